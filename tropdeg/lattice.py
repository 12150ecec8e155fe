"""Exact integer linear algebra: kernels, saturations, determinants, Smith invariants.

Everything here is exact (python-flint's ``fmpz_mat`` over Python ints); floating point never
enters.  Lattices are given by generating vectors, as tuples of Python ints.

Conventions: a *lattice basis of a linear space V* means a basis of the saturated lattice
``V ∩ Z^n``; the functions accept any spanning set of ``V``.
"""

from __future__ import annotations

from collections.abc import Sequence
from math import gcd

import flint

IntVector = tuple[int, ...]
IntMatrix = tuple[IntVector, ...]


def _fmpz(rows: Sequence[Sequence[int]], ncols: int) -> flint.fmpz_mat:
    return flint.fmpz_mat(len(rows), ncols, [int(x) for row in rows for x in row])


def _rows(m: flint.fmpz_mat) -> IntMatrix:
    return tuple(tuple(int(x) for x in row) for row in m.tolist())


def rank(rows: Sequence[Sequence[int]], ncols: int | None = None) -> int:
    """Rank of an integer matrix given by its rows."""
    if not rows:
        return 0
    n = len(rows[0]) if ncols is None else ncols
    return int(_fmpz(rows, n).rank())


def determinant(rows: Sequence[Sequence[int]]) -> int:
    """Exact determinant of a square integer matrix."""
    n = len(rows)
    if n == 0:
        return 1
    return int(_fmpz(rows, n).det())


def integer_kernel(rows: Sequence[Sequence[int]], ncols: int) -> IntMatrix:
    """A basis of ``{x ∈ Z^ncols : M x = 0}`` for the matrix M with the given rows.

    The kernel lattice is saturated.  It is read off the Hermite normal form of ``[Mᵀ | I]``:
    the rows whose ``Mᵀ`` part vanishes carry the unimodular multipliers that kill ``Mᵀ``.
    The basis is LLL-reduced, so that it is short and readable.

    >>> integer_kernel([(1, 1, 1)], 3)
    ((1, 0, -1), (0, 1, -1))
    """
    m = len(rows)
    if m == 0:
        return tuple(tuple(int(i == j) for j in range(ncols)) for i in range(ncols))
    aug = [
        [int(rows[i][j]) for i in range(m)] + [int(j == k) for k in range(ncols)]
        for j in range(ncols)
    ]
    h = _rows(_fmpz(aug, m + ncols).hnf())
    kernel = [row[m:] for row in h if not any(row[:m])]
    if not kernel:
        return ()
    return _lll(kernel)


def _lll(rows: Sequence[Sequence[int]]) -> IntMatrix:
    ncols = len(rows[0])
    reduced = _rows(_fmpz(rows, ncols).lll())
    return tuple(_normalize_sign(r) for r in reduced if any(r))


def _normalize_sign(v: Sequence[int]) -> IntVector:
    """Make the first nonzero entry positive (a canonical sign for basis vectors)."""
    for x in v:
        if x:
            return tuple(v) if x > 0 else tuple(-y for y in v)
    return tuple(v)


def saturation(rows: Sequence[Sequence[int]], ncols: int) -> IntMatrix:
    """A basis of ``span_R(rows) ∩ Z^ncols``: the kernel of the kernel.

    >>> saturation([(2, 4)], 2)
    ((1, 2),)
    """
    if not rows or rank(rows, ncols) == 0:
        return ()
    dual = integer_kernel(rows, ncols)
    return integer_kernel(dual, ncols)


def smith_invariants(rows: Sequence[Sequence[int]], ncols: int) -> tuple[int, ...]:
    """The nonzero invariant factors d_1 | d_2 | ... of an integer matrix."""
    if not rows:
        return ()
    s = _rows(_fmpz(rows, ncols).snf())
    return tuple(abs(s[i][i]) for i in range(min(len(s), ncols)) if s[i][i] != 0)


def lattice_index(sub: Sequence[Sequence[int]], ncols: int) -> int:
    """Index of the lattice spanned by ``sub`` in its saturation ``span ∩ Z^n``.

    It is the product of the Smith invariants of ``sub``.
    """
    index = 1
    for d in smith_invariants(sub, ncols):
        index *= d
    return index


def primitive(v: Sequence[int]) -> IntVector:
    """The primitive integer vector on the ray through a nonzero integer vector ``v``."""
    g = 0
    for x in v:
        g = gcd(g, int(x))
    if g == 0:
        raise ValueError("the zero vector has no primitive direction")
    return tuple(int(x) // g for x in v)


def mat_vec(rows: Sequence[Sequence[int]], v: Sequence[int]) -> IntVector:
    """The product ``M v`` of an integer matrix and an integer vector."""
    return tuple(sum(int(a) * int(b) for a, b in zip(row, v, strict=True)) for row in rows)
