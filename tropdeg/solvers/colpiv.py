"""The online elimination with basis selection by column pivoting (issue 20).

Byröd, Josephson and Åström's remedy for an elimination template whose fixed basis B,
chosen over Z/p, is badly conditioned on some real instances ("Fast and stable polynomial
equation solving and its application to computer vision", IJCV 2009, Sect. 4): instead of
B, the template's *permissible* monomials P = {m : a·m is a column} are kept, and the basis
is chosen per instance, numerically.  The columns are ordered E | R | P with R = a·P ∖ P and
E the others.  LU with partial pivoting eliminates [E R] (all s rows take part); its
Schur complement S on the P columns ((s − |E| − |R|) × |P|, rank |P| − N for N = deg X_[u]
solutions) is factored by QR with column pivoting, S Π = Q [R₁₁ R₁₂]: the first |P| − N
columns of Π become reducible, p_e ≡ −R₁₁⁻¹ R₁₂ · B, and the last N are the basis B of this
instance.  With T (|P| × N) the normal forms of all of P in B (the identity on B) and
r ≡ −U₂₂⁻¹ Y_R T for r ∈ R (the trailing rows of the LU), the action matrix has the columns
NF(a·b) for b ∈ B, and an eigenvector v = B(ζ) of M_aᵀ extends to the values P(ζ) = T v of
every permissible monomial, from which the unknowns are read (all of 1, t_1, …, t_n are in
P), whatever B was chosen.

A template is eligible when its rows have rank |columns| − N (then the null space of the
filled template is spanned by the N solution vectors, and any N permissible columns whose
values at the solutions are independent are a basis) and P holds 1 and every t_l: the
nullspace formulation's templates with the standard basis (``--basis standard``), whose
columns are all monomials up to the expansion degree, are such.
"""

from __future__ import annotations

from functools import cached_property
from typing import Any

import numpy as np

__all__ = ["Permissible", "eligible", "expanded"]

Mono = tuple[int, ...]


RANK_TOL = 1e-13
"""|R₁₁| of the last pivot relative to the first below which the rank is deficient."""


def _add(a: Mono, b: Mono) -> Mono:
    return tuple(x + y for x, y in zip(a, b, strict=True))


def _upto(n: int, d: int) -> list[Mono]:
    """All exponent vectors of total degree ≤ d in n variables (as
    :func:`tropdeg.solvers.macaulay.monomials_upto`, which sits above this module)."""
    out: list[Mono] = [()]
    for _ in range(n):
        out = [(*m, a) for m in out for a in range(d + 1 - sum(m))]
    return out


def eligible(tpl: Any) -> str:
    """Why column pivoting cannot run on ``tpl``, or "" (it can).

    Checked from the template's structure only: the E block eliminated by LU (no SVD), a
    basis of exactly deg X_[u] monomials (not redundant), a permissible set that holds 1 and
    every unknown, and rows enough for the elimination: s ≥ |E| + |R| + |P| − N in the
    order E | R | P.  That the rows have that rank is a property of the data, checked online
    (a rank-deficient instance fails).  Measured and tested on the nullspace formulation's
    templates of the standard basis only (``tests/test_solvers_colpiv.py``).
    """
    if tpl.e_rank >= 0:
        return "its E block is eliminated by an SVD"
    if tpl.redundant:
        return "its solving set is redundant"
    perm = Permissible(tpl)
    n = tpl.n
    need = [(0,) * n] + [tuple(int(i == j) for i in range(n)) for j in range(n)]
    if any(m not in perm.index_p for m in need):
        return "its permissible monomials do not hold 1 and every unknown"
    if perm.k < 1:
        return "its permissible monomials are its basis (nothing to choose)"
    if len(tpl.rows) < perm.lead + perm.k:
        return (
            f"it has {len(tpl.rows)} rows, fewer than |E| + |R| + |P| − N = "
            f"{perm.lead + perm.k} (the order E | R | P)"
        )
    return ""


