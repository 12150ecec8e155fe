"""One random instance of a minimal problem over Z/p, and what is computed from it.

The generator (:mod:`tropdeg.solvers.generator`) works on random instances over the prime
field Z/p, p = :data:`PRIME`: random integer data give the constraint matrix C by the
problem's declared cut (:mod:`tropdeg.solvers.cut`; eq. (9) for two views), its kernel
gives the system in the unknowns, and Macaulay2 counts the solutions (the standard monomials
of a Gröbner basis), which must be tropdeg's degree.  Ranks and reduced
row echelon forms are python-flint's, exact.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from tropdeg.errors import SolverError
from tropdeg.solvers.cut import pairs_as_data, problem_cut, two_view_cut
from tropdeg.solvers.expand import Expander
from tropdeg.solvers.problem import DataCut, Problem

__all__ = [
    "PRIME",
    "constraint_matrix_mod_p",
    "cut_count",
    "minimal_system",
    "pivot_columns",
    "random_instance_mod_p",
    "saturated_count",
    "solution_count",
    "standard_monomials",
]

PRIME = 67108859
"""The largest prime below 2^26, so that int64 products of residues do not overflow."""

Mono = tuple[int, ...]


# --------------------------------------------------------------------------------------------
# linear algebra mod p
# --------------------------------------------------------------------------------------------


def _rank(rows: np.ndarray, p: int) -> int:
    import flint

    if rows.shape[0] == 0 or rows.shape[1] == 0:
        return 0
    m = flint.nmod_mat(rows.shape[0], rows.shape[1], [int(x) for x in rows.ravel()], p)
    return int(m.rank())


def pivot_columns(rref: Any, rank: int, ncols: int) -> list[int]:
    """The pivot column of each of the first ``rank`` rows of a reduced row echelon form (a
    python-flint nmod_mat or fmpq_mat)."""
    pivots = []
    for i in range(rank):
        for j in range(ncols):
            if rref[i, j] != 0:
                pivots.append(j)
                break
    return pivots


def _rref_pivots(rows: np.ndarray, p: int) -> list[int]:
    import flint

    if rows.shape[0] == 0 or rows.shape[1] == 0:
        return []
    m = flint.nmod_mat(rows.shape[0], rows.shape[1], [int(x) for x in rows.ravel()], p)
    r, rank = m.rref()
    return pivot_columns(r, rank, rows.shape[1])


def _kernel_mod_p(c: np.ndarray, p: int) -> np.ndarray:
    """A basis of the null space of C mod p, as the columns of an (N+1) × k matrix."""
    import flint

    d, n = c.shape
    m = flint.nmod_mat(d, n, [int(x) for x in c.ravel()], p)
    r, rank = m.rref()
    pivots = pivot_columns(r, rank, n)
    free = [j for j in range(n) if j not in pivots]
    basis = np.zeros((n, len(free)), dtype=np.int64)
    for a, f in enumerate(free):
        basis[f, a] = 1
        for i, pj in enumerate(pivots):
            basis[pj, a] = (-int(r[i, f])) % p
    return basis


# --------------------------------------------------------------------------------------------
# one random instance over Z/p
# --------------------------------------------------------------------------------------------


def constraint_matrix_mod_p(problem: Problem, pairs: np.ndarray, p: int) -> np.ndarray:
    """C mod p for integer point pairs (n, 2, 2): the rows c of eq. (9), by the problem's
    declared cut (:func:`~tropdeg.solvers.cut.two_view_cut`)."""
    return two_view_cut(problem).evaluate_mod_p(pairs_as_data(np.asarray(pairs)), p)


def random_instance_mod_p(
    problem: Problem, p: int, rng: np.random.Generator, cut: DataCut | None = None
) -> tuple[np.ndarray, list[dict[Mono, int]]]:
    """(kernel, polynomials in γ) of one random instance over Z/p.

    Random integer data (n, e) give C by the declared ``cut`` (default: the problem's own,
    :func:`~tropdeg.solvers.cut.problem_cut`; a two-view cut's data are the pairs (n, 2, 2)
    flattened, so the draws are those of pairs); its null space, mixed by a random
    invertible matrix so that no entry is structurally zero, is the K of eq. (26); the
    last column is n_k (γ_k = 1).
    """
    _, kernel, polys = _instance(problem, p, rng, cut)
    return kernel, polys


def _instance(
    problem: Problem, p: int, rng: np.random.Generator, cut: DataCut | None = None
) -> tuple[np.ndarray, np.ndarray, list[dict[Mono, int]]]:
    """(data, kernel, polynomials in γ) of one random instance: :func:`random_instance_mod_p`."""
    n = problem.n_unknowns
    spec = cut if cut is not None else problem_cut(problem)
    if spec.n_rows != problem.n_pairs or spec.n_coordinates != len(problem.variables):
        raise SolverError(
            f"the cut gives {spec.n_rows} constraints on {spec.n_coordinates} coordinates; "
            f"{problem.name} needs dim X_[u] = {problem.n_pairs} on {len(problem.variables)}"
        )
    for _ in range(20):
        data = rng.integers(0, p, size=(spec.n_data, len(spec.entries)))
        c = spec.evaluate_mod_p(data, p)
        kernel = _kernel_mod_p(c, p)
        if kernel.shape[1] != n + 1:
            continue
        mix = rng.integers(0, p, size=(n + 1, n + 1))
        if _rank(mix, p) < n + 1:
            continue
        kernel = np.array(
            [
                [
                    sum(int(kernel[i, a]) * int(mix[a, b]) for a in range(n + 1)) % p
                    for b in range(n + 1)
                ]
                for i in range(kernel.shape[0])
            ],
            dtype=np.int64,
        )
        break
    else:
        raise SolverError("could not draw a random instance of full rank over Z/p")
    expander = Expander(problem.generators, n + 1)
    coefs = expander.expand(kernel[None], p=p)
    polys = []
    for i, arr in enumerate(coefs):
        poly = {}
        for slot, value in zip(expander.slots[i], arr[0], strict=True):
            if int(value) % p:
                poly[slot] = int(value) % p
        polys.append(poly)
    return data, kernel, polys


def cut_count(
    problem: Problem, p: int, rng: np.random.Generator, saturate: bool = False
) -> int | None:
    """The number of points of X_[u] ∩ L for one random instance over Z/p (with
    multiplicity): the degree of I(X_[u]) + ⟨C m⟩ in the coordinates m of P^N (Macaulay2),
    chart-free and independent of any formulation.  With ``saturate``, of its saturation by
    the product of the problem's ``nonzero`` forms at the data: the points where no form
    vanishes on any datum (P4Pfr's two-row cut: 16 of deg X_[u] = 80).  None if the set is
    not finite (the affine cone has dimension above 1), or with ``saturate`` for a problem
    that declares no forms.

    This is the count of an overdetermined cut (:class:`~tropdeg.solvers.problem.Problem`),
    and the second method beside a formulation's count in its unknowns.
    """
    from fractions import Fraction

    from tropdeg.backends import macaulay2

    if saturate and problem.nonzero is None:
        return None
    cut, width = problem_cut(problem), len(problem.variables)
    data = rng.integers(0, p, size=(cut.n_data, len(cut.entries)))

    def residue(c: Fraction) -> int:
        return int(c.numerator) * pow(int(c.denominator), -1, p) % p

    unit = [tuple(int(i == j) for i in range(width)) for j in range(width)]

    def linear(row: np.ndarray) -> str:
        return _m2_poly({unit[j]: r for j, c in enumerate(row) if (r := int(c) % p)}, "m")

    gens = [
        _m2_poly({e: r for c, e in g if (r := residue(Fraction(c)))}, "m")
        for g in problem.generators
    ]
    rows = [linear(r) for r in cut.evaluate_mod_p(data, p)]
    lines = [
        f"R = ZZ/{int(p)}[m_0..m_{width - 1}, MonomialOrder => GRevLex];",
        "J = ideal(" + ", ".join(gens) + ") + ideal(" + ", ".join(rows) + ");",
    ]
    if saturate:
        assert problem.nonzero is not None
        forms = [linear(r) for r in problem.nonzero.evaluate_mod_p(data, p)]
        if any(f == "0" for f in forms):
            return None  # a form that vanishes identically on L: nothing survives
        lines.append("J = saturate(J, " + "*".join(f"({f})" for f in forms) + ");")
    lines.append('print("TROPDEG_CUT dim=" | toString(dim J) | " count=" | toString(degree J));')
    run = macaulay2.run_script("\n".join(lines), timeout=600, name="solver-cut-count")
    fields = macaulay2.parse_marked(run, "TROPDEG_CUT")
    dim = int(fields["dim"])
    if dim > 1:
        return None
    return 0 if dim < 1 else int(fields["count"])


def saturated_count(problem: Problem, p: int, rng: np.random.Generator) -> int | None:
    """The points of one random instance over Z/p left after saturating by the problem's
    ``nonzero`` forms (:func:`cut_count` with ``saturate``): P4Pfr's 16 of deg X_[u] = 80."""
    return cut_count(problem, p, rng, saturate=True)


# --------------------------------------------------------------------------------------------
# standard monomials: a Gröbner basis mod p in Macaulay2
# --------------------------------------------------------------------------------------------


def _m2_poly(poly: dict[Mono, int], var: str = "g") -> str:
    """Macaulay2 text of {exponent: integer coefficient} in the variables ``var``_0, ...
    (tropdeg's own names; only integers reach the script)."""
    terms = []
    for e, c in poly.items():
        factors = [str(int(c))]
        factors += [f"{var}_{i}^{a}" for i, a in enumerate(e) if a]
        terms.append("*".join(factors))
    return " + ".join(terms) if terms else "0"


def standard_monomials(polys: Sequence[dict[Mono, int]], n: int, p: int) -> list[Mono]:
    """The standard monomials of ⟨polys⟩ ⊂ Z/p[γ_1..γ_n] for grevlex (Macaulay2), sorted.

    Only integers and tropdeg's own variable names reach the script (no user text).
    """
    from tropdeg.backends import macaulay2

    if not all(isinstance(c, int) for poly in polys for c in poly.values()):
        raise SolverError("internal: coefficients mod p must be integers")
    lines = [
        f"R = ZZ/{int(p)}[g_0..g_{n - 1}, MonomialOrder => GRevLex];",
        "I = ideal(" + ", ".join(_m2_poly(q) for q in polys) + ");",
        'if dim I != 0 then (print "TROPDEG_BASIS dim=positive"; exit 0);',
        "B = flatten entries basis(R/I);",
        'print("TROPDEG_BASIS dim=0 monomials=" | '
        'demark(";", apply(B, m -> demark(",", apply(first exponents lift(m, R), toString)))));',
    ]
    run = macaulay2.run_script("\n".join(lines), timeout=600, name="solver-basis")
    fields = macaulay2.parse_marked(run, "TROPDEG_BASIS")
    if fields.get("dim") != "0":
        raise SolverError("the random instance is not zero-dimensional over Z/p")
    monos = [tuple(int(a) for a in m.split(",")) for m in fields["monomials"].split(";") if m]
    return sorted(monos, key=lambda e: (sum(e), e))


def solution_count(polys: Sequence[dict[Mono, int]], n: int, p: int) -> int | None:
    """The number of solutions of ⟨polys⟩ over the algebraic closure of Z/p (with
    multiplicity), or None if it is not zero-dimensional."""
    try:
        return len(standard_monomials(polys, n, p))
    except SolverError as exc:
        if "not zero-dimensional" in str(exc):
            return None
        raise


def minimal_system(
    system: Sequence[tuple[int, dict[Mono, int]]],
    n: int,
    p: int,
    degree: int,
    say: Callable[[str], None] = lambda _m: None,
) -> list[tuple[int, dict[Mono, int]]]:
    """A small subset of the equations with the same deg X_[u] solutions (Macaulay2's count
    over Z/p): the lowest-degree equations are taken until their count is ``degree``, then
    each (highest degree first) is dropped if the count stays.  Fewer and lower equations
    give smaller templates (the published formulations use the consistency relations and
    det only); the whole system if no subset does."""
    order = sorted(
        range(len(system)), key=lambda i: (max(sum(e) for e in system[i][1]), len(system[i][1]))
    )
    chosen: list[int] = []
    for i in order:
        chosen.append(i)
        if len(chosen) >= n and solution_count([system[j][1] for j in chosen], n, p) == degree:
            break
    else:
        return list(system)
    for i in sorted(chosen, key=lambda i: -max(sum(e) for e in system[i][1])):
        trial = [j for j in chosen if j != i]
        if len(trial) >= n and solution_count([system[j][1] for j in trial], n, p) == degree:
            chosen = trial
    say(f"  {len(chosen)} of the {len(system)} equations give the {degree} solutions")
    return [system[j] for j in sorted(chosen)]
