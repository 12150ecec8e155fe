"""tropdeg.solvers.formulation: elimination formulations, checked against the geometry and
against tropdeg's degree."""

from __future__ import annotations

import numpy as np
import pytest

from tropdeg.solvers import builtin_solver
from tropdeg.solvers import camera as cam
from tropdeg.solvers import formulation as fm
from tropdeg.solvers.scenes import two_view

DISTORTED = ["Fl", "Fl1l2", "El", "Efl", "fEl"]


@pytest.mark.parametrize("name", DISTORTED)
def test_candidates_fit_their_problem_and_eliminate_the_duplicated_coordinates(name: str) -> None:
    problem = builtin_solver(name).problem
    found = fm.candidates(problem)
    assert found
    best = found[0]
    assert best.n < problem.n_unknowns  # fewer unknowns than the γ of eq. (26)
    for f in found[:50]:
        assert f.check(problem) == ""
        assert len(f.eliminated) == problem.n_pairs
        assert f.n == len(f.exponents[0]) and len(f.exponents) == f.k - 1


@pytest.mark.parametrize("name", DISTORTED)
def test_the_kernel_spans_the_linear_space_of_the_data(name: str) -> None:
    """T(C) of an elimination: C T = 0, and T is the identity on the kept coordinates."""
    problem = builtin_solver(name).problem
    f = fm.candidates(problem)[0]
    sc = two_view(problem, 5, seed=3)
    c = cam.constraint_matrix(problem, sc.pairs)
    t, singular = f.kernels(c)
    assert not singular.any()
    assert np.abs(c @ t).max() < 1e-9 * np.abs(c).max() * np.abs(t).max()
    assert np.array_equal(
        t[:, list(f.kept), :], np.broadcast_to(np.eye(f.k), t[:, list(f.kept)].shape)
    )


@pytest.mark.parametrize("name", DISTORTED)
def test_the_truth_of_a_scene_is_a_point_of_the_formulation(name: str) -> None:
    """With t read off the true X and λ (the kept entries over the chart, the λ's),
    T(C) Φ(t) is the true point of X_[u] ∩ L: its coordinates are x_e λ^α of the truth."""
    solver = builtin_solver(name)
    problem = solver.problem
    f = fm.candidates(problem)[0]
    sc = two_view(problem, 4, seed=9)
    c = cam.constraint_matrix(problem, sc.pairs)
    t, _ = f.kernels(c)
    chart = problem.coordinates[f.kept[-1]]
    for b in range(len(sc)):
        x = sc.X[b]
        truth = np.array(
            [
                x[co.row - 1, co.col - 1] * np.prod(sc.lam[b] ** np.array(co.alpha))
                for co in problem.coordinates
            ]
        )
        values = {}
        for name_, var in zip(f.unknowns, range(f.n), strict=True):
            if name_ in problem.parameters:
                values[var] = sc.lam[b, problem.parameters.index(name_)]
            else:
                values[var] = (
                    x[int(name_[1]) - 1, int(name_[2]) - 1] / x[chart.row - 1, chart.col - 1]
                )
        tt = np.array([values[v] for v in range(f.n)])
        phi = np.array([np.prod(tt ** np.array(beta)) for beta in f.exponents] + [1.0])
        m = t[b] @ phi
        truth_scaled = truth / truth[f.kept[-1]]
        assert np.allclose(m, truth_scaled, rtol=1e-7, atol=1e-9 * np.abs(truth_scaled).max())


def test_a_formulation_that_does_not_fit_is_named() -> None:
    problem = builtin_solver("Fl").problem
    f = fm.candidates(problem)[0]
    from dataclasses import replace

    repeated = (*f.kept[:-2], f.kept[0], f.kept[-1])
    assert "partition" in replace(f, kept=repeated).check(problem)
    assert "exponents" in replace(f, kept=f.kept[:-1]).check(problem)
    moved = (*f.kept[:-1], f.eliminated[0], f.kept[-1])  # one more kept, one fewer data
    one_less = replace(
        f, kept=moved, eliminated=f.eliminated[1:], exponents=(*f.exponents, f.exponents[0])
    )
    assert "for 8 constraints" in one_less.check(problem)
    assert "unknown formulation" in replace(f, kind="magic").check(problem)
    assert fm.nullspace(problem).check(problem) == ""


@pytest.mark.macaulay2
@pytest.mark.slow
@pytest.mark.parametrize("name", DISTORTED)
def test_the_count_of_the_formulation_is_tropdegs_degree(name: str) -> None:
    """Two independent counts: the quotient basis of the eliminated system over Z/p
    (Macaulay2's Gröbner basis) and tropdeg's tropical degree of X_[u]."""
    import tropdeg
    from tropdeg.solvers.builtin import spec
    from tropdeg.solvers.modp import PRIME, standard_monomials

    problem = builtin_solver(name).problem
    s = spec(name)
    degree = tropdeg.degree(s.model, s.config).degree
    for f in fm.candidates(problem)[:2]:
        system = fm.system_mod_p(problem, f, PRIME, np.random.default_rng(5))
        assert len(standard_monomials([q for _, q in system], f.n, PRIME)) == degree
