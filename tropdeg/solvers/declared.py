"""The solver of a declared problem: data → C by the problem's cut → X_[u] ∩ L → its reads.

A problem file (:mod:`tropdeg.solvers.problem_file`, docs/problems.md) declares how one
datum cuts L: ``n_data`` data give the constraint matrix C (n_data·c, N+1) of
:meth:`~tropdeg.solvers.problem.DataCut.evaluate`, whose null space is L.  The online stage
is the one of every template (:mod:`tropdeg.solvers.online`: the formulation's kernel, the
elimination template, the eigenvectors, Gauss–Newton on the real points); this module adds
what is the problem's own:

* the rows of C are scaled to unit length (the same L, a better conditioned elimination);
* a point where a declared ``nonzero`` form vanishes on some datum is *spurious* (for P4Pfr
  the points at depth P3·Y = 0 with λ = −1/r², 64 of the 80 = deg X_[u]): it is a point of
  X_[u] ∩ L, and it is reported, flagged, never as a solution of the problem;
* the reads: each distortion parameter λ_k = m_{x·λ_k}/m_x (the least-squares ratio over
  all entries, as for two views), each declared matrix up to scale (unit Frobenius norm,
  the sign of its largest entry positive), and each declared root √(num/den) (formula (27)
  for f is such a root).

Scenes for tests and for the generator's acceptance (:func:`draw_scenes`) come from the
file's ``"scenes"``: the truth from the model's parametrisation, the data from it, so the
truth is known exactly (:func:`~tropdeg.solvers.problem_file.check_scenes`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np

from tropdeg.errors import SolverError
from tropdeg.solvers.expand import PolyEval
from tropdeg.solvers.online import Online, online, relative_residuals, unit_phase
from tropdeg.solvers.problem import DataCut, Problem
from tropdeg.solvers.solver import (
    REAL_TOL,
    parameter_index,
    parameter_values,
    refine_near_real,
)
from tropdeg.solvers.template import Template, load_template

__all__ = [
    "DeclaredBatch",
    "DeclaredEstimate",
    "DeclaredEstimator",
    "DeclaredScenes",
    "DeclaredSolver",
    "draw_scenes",
    "estimate_declared",
    "scene_accuracy",
]

SPURIOUS_TOL = 1e-7
"""A nonzero form vanishes at m when |form·m| ≤ this × ‖form‖‖m‖."""


def _quotients(quotients: Any, width: int) -> PolyEval:
    """An evaluator of the numerators and denominators (None: 1) of ``quotients``, each a
    pair of {exponents: coefficient} in ``width`` variables: values (..., 2·len)."""
    one = ((Fraction(1), (0,) * width),)
    polys = []
    for num, den in quotients:
        polys.append(tuple((c, m) for m, c in num.items()))
        polys.append(one if den is None else tuple((c, m) for m, c in den.items()))
    return PolyEval(polys, width)


@dataclass(frozen=True)
class DeclaredScenes:
    """Scenes of a declared problem: ``data`` (S, n, e), the truth ``m`` (S, N+1) with unit
    norm and ``lam`` (S, r), drawn by the problem file's ``"scenes"``."""

    data: np.ndarray
    m: np.ndarray
    lam: np.ndarray


def draw_scenes(
    problem: Problem, spec: Any, count: int, seed: int, n_data: int | None = None
) -> DeclaredScenes:
    """``count`` scenes of ``problem`` by the file's scene spec
    (:class:`~tropdeg.solvers.problem_file.SceneSpec`), seeded: parameters uniform in their
    ranges, free names uniform per datum, the truth m from the parametrisation, the data by
    the declared quotients; ``n_data`` data each (default: the minimal number).  A scene
    with a denominator near 0 is drawn again."""
    from dataclasses import replace

    cut = problem.cut
    if cut is None:
        raise SolverError(f"{problem.name} is not a declared problem")
    if n_data is not None:
        cut = replace(cut, n_data=int(n_data))
    rng = np.random.default_rng(seed)
    r = len(problem.parameters)
    coordinates = _quotients(spec.coordinates, len(spec.parameters) - r)
    entries_at = _quotients(spec.entries, len(spec.parameters) + len(spec.free))
    data: list[np.ndarray] = []
    truth: list[np.ndarray] = []
    lams: list[np.ndarray] = []
    while sum(int(d.shape[0]) for d in data) < count:
        b = 2 * count
        lo, hi = np.array(spec.ranges).T
        params = rng.uniform(lo, hi, size=(b, len(lo)))
        flo, fhi = np.array(spec.free_ranges).T.reshape(2, -1)
        free = rng.uniform(flo, fhi, size=(b, cut.n_data, len(flo)))
        values = coordinates.values(params[:, : params.shape[1] - r])
        x = values[:, 0::2] / values[:, 1::2]
        lam = params[:, params.shape[1] - r :]
        m = np.stack(
            [x[:, var] * np.prod(lam ** np.array(alpha), axis=-1) for var, alpha in spec.where],
            axis=-1,
        )
        point = np.concatenate([np.repeat(params[:, None, :], cut.n_data, axis=1), free], -1)
        values = entries_at.values(point)
        num, den = values[..., 0::2], values[..., 1::2]
        small = np.any(np.abs(den) < 1e-9, axis=(1, 2))
        entries = num / np.where(den == 0, 1.0, den)
        ok = ~small & np.all(np.isfinite(m), axis=1)
        m = m / np.linalg.norm(m, axis=1, keepdims=True)
        data.append(entries[ok])
        truth.append(m[ok])
        lams.append(lam[ok])
    return DeclaredScenes(
        np.concatenate(data)[:count], np.concatenate(truth)[:count], np.concatenate(lams)[:count]
    )


