"""The C kernels of :mod:`tropdeg.batched` (``tropdeg/_kernels.c``), loaded with ctypes.

They are built when tropdeg is installed with a C compiler (``setup.py``; optional).  Without
them, or with ``TROPDEG_KERNELS=numpy`` in the environment, the engine runs the same exact
steps in numpy.  :func:`library` returns None then; :func:`status` says which is in use.
"""

from __future__ import annotations

import ctypes
import importlib.machinery
import os
from functools import cache
from pathlib import Path

# The kernels' return codes (see _kernels.c).
OK, TIE, REMAINDER, OVERFLOW = 0, 1, 2, 3

_I64 = ctypes.c_int64
_PTR = ctypes.c_void_p
_RANK_ONE_TAIL = (_PTR, _PTR, _I64, _I64, _PTR)
_SIGNATURES = {
    "ratio_test": [_I64, _I64, _I64, _PTR, _I64, _PTR, _I64, _I64, _PTR],
    "enter_walks": [*[_I64] * 5, *[_PTR] * 4, _I64, _I64, *[_PTR] * 3, _I64, _PTR, _PTR],
    # k, cols, width; idx, a, M; m_item, m_col; u, u_item; v, v_item; div, out, o_item, small,
    # bounds
    "rank_one": [*[_I64] * 3, *[_PTR] * 3, *[_I64] * 2, _PTR, _I64, _PTR, _I64, *_RANK_ONE_TAIL],
}


def _path() -> Path | None:
    here = Path(__file__).resolve().parent
    for suffix in importlib.machinery.EXTENSION_SUFFIXES:
        candidate = here / f"_kernels{suffix}"
        if candidate.exists():
            return candidate
    return None


@cache
def library() -> ctypes.CDLL | None:
    """The loaded kernels, or None (not built, or disabled by TROPDEG_KERNELS=numpy)."""
    if os.environ.get("TROPDEG_KERNELS", "").lower() == "numpy":
        return None
    path = _path()
    if path is None:
        return None
    try:
        lib = ctypes.CDLL(str(path))
    except OSError:
        return None
    for name, argtypes in _SIGNATURES.items():
        fn = getattr(lib, name)
        fn.argtypes = argtypes
        fn.restype = ctypes.c_int
    return lib


def status() -> str:
    """'C kernels' or 'numpy (…why…)', for messages and benchmarks."""
    if library() is not None:
        return "C kernels"
    if os.environ.get("TROPDEG_KERNELS", "").lower() == "numpy":
        return "numpy (TROPDEG_KERNELS=numpy)"
    return "numpy (the C kernels are not built: reinstall tropdeg with a C compiler)"
