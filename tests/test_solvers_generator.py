"""tropdeg.solvers.generator: the generator over Z/p; |B| = tropdeg's degree; shipped data."""

from __future__ import annotations

import numpy as np
import pytest

from tropdeg.errors import SolverError
from tropdeg.solvers import BUILTIN, builtin_solver
from tropdeg.solvers.builtin import spec, template_path

NAMES = [s.name for s in BUILTIN if template_path(s.name).exists()]


TEMPLATES = [(n, False) for n in NAMES] + [(n, True) for n in NAMES if spec(n).complete]


@pytest.mark.parametrize(("name", "complete"), TEMPLATES)
def test_the_template_solves_for_tropdegs_degree_of_distinct_points(
    name: str, complete: bool
) -> None:
    """Two independent counts: tropdeg's degree of X_[u] (the tropical engine) and the
    number of distinct points of X_[u] ∩ L that the shipped template finds on a random
    complex instance (its residual in I(X_[u]) below 1e-8 after refinement).  Issue 19:
    the old test compared |B| with the degree recorded by the generator, which held by
    construction.  The complete templates too (SPEC.complete)."""
    from tropdeg.api import degree
    from tropdeg.solvers.checks import random_complex_constraints
    from tropdeg.solvers.online import online, refine, relative_residuals

    s = spec(name)
    want = degree(s.model, s.config).degree
    solver = builtin_solver(name)
    tpl = solver.complete.template if complete else solver.template
    stage = online(tpl)
    found = []
    for seed in range(3):
        c = random_complex_constraints(tpl.problem, np.random.default_rng(seed), 1)
        m, failed, kernel = stage.solve_constraints(c)
        assert not failed[0]
        m = refine(stage.evaluator, kernel, m, 3)[0]
        m = m[relative_residuals(tpl.problem, m[None], stage.residual_evaluator)[0] < 1e-8]
        m = m / np.linalg.norm(m, axis=-1, keepdims=True)
        m = m * np.exp(-1j * np.angle(m[:, :1]))
        distinct = [
            i for i in range(len(m)) if all(np.linalg.norm(m[i] - m[j]) > 1e-6 for j in range(i))
        ]
        found.append(len(distinct))
    assert max(found) == want
    assert len(tpl.basis) >= want  # a solving set may be redundant, never short


def test_sizes_against_the_published_ones() -> None:
    """f+E+λ no larger than the paper's 103×126; no larger than autogen where reached."""
    shape = {n: builtin_solver(n).template.shape for n in NAMES}
    assert shape["fEl"][0] <= 103 and shape["fEl"][1] <= 126
    assert shape["fEf"][0] <= 31 and shape["fEf"][1] <= 50
    assert shape["Efl"][0] <= 51 and shape["Efl"][1] <= 70
    assert shape["Fl"][0] <= 32 and shape["Fl"][1] <= 50
    for n in NAMES:
        tpl = builtin_solver(n).template
        rank_e = tpl.e_rank if tpl.e_rank >= 0 else len(tpl.excessive)
        assert tpl.shape[0] >= rank_e + len(tpl.reducible)  # [E R] invertible, or tall
        assert tpl.shape[1] == len(tpl.excessive) + len(tpl.reducible) + len(tpl.basis)


@pytest.mark.parametrize("name", NAMES)
def test_provenance_is_complete(name: str) -> None:
    prov = builtin_solver(name).template.provenance
    for key in ("generator_version", "prime", "seed", "model", "config", "expanded_shape"):
        assert key in prov
    assert prov["model"] == spec(name).model


@pytest.mark.macaulay2
def test_a_template_that_loses_real_solutions_is_refused_unless_asked_for() -> None:
    """8pt F+λ's elimination (unknowns x13, x23, λ; action 1/λ) finds the truth on 99.8% of
    scenes but loses other real solutions (wrong parity on 3.7%): the search refuses it and
    says why, and keeps it for a solver that only has to find the truth."""
    from tropdeg.solvers.generator import build_template

    problem = builtin_solver("Fl").problem
    options = {
        "formulation": {"unknowns": ["x13", "x23", "l"], "chart": "x33"},
        "actions": ["1/l"],
        "budget": 20,
    }
    with pytest.raises(SolverError, match=r"lost other real solutions.*--truth-only"):
        build_template(problem, **options)
    tpl = build_template(problem, max_wrong_parity=1.0, **options)
    assert tpl.provenance["scenes"]["found"] >= 0.997
    assert tpl.provenance["scenes"]["wrong_parity"] > 0.002


def test_the_new_solver_finds_the_truth_on_scenes_of_its_kind() -> None:
    """fEfl (f+E+fλ, G_[v], 37 solutions), the solver we found no published one for: on
    scenes drawn from the geometry (one f for both cameras, λ on the right one) the truth is
    among its real solutions, within 1e-6 after the default refinement, on at least 99.5 % of
    them (100 % of 1,000 measured; docs/solvers.md)."""
    from tropdeg.solvers.scenes import truth_errors, two_view

    solver = builtin_solver("fEfl")
    sc = two_view(solver.problem, 300, seed=2027)
    assert np.mean(truth_errors(solver.problem, sc, solver.solve_batch(sc.pairs)) < 1e-6) >= 0.995
