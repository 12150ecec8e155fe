"""The C kernels of :mod:`tropdeg.engine.batched` (``tropdeg/_kernels.c``), loaded with ctypes.

They are built when tropdeg is installed with a C compiler (``setup.py``; optional).  Without
them, or with ``TROPDEG_KERNELS=numpy`` in the environment, the engine runs the same exact
steps in numpy.  :func:`library` returns None then; :func:`status` says which is in use.

:func:`ratio_test`, :func:`enter_walks`, :func:`rank_one`, :func:`key_counts` and
:class:`KeySet` marshal numpy arrays (int64, last axis contiguous; strides are passed in
elements), check the shapes and indices the C code relies on, and raise :class:`KernelError`
with the kernel's return code when it refuses; arguments that break what the C code relies on
(a bug of the caller) raise :class:`~tropdeg.errors.InternalError` before the call.
"""

from __future__ import annotations

import ctypes
import importlib.machinery
import os
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

from tropdeg.errors import InternalError

# The kernels' return codes, and the version of their calling convention (see _kernels.c).
OK, TIE, REMAINDER, OVERFLOW = 0, 1, 2, 3
ABI = 3

_I64 = ctypes.c_int64
_PTR = ctypes.c_void_p
_RANK_ONE_TAIL = (_PTR, _PTR, _I64, _I64, _PTR)  # div, out; o_item, small; bounds
# The argument types, in the order of the C prototypes.
_SIGNATURES = {
    # k, d, rows; slack, s_item; rates, r_item, r_dir; out
    "ratio_test": [_I64, _I64, _I64, _PTR, _I64, _PTR, _I64, _I64, _PTR],
    # nw, rows, width, m, n; pt, ray, scale, state; s_item, s_dir; rays, ext, tiecoord; full;
    # delta_out, row
    "enter_walks": [*[_I64] * 5, *[_PTR] * 4, _I64, _I64, *[_PTR] * 3, _I64, _PTR, _PTR],
    # k, cols, width; idx, a, M; m_item, m_col; u, u_item; v, v_item; then the tail
    "rank_one": [*[_I64] * 3, *[_PTR] * 3, _I64, _I64, _PTR, _I64, _PTR, _I64, *_RANK_ONE_TAIL],
    # n, keys, table, cap, fresh, count
    "insert_keys": [_I64, _PTR, _PTR, _I64, _PTR, _PTR],
    # n, keys, table, counts, cap, mult
    "key_counts": [_I64, _PTR, _PTR, _PTR, _I64, _PTR],
}


def _path() -> Path | None:
    here = Path(__file__).resolve().parent
    for suffix in importlib.machinery.EXTENSION_SUFFIXES:
        candidate = here / f"_kernels{suffix}"
        if candidate.exists():
            return candidate
    return None


@cache
def _load() -> tuple[ctypes.CDLL | None, str]:
    """The kernels and "C kernels", or None and why numpy runs instead."""
    if os.environ.get("TROPDEG_KERNELS", "").lower() == "numpy":
        return None, "numpy (TROPDEG_KERNELS=numpy)"
    path = _path()
    if path is None:
        return None, "numpy (the C kernels are not built: reinstall tropdeg with a C compiler)"
    try:
        lib = ctypes.CDLL(str(path))
        version = lib.tropdeg_kernels_abi
    except (OSError, AttributeError) as exc:
        return None, f"numpy (the C kernels at {path} do not load: {exc})"
    version.restype = ctypes.c_int
    if version() != ABI:
        return None, f"numpy (the C kernels at {path} are out of date: reinstall tropdeg)"
    for name, argtypes in _SIGNATURES.items():
        fn = getattr(lib, name)
        fn.argtypes = argtypes
        fn.restype = ctypes.c_int
    return lib, "C kernels"


def library() -> ctypes.CDLL | None:
    """The loaded kernels, or None (not built, out of date, or TROPDEG_KERNELS=numpy)."""
    return _load()[0]