@dataclass(frozen=True)
class DeclaredBatch:
    """The points of X_[u] ∩ L of B instances and what they read.

    ``m`` (B, S, N+1), largest entry 1; ``real``, ``spurious`` (B, S); ``residual`` (B, S),
    the relative residual in I(X_[u]); ``lam`` (B, S, r); ``matrices`` name → (B, S, rows,
    cols), unit Frobenius norm; ``roots`` name → (B, S), NaN where the quotient is negative
    or not real; ``failed`` (B,), where the elimination failed (never a guess).
    """

    m: np.ndarray
    real: np.ndarray
    spurious: np.ndarray
    residual: np.ndarray
    lam: np.ndarray
    matrices: dict[str, np.ndarray]
    roots: dict[str, np.ndarray]
    failed: np.ndarray
    parameters: tuple[str, ...] = field(default=())

    def solutions(self, b: int = 0) -> list[dict[str, Any]]:
        """The real, non-spurious solutions of instance ``b`` as plain dicts: each read
        (matrices as nested lists), each parameter, and the residual."""
        if self.failed[b]:
            return []
        return [
            {**self.reads(b, int(s)), "residual": float(self.residual[b, s])}
            for s in np.nonzero(self.real[b] & ~self.spurious[b])[0]
        ]

    def reads(self, b: int, s: int) -> dict[str, Any]:
        """The reads of point s of instance b, real parts: each matrix (nested lists), each
        root and each parameter."""
        one: dict[str, Any] = {k: v[b, s].real.tolist() for k, v in self.matrices.items()}
        one |= {k: float(v[b, s].real) for k, v in self.roots.items()}
        one |= {p: float(self.lam[b, s, k].real) for k, p in enumerate(self.parameters)}
        return one


