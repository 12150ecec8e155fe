"""The C kernels of :mod:`tropdeg.engine.batched` (``tropdeg/_kernels.c``), loaded with ctypes.

They are built when tropdeg is installed with a C compiler (``setup.py``; optional).  Without
them, or with ``TROPDEG_KERNELS=numpy`` in the environment, the engine runs the same exact
steps in numpy.  :func:`library` returns None then; :func:`status` says which is in use.

:func:`ratio_test`, :func:`enter_walks`, :func:`rank_one`, :func:`relint`, :func:`tie_keys`,
:func:`key_counts`, :func:`level_cofaces` and :class:`KeySet` marshal numpy arrays (int64, last
axis contiguous; strides are passed in elements), check the shapes and indices the C code
relies on, and raise :class:`KernelError` with the kernel's return code when it refuses;
arguments that break what the C code relies on (a bug of the caller) raise
:class:`~tropdeg.errors.InternalError` before the call.
"""

from __future__ import annotations

import ctypes
from pathlib import Path
from typing import Any

import numpy as np

from tropdeg import _clib
from tropdeg.errors import InternalError

# The kernels' return codes, and the version of their calling convention (see _kernels.c).
OK, TIE, REMAINDER, OVERFLOW, INVALID = 0, 1, 2, 3, 4
ABI = 11

_I64 = ctypes.c_int64
_PTR = ctypes.c_void_p
_RANK_ONE_TAIL = (_PTR, _PTR, _I64, _I64, _PTR, _I64, _I64)  # div, out; o_item, small; bounds;
# rows, ties
# The argument types, in the order of the C prototypes.
_SIGNATURES = {
    # k, d, rows; slack, s_item; rates, r_item, r_dir; out
    "ratio_test": [_I64, _I64, _I64, _PTR, _I64, _PTR, _I64, _I64, _PTR],
    # nw, rows, width, m, n; pt, ray, scale, state; s_item, s_dir; rays, ext, tiecoord; full,
    # small; delta_out, row
    "enter_walks": [*[_I64] * 5, *[_PTR] * 4, _I64, _I64, *[_PTR] * 3, _I64, _I64, _PTR, _PTR],
    # k, cols, width; idx, a, M; m_item, m_col; u, u_item; v, v_item; then the tail
    "rank_one": [*[_I64] * 3, *[_PTR] * 3, _I64, _I64, _PTR, _I64, _PTR, _I64, *_RANK_ONE_TAIL],
    # k, n, f; faces, table, k_table, index, facets, a; zs, z_item; zc, xi, s; wp, w_item;
    # small; out
    "relint": [*[_I64] * 3, _PTR, _PTR, _I64, *[_PTR] * 4, _I64, *[_PTR] * 4, _I64, _I64, _PTR],
    # k, m, shift, faces, ties, which, keys
    "tie_keys": [*[_I64] * 3, *[_PTR] * 4],
    # n, words, keys, table, cap, fresh, count
    "insert_keys": [_I64, _I64, _PTR, _PTR, _I64, _PTR, _PTR],
    # n, words, keys, table, counts, cap, mult
    "key_counts": [_I64, _I64, _PTR, _PTR, _PTR, _I64, _PTR],
    # faces, f, r, n; rays, facets, table, k_table, index, prim; small, n_below; start,
    # face_out, ray_out, ratio_out
    "level_cofaces": [*[_I64] * 4, _PTR, _PTR, _PTR, _I64, _PTR, _PTR, _I64, _I64, *[_PTR] * 4],
}


def _load() -> tuple[ctypes.CDLL | None, str]:
    """The kernels and "C kernels", or None and why numpy runs instead (ABI read now)."""
    here = Path(__file__).resolve().parent
    return _clib.load(here, "_kernels", "tropdeg_kernels_abi", ABI, _SIGNATURES)


_LIBRARY = _clib.KernelLibrary(_load)
library, status, reload = _LIBRARY.library, _LIBRARY.status, _LIBRARY.reload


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