def status() -> str:
    """'C kernels' or 'numpy (…why…)', for messages and benchmarks."""
    return _load()[1]


def reload() -> None:
    """Forget the loaded kernels, e.g. after changing TROPDEG_KERNELS."""
    _load.cache_clear()


class KernelError(Exception):
    """A kernel refused: ``code`` is TIE (ξ not generic), REMAINDER or OVERFLOW."""

    def __init__(self, code: int) -> None:
        super().__init__(code)
        self.code = code


def _run(code: int) -> None:
    if code != OK:
        raise KernelError(code)


def _strides(a: np.ndarray) -> tuple[int, ...]:
    """The strides of ``a`` in elements, but the last (which must be 1)."""
    if a.dtype != np.int64 or a.strides[-1] != a.itemsize:
        raise InternalError("a kernel argument is not int64 with a contiguous last axis")
    return tuple(x // a.itemsize for x in a.strides[:-1])


def _require(ok: bool, what: str) -> None:
    if not ok:
        raise InternalError(f"bad kernel arguments ({what})")


def _within(index: np.ndarray, size: int) -> bool:
    return not len(index) or (int(index.min()) >= 0 and int(index.max()) < size)


def _int64(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.int64)


def ratio_test(lib: Any, slack: np.ndarray, rates: np.ndarray) -> np.ndarray:
    """For slack (k, R) and rates (k, d, R): the blocking row of each direction (−1: a ray)."""
    k, d, rows = rates.shape
    _require(slack.shape[0] == k and slack.shape[1] >= rows, "ratio_test: slack shape")
    out = np.empty((k, d), dtype=np.int64)
    if k and d:
        (s_item,), (r_item, r_dir) = _strides(slack), _strides(rates)
        _run(
            lib.ratio_test(
                *(k, d, rows, slack.ctypes.data, s_item, rates.ctypes.data, r_item, r_dir),
                out.ctypes.data,
            )
        )
    return out


def enter_walks(
    lib: Any,
    pt: np.ndarray,
    ray: np.ndarray,
    scale: np.ndarray,
    state: np.ndarray,
    rays: np.ndarray,
    ext: np.ndarray,
    tiecoord: np.ndarray,
    rows: int,
    full: bool,
) -> tuple[np.ndarray, np.ndarray]:
    """The walks from the points pt[w] (scale, state) along rays[ray[w]]: (row, δ).

    ``row[w]`` is the blocking row (−1: a ray); δ (walks, width) only if ``full``, else an
    empty array.  ``ext`` maps the entries of δ to ambient coordinates, ``tiecoord`` the ties
    of every point.
    """
    pt, ray, scale, ext, tiecoord = (_int64(x) for x in (pt, ray, scale, ext, tiecoord))
    rays = _int64(rays)
    nw, width, (n, m) = len(pt), len(ext), (rays.shape[1], tiecoord.shape[1])
    _require(len(ray) == nw and len(scale) == len(state) == len(tiecoord), "enter_walks: lengths")
    _require(state.shape[1] > m and state.shape[2] >= width >= rows, "enter_walks: state shape")
    _require(_within(pt, len(state)) and _within(ray, len(rays)), "enter_walks: an index")
    _require(_within(ext, n) and _within(tiecoord, n), "enter_walks: a coordinate")
    delta = np.empty((nw if full else 1, width), dtype=np.int64)
    row = np.empty(nw, dtype=np.int64)
    if nw:
        s_item, s_dir = _strides(state)
        _run(
            lib.enter_walks(
                *(nw, rows, width, m, n, pt.ctypes.data, ray.ctypes.data, scale.ctypes.data),
                *(state.ctypes.data, s_item, s_dir, rays.ctypes.data, ext.ctypes.data),
                *(tiecoord.ctypes.data, int(full), delta.ctypes.data, row.ctypes.data),
            )
        )
    return row, delta if full else delta[:0]


def rank_one(
    lib: Any,
    idx: np.ndarray,
    a: np.ndarray,
    m: np.ndarray,
    u: np.ndarray,
    v: np.ndarray,
    div: np.ndarray,
    out: np.ndarray,
    small: bool,
) -> tuple[int, int]:
    """out[i] = (a_i·M[idx_i] + u_i ⊗ v_i) / div_i, exactly.

    M (·, C, W), u (k, C), v (k, W), out (k, C', W) with C' ≥ C (columns C.. are left alone).
    ``small``: |a·M| + |u·v| < 2^62 is known, so int64 suffices.  Returns the bounds max |out|
    over column 0 and over the columns 1..C − 1.
    """
    k, cols = u.shape
    width = m.shape[2]
    _require(len(idx) == len(a) == len(div) == k and v.shape == (k, width), "rank_one: lengths")
    _require(m.shape[1] >= cols and out.shape[1] >= cols, "rank_one: columns")
    _require(_within(np.asarray(idx), len(m)), "rank_one: an index")
    bounds = np.zeros(2, dtype=np.int64)
    if k:
        idx, a, div = (_int64(x) for x in (idx, a, div))
        (m_item, m_col), (u_item,), (v_item,) = _strides(m), _strides(u), _strides(v)
        o_item, o_col = _strides(out)
        if o_col != width or out.shape[0] != k:
            raise InternalError("the output of rank_one has the wrong layout")
        _run(
            lib.rank_one(
                *(k, cols, width, idx.ctypes.data, a.ctypes.data, m.ctypes.data, m_item, m_col),
                *(u.ctypes.data, u_item, v.ctypes.data, v_item, div.ctypes.data),
                *(out.ctypes.data, o_item, int(small), bounds.ctypes.data),
            )
        )
    return int(bounds[0]), int(bounds[1])


def _capacity(n: int) -> int:
    """A power of two at least 2n (a hash table at most half full)."""
    return 1 << max(4, (2 * n - 1).bit_length())


class KeySet:
    """A growing set of non-negative int64 keys (a hash table in C)."""

    def __init__(self, lib: Any) -> None:
        self.lib = lib
        self.size = 0
        self.table = np.full(_capacity(0), -1, dtype=np.int64)

    def insert(self, keys: np.ndarray) -> np.ndarray:
        """Indices (increasing) of the first occurrence of each key not in the set; adds them."""
        keys = _int64(keys)
        if len(self.table) < _capacity(self.size + len(keys)):
            old = self.table[self.table >= 0]
            self.table = np.full(_capacity(self.size + len(keys)), -1, dtype=np.int64)
            self.size = 0
            self._insert(old)
        return self._insert(keys)

    def _insert(self, keys: np.ndarray) -> np.ndarray:
        _require(not len(keys) or int(keys.min()) >= 0, "KeySet: a negative key")
        fresh = np.empty(len(keys), dtype=np.int64)
        count = np.zeros(1, dtype=np.int64)
        if len(keys):
            _run(
                self.lib.insert_keys(
                    len(keys),
                    keys.ctypes.data,
                    self.table.ctypes.data,
                    len(self.table),
                    fresh.ctypes.data,
                    count.ctypes.data,
                )
            )
        self.size += int(count[0])
        return fresh[: int(count[0])]


def key_counts(lib: Any, keys: np.ndarray) -> np.ndarray:
    """The number of occurrences of each key among ``keys`` (non-negative int64)."""
    keys = _int64(keys)
    _require(not len(keys) or int(keys.min()) >= 0, "key_counts: a negative key")
    cap = _capacity(len(keys))
    table = np.full(cap, -1, dtype=np.int64)
    counts = np.zeros(cap, dtype=np.int64)
    mult = np.empty(len(keys), dtype=np.int64)
    if len(keys):
        _run(
            lib.key_counts(
                len(keys),
                keys.ctypes.data,
                table.ctypes.data,
                counts.ctypes.data,
                cap,
                mult.ctypes.data,
            )
        )
    return mult