class DeclaredSolver:
    """A minimal solver of a declared problem, read from a template (its problem has a cut).

    ``solve_batch(data)`` with data (B, n, e): the entries of the n data of each instance,
    in the order of the problem file's ``"datum"``.
    """

    def __init__(self, template: Template, method: str | None = None) -> None:
        if template.problem.cut is None:
            raise SolverError(
                f"{template.problem.name} is a two-view problem; use tropdeg.solvers.Solver"
            )
        self.template = template
        self.problem: Problem = template.problem
        self.cut: DataCut = template.problem.cut
        self.method = method or template.elimination
        self.online: Online = online(template)
        self._lam_pairs = parameter_index(self.problem)
        reads = self.problem.reads
        roots = () if reads is None else reads.roots
        width = len(self.problem.variables)
        self._roots = (
            PolyEval([poly for _, a, b in roots for poly in (a, b)], width) if roots else None
        )

    @classmethod
    def from_file(cls, path: str | Path) -> DeclaredSolver:
        """The solver of a template file (untrusted): its checksum and structure
        (:func:`~tropdeg.solvers.template.load_template`), then it must solve its own
        equations on random instances (:func:`~tropdeg.solvers.checks.self_check`)."""
        return cls.from_template(load_template(path), str(path))

    @classmethod
    def from_template(cls, tpl: Template, source: str) -> DeclaredSolver:
        """:meth:`from_file` of a template already read from the file ``source``."""
        from tropdeg.solvers.checks import require_self_check

        if tpl.problem.cut is None:
            raise SolverError(f"template {source!r} is a two-view solver, not a declared one")
        require_self_check(tpl, source)
        return cls(tpl)

    @property
    def name(self) -> str:
        return self.problem.name

    @property
    def n_solutions(self) -> int:
        """The points of X_[u] ∩ L, spurious ones included: deg X_[u], or the count of an
        overdetermined cut (:attr:`~tropdeg.solvers.problem.Problem.n_solutions`)."""
        return self.problem.n_solutions

    def check_data(self, data: object, batch: bool = False) -> np.ndarray:
        """Data as a float array (n, e) (or (B, n, e)); a one-line SolverError otherwise."""
        n, e = self.cut.n_data, len(self.cut.entries)
        shape = f"({'B, ' if batch else ''}{n}, {e})"
        try:
            arr = np.asarray(data, dtype=np.float64)
        except (TypeError, ValueError):
            raise SolverError(
                f"{self.name} needs data {shape}: {n} data of the entries "
                f"{', '.join(self.cut.entries)}, as numbers"
            ) from None
        if arr.shape[-2:] != (n, e) or arr.ndim != (3 if batch else 2):
            raise SolverError(
                f"{self.name} needs data {shape} ({n} data of the entries "
                f"{', '.join(self.cut.entries)}); got shape {arr.shape}"
            )
        if not np.all(np.isfinite(arr)):
            raise SolverError(f"{self.name}: the data hold a NaN or an infinite value")
        return arr

    def solve(self, data: object, refine: int = 2) -> DeclaredBatch:
        """Solve one instance (data (n, e)); the result has B = 1
        (:meth:`DeclaredBatch.solutions` lists its real solutions)."""
        return self.solve_batch(self.check_data(data)[None], refine=refine)

    def solve_batch(self, data: object, residuals: bool = True, refine: int = 2) -> DeclaredBatch:
        """Solve B instances, data (B, n, e), with stacked linear algebra."""
        arr = self.check_data(data, batch=True)
        c = self.cut.evaluate(arr)
        with np.errstate(invalid="ignore", divide="ignore"):
            c = c / np.linalg.norm(c, axis=-1, keepdims=True)
        failed_rows = ~np.all(np.isfinite(c.reshape(len(c), -1)), axis=1)
        c[failed_rows] = 1.0
        with np.errstate(all="ignore"):
            m, failed, kernel = self.online.solve_constraints(c)
            failed = failed | failed_rows
            m = unit_phase(m)
            m[failed] = np.nan
            if refine:
                m = refine_near_real(self.online, m, failed, kernel, refine)
            return self._finish(m, failed, arr, residuals)

    def _finish(
        self, m: np.ndarray, failed: np.ndarray, data: np.ndarray, residuals: bool
    ) -> DeclaredBatch:
        prob = self.problem
        real = (np.abs(m.imag).max(axis=-1) <= REAL_TOL) & ~failed[:, None]
        spurious = np.zeros(m.shape[:2], dtype=bool)
        if prob.nonzero is not None:
            forms = prob.nonzero.evaluate(data)  # (B, n·k, N+1)
            values = np.abs(np.einsum("bfj,bsj->bsf", forms, m))
            scale = (
                np.linalg.norm(forms, axis=-1)[:, None, :] * np.linalg.norm(m, axis=-1)[..., None]
            )
            spurious = np.any(values <= SPURIOUS_TOL * scale, axis=-1) & ~failed[:, None]
        lam = parameter_values(m, self._lam_pairs)
        matrices, roots = {}, {}
        if prob.reads is not None:
            for name, rows in prob.reads.matrices:
                mat = m[..., np.array(rows, dtype=np.intp)]
                mat = mat / np.linalg.norm(mat, axis=(-1, -2), keepdims=True)
                flat = mat.reshape(*mat.shape[:2], -1)
                big = np.take_along_axis(flat, np.abs(flat).argmax(-1)[..., None], -1)
                sign = np.where(big.real < 0, -1.0, 1.0)[..., None]
                matrices[name] = mat * sign
        if prob.reads is not None and self._roots is not None:
            values = self._roots.values(m)
            for k, (name, _, _) in enumerate(prob.reads.roots):
                q = values[..., 2 * k] / values[..., 2 * k + 1]
                ok = (np.abs(q.imag) <= REAL_TOL * np.abs(q)) & (q.real >= 0)
                roots[name] = np.where(ok, np.sqrt(np.abs(q.real)), np.nan)
        if residuals:
            res = relative_residuals(prob, m, self.online.residual_evaluator)
            res[failed] = np.nan
        else:
            res = np.full(m.shape[:2], np.nan)
        return DeclaredBatch(
            m=m,
            real=real,
            spurious=spurious,
            residual=res,
            lam=lam,
            matrices=matrices,
            roots=roots,
            failed=failed,
            parameters=prob.parameters,
        )


