"""Loading tropdeg's optional C kernels with ctypes (one loader for every kernel library).

A kernel library is plain C built by ``setup.py`` next to its Python module (``optional=True``:
without a C compiler it is missing and numpy runs the same algorithm).  It exports
``<abi_symbol>()`` returning its calling-convention version; a library of another version is
not used.  ``TROPDEG_KERNELS=numpy`` in the environment turns every kernel library off.
"""

from __future__ import annotations

import ctypes
import importlib.machinery
import os
from collections.abc import Callable
from functools import cache
from pathlib import Path
from typing import Any


def _path(folder: Path, stem: str) -> Path | None:
    for suffix in importlib.machinery.EXTENSION_SUFFIXES:
        candidate = folder / f"{stem}{suffix}"
        if candidate.exists():
            return candidate
    return None


def load(
    folder: Path, stem: str, abi_symbol: str, abi: int, signatures: dict[str, list[Any]]
) -> tuple[ctypes.CDLL | None, str]:
    """The library ``folder/stem*.so`` with typed functions and "C kernels", or None and why.

    ``signatures`` maps each function to its ctypes argument types; every function returns a
    C ``int``.
    """
    if os.environ.get("TROPDEG_KERNELS", "").lower() == "numpy":
        return None, "numpy (TROPDEG_KERNELS=numpy)"
    path = _path(folder, stem)
    if path is None:
        return None, "numpy (the C kernels are not built: reinstall tropdeg with a C compiler)"
    try:
        lib = ctypes.CDLL(str(path))
        version = getattr(lib, abi_symbol)
    except (OSError, AttributeError) as exc:
        return None, f"numpy (the C kernels at {path} do not load: {exc})"
    version.restype = ctypes.c_int
    if version() != abi:
        return None, f"numpy (the C kernels at {path} are out of date: reinstall tropdeg)"
    for name, argtypes in signatures.items():
        fn = getattr(lib, name, None)
        if fn is None:
            return None, f"numpy (the C kernels at {path} lack {name}: reinstall tropdeg)"
        fn.argtypes = argtypes
        fn.restype = ctypes.c_int
    return lib, "C kernels"


class KernelLibrary:
    """One kernel library, loaded by ``load`` (a call of :func:`load`) on first use.

    A module exposes :meth:`library`, :meth:`status` and :meth:`reload` as its own functions.
    """

    def __init__(self, load: Callable[[], tuple[ctypes.CDLL | None, str]]) -> None:
        self._load = cache(load)

    def library(self) -> ctypes.CDLL | None:
        """The loaded kernels, or None (not built, out of date, or TROPDEG_KERNELS=numpy)."""
        return self._load()[0]

    def status(self) -> str:
        """'C kernels' or 'numpy (…why…)', for messages and benchmarks."""
        return self._load()[1]

    def reload(self) -> None:
        """Forget the loaded kernels, e.g. after changing TROPDEG_KERNELS."""
        self._load.cache_clear()