class Permissible:
    """The template's columns reordered E | R | P, and the index arrays of the online stage.

    ``order`` gives, for each new column, its position in the template's own order
    E | R | B (the order of :attr:`tropdeg.solvers.online.Online._fill`).
    """

    def __init__(self, tpl: Any) -> None:
        self.tpl = tpl
        columns = [*tpl.excessive, *tpl.reducible, *tpl.basis]
        cset = set(columns)
        shift = tuple(tpl.sign if i == tpl.action else 0 for i in range(tpl.n))
        self.shift = shift
        # P in the template's order (B last)
        self.permissible: tuple[Mono, ...] = tuple(m for m in columns if _add(m, shift) in cset)
        pset = set(self.permissible)
        targets = {_add(p, shift) for p in self.permissible}
        self.reducible: tuple[Mono, ...] = tuple(
            m for m in columns if m in targets and m not in pset
        )
        rset = set(self.reducible)
        self.excessive: tuple[Mono, ...] = tuple(
            m for m in columns if m not in pset and m not in rset
        )
        where = {m: j for j, m in enumerate(columns)}
        self.order = np.array(
            [where[m] for m in (*self.excessive, *self.reducible, *self.permissible)],
            dtype=np.intp,
        )
        self.index_p = {m: j for j, m in enumerate(self.permissible)}
        self.index_r = {m: j for j, m in enumerate(self.reducible)}
        self.lead = len(self.excessive) + len(self.reducible)
        self.n_solutions = tpl.problem.n_solutions
        self.k = len(self.permissible) - self.n_solutions
        """|P| − N: the permissible columns that each instance makes reducible."""

    @cached_property
    def action_targets(self) -> tuple[np.ndarray, np.ndarray]:
        """For each p ∈ P: the index of a·p in P (or −1), and in R (or −1)."""
        in_p = np.full(len(self.permissible), -1, dtype=np.intp)
        in_r = np.full(len(self.permissible), -1, dtype=np.intp)
        for j, m in enumerate(self.permissible):
            t = _add(m, self.shift)
            if t in self.index_p:
                in_p[j] = self.index_p[t]
            else:
                in_r[j] = self.index_r[t]
        return in_p, in_r

    @cached_property
    def extract(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """For each unknown t_l the pairs (p, t_l·p) of permissible monomials, concatenated
        (sources, targets) with the start of each t_l's run."""
        n = self.tpl.n
        src: list[int] = []
        dst: list[int] = []
        starts = []
        for var in range(n):
            unit = tuple(int(i == var) for i in range(n))
            starts.append(len(src))
            for m, i in self.index_p.items():
                t = _add(m, unit)
                if t in self.index_p:
                    src.append(i)
                    dst.append(self.index_p[t])
        return (
            np.array(src, dtype=np.intp),
            np.array(dst, dtype=np.intp),
            np.array(starts, dtype=np.intp),
        )

    def normal_forms(self, tf: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """For transposed templates ``tf`` (B, w, s) in the template's column order: the
        transposed action matrices M_aᵀ (B, N, N), the normal forms T (B, |P|, N) of the
        permissible monomials in each instance's basis, and a failure flag (a zero pivot of
        the LU, or R₁₁ of numerical rank below |P| − N: :data:`RANK_TOL`)."""
        from scipy.linalg import get_lapack_funcs

        batch = tf.shape[0]
        nsol, k, lead = self.n_solutions, self.k, self.lead
        nr = len(self.reducible)
        npm = len(self.permissible)
        dtype = tf.dtype
        act = np.zeros((batch, nsol, nsol), dtype=dtype)
        nf = np.zeros((batch, npm, nsol), dtype=dtype)
        failed = np.zeros(batch, dtype=bool)
        getrf, trtrs, laswp = get_lapack_funcs(("getrf", "trtrs", "laswp"), (tf,))
        in_p, in_r = self.action_targets
        tpl_all = np.ascontiguousarray(tf[:, self.order, :])  # (B, w', s), reordered
        eye = np.eye(nsol, dtype=dtype)
        for b in range(batch):
            a = tpl_all[b].T  # (s, w) in Fortran order
            lu, piv, info = getrf(np.asfortranarray(a[:, :lead]), overwrite_a=1)
            if 0 < info <= lead:
                failed[b] = True
                continue
            rest = laswp(np.asfortranarray(a[:, lead:]), piv, overwrite_a=1)
            low = np.tril(lu[:lead, :lead], -1) + np.eye(lead, dtype=dtype)
            y1, info = trtrs(low, rest[:lead], lower=1, unitdiag=1)
            if info != 0:
                failed[b] = True
                continue
            schur = rest[lead:] - lu[lead:, :lead] @ y1
            r_mat, cols = _qr_pivoted(schur)
            r11, r12 = r_mat[:k, :k], r_mat[:k, k:]
            diag = np.abs(np.diag(r11))
            # the pivoted diagonal does not increase: a last one at rounding level is a
            # rank below |P| − N (rows that do not determine P), a failure, never a guess
            if not np.all(np.isfinite(r11)) or not diag[-1] > RANK_TOL * diag[0]:
                failed[b] = True
                continue
            z, info = trtrs(r11, r12)
            if info != 0:
                failed[b] = True
                continue
            t = np.empty((npm, nsol), dtype=dtype)
            t[cols[:k]] = -z
            t[cols[k:]] = eye
            # r ∈ R: U₂₂ r + Y_R P = 0 on the trailing |R| rows of the LU of [E R]
            lo = lead - nr
            zr, info = trtrs(lu[lo:lead, lo:lead], y1[lo:lead] @ t)
            if info != 0:
                failed[b] = True
                continue
            basis = cols[k:]
            # M_aᵀ v = a v for v = B(ζ): row j holds NF(a·b_j)
            tp, tr = in_p[basis], in_r[basis]
            rows = np.empty((nsol, nsol), dtype=dtype)
            sel = tp >= 0
            rows[sel] = t[tp[sel]]
            rows[~sel] = -zr[tr[~sel]]
            act[b] = rows
            nf[b] = t
        return act, nf, failed


def expanded(tpl: Any) -> Any:
    """The template with every row μ·g_i of total degree ≤ D (D that of its highest row),
    every monomial of their support a column (the new ones excessive, in decreasing
    grevlex order, as the generator orders E), and ``elimination="colpiv"``.

    For the templates of the standard basis this is the Macaulay matrix at the degree of
    the expansion that the generator started from, before it removed rows: a tall template
    whose extra rows condition the elimination, which column pivoting can use (LU on [E R]
    pivots over all rows).  Built from the template alone, so that a shipped template and its
    expansion are the same construction.
    """
    from dataclasses import replace

    degree = [sum(g[0][1]) for g in tpl.problem.generators]
    top = max(sum(mu) + degree[i] for i, mu in tpl.rows)
    used = sorted({i for i, _ in tpl.rows})
    rows = tuple((i, mu) for i in used for mu in _upto(tpl.n, top - degree[i]))
    support = set(_upto(tpl.n, top))
    keep = set(tpl.reducible) | set(tpl.basis)
    excessive = sorted(
        (m for m in support if m not in keep),
        key=lambda e: (sum(e), tuple(-x for x in reversed(e))),
        reverse=True,
    )
    provenance = {
        **tpl.provenance,
        "elimination": "colpiv",
        "rows_from": f"every row of total degree <= {top} (tropdeg.solvers.colpiv.expanded)",
        "square_shape": list(tpl.shape),
    }
    return replace(
        tpl,
        rows=rows,
        excessive=tuple(excessive),
        elimination="colpiv",
        provenance=provenance,
        checksum="",
        cache={},
    )


def _qr_pivoted(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """R and the column order of a QR factorisation with column pivoting (LAPACK geqp3)."""
    from scipy.linalg import qr

    r, cols = qr(a, mode="r", pivoting=True, check_finite=False)
    return r, cols