def truth_errors(scenes: DeclaredScenes, out: DeclaredBatch) -> np.ndarray:
    """Per scene, the projective distance sin∠(m, m_true) of the real, non-spurious point
    nearest the truth (inf if there is none): the norm of the part of m/‖m‖ orthogonal to
    the unit truth, accurate to rounding (√(1 − cos²) would resolve nothing below 1e-8)."""
    m = out.m.real
    truth = scenes.m / np.linalg.norm(scenes.m, axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        mn = m / np.linalg.norm(m, axis=-1, keepdims=True)
        dot = np.einsum("bsj,bj->bs", mn, truth)
        err = np.linalg.norm(mn - dot[..., None] * truth[:, None, :], axis=-1)
    ok = out.real & ~out.spurious & ~out.failed[:, None] & np.isfinite(err)
    return np.where(ok, err, np.inf).min(axis=1)


def scene_accuracy(tpl: Template, scenes: DeclaredScenes, method: str | None = None) -> dict:
    """:func:`tropdeg.solvers.generator.scene_accuracy` for a declared problem: the fraction
    of scenes whose truth is found within 1e-6 after refinement (``found``) and before
    (``raw_found``), the raw median log10 error, and the fraction whose number of real
    points (spurious ones included: they are points of X_[u] ∩ L) has the wrong parity."""
    solver = DeclaredSolver(tpl, method=method)
    out = solver.solve_batch(scenes.data, residuals=False)
    raw = truth_errors(scenes, solver.solve_batch(scenes.data, residuals=False, refine=0))
    refined = truth_errors(scenes, out)
    wrong = (out.real.sum(axis=1) % 2 != tpl.problem.n_solutions % 2) & ~out.failed
    return {
        "found": float(np.mean(refined < 1e-6)),
        "raw_found": float(np.mean(raw < 1e-6)),
        "raw_median": float(np.median(np.log10(np.maximum(raw, 1e-17)))),
        "wrong_parity": float(np.mean(wrong)),
    }


# --------------------------------------------------------------------------------------------
# robust estimation from many data
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class DeclaredEstimate:
    """The result of :func:`estimate_declared`: the model's point ``m`` of X_[u] (unit
    norm), its reads (``solution``: each matrix, root and parameter, as
    :meth:`DeclaredBatch.solutions`), the inlier mask, the threshold and the loop's
    statistics."""

    solver: str
    m: np.ndarray
    solution: dict[str, Any]
    inliers: np.ndarray
    threshold: float
    stats: Any
    seconds: float

    @property
    def n_inliers(self) -> int:
        return int(self.inliers.sum())

    def to_json(self) -> dict[str, Any]:
        return {
            **self.solution,
            "m": self.m.tolist(),
            "inliers": self.inliers.tolist(),
            "n_inliers": self.n_inliers,
            "iterations": self.stats.iterations,
            "threshold": self.threshold,
            "seconds": round(self.seconds, 4),
        }


class DeclaredEstimator:
    """:class:`~tropdeg.solvers.ransac.Estimator` of a declared problem.

    A model is a real, non-spurious point m of X_[u] ∩ L of a minimal sample.  The error of
    datum d is its algebraic one, e_d = ‖C_d m‖ / (‖C_d‖ ‖m‖), C_d the rows the datum cuts
    (its constraints, in the file's units: the problem file declares no residual in image
    units).  The local optimisation solves minimal samples drawn from the model's inliers
    (the inner sampling of LO-RANSAC) and keeps the best of them.
    """

    def __init__(
        self, solver: DeclaredSolver, data: np.ndarray, threshold: float, rng: np.random.Generator
    ) -> None:
        self.solver = solver
        self.data = data
        self.threshold = threshold
        self.rng = rng
        from dataclasses import replace

        cut = solver.cut
        c = replace(cut, n_data=len(data)).evaluate(data[None])[0]  # (N·k, N+1)
        self.rows = c.reshape(len(data), cut.n_constraints, -1)
        self.norms = np.linalg.norm(self.rows, axis=(1, 2))

    @property
    def sample_size(self) -> int:
        return self.solver.cut.n_data

    @property
    def num_data(self) -> int:
        return len(self.data)

    def errors(self, m: np.ndarray) -> np.ndarray:
        """e (len(models), num_data) of unit points m (len(models), N+1)."""
        values = np.einsum("dkj,sj->sdk", self.rows, m)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.linalg.norm(values, axis=-1) / self.norms[None, :]

    def _solve(self, samples: np.ndarray) -> list[np.ndarray]:
        out = self.solver.solve_batch(self.data[samples], residuals=False)
        keep = out.real & ~out.spurious & ~out.failed[:, None]
        m = out.m.real[keep]
        return [v / np.linalg.norm(v) for v in m if np.all(np.isfinite(v))]

    def generate_models(self, rng: np.random.Generator, n_samples: int) -> list[np.ndarray]:
        n = self.sample_size
        samples = np.array([rng.choice(self.num_data, n, replace=False) for _ in range(n_samples)])
        return self._solve(samples)

    def score_models(self, models: Any) -> tuple[np.ndarray, np.ndarray]:
        e2 = self.errors(np.array(models)) ** 2
        t2 = self.threshold**2
        e2 = np.where(np.isfinite(e2), e2, np.inf)
        return np.minimum(e2, t2).sum(axis=1), (e2 < t2).sum(axis=1)

    def refine_model(self, model: np.ndarray, iterations: int) -> np.ndarray:
        inliers = np.flatnonzero(self.errors(model[None])[0] < self.threshold)
        n = self.sample_size
        if len(inliers) <= n or iterations <= 0:
            return model
        samples = np.array(
            [self.rng.choice(inliers, n, replace=False) for _ in range(max(1, iterations))]
        )
        candidates = self._solve(samples)
        if not candidates:
            return model
        scores, _ = self.score_models(candidates)
        return candidates[int(np.argmin(scores))]


def estimate_declared(
    data: object,
    solver: DeclaredSolver,
    threshold: float,
    seed: int = 0,
    **options: Any,
) -> DeclaredEstimate:
    """Robust estimation of a declared problem from any number of data ≥ the minimal one:
    :func:`~tropdeg.solvers.ransac.lo_ransac` over :class:`DeclaredEstimator` (options as
    :class:`~tropdeg.solvers.ransac.RansacOptions`; ``min_inliers`` default: twice the
    minimal number).  Seeded and reproducible; too few data, non-finite data, a threshold
    that is not a positive number, or no model with enough inliers is a one-line
    :class:`SolverError`."""
    import math
    import time

    from tropdeg.solvers.ransac import RansacOptions, lo_ransac

    cut = solver.cut
    try:
        arr = np.asarray(data, dtype=np.float64)
    except (TypeError, ValueError):
        raise SolverError("the data must be numbers") from None
    if arr.ndim != 2 or arr.shape[1] != len(cut.entries):
        raise SolverError(
            f"{solver.name} needs data (N, {len(cut.entries)}): the entries "
            f"{', '.join(cut.entries)} of each datum; got shape {arr.shape}"
        )
    if len(arr) < cut.n_data:
        raise SolverError(f"{solver.name} needs at least {cut.n_data} data; got {len(arr)}")
    if not np.all(np.isfinite(arr)):
        raise SolverError("the data hold a NaN or an infinite value")
    if not (isinstance(threshold, (int, float)) and math.isfinite(threshold) and threshold > 0):
        raise SolverError(f"the threshold must be a positive number, not {threshold!r}")
    min_inliers = options.pop("min_inliers", None)
    opts = RansacOptions(**{"final_iterations": 20, **options})
    need = 2 * cut.n_data if min_inliers is None else int(min_inliers)
    rng = np.random.default_rng(seed)
    t0 = time.perf_counter()
    estimator = DeclaredEstimator(solver, arr, float(threshold), np.random.default_rng(seed + 1))
    best, stats = lo_ransac(estimator, opts, rng)
    seconds = time.perf_counter() - t0
    if best is None or stats.num_inliers < need:
        got = 0 if best is None else stats.num_inliers
        raise SolverError(
            f"no model of {solver.name} has {need} inliers within {threshold:g} (the best has "
            f"{got} of {len(arr)}): too many outliers, or the threshold is too small"
        )
    inliers = estimator.errors(best[None])[0] < threshold
    read = solver._finish(
        best[None, None].astype(complex), np.zeros(1, dtype=bool), arr[None, : cut.n_data], False
    )
    solution = read.reads(0, 0)
    return DeclaredEstimate(solver.name, best, solution, inliers, float(threshold), stats, seconds)
