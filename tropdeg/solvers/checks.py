"""Checks of a template on instances: random generic ones and scenes drawn from the geometry.

:func:`self_check` (on loading a template file: it must solve its own equations) and
:func:`stability` (the generator's residual on random instances).  The truth found on
scenes drawn from the geometry is the generator's
(:func:`tropdeg.solvers.generator.scene_accuracy`), since it runs the whole solver.
"""

from __future__ import annotations

import numpy as np

from tropdeg.errors import SolverError
from tropdeg.solvers.online import Online, online, refine, relative_residuals
from tropdeg.solvers.problem import Problem
from tropdeg.solvers.template import Template

__all__ = [
    "random_complex_constraints",
    "random_complex_kernels",
    "random_real_constraints",
    "require_self_check",
    "self_check",
    "stability",
]


def random_complex_constraints(
    problem: Problem, rng: np.random.Generator, batch: int
) -> np.ndarray:
    """Random complex constraint matrices C (B, d, N+1): a generic L; for an overdetermined
    cut, whose L no generic one is, the cut at random complex data."""
    if problem.overdetermined:
        assert problem.cut is not None
        shape = (batch, problem.cut.n_data, len(problem.cut.entries))
        return problem.cut.evaluate(rng.standard_normal(shape) + 1j * rng.standard_normal(shape))
    d, width = problem.n_pairs, len(problem.variables)
    return rng.standard_normal((batch, d, width)) + 1j * rng.standard_normal((batch, d, width))


def random_real_constraints(problem: Problem, rng: np.random.Generator, batch: int) -> np.ndarray:
    """The constraint matrices C (B, d, N+1) of random real data in [−1, 1]: point pairs
    through the camera, or a declared problem's data through its cut."""
    if problem.cut is not None:
        cut = problem.cut
        return cut.evaluate(rng.uniform(-1.0, 1.0, size=(batch, cut.n_data, len(cut.entries))))
    from tropdeg.solvers import camera as cam

    pairs = rng.uniform(-1.0, 1.0, size=(batch, problem.n_pairs, 2, 2))
    return cam.constraint_matrix(problem, pairs)


def random_complex_kernels(problem: Problem, rng: np.random.Generator, batch: int) -> np.ndarray:
    """Null-space bases of random complex constraint matrices (generic L), (B, N+1, k)."""
    from tropdeg.solvers import camera as cam

    return cam.null_space(random_complex_constraints(problem, rng, batch))[0]


def self_check(tpl: Template, attempts: int = 3) -> bool:
    """Whether the template solves its own equations: on each of ``attempts`` random complex
    instances (a generic L, seeded) where its elimination does not fail, and on one at least,
    all deg X_[u] solutions, after two Gauss–Newton steps, have a relative residual below
    1e-6 and are distinct.

    A template whose rows, columns or basis were altered (its checksum resealed) fails it:
    its eigenvectors are not the points of X_[u] ∩ L.  Every instance must pass, not one of
    them: 8pt F+λ's 28×39 with one row's multiplier changed still solves the first instance
    (its redundant solving set has points to spare) and finds the truth on 11 % of scenes.
    """
    rng = np.random.default_rng(20260101)
    solved_one = False
    for _ in range(attempts):
        c = random_complex_constraints(tpl.problem, rng, 1)
        solved = _refined_points(online(tpl), tpl.problem, c)
        if solved is None:
            continue
        mn, res = solved
        if not (np.all(res < 1e-6) and _n_distinct(mn) == len(mn) and _count_holds(tpl, c)):
            return False
        solved_one = True
    return solved_one


def _refined_points(
    stage: Online, problem: Problem, c: np.ndarray
) -> tuple[np.ndarray, np.ndarray] | None:
    """The points of one instance C (1, d, N+1) by the online ``stage``, after two
    Gauss–Newton steps, with unit norm and the phase of their first coordinate removed, and
    their relative residuals; None if the stage fails on C."""
    with np.errstate(all="ignore"):
        m, failed, kernel = stage.solve_constraints(c)
        if failed[0]:
            return None
        m = refine(stage.evaluator, kernel, m, 2)
        res = relative_residuals(problem, m, stage.residual_evaluator)[0]
        mn = m[0] / np.linalg.norm(m[0], axis=-1, keepdims=True)
        return mn * np.exp(-1j * np.angle(mn[:, :1])), res


def _count_holds(tpl: Template, c: np.ndarray) -> bool:
    """For an overdetermined cut with a redundant solving set, whether exactly ``count`` of
    its |B| points at the instance C are distinct points of X_[u] ∩ L (the online stage keeps
    the ``count`` best; a file that understates the count would drop true solutions).  Every
    point K Φ(t) is on L, so a small residual in I(X_[u]) makes it a solution."""
    if not (tpl.problem.overdetermined and tpl.redundant):
        return True
    stage = Online(tpl)
    stage.redundant = False  # all |B| points, unselected
    solved = _refined_points(stage, tpl.problem, c)
    if solved is None:
        return False
    mn, res = solved
    return _n_distinct(mn[np.isfinite(res) & (res < 1e-6)]) == tpl.problem.n_solutions


def _n_distinct(mn: np.ndarray) -> int:
    """The number of distinct points among ``mn`` (S, N+1) (:func:`_refined_points`'
    normalisation): those farther than 1e-6 from every one before them."""
    return sum(
        1 for i in range(len(mn)) if all(np.linalg.norm(mn[i] - mn[j]) > 1e-6 for j in range(i))
    )


def require_self_check(tpl: Template, source: str) -> None:
    """:func:`self_check`, or the one-line :class:`SolverError` of a template file
    ``source`` that fails it (altered or broken)."""
    if not self_check(tpl):
        raise SolverError(
            f"template {source!r} does not solve its own equations on random "
            "instances (altered or broken); rebuild it with 'tropdeg solver build'"
        )


def stability(
    tpl: Template, rng: np.random.Generator, trials: int = 20, real: bool = True
) -> float:
    """The 90th percentile over random instances of log10 of the worst residual.

    Half the instances are random real point pairs (the structured L of the camera), half
    random complex constraint matrices (a generic L); with ``real=False`` all are complex.
    """
    half = max(1, trials // 2)
    first = random_real_constraints if real else random_complex_constraints
    constraints = [first(tpl.problem, rng, half).astype(complex)]
    constraints.append(random_complex_constraints(tpl.problem, rng, half))
    worst = []
    for c in constraints:
        m, failed, _ = online(tpl).solve_constraints(c)
        if failed.all():
            return 0.0
        res = relative_residuals(tpl.problem, m[~failed], online(tpl).residual_evaluator)
        worst.extend(np.log10(np.maximum(res.max(axis=1), 1e-300)).tolist())
        worst.extend([0.0] * int(failed.sum()))
    return float(np.percentile(worst, 90))
