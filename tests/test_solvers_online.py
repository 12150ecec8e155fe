"""tropdeg.solvers.online: every built-in solver finds deg X_[u] solutions on random data."""

from __future__ import annotations

import numpy as np
import pytest

from tropdeg.solvers import BUILTIN, builtin_solver
from tropdeg.solvers.builtin import template_path
from tropdeg.solvers.online import random_complex_kernels, refine, relative_residuals

NAMES = [s.name for s in BUILTIN if template_path(s.name).exists()]


@pytest.mark.parametrize("name", NAMES)
def test_all_solutions_on_random_complex_data(name: str) -> None:
    """|B| distinct solutions, each with residual < 1e-8 in the generators of I(X_[u])."""
    solver = builtin_solver(name)
    tpl = solver.template
    rng = np.random.default_rng(11)
    kernels = random_complex_kernels(solver.problem, rng, 12)
    m, failed = tpl.solve_kernels(kernels)
    assert not failed.any()
    m = refine(tpl.evaluator, kernels, m, 2)
    res = relative_residuals(solver.problem, m)
    good = 0
    for b in range(len(m)):
        mn = m[b] / np.linalg.norm(m[b], axis=-1, keepdims=True)
        mn = mn * np.exp(-1j * np.angle(mn[:, :1]))
        dist = np.linalg.norm(mn[:, None, :] - mn[None, :, :], axis=-1) + np.eye(len(mn))
        if (res[b] < 1e-8).all() and dist.min() > 1e-6:
            good += 1
    assert m.shape[1] == solver.n_solutions == solver.problem.degree
    assert good >= 11, f"{name}: {good}/12 instances with all {solver.n_solutions} solutions"


@pytest.mark.parametrize("name", ["fEl", "fEf", "Efl"])
def test_raw_solutions_without_refinement(name: str) -> None:
    """Before Gauss–Newton, the median residual is already below 1e-8."""
    solver = builtin_solver(name)
    kernels = random_complex_kernels(solver.problem, np.random.default_rng(5), 20)
    m, _ = solver.template.solve_kernels(kernels)
    assert np.median(relative_residuals(solver.problem, m)) < 1e-8


def test_a_degenerate_instance_is_flagged_not_guessed() -> None:
    solver = builtin_solver("fEl")
    kernels = random_complex_kernels(solver.problem, np.random.default_rng(1), 3)
    kernels[1] = 0.0  # every template entry zero: elimination must fail
    kernels[2, 0, 0] = np.nan
    m, failed = solver.template.solve_kernels(kernels)
    assert failed.tolist() == [False, True, True]
    assert np.isnan(m[1:]).all() and np.isfinite(m[0]).all()
