"""Substitution m = K γ of eq. (26) into the generators of I(X_[u]), vectorised over a batch.

With K the (N+1) × k null-space basis of the constraint matrix C and γ = (γ_1, …, γ_{k−1}, 1),
every coordinate m_j = Σ_l K_jl γ_l is a linear form, and a homogeneous generator g of degree D
becomes a polynomial of degree ≤ D in γ_1, …, γ_{k−1}.  Its coefficients are computed by
multiplying linear forms along a tree of monomials (each monomial of degree d is its parent of
degree d − 1 times one coordinate), one stacked product and one scatter matrix per degree, and
then one matrix product per generator degree.  The same code runs on float/complex arrays
(the online solver), on int64 arrays mod p (the offline generator) and on object arrays of
Fractions (exact systems for msolve).
"""

from __future__ import annotations

from collections.abc import Sequence
from fractions import Fraction
from itertools import combinations_with_replacement
from typing import Any

import numpy as np

from tropdeg.solvers.problem import SparsePoly

__all__ = ["Expander", "homogeneous_monomials"]


def homogeneous_monomials(k: int, d: int) -> list[tuple[int, ...]]:
    """All exponent vectors of degree d in k variables, in a fixed order."""
    out = []
    for combo in combinations_with_replacement(range(k), d):
        e = [0] * k
        for i in combo:
            e[i] += 1
        out.append(tuple(e))
    return out


class Expander:
    """Coefficients of g(K γ) for every generator g, as arrays (B, M_D) per generator.

    ``slots[i]`` lists, for generator i, the dehomogenised γ-exponents (length k − 1) of its
    coefficients in the order of the output columns.
    """

    CHUNK = 16
    """Instances per pass: the per-degree arrays of a chunk stay in the cache."""

    def __init__(self, generators: Sequence[SparsePoly], k: int) -> None:
        self.k = k
        self.generators = tuple(generators)
        degrees = []
        for g in self.generators:
            ds = {sum(e) for _, e in g}
            if len(ds) != 1:
                raise ValueError("generators must be homogeneous")
            degrees.append(ds.pop())
        self.degrees = tuple(degrees)
        dmax = max(degrees)
        # monomials in m as sorted variable tuples; levels by degree
        level: list[dict[tuple[int, ...], int]] = [{} for _ in range(dmax + 1)]
        level[0][()] = 0
        for g in self.generators:
            for _, e in g:
                mono = tuple(j for j, a in enumerate(e) for _ in range(a))
                for d in range(1, len(mono) + 1):
                    level[d].setdefault(mono[:d], len(level[d]))
        self.level_monos = [list(lv) for lv in level]
        self.parent = [
            np.array([level[d - 1][m[:-1]] for m in self.level_monos[d]], dtype=np.intp)
            for d in range(1, dmax + 1)
        ]
        self.var = [
            np.array([m[-1] for m in self.level_monos[d]], dtype=np.intp)
            for d in range(1, dmax + 1)
        ]
        self.hom = [homogeneous_monomials(k, d) for d in range(dmax + 1)]
        hom_index = [{m: i for i, m in enumerate(h)} for h in self.hom]
        # pidx[d-2][t, b]: index of α_t − e_b among degree d − 1 (or the padding index)
        self.pidx: list[np.ndarray] = []
        for d in range(2, dmax + 1):
            pad = len(self.hom[d - 1])
            idx = np.full((len(self.hom[d]), k), pad, dtype=np.intp)
            for t, hmono in enumerate(self.hom[d]):
                for b in range(k):
                    if hmono[b]:
                        lower = list(hmono)
                        lower[b] -= 1
                        idx[t, b] = hom_index[d - 1][tuple(lower)]
            self.pidx.append(idx)
        # generator matrices per degree
        self.by_degree: dict[int, list[int]] = {}
        for i, d in enumerate(degrees):
            self.by_degree.setdefault(d, []).append(i)
        self.gen_matrix: dict[int, list[list[tuple[int, Fraction]]]] = {}
        for d, members in self.by_degree.items():
            rows = []
            for i in members:
                row = []
                for c, e in self.generators[i]:
                    key = tuple(j for j, a in enumerate(e) for _ in range(a))
                    row.append((level[d][key], c))
                rows.append(row)
            self.gen_matrix[d] = rows
        self.slots = [[m[:-1] for m in self.hom[d]] for d in degrees]
        self._dense: dict[tuple[int, str], np.ndarray] = {}

    def _gmat(self, d: int, kind: str, p: int | None) -> np.ndarray:
        key = (d, kind)
        if key not in self._dense:
            rows = self.gen_matrix[d]
            n = len(self.level_monos[d])
            if kind == "object":
                g = np.zeros((len(rows), n), dtype=object)
                g[:] = 0
            elif kind == "int":
                g = np.zeros((len(rows), n), dtype=np.int64)
            else:
                g = np.zeros((len(rows), n), dtype=np.float64)
            for a, row in enumerate(rows):
                for col, c in row:
                    if kind == "int":
                        assert p is not None
                        g[a, col] = int(c.numerator) * pow(int(c.denominator), -1, p) % p
                    elif kind == "object":
                        g[a, col] = c
                    else:
                        g[a, col] = float(c)
            self._dense[key] = g
        return self._dense[key]

    def expand(self, kernel: np.ndarray, p: int | None = None) -> list[np.ndarray]:
        """Coefficients for kernels (B, N+1, k): a list, per generator, of (B, M_{D_i}).

        ``p``: compute mod p (``kernel`` int64 with entries in [0, p), p < 2^26).  Object
        arrays (Fractions) are computed exactly.
        """
        kind = "object" if kernel.dtype == object else ("int" if p is not None else "float")
        batch = kernel.shape[0]
        if batch > self.CHUNK:
            parts = [
                self.expand(kernel[a : a + self.CHUNK], p) for a in range(0, batch, self.CHUNK)
            ]
            return [np.concatenate(col, axis=0) for col in zip(*parts, strict=True)]
        polys = [np.ones((batch, 1, 1), dtype=kernel.dtype)]
        for d in range(1, len(self.level_monos)):
            lin = kernel[:, self.var[d - 1], :]  # (B, n_d, k)
            if d == 1:
                cur = lin
            else:
                prev = polys[d - 1][:, self.parent[d - 1], :]  # (B, n_d, M_{d-1})
                zero = np.zeros((*prev.shape[:2], 1), dtype=prev.dtype)
                prev = np.concatenate([prev, zero], axis=2)
                pidx = self.pidx[d - 2]
                cur = prev[:, :, pidx[:, 0]] * lin[:, :, 0:1]
                for b in range(1, self.k):
                    cur = cur + prev[:, :, pidx[:, b]] * lin[:, :, b : b + 1]
                if p is not None:
                    cur %= p
            polys.append(cur)
        result: list[np.ndarray] = [np.empty(0)] * len(self.generators)
        for d, idx in self.by_degree.items():
            g = self._gmat(d, kind, p)
            if kind == "float":
                g = g.astype(kernel.dtype)
            out = np.matmul(g, polys[d])  # (B, n_gen_d, M_d)
            if p is not None:
                out %= p
            for a, i in enumerate(idx):
                result[i] = out[:, a, :]
        return result