def _abs_max(a: np.ndarray) -> int:
    """max |a| as a Python integer (0 for an empty array)."""
    return max(int(a.max()), -int(a.min())) if a.size else 0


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
    small: bool = True,
) -> tuple[np.ndarray, np.ndarray]:
    """The walks from the points pt[w] (scale, state) along rays[ray[w]]: (row, δ).

    ``row[w]`` is the blocking row (−1: a ray); δ (walks, width) only if ``full``, else an
    empty array.  ``ext`` maps the entries of δ to ambient coordinates, ``tiecoord`` the ties
    of every point.  ``small``: max|ρ|·(max c + m·max|state[:, 1:]|) < 2^62 is known, so int64
    suffices; otherwise δ is accumulated in 128 bits and must fit (OVERFLOW).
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
                *(tiecoord.ctypes.data, int(full), int(small)),
                *(delta.ctypes.data, row.ctypes.data),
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
    slacks: tuple[int, int] | None = None,
) -> tuple[int, int]:
    """out[i] = (a_i·M[idx_i] + u_i ⊗ v_i) / div_i, exactly.

    M (·, C, W), u (k, C), v (k, W), out (k, C', W) with C' ≥ C (columns C.. are left alone).
    ``small``: |a·M| + |u·v| < 2^62 is known, so int64 suffices.  With ``slacks`` = (rows,
    ties), column 0 of each out[i] must have exactly ``ties`` zeros and no negative entry
    among its first ``rows`` entries (the slacks of a new vertex), else KernelError INVALID.
    Returns the bounds max |out| over column 0 and over the columns 1..C − 1.
    """
    k, cols = u.shape
    width = m.shape[2]
    rows, ties = slacks if slacks is not None else (0, -1)
    _require(len(idx) == len(a) == len(div) == k and v.shape == (k, width), "rank_one: lengths")
    _require(m.shape[1] >= cols and out.shape[1] >= cols, "rank_one: columns")
    _require(_within(np.asarray(idx), len(m)), "rank_one: an index")
    _require(0 <= rows <= width, "rank_one: the slack rows")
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
                *(out.ctypes.data, o_item, int(small), bounds.ctypes.data, rows, ties),
            )
        )
    return int(bounds[0]), int(bounds[1])


def tie_keys(
    lib: Any, faces: np.ndarray, ties: np.ndarray, shift: int, which: np.ndarray | None = None
) -> np.ndarray:
    """faces·2^shift + Σ_q 2^ties[t, q] for each item, t = which[i] (or i): one int64 each.

    Ties outside 0 .. shift − 1, or faces of 2^(62 − shift) or more: KernelError OVERFLOW.
    """
    faces, ties = _int64(faces), _int64(ties)
    k, m = len(faces), ties.shape[1]
    _require(0 < shift <= 62 and ties.ndim == 2, "tie_keys: shapes")
    if which is not None:
        which = _int64(which)
        _require(len(which) == k and _within(which, len(ties)), "tie_keys: an index")
    else:
        _require(len(ties) == k, "tie_keys: lengths")
    keys = np.empty(k, dtype=np.int64)
    if k:
        pointer = which.ctypes.data if which is not None else None
        _run(
            lib.tie_keys(
                k, m, shift, faces.ctypes.data, ties.ctypes.data, pointer, keys.ctypes.data
            )
        )
    return keys


def relint(
    lib: Any,
    faces: np.ndarray,
    table: np.ndarray,
    index: np.ndarray,
    facets: np.ndarray,
    a: np.ndarray,
    zs: np.ndarray,
    zc: np.ndarray,
    xi: np.ndarray,
    s: np.ndarray,
    wp: np.ndarray,
    small: bool = False,
) -> np.ndarray:
    """Whether w = a·(zs + zc·ξ) + s·wp lies strictly inside every facet of its face (bool, k).

    The inward normals of one level are ``table`` (k_table, n) and the row ``index`` (faces, f)
    of each facet's normal; ``facets`` (faces, f) is −1 padded.  The items' ``faces``, ``a``,
    ``zc``, ``s`` (k,) and ``zs``, ``wp`` (k, n).  A zero on a facet: TIE; a row outside the
    table: INVALID.  The caller bounds n·max|h|·(|a|·|zs + zc·ξ| + |s|·|wp|) below 2^126, and
    with ``small`` below 2^62 (int64 arithmetic is then exact).
    """
    faces, a, zc, s, xi = (_int64(x) for x in (faces, a, zc, s, xi))
    table, index, facets, zs, wp = (_int64(x) for x in (table, index, facets, zs, wp))
    k, (n_faces, f), n = len(faces), facets.shape, table.shape[1]
    _require(index.shape == (n_faces, f) and len(xi) == n, "relint: level shapes")
    _require(len(a) == len(zc) == len(s) == k, "relint: lengths")
    _require(zs.shape == (k, n) and wp.shape == (k, n), "relint: item shapes")
    _require(_within(faces, n_faces), "relint: a face index")
    out = np.empty(k, dtype=np.int64)
    if k:
        (z_item,), (w_item,) = _strides(zs), _strides(wp)
        _run(
            lib.relint(
                *(k, n, f, faces.ctypes.data, table.ctypes.data, len(table)),
                *(index.ctypes.data, facets.ctypes.data, a.ctypes.data, zs.ctypes.data, z_item),
                *(zc.ctypes.data, xi.ctypes.data, s.ctypes.data, wp.ctypes.data, w_item),
                *(int(small), out.ctypes.data),
            )
        )
    return out.astype(bool)


def _capacity(n: int) -> int:
    """A power of two at least 2n (a hash table at most half full)."""
    return 1 << max(4, (2 * n - 1).bit_length())


def _key_rows(keys: np.ndarray, what: str) -> np.ndarray:
    """Keys (k,) or (k, words) as a contiguous int64 array (k, words), first words ≥ 0."""
    keys = _int64(keys)
    rows = keys[:, None] if keys.ndim == 1 else keys
    _require(rows.ndim == 2 and rows.shape[1] >= 1, f"{what}: keys of no words")
    _require(not len(rows) or int(rows[:, 0].min()) >= 0, f"{what}: a negative key")
    return rows


class KeySet:
    """A growing set of keys of ``words`` int64 each, the first non-negative (a hash table in C).

    Keys are passed as (k,) for one word, or (k, words).
    """

    def __init__(self, lib: Any, words: int = 1) -> None:
        self.lib = lib
        self.words = words
        self.size = 0
        self.table = np.full((_capacity(0), words), -1, dtype=np.int64)

    def insert(self, keys: np.ndarray) -> np.ndarray:
        """Indices (increasing) of the first occurrence of each key not in the set; adds them."""
        rows = _key_rows(keys, "KeySet")
        _require(rows.shape[1] == self.words, "KeySet: keys of another width")
        if len(self.table) < _capacity(self.size + len(rows)):
            old = np.ascontiguousarray(self.table[self.table[:, 0] >= 0])
            self.table = np.full((_capacity(self.size + len(rows)), self.words), -1, np.int64)
            self.size = 0
            self._insert(old)
        return self._insert(rows)

    def _insert(self, rows: np.ndarray) -> np.ndarray:
        fresh = np.empty(len(rows), dtype=np.int64)
        count = np.zeros(1, dtype=np.int64)
        if len(rows):
            _run(
                self.lib.insert_keys(
                    *(len(rows), self.words, rows.ctypes.data, self.table.ctypes.data),
                    *(len(self.table), fresh.ctypes.data, count.ctypes.data),
                )
            )
        self.size += int(count[0])
        return fresh[: int(count[0])]


def key_counts(lib: Any, keys: np.ndarray) -> np.ndarray:
    """The number of occurrences of each key among ``keys`` ((k,) or (k, words), first ≥ 0)."""
    rows = _key_rows(keys, "key_counts")
    words = rows.shape[1]
    cap = _capacity(len(rows))
    table = np.full((cap, words), -1, dtype=np.int64)
    counts = np.zeros(cap, dtype=np.int64)
    mult = np.empty(len(rows), dtype=np.int64)
    if len(rows):
        _run(
            lib.key_counts(
                *(len(rows), words, rows.ctypes.data, table.ctypes.data, counts.ctypes.data),
                *(cap, mult.ctypes.data),
            )
        )
    return mult


def level_cofaces(
    lib: Any,
    rays: np.ndarray,
    facets: np.ndarray,
    table: np.ndarray,
    index: np.ndarray,
    prim: np.ndarray,
    n_below: int,
) -> tuple[np.ndarray, ...]:
    """The pairs (g, p) of a face g of one level and a facet p of it, listed by the facet
    facets[g, p] (one of ``n_below`` faces one level down): (start, face, ray, ratio).

    The pairs on facet F are start[F] .. start[F + 1] − 1, in the order of (g, p); for each,
    ``face`` is g, ``ray`` the ray of g with the smallest h_p > 0 on the primitive rays
    ``prim`` and ``ratio`` that h_p over the gcd of h_p on the rays of g.  ``rays`` (faces, r)
    and ``facets`` (faces, f) are −1 padded; the normal h_p is row ``index[g, p]`` of
    ``table`` (k_table, n).
    """
    rays, facets, table, index, prim = (_int64(x) for x in (rays, facets, table, index, prim))
    (faces, r), (_, f) = rays.shape, facets.shape
    n = prim.shape[1]
    _require(facets.shape[0] == faces and index.shape == (faces, f), "level_cofaces: shapes")
    _require(table.ndim == 2 and table.shape[1] == n, "level_cofaces: the normals' shape")
    _require(not rays.size or int(rays.max()) < len(prim), "level_cofaces: a ray index")
    pairs = int(np.count_nonzero(facets >= 0))
    start = np.zeros(n_below + 1, dtype=np.int64)
    face, ray, ratio = (np.empty(pairs, dtype=np.int64) for _ in range(3))
    if pairs:
        bound = max(_abs_max(table), 1) * max(_abs_max(prim), 1) * n
        _run(
            lib.level_cofaces(
                *(faces, f, r, n, rays.ctypes.data, facets.ctypes.data),
                *(table.ctypes.data, len(table), index.ctypes.data, prim.ctypes.data),
                *(int(bound < 2**62), n_below, start.ctypes.data, face.ctypes.data),
                *(ray.ctypes.data, ratio.ctypes.data),
            )
        )
    return start, face, ray, ratio
