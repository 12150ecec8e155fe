"""Formulations: how the data turn I(X_[u]) into a zero-dimensional system in few unknowns.

The coordinates of P^N are m_j = x_{e(j)} · λ^{α_j} (an entry e of X and a parameter
monomial), and the data cut the linear space L = {m : C m = 0} (eqs. (6), (9); C has one row
per datum).  A formulation writes every point of L as m = T(C) · Φ(t), with Φ a vector of
monomials in the unknowns t and T computed from C by linear algebra, so that the generators
g of I(X_[u]) (Theorem 3.10, Prop. 4.2) become polynomials g(T Φ(t)) in t whose common zeros
are the points of X_[u] ∩ L:

* ``nullspace`` (Section 5, eq. (26)): T = K, a basis of ker C, Φ = (γ_1, …, γ_{k−1}, 1), and
  the unknowns are the k − 1 = codim X_[u] coordinates γ.
* ``elimination`` ("linearization via lifting", Kukelova–Kileel–Sturmfels–Pajdla, *A clever
  elimination strategy for efficient minimal solvers*, CVPR 2017): choose a chart entry c
  (x_c = 1) and a set Z of as many coordinates as C has rows, whose columns C_Z are
  invertible for generic data; keep the others, M.  Every kept coordinate is a monomial
  x_e λ^α in the unknowns t = (x_e for the entries e ≠ c of M; λ_1, …, λ_r), and the
  eliminated ones are linear in them: m_Z = −C_Z⁻¹ C_M m_M.  So T = [−C_Z⁻¹ C_M ; I] and
  Φ_j = t^{β_j}.  Every point of X_[u] ∩ L with x_c ≠ 0 gives exactly one t (its entries
  and its λ, read off the kept coordinates), and conversely; the generators whose terms are
  all kept monomials vanish identically and drop out, the others are the consistency
  relations of the eliminated coordinates (such as m_{λx13} = λ·m_{x13}) and the equations
  of X.  The duplicated coordinates y = λx are no unknowns any more, which is where the
  published solvers' small templates come from.

:func:`candidates` enumerates the elimination formulations of a problem (every chart and set
of kept entries that leaves as many eliminated coordinates as rows of C), fewest unknowns first;
the generator (:mod:`tropdeg.solvers.generator`) builds a template for each promising one and
keeps the best.  A :class:`Formulation` is data: it is stored in the template file.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from tropdeg.errors import SolverError
from tropdeg.solvers.problem import Problem

__all__ = ["KINDS", "Formulation", "candidates", "find", "nullspace"]

KINDS = ("nullspace", "elimination")

Mono = tuple[int, ...]


@dataclass(frozen=True)
class Formulation:
    """m = T(C) Φ(t) (module docstring).

    ``kept`` lists the columns of T in the order of Φ, the chart (Φ = 1) last; for
    ``elimination`` they are coordinates of P^N and ``eliminated`` the others (as many as
    rows of C), for ``nullspace`` ``kept`` is ``range(k)`` (the columns of K) and ``eliminated``
    empty.  ``exponents[l]`` is β_l, the exponent vector of Φ_l in ``unknowns``, for every
    kept column but the chart.
    """

    kind: str
    unknowns: tuple[str, ...]
    kept: tuple[int, ...]
    eliminated: tuple[int, ...]
    exponents: tuple[Mono, ...]

    @property
    def n(self) -> int:
        """The number of unknowns."""
        return len(self.unknowns)

    @property
    def k(self) -> int:
        """The number of columns of T (kept coordinates, the chart included)."""
        return len(self.kept)

    def describe(self, problem: Problem) -> str:
        """One line: the kind, the unknowns and (elimination) the chart."""
        if self.kind == "nullspace":
            return f"nullspace (eq. (26)): {self.n} unknowns γ"
        chart = problem.variables[self.kept[-1]]
        return f"elimination: unknowns {', '.join(self.unknowns)}; chart {chart} = 1"

    def describe_kind(self) -> str:
        return "nullspace formulation" if self.kind == "nullspace" else "elimination"

    def to_json(self) -> dict[str, Any]:
        return {
            "kind": self.kind,
            "unknowns": list(self.unknowns),
            "kept": list(self.kept),
            "eliminated": list(self.eliminated),
            "exponents": [list(b) for b in self.exponents],
        }

    # ---- the kernel T ---------------------------------------------------------------------

    def check(self, problem: Problem) -> str:
        """What does not fit ``problem``, or "" (for templates read from files)."""
        width, n = len(problem.variables), self.n
        if self.kind not in KINDS:
            return f"unknown formulation {self.kind!r}"
        if n < 1 or len(set(self.unknowns)) != n:
            return "the unknowns are empty or repeated"
        if len(self.exponents) != self.k - 1 or any(
            len(b) != n or min(b) < 0 for b in self.exponents
        ):
            return "the exponents of Φ do not fit the unknowns"
        if self.kind == "nullspace":
            if self.eliminated or self.kept != tuple(range(n + 1)):
                return "a nullspace formulation keeps the columns of K"
            if problem.overdetermined:
                return "an overdetermined cut has elimination formulations only"
            if n != problem.n_unknowns:
                return f"{n} unknowns γ for codim X_[u] = {problem.n_unknowns}"
            return ""
        cols = (*self.kept, *self.eliminated)
        if sorted(cols) != list(range(width)):
            return "kept and eliminated coordinates do not partition the coordinates"
        if len(self.eliminated) != problem.n_rows:
            return f"{len(self.eliminated)} eliminated coordinates for {problem.n_rows} constraints"
        return ""

    def kernel_mod_p(self, c: np.ndarray, p: int) -> np.ndarray | None:
        """T mod p for one constraint matrix C mod p (None if C_Z is singular)."""
        import flint

        width = c.shape[1]
        z, mcols = list(self.eliminated), list(self.kept)
        nz = len(z)
        cz = flint.nmod_mat(nz, nz, [int(v) for v in c[:, z].ravel()], p)
        cm = flint.nmod_mat(nz, len(mcols), [int(v) for v in c[:, mcols].ravel()], p)
        if cz.rank() < nz:
            return None
        a = -(cz.inv() * cm)
        t = np.zeros((width, len(mcols)), dtype=np.int64)
        for col, j in enumerate(mcols):
            t[j, col] = 1
        for row, j in enumerate(z):
            for col in range(len(mcols)):
                t[j, col] = int(a[row, col])
        return t

    def kernels(self, c: np.ndarray, rcond: float = 1e-13) -> tuple[np.ndarray, np.ndarray]:
        """T (B, N+1, k) for constraint matrices C (B, d, N+1), and a flag: C_Z singular
        (its reciprocal condition number below ``rcond``).

        For real C with the C kernels, by a Householder QR of C_Z with column pivoting
        (:func:`tropdeg.solvers.native.elimination_real`; singular: |R_dd| ≤ ``rcond``
        |R_11|), as the per-call solver does; else by numpy's SVD and LU solve.
        """
        if c.dtype == np.float64:
            from tropdeg.solvers import native

            lib = native.library()
            if lib is not None:
                return native.elimination_real(lib, c, self.kept, self.eliminated, rcond)
        batch, width = c.shape[0], c.shape[2]
        z, mcols = list(self.eliminated), list(self.kept)
        cz, cm = c[:, :, z], c[:, :, mcols]
        t = np.zeros((batch, width, len(mcols)), dtype=c.dtype)
        t[:, mcols, np.arange(len(mcols))] = 1.0
        sv = np.linalg.svd(cz, compute_uv=False)
        deficient = ~(sv[:, -1] > rcond * sv[:, 0])
        cz = np.where(deficient[:, None, None], np.eye(len(z)), cz)
        t[:, z, :] = -np.linalg.solve(cz, cm)
        return t, deficient


def nullspace(problem: Problem) -> Formulation:
    """Eq. (26): m = K (γ_1, …, γ_n, 1), the unknowns γ (a square cut: K has codim X_[u] + 1
    columns)."""
    if problem.overdetermined:
        raise SolverError(
            f"{problem.name}: its cut is overdetermined ({problem.n_rows} constraints for dim "
            f"X_[u] = {problem.n_pairs}); use an elimination formulation"
        )
    n = problem.n_unknowns
    eye = tuple(tuple(int(i == j) for j in range(n)) for i in range(n))
    return Formulation(
        "nullspace", tuple(f"g{i + 1}" for i in range(n)), tuple(range(n + 1)), (), eye
    )


def find(problem: Problem, unknowns: Sequence[str], chart: str) -> Formulation:
    """The elimination of ``problem`` with these unknowns and this chart coordinate (the
    first of :func:`candidates` that has them); a :class:`SolverError` if there is none."""
    for f in candidates(problem):
        if list(f.unknowns) == list(unknowns) and problem.variables[f.kept[-1]] == chart:
            return f
    raise SolverError(
        f"{problem.name} has no elimination with the unknowns {', '.join(unknowns)} and the "
        f"chart {chart} = 1"
    )


def _entry(problem: Problem, j: int) -> tuple[int, int]:
    c = problem.coordinates[j]
    return (c.row, c.col)


def candidates(problem: Problem) -> list[Formulation]:
    """Every elimination formulation of ``problem`` (module docstring), best first.

    A chart c is an entry with its undistorted coordinate; the kept entries S ∌ c; the
    eliminated set Z holds every coordinate of the entries outside S ∪ {c} and, to make
    |Z| the number of rows of C, distorted coordinates of S ∪ {c}.  Sorted by the number of
    unknowns, then by the total degree of Φ (a low-degree lifting gives low-degree
    equations), then by the number of kept coordinates.
    """
    d = problem.n_rows
    coords = problem.coordinates
    entries = sorted({_entry(problem, j) for j in range(len(coords))})
    by_entry = {e: [j for j in range(len(coords)) if _entry(problem, j) == e] for e in entries}
    plain = {e: j for e in entries for j in by_entry[e] if not any(coords[j].alpha)}
    out: dict[tuple[Any, ...], Formulation] = {}
    for c in entries:
        if c not in plain:
            continue
        others = [e for e in entries if e != c]
        for size in range(len(others) + 1):
            for s in itertools.combinations(others, size):
                kept_entries = {c, *s}
                forced = [j for e in entries if e not in kept_entries for j in by_entry[e]]
                if len(forced) > d:
                    continue
                optional = [
                    j for e in sorted(kept_entries) for j in by_entry[e] if any(coords[j].alpha)
                ]
                for extra in itertools.combinations(optional, d - len(forced)):
                    f = _formulation(problem, c, s, (*forced, *extra), plain)
                    if f is not None:
                        out.setdefault((f.kept, f.eliminated), f)

    def score(f: Formulation) -> tuple[int, int, int]:
        return (f.n, sum(sum(b) for b in f.exponents), f.k)

    return sorted(out.values(), key=lambda f: (score(f), f.kept))


def _formulation(
    problem: Problem,
    chart: tuple[int, int],
    kept_entries: Sequence[tuple[int, int]],
    eliminated: Sequence[int],
    plain: dict[tuple[int, int], int],
) -> Formulation | None:
    coords = problem.coordinates
    # an unknown is named as the model names its entry: x13 for a built-in, c for det_abc
    names = [problem.variables[plain[e]] for e in kept_entries] + list(problem.parameters)
    index = {e: i for i, e in enumerate(kept_entries)}
    r, ns = len(problem.parameters), len(kept_entries)
    zset = set(eliminated)
    kept = [j for j in range(len(coords)) if j not in zset and j != plain[chart]]
    if plain[chart] in zset:
        return None
    exps = []
    for j in kept:
        e = _entry(problem, j)
        beta = [0] * (ns + r)
        if e != chart:
            beta[index[e]] = 1
        for k, a in enumerate(coords[j].alpha):
            beta[ns + k] = a
        exps.append(tuple(beta))
    used = [any(b[i] for b in exps) for i in range(ns)]
    if not all(used):
        return None  # a kept entry whose undistorted coordinate was eliminated
    return Formulation(
        "elimination",
        tuple(names),
        (*kept, plain[chart]),
        tuple(sorted(eliminated)),
        tuple(exps),
    )


def system_mod_p(
    problem: Problem, formulation: Formulation, p: int, rng: np.random.Generator
) -> list[tuple[int, dict[Mono, int]]]:
    """The polynomials g(T Φ(t)) in the unknowns of one random instance over Z/p.

    Random data mod p give C (eq. (9)), T its kernel (a random basis of ker C for
    ``nullspace``, mixed so that no entry is structurally zero); every generator of I(X_[u])
    is expanded in Φ and its terms collected by their monomial in t.  Identically zero
    polynomials are dropped; each polynomial comes with the index of its generator.
    """
    from tropdeg.solvers.cut import problem_cut
    from tropdeg.solvers.expand import Expander
    from tropdeg.solvers.modp import random_instance_mod_p

    if formulation.kind == "nullspace":
        _, polys = random_instance_mod_p(problem, p, rng)
        return [(i, q) for i, q in enumerate(polys) if q]
    cut = problem_cut(problem)
    for _ in range(20):
        # random data; for two views the pairs (n, 2, 2) flattened, the draws of the pairs
        data = rng.integers(0, p, size=(cut.n_data, len(cut.entries)))
        t = formulation.kernel_mod_p(cut.evaluate_mod_p(data, p), p)
        if t is not None:
            break
    else:
        raise SolverError("could not draw a random instance with invertible C_Z over Z/p")
    expander = Expander(problem.generators, formulation.k)
    coefs = expander.expand(t[None], p=p)
    beta = np.array(formulation.exponents, dtype=np.int64).reshape(-1, formulation.n)
    out = []
    for i, arr in enumerate(coefs):
        poly: dict[Mono, int] = {}
        for slot, value in zip(expander.slots[i], arr[0], strict=True):
            if int(value) % p:
                mono = tuple(int(x) for x in np.asarray(slot, dtype=np.int64) @ beta)
                poly[mono] = (poly.get(mono, 0) + int(value)) % p
        poly = {m: c for m, c in poly.items() if c}
        if poly:
            out.append((i, poly))
    return out