class PolyEval:
    """Values and Jacobians of sparse polynomials at points m (..., N+1).

    Every monomial that occurs in a polynomial or in one of its partial derivatives is
    computed once, as its prefix (a monomial of one degree less, sorted variables) times one
    coordinate, level by level; values and Jacobian entries are then one gather of those
    monomials, one product with the coefficients and one ``reduceat`` each.
    """

    norms: np.ndarray

    def __init__(self, polys: Sequence[SparsePoly], width: int) -> None:
        self.width = width
        self.n_polys = len(polys)
        terms: list[tuple[int, float, tuple[int, ...]]] = []
        dterms: list[tuple[int, int, float, tuple[int, ...]]] = []
        for i, g in enumerate(polys):
            for c, e in g:
                mono = tuple(j for j, a in enumerate(e) for _ in range(a))
                terms.append((i, float(c), mono))
                for j, a in enumerate(e):
                    if a:
                        rest = list(mono)
                        rest.remove(j)
                        dterms.append((i, j, float(c) * a, tuple(rest)))
        terms.sort(key=lambda t: t[0])
        dterms.sort(key=lambda t: (t[0], t[1]))
        # the value table: the monomials of the polynomials and their prefixes; the full
        # table adds those of the partial derivatives
        self.value_table = _MonomialTable([t[2] for t in terms])
        self.full_table = _MonomialTable([t[2] for t in terms] + [t[3] for t in dterms])
        self.coef = np.array([c for _, c, _ in terms])[:, None]
        self.term_mono = self.value_table.lookup([t[2] for t in terms])
        self.term_mono_full = self.full_table.lookup([t[2] for t in terms])
        owners = [t[0] for t in terms]
        vstarts = [t for t in range(len(owners)) if t == 0 or owners[t] != owners[t - 1]]
        self.vstart = np.array(vstarts, dtype=np.intp)
        self.vtarget = np.array([owners[t] for t in vstarts], dtype=np.intp)
        # derivative terms sorted by their target (i, j); summed with one reduceat
        self.dterm_mono = self.full_table.lookup([t[3] for t in dterms])
        self.dcoef = np.array([c for _, _, c, _ in dterms])[:, None]
        targets = [i * width + j for i, j, _, _ in dterms]
        starts = [t for t in range(len(targets)) if t == 0 or targets[t] != targets[t - 1]]
        self.dstart = np.array(starts, dtype=np.intp)
        self.dtarget = np.array([targets[t] for t in starts], dtype=np.intp)

    def _sum_values(self, monos: np.ndarray, which: np.ndarray) -> np.ndarray:
        """(G, P) values from the monomials (n_monos, P) of the points."""
        out = np.zeros((self.n_polys, monos.shape[1]), dtype=monos.dtype)
        terms = monos[which] * self.coef
        out[self.vtarget] = np.add.reduceat(terms, self.vstart, axis=0)
        return out

    CHUNK = 128
    """Points per pass, so that the monomials stay in the cache."""

    def _chunked(self, fn: Any, m: np.ndarray) -> Any:
        flat = m.reshape(-1, m.shape[-1])
        if flat.shape[0] <= self.CHUNK:
            return fn(m)
        parts = [fn(flat[a : a + self.CHUNK]) for a in range(0, flat.shape[0], self.CHUNK)]
        if isinstance(parts[0], tuple):
            return tuple(
                np.concatenate(col, axis=0).reshape(*m.shape[:-1], *col[0].shape[1:])
                for col in zip(*parts, strict=True)
            )
        return np.concatenate(parts, axis=0).reshape(*m.shape[:-1], *parts[0].shape[1:])

    def values(self, m: np.ndarray) -> np.ndarray:
        """g_i(m), shape (..., G)."""
        return self._chunked(self._values, m)

    def jacobian(self, m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(g(m) of shape (..., G), ∂g_i/∂m_j of shape (..., G, N+1))."""
        return self._chunked(self._jacobian, m)

    def _values(self, m: np.ndarray) -> np.ndarray:
        mt = np.ascontiguousarray(m.reshape(-1, m.shape[-1]).T)
        val = self._sum_values(self.value_table.evaluate(mt), self.term_mono)
        return val.T.reshape(*m.shape[:-1], self.n_polys)

    def _jacobian(self, m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        mt = np.ascontiguousarray(m.reshape(-1, m.shape[-1]).T)
        monos = self.full_table.evaluate(mt)
        val = self._sum_values(monos, self.term_mono_full)
        jac = np.zeros((self.n_polys * self.width, mt.shape[1]), dtype=m.dtype)
        dmono = monos[self.dterm_mono] * self.dcoef
        jac[self.dtarget] = np.add.reduceat(dmono, self.dstart, axis=0)
        return (
            val.T.reshape(*m.shape[:-1], self.n_polys),
            jac.T.reshape(*m.shape[:-1], self.n_polys, self.width),
        )


class _MonomialTable:
    """Monomials (sorted variable tuples) closed under prefixes, numbered level by level.

    :meth:`evaluate` computes all of them at points (N+1, P) as (n, P): each is its prefix
    times one coordinate, one row gather and one product per level.
    """

    def __init__(self, monos: Sequence[tuple[int, ...]]) -> None:
        levels: list[list[tuple[int, ...]]] = [[()]]
        seen: set[tuple[int, ...]] = {()}
        for mono in monos:
            for d in range(1, len(mono) + 1):
                pre = mono[:d]
                if pre not in seen:
                    seen.add(pre)
                    while len(levels) <= d:
                        levels.append([])
                    levels[d].append(pre)
        order = [mono for lv in levels for mono in lv]
        self.index = {mono: a for a, mono in enumerate(order)}
        self.n = len(order)
        self.steps = []
        lo = 1
        for d in range(1, len(levels)):
            hi = lo + len(levels[d])
            par = np.array([self.index[mono[:-1]] for mono in levels[d]], dtype=np.intp)
            var = np.array([mono[-1] for mono in levels[d]], dtype=np.intp)
            self.steps.append((lo, hi, par, var))
            lo = hi

    def lookup(self, monos: Sequence[tuple[int, ...]]) -> np.ndarray:
        return np.array([self.index[mono] for mono in monos], dtype=np.intp)

    def evaluate(self, mt: np.ndarray) -> np.ndarray:
        out = np.empty((self.n, mt.shape[1]), dtype=mt.dtype)
        out[0] = 1.0
        for lo, hi, par, var in self.steps:
            np.multiply(out[par], mt[var], out=out[lo:hi])
        return out
