"""One calling shape for every minimal solver: pairs in, all complex solutions out.

See the package docstring (:mod:`tropdeg.solvers`) for the API.
"""

from __future__ import annotations

import threading
from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from tropdeg.errors import InternalError, SolverError
from tropdeg.solvers import camera as cam
from tropdeg.solvers import native
from tropdeg.solvers.expand import Expander
from tropdeg.solvers.online import Online, online, relative_residuals, unit_phase
from tropdeg.solvers.problem import Problem
from tropdeg.solvers.template import Template, load_template

__all__ = [
    "BatchSolutions",
    "PolynomialSystem",
    "RealSolution",
    "RealSolutions",
    "Solutions",
    "Solver",
    "certified",
    "parameter_index",
    "parameter_values",
    "refine_near_real",
]

_DECLARED = (
    "{name} is a declared problem (a problem file): solve it with "
    "tropdeg.solvers.DeclaredSolver, or tropdeg solve --data"
)
REAL_TOL = 1e-6
NEAR_REAL = 1e-4
"""A solution is real if max |Im| ≤ REAL_TOL · max |m| after fixing the phase of m."""

_DEFICIENT = (
    "the {n} pairs give a rank-deficient constraint matrix (degenerate or repeated correspondences)"
)


def _steps(refine: object) -> int:
    """The number of Gauss–Newton steps, an integer ≥ 0 (else a :class:`SolverError`)."""
    if isinstance(refine, bool) or not isinstance(refine, int | np.integer) or refine < 0:
        raise SolverError(f"refine must be an integer ≥ 0 (Gauss–Newton steps), not {refine!r}")
    return int(refine)


@dataclass(frozen=True)
class Solutions:
    """All complex solutions of one instance (S = deg X_[u] rows), in image coordinates.

    ``X`` (S, 3, 3): the matrix in (u_l, v_l, 1) X (u_r, v_r, 1 + λ r_r²)ᵀ = 0, unit norm;
    ``E`` (S, 3, 3) or None: the essential matrix (K_l X K_r, unit norm); ``f`` (S,) or None:
    the focal length (√f², Lemma 5.1's −f implied); ``lam`` (S, r): the distortion parameters
    in the order of ``parameters``; ``real`` (S,): the real solutions; ``residual`` (S,): the
    worst relative residual over the generators of I(X_[u]) at m; ``m`` (S, N+1): the point
    of X_[u] ∩ L in the normalised coordinates.  ``failed``: elimination failed (then every
    array is empty).
    """

    X: np.ndarray
    E: np.ndarray | None
    f: np.ndarray | None
    lam: np.ndarray
    real: np.ndarray
    residual: np.ndarray
    m: np.ndarray
    parameters: tuple[str, ...]
    failed: bool = False
    certified: bool | None = None
    """From :meth:`Solver.solve_complete`: the solutions are all of X_[u] ∩ L
    (:func:`certified`); None from :meth:`Solver.solve`."""

    def __len__(self) -> int:
        return int(self.X.shape[0])

    def real_solutions(self) -> list[RealSolution]:
        """The real solutions (:class:`RealSolution`), in the order of the arrays."""
        out = []
        for s in np.flatnonzero(self.real):
            f = None
            if self.f is not None:
                f2 = float((self.f[s] ** 2).real)
                f = float(np.sqrt(f2)) if f2 > 0 else None
            # with f² ≤ 0 there is no real (E, f): X is real but E = K X K is not
            no_e = self.E is None or (self.f is not None and f is None)
            out.append(
                RealSolution(
                    X=self.X[s].real.copy(),
                    E=None if no_e or self.E is None else self.E[s].real.copy(),
                    f=f,
                    lam=tuple(float(v.real) for v in self.lam[s]),
                    parameters=self.parameters,
                    residual=float(self.residual[s]),
                )
            )
        return out


@dataclass(frozen=True)
class RealSolution:
    """One real solution: ``X`` (3, 3), unit norm; ``E`` (3, 3) or None (no essential matrix
    in the problem, or no real one: f² ≤ 0); ``f`` the positive focal length or None (f
    is not an unknown, or f² ≤ 0); ``lam`` the distortion parameters in the order of
    ``parameters`` (empty for none); ``residual`` the worst relative residual over the
    generators of I(X_[u])."""

    X: np.ndarray
    E: np.ndarray | None
    f: float | None
    lam: tuple[float, ...]
    parameters: tuple[str, ...]
    residual: float

    def to_json(self) -> dict[str, Any]:
        """``{"X", "E", "f", "lambda", "parameters", "residual"}``; ``lambda`` is a list."""
        return {
            "X": self.X.tolist(),
            "E": None if self.E is None else self.E.tolist(),
            "f": self.f,
            "lambda": list(self.lam),
            "parameters": list(self.parameters),
            "residual": self.residual,
        }


@dataclass(frozen=True)
class RealSolutions:
    """The real solutions of one instance as arrays (:meth:`Solver.solve_real`), R of them,
    in the order of :meth:`Solutions.real_solutions`.

    ``X`` (R, 3, 3) unit norm; ``f`` (R,) the positive focal length, NaN where f² ≤ 0 (None
    if f is not an unknown); ``lam`` (R, r) in the order of ``parameters``; ``E`` (R, 3, 3)
    with ``essential=True`` for a calibrated problem, NaN where f² ≤ 0 (else None);
    ``residual`` (R,) as in :class:`Solutions`; ``failed``: the elimination failed (R = 0).
    """

    X: np.ndarray
    f: np.ndarray | None
    lam: np.ndarray
    E: np.ndarray | None
    residual: np.ndarray
    parameters: tuple[str, ...]
    failed: bool = False

    def __len__(self) -> int:
        return int(self.X.shape[0])


@dataclass(frozen=True)
class BatchSolutions:
    """Stacked solutions of B instances: every array of :class:`Solutions` with a leading B.

    ``failed`` (B,): the instance was degenerate (rank-deficient constraints, singular
    template block, non-finite eigenvectors); its rows are NaN and ``real`` is False.
    """

    X: np.ndarray
    E: np.ndarray | None
    f: np.ndarray | None
    lam: np.ndarray
    real: np.ndarray
    residual: np.ndarray
    m: np.ndarray
    failed: np.ndarray
    parameters: tuple[str, ...]
    deficient: np.ndarray | None = None
    certified: np.ndarray | None = None
    """(B,) from :meth:`Solver.solve_batch_complete`: the instance's solutions are all of
    X_[u] ∩ L (:func:`certified`); None from :meth:`Solver.solve_batch`."""

    def __len__(self) -> int:
        return int(self.X.shape[0])

    def __getitem__(self, b: int) -> Solutions:
        return Solutions(
            X=self.X[b],
            E=None if self.E is None else self.E[b],
            f=None if self.f is None else self.f[b],
            lam=self.lam[b],
            real=self.real[b],
            residual=self.residual[b],
            m=self.m[b],
            parameters=self.parameters,
            failed=bool(self.failed[b]),
            certified=None if self.certified is None else bool(self.certified[b]),
        )


@dataclass(frozen=True)
class PolynomialSystem:
    """The equations of X_[u] ∩ L for one instance, with exact rational coefficients.

    ``variables`` are γ_1..γ_n; ``polynomials`` are strings (``*``, ``^``, rationals ``a/b``)
    of the generators of I(X_[u]) after m = K (γ, 1), K the exact null-space basis (free
    columns of the reduced row echelon form of C, so the chart is m_{chart} = 1).
    ``kernel`` is K as Fractions, ``chart`` the coordinate set to 1.
    """

    variables: tuple[str, ...]
    polynomials: tuple[str, ...]
    kernel: tuple[tuple[Fraction, ...], ...]
    chart: str

    def sympy(self) -> list[Any]:
        """The polynomials as sympy Polys over QQ."""
        import sympy

        gens = sympy.symbols(list(self.variables))
        local = dict(zip(self.variables, gens, strict=True))
        return [
            sympy.Poly(sympy.sympify(p.replace("^", "**"), locals=local), *gens, domain="QQ")
            for p in self.polynomials
        ]


class Solver:
    """A minimal solver read from a template (built-in or a file).

    >>> from tropdeg.solvers import builtin_solver
    >>> s = builtin_solver("fEl")
    >>> s.problem.n_pairs, s.n_solutions, s.template.shape
    (7, 23, (103, 126))
    """

    def __init__(
        self,
        template: Template,
        method: str | None = None,
        checked: bool = True,
        complete: Solver | None = None,
    ) -> None:
        if complete is not None and complete.problem != template.problem:
            raise SolverError("a complete solver must solve the same problem")
        if method is None:
            method = template.elimination
        if method not in ("lu", "qr", "colpiv"):
            raise SolverError(f"unknown elimination {method!r}; choose lu, qr or colpiv")
        if template.problem.cut is not None:
            raise SolverError(_DECLARED.format(name=template.problem.name))
        self.template = template
        self.online: Online = online(template)
        self.checked = checked
        """Whether the template's equations were recomputed from its model and configuration
        (always for the shipped solvers; for a file, see :meth:`from_file`)."""
        self.method = method
        self.problem: Problem = template.problem
        self.complete = complete
        """The solver of :meth:`solve_batch_complete` where this one's solutions are not
        certified complete (a built-in's ``<name>_complete.json``), or None."""
        self._spec = cam.ConstraintSpec(self.problem)
        # index arrays that _finish needs on every call
        self._xi = np.array(self.problem.matrix_index(), dtype=np.intp)
        self._lam_pairs = parameter_index(self.problem)
        # one workspace of the C per-call path per thread (the C code runs without the GIL)
        self._local = threading.local()

    @classmethod
    def from_file(cls, path: str | Path, model: Any = None) -> Solver:
        """The solver of a template file, which is untrusted.

        Beyond its checksum and structure (:func:`~tropdeg.solvers.template.load_template`),
        its problem is recomputed from the model and configuration it names — when the model
        is built in, or from ``model`` (a :class:`~tropdeg.models.model.Model` or the path of
        the user's model file; never a path the template names) — and must be the same:
        the camera, the coordinates, every generator and the degree.  Otherwise
        :attr:`checked` is False and the equations are taken on trust.  Then the template
        must solve its own equations on random instances
        (:func:`~tropdeg.solvers.checks.self_check`).  Any failure is a :class:`SolverError`.
        """
        return cls.from_template(load_template(path), str(path), model)

    @classmethod
    def from_template(cls, tpl: Template, source: str, model: Any = None) -> Solver:
        """:meth:`from_file` of a template already read from the file ``source``."""
        from tropdeg.solvers.checks import require_self_check
        from tropdeg.solvers.from_model import mismatch

        if tpl.problem.cut is not None:
            raise SolverError(_DECLARED.format(name=tpl.problem.name))
        if model is not None and not hasattr(model, "equations"):
            from tropdeg.tropical.variety import resolve_model

            model = resolve_model(model)
        why = mismatch(tpl.problem, model)
        if why:
            raise SolverError(
                f"template {source!r} does not belong to the problem it names: {why} "
                f"({tpl.problem.model!r} with its configuration); rebuild it with "
                "'tropdeg solver build'"
            )
        require_self_check(tpl, source)
        return cls(tpl, checked=why == "")

    @property
    def name(self) -> str:
        return self.problem.name

    @property
    def n_solutions(self) -> int:
        """deg X_[u]: the number of complex solutions (|B| for a solving set that is a
        basis; a redundant one has more monomials than solutions)."""
        return self.problem.n_solutions

    def __repr__(self) -> str:
        t = self.template
        return (
            f"Solver({self.name!r}: {self.problem.model} with {self.problem.n_pairs} pairs, "
            f"{self.n_solutions} solutions, template {t.shape[0]}×{t.shape[1]})"
        )

    # ---- solving --------------------------------------------------------------------------

    def solve(self, pairs: object, refine: int = 2) -> Solutions:
        """Solve one instance, pairs (n, 2, 2); raises :class:`SolverError` on bad input.

        Repeated points, a wrong number of pairs, NaN/inf and a rank-deficient constraint
        matrix raise; an instance where the elimination fails returns no solutions with
        ``failed=True``.  ``refine``: Gauss–Newton steps on the real solutions (0: none).

        With the C kernels this is one C call (``solve_pairs`` of ``_pipeline.h``: the
        checks, the normalisation, C, T, the online stage, the refinement and the finish),
        the same arithmetic as :meth:`solve_batch`; without them, :meth:`solve_batch` of
        one instance.
        """
        steps = _steps(refine)
        work = self._per_call()
        if work is None:
            return self._solve_numpy(pairs, steps)
        self._load(work, pairs)
        code = work.full(steps)
        if code < 0:
            self._refuse(code, work)
            return self._no_solutions()
        # the fields as __init__ would set them (a frozen dataclass's __init__ sets each by
        # object.__setattr__, which costs more than the smallest solver)
        out = object.__new__(Solutions)
        out.__dict__.update(
            X=work.x.copy(),
            E=None if work.e is None else work.e.copy(),
            f=None if work.f is None else work.f.copy(),
            lam=work.lam.copy(),
            real=work.real.copy(),
            residual=work.residual.copy(),
            m=work.m.copy(),
            parameters=self.problem.parameters,
            failed=False,
        )
        return out

    def solve_real(self, pairs: object, refine: int = 2, essential: bool = False) -> RealSolutions:
        """The real solutions of one instance as arrays (:class:`RealSolutions`), for RANSAC.

        The same solutions as ``solve(pairs).real_solutions()`` (the same checks and errors),
        without the complex ones: with the C kernels, one C call that finishes the real
        points only.  ``essential=True`` adds E (calibrated problems).
        """
        steps = _steps(refine)
        work = self._per_call()
        if work is None:
            return self._real_numpy(self._solve_numpy(pairs, steps), essential)
        self._load(work, pairs)
        # rows of X, f, λ, E (calibrated problems) and the residual (work.row doubles)
        count = work.compact(steps, native.SOLVE_E | native.SOLVE_RESIDUAL)
        if count < 0:
            self._refuse(count, work)
            return self._real_numpy(self._no_solutions(), essential)
        rows = work.rows[:count].copy()
        focal, r = work.f is not None, work.lam.shape[1]
        at = 10 if focal else 9
        out = object.__new__(RealSolutions)  # as in solve
        out.__dict__.update(
            X=rows[:, :9].reshape(count, 3, 3),
            f=rows[:, 9] if focal else None,
            lam=rows[:, at : at + r],
            E=rows[:, at + r : at + r + 9].reshape(count, 3, 3)
            if essential and work.e is not None
            else None,
            residual=rows[:, -1],
            parameters=self.problem.parameters,
            failed=False,
        )
        return out

    # ---- the per-call path ----------------------------------------------------------------

    @cached_property
    def _program(self) -> native.SolverProgram:
        """The solver compiled for the C per-call path (checked once)."""
        return native.SolverProgram.compile(self)

    def _per_call(self) -> native.PerCall | None:
        """This thread's workspace of the C per-call path, or None where it does not run (no
        C kernels, ``method="qr"``, or a template whose E block is eliminated by an SVD)."""
        lib = native.library()
        if lib is None or self.method != "lu" or self.template.e_rank >= 0:
            return None
        work: native.PerCall | None = getattr(self._local, "work", None)
        if work is None or work.lib is not lib:
            work = self._local.work = native.PerCall(lib, self._program)
        return work

    def _load(self, work: native.PerCall, pairs: object) -> None:
        """Copy pairs (n, 2, 2) into the workspace (any other shape, or what is not an
        array of reals, is :func:`~tropdeg.solvers.camera.check_pairs`'s error)."""
        try:
            arr = np.asarray(pairs, dtype=np.float64)
        except (TypeError, ValueError):
            arr = None
        if arr is None or arr.shape != work.pairs.shape:
            cam.check_pairs(self.problem, pairs)
            raise InternalError("check_pairs accepted pairs of the wrong shape")
        work.pairs[...] = arr

    def _refuse(self, code: int, work: native.PerCall) -> None:
        """Raise the :class:`SolverError` of a negative code of ``solve_pairs`` (the one
        :func:`~tropdeg.solvers.camera.check_pairs` or :meth:`solve` gives for it), or
        return for a failed elimination."""
        if code in (-1, -2):
            cam.check_pairs(self.problem, work.pairs)
            raise InternalError(f"solve_pairs refused pairs that check_pairs accepts ({code})")
        if code == -3:
            raise SolverError(_DEFICIENT.format(n=self.problem.n_pairs))
        if code != -4:
            raise InternalError(f"solve_pairs returned {code}")

    def _no_solutions(self) -> Solutions:
        """The empty solutions of an instance whose elimination failed."""
        r = len(self.problem.parameters)
        width = len(self.problem.variables)
        cmr = self.problem.camera
        return Solutions(
            X=np.zeros((0, 3, 3)),
            E=np.zeros((0, 3, 3)) if cmr.calibrated else None,
            f=np.zeros(0) if cmr.focal else None,
            lam=np.zeros((0, r)),
            real=np.zeros(0, dtype=bool),
            residual=np.zeros(0),
            m=np.zeros((0, width)),
            parameters=self.problem.parameters,
            failed=True,
        )

    def _solve_numpy(self, pairs: object, steps: int) -> Solutions:
        """:meth:`solve` by the batch path (no C kernels, or a template it does not run)."""
        arr = cam.check_pairs(self.problem, pairs)
        return self._one(self._solve(arr[None], True, steps))

    def _one(self, out: BatchSolutions) -> Solutions:
        """The solutions of a batch of one instance, as :meth:`solve` gives them (a
        rank-deficient constraint matrix raises; a failed elimination has none)."""
        if out.deficient is not None and out.deficient[0]:
            raise SolverError(_DEFICIENT.format(n=self.problem.n_pairs))
        one = out[0]
        return self._no_solutions() if one.failed else one

    def _real_numpy(self, sols: Solutions, essential: bool) -> RealSolutions:
        """:class:`RealSolutions` from :meth:`Solutions.real_solutions`."""
        prob = self.problem
        real = sols.real_solutions()
        count, r = len(real), len(prob.parameters)
        return RealSolutions(
            X=np.array([s.X for s in real]).reshape(count, 3, 3),
            f=np.array([np.nan if s.f is None else s.f for s in real])
            if prob.camera.focal
            else None,
            lam=np.array([s.lam for s in real], dtype=np.float64).reshape(count, r),
            E=np.array([np.full((3, 3), np.nan) if s.E is None else s.E for s in real]).reshape(
                count, 3, 3
            )
            if essential and prob.camera.calibrated
            else None,
            residual=np.array([s.residual for s in real], dtype=np.float64),
            parameters=prob.parameters,
            failed=sols.failed,
        )

    def solve_batch(self, pairs: object, residuals: bool = True, refine: int = 2) -> BatchSolutions:
        """Solve B instances, pairs (B, n, 2, 2), with stacked linear algebra.

        Degenerate instances are flagged in ``failed`` (never raise, never guess).
        ``residuals=False`` skips the residual evaluation (NaN) for speed; ``refine`` is the
        number of Gauss–Newton steps on the equations in γ (0: the raw eigenvector solutions).
        """
        arr = cam.check_pairs(self.problem, pairs, batch=True)
        return self._solve(arr, residuals, refine)

    def solve_batch_complete(self, pairs: object, refine: int = 2) -> BatchSolutions:
        """:meth:`solve_batch` with every instance's solutions certified complete, for
        counting real solutions (Section 5.2's statistics).

        An instance is certified when its points, refined by :data:`CERTIFY_STEPS`
        Gauss–Newton steps (the complex ones too), pass :func:`certified` and are real
        where the returned ones are; the points returned are those of ``refine`` steps, as
        :meth:`solve_batch` gives them.  The instances not certified are solved again by
        :attr:`complete` (if this solver has one) and certified in turn; ``certified`` of
        the result says which instances hold all deg X_[u] points.  A template chosen for
        solving may lose real solutions that no scene could give (8pt F+λ's 28×39 loses some
        with |λ| in the hundreds on 6 % of scenes; its 194×210 loses none), and its complete
        template costs only where that happens.
        """
        arr = cam.check_pairs(self.problem, pairs, batch=True)
        steps = _steps(refine)
        out, kernel = self._solve_kernel(arr, True, steps)
        ok = self._certify(kernel, out)
        if self.complete is not None and not ok.all():
            again = np.flatnonzero(~ok)
            # the same problem: the same normalisation and null spaces
            redo, _ = self.complete._solve_kernel(arr[again], True, steps)
            fields = ("X", "E", "f", "lam", "real", "residual", "m", "failed", "deficient")
            for name in fields:
                mine, theirs = getattr(out, name), getattr(redo, name)
                if mine is not None and theirs is not None:
                    mine[again] = theirs
            ok[again] = self._certify(kernel[again], redo)
        object.__setattr__(out, "certified", ok)
        return out

    def solve_complete(self, pairs: object, refine: int = 2) -> Solutions:
        """:meth:`solve_batch_complete` of one instance, pairs (n, 2, 2), with the checks
        and errors of :meth:`solve`; ``certified`` says whether the solutions are all of
        X_[u] ∩ L (``tropdeg solve``)."""
        arr = cam.check_pairs(self.problem, pairs)
        return self._one(self.solve_batch_complete(arr[None], refine))

    def _certify(self, kernel: np.ndarray, out: BatchSolutions) -> np.ndarray:
        """:func:`certified` of ``out``'s points refined by :data:`CERTIFY_STEPS`
        Gauss–Newton steps in complex arithmetic on the null spaces ``kernel`` (a pair of
        spurious complex points close to two lost real ones can have an unrefined residual
        as small as a true pair's), and the same points real before and after."""
        from dataclasses import replace

        from tropdeg.solvers.online import refine as gauss_newton

        good = np.isfinite(out.m).all(axis=(1, 2)) & ~out.failed
        m = np.where(good[:, None, None], out.m, 1.0).astype(np.complex128)
        with np.errstate(all="ignore"):
            kernel = kernel.astype(np.complex128)
            m = unit_phase(gauss_newton(self.online.evaluator, kernel, m, CERTIFY_STEPS))
            real = (np.abs(m.imag).max(axis=-1) <= REAL_TOL) & good[:, None]
            res = relative_residuals(self.problem, m, self.online.residual_evaluator)
        view = replace(out, m=m, residual=res, real=real, failed=out.failed | ~good)
        return certified(view, self.n_solutions) & np.all(real == out.real, axis=1)

    def _solve(self, arr: np.ndarray, residuals: bool, refine: int) -> BatchSolutions:
        return self._solve_kernel(arr, residuals, refine)[0]

    def _solve_kernel(
        self, arr: np.ndarray, residuals: bool, refine: int
    ) -> tuple[BatchSolutions, np.ndarray]:
        """:meth:`_solve`, and the null spaces K (B, N+1, k) of the normalised constraints."""
        prob = self.problem
        sl, sr = cam.scales(prob, arr)
        scaled = arr.copy()
        scaled[:, :, 0, :] *= sl[:, None, None]
        scaled[:, :, 1, :] *= sr[:, None, None]
        c = cam.constraint_matrix(prob, scaled, self._spec)
        kernel, deficient = cam.null_space(c)
        if self.template.formulation.kind == "nullspace":
            m, failed = self.online.solve_kernels(kernel, method=self.method)
        else:
            t, singular = self.online.kernels(c)
            m, failed = self.online.solve_kernels(t, method=self.method)
            failed = failed | singular
        failed = failed | deficient
        mn = m  # largest entry 1 (unit_phase)
        mn[failed] = np.nan
        if refine:
            mn = self._refine_real(mn, failed, kernel, refine)
        out = self._finish(mn, failed, sl, sr, residuals)
        object.__setattr__(out, "deficient", deficient)
        return out, kernel

    def _refine_real(
        self, mn: np.ndarray, failed: np.ndarray, kernel: np.ndarray, steps: int
    ) -> np.ndarray:
        """:func:`refine_near_real` with this solver's online stage."""
        return refine_near_real(self.online, mn, failed, kernel, steps)

    def solve_kernels(self, kernel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Points m (B, S, N+1) of X_[u] ∩ L for null-space bases K (B, N+1, k) (eq. (26))."""
        return self.online.solve_kernels(kernel, method=self.method)

    def _finish(
        self,
        mn: np.ndarray,
        failed: np.ndarray,
        sl: np.ndarray,
        sr: np.ndarray,
        residuals: bool,
    ) -> BatchSolutions:
        """X, E, f, λ from the points ``mn`` (largest entry 1; NaN where ``failed``)."""
        prob = self.problem
        with np.errstate(invalid="ignore"):
            real = (np.abs(mn.imag).max(axis=-1) <= REAL_TOL) & ~failed[:, None]
        xs = mn[..., self._xi].reshape(*mn.shape[:-1], 3, 3)
        r = len(prob.parameters)
        lam = parameter_values(mn, self._lam_pairs)
        f2 = cam.focal_squared(prob, xs)
        f = None if f2 is None else np.sqrt(f2.astype(np.complex128))
        # undo the normalisation: X = D_l^{-1} X' D_r^{-1}, λ = λ' s², f = f'/s (xs is a
        # gathered copy of mn)
        x = xs
        x[..., 2, :] /= sl[:, None, None]
        x[..., :, 2] /= sr[:, None, None]
        with np.errstate(invalid="ignore", divide="ignore"):
            x = x / np.sqrt(np.sum(x.real**2 + x.imag**2, axis=(-1, -2)))[..., None, None]
        cmr = prob.camera
        for k in range(r):
            if k in cmr.left_params:
                lam[..., k] *= (sl**2)[:, None]
            elif k in cmr.right_params:
                lam[..., k] *= (sr**2)[:, None]
        if f is not None:
            s = sl if cmr.focal in ("left", "both") else sr
            f = f / s[:, None]
            f = np.where(f.real < 0, -f, f)
        e = cam.essential_from_x(prob, x, f)
        if residuals:
            res = relative_residuals(prob, mn, self.online.residual_evaluator)
            res[failed] = np.nan
        else:
            res = np.full(mn.shape[:-1], np.nan)
        return BatchSolutions(
            X=x,
            E=e,
            f=f,
            lam=lam,
            real=real,
            residual=res,
            m=mn,
            failed=failed,
            parameters=prob.parameters,
        )

    # ---- the exact system -----------------------------------------------------------------

    def system(self, pairs: object) -> PolynomialSystem:
        """The polynomial system of one instance with exact rational coefficients.

        ``pairs`` (n, 2, 2) of Fractions, ints or decimal strings (floats are converted
        exactly).  The system is the generators of I(X_[u]) after m = K (γ, 1) with K the
        exact null space of C (eq. (26)); its solutions are the deg X_[u] points of
        X_[u] ∩ L outside the hyperplane m_{chart} = 0.  For msolve or sympy.
        """
        import flint

        prob = self.problem
        rows = list(pairs)  # type: ignore[call-overload]
        if len(rows) != prob.n_pairs:
            raise SolverError(f"{prob.name} needs {prob.n_pairs} pairs; got {len(rows)}")
        if any(len(pair) != 2 or any(len(pt) != 2 for pt in pair) for pair in rows):
            raise SolverError("each pair must be [[u_left, v_left], [u_right, v_right]]")
        exact = [[Fraction(v) for pt in pair for v in pt] for pair in rows]
        from tropdeg.solvers.cut import two_view_cut
        from tropdeg.solvers.modp import pivot_columns

        cmat = two_view_cut(prob).evaluate_exact(exact)  # eq. (9), by the declared cut
        d, width = len(cmat), len(prob.variables)
        fm = flint.fmpq_mat(
            d, width, [flint.fmpq(v.numerator, v.denominator) for r in cmat for v in r]
        )
        rref, rank = fm.rref()
        if rank < d:
            raise SolverError("the pairs give a rank-deficient constraint matrix")
        pivots = pivot_columns(rref, rank, width)
        free = [j for j in range(width) if j not in pivots]
        kern = np.zeros((width, len(free)), dtype=object)
        kern[:] = Fraction(0)
        for a, fcol in enumerate(free):
            kern[fcol, a] = Fraction(1)
            for i, pj in enumerate(pivots):
                q = rref[i, fcol]
                kern[pj, a] = -Fraction(int(q.p), int(q.q))
        n = prob.n_unknowns
        names = tuple(f"g{i + 1}" for i in range(n))
        expander = Expander(prob.generators, n + 1)
        coefs = expander.expand(kern[None])
        polys = []
        for i, arr in enumerate(coefs):
            terms = []
            for slot, v in zip(expander.slots[i], arr[0], strict=True):
                if v == 0:
                    continue
                mono = "*".join(
                    f"{names[j]}^{e}" if e > 1 else names[j] for j, e in enumerate(slot) if e
                )
                terms.append(f"({v})" + (f"*{mono}" if mono else ""))
            polys.append(" + ".join(terms) if terms else "0")
        return PolynomialSystem(
            variables=names,
            polynomials=tuple(polys),
            kernel=tuple(tuple(Fraction(v) for v in row) for row in kern),
            chart=prob.variables[free[-1]],
        )


CERTIFY_RESIDUAL = 1e-9
"""The largest relative residual of a certified point (:func:`certified`), after
:data:`CERTIFY_STEPS` Gauss–Newton steps."""
CERTIFY_STEPS = 2
"""The Gauss–Newton steps of every point before :meth:`Solver.solve_batch_complete`
certifies it."""
CERTIFY_SEPARATION = 1e-8
"""The least 1 − |⟨m̂_i, m̂_j⟩| between two certified points (unit vectors m̂)."""


def certified(out: BatchSolutions, n_solutions: int) -> np.ndarray:
    """(B,): whether each instance's solutions are all the points of X_[u] ∩ L.

    For generic data X_[u] ∩ L is deg X_[u] points (``n_solutions``; the template's count
    for an overdetermined cut).  An instance that holds that many points m, each a zero of
    the generators of I(X_[u]) to a relative residual of at most :data:`CERTIFY_RESIDUAL`
    (they lie on L by construction) and pairwise distinct (1 − |⟨m̂_i, m̂_j⟩| above
    :data:`CERTIFY_SEPARATION`), holds them all, up to rounding: no point is lost and none
    is counted twice.  Its real ones are then counted right when their number has the
    parity of deg X_[u] (the non-real points of real data come in conjugate pairs).  The
    instances that fail are not wrong, only uncertified.  The residuals must have been
    computed (``residuals=True``).
    """
    m = np.asarray(out.m)
    failed = np.asarray(out.failed, dtype=bool)
    b = m.shape[0]
    if m.ndim != 3 or m.shape[1] != n_solutions:
        return np.zeros(b, dtype=bool)
    with np.errstate(invalid="ignore", divide="ignore"):
        res = np.asarray(out.residual, dtype=np.float64)
        small = np.all(res <= CERTIFY_RESIDUAL, axis=1)
        unit = m / np.linalg.norm(m, axis=-1, keepdims=True)
        gram = np.abs(np.einsum("bik,bjk->bij", unit.conj(), unit))
        gram[:, np.arange(n_solutions), np.arange(n_solutions)] = 0.0
        distinct = 1.0 - gram.max(axis=(1, 2), initial=0.0) > CERTIFY_SEPARATION
    parity = np.asarray(out.real).sum(axis=1) % 2 == n_solutions % 2
    return ~failed & small & distinct & parity & np.isfinite(m).all(axis=(1, 2))


def parameter_index(problem: Problem) -> list[tuple[np.ndarray, np.ndarray]]:
    """For each distortion parameter λ_k, the positions (j0, j1) of the pairs of coordinates
    with m[j1] = λ_k · m[j0] on X_[u] (:meth:`~tropdeg.solvers.problem.Problem.parameter_pairs`),
    as index arrays for :func:`parameter_values`."""
    out = []
    for k in range(len(problem.parameters)):
        pairs = problem.parameter_pairs(k)
        out.append(
            (
                np.array([a for a, _ in pairs], dtype=np.intp),
                np.array([b for _, b in pairs], dtype=np.intp),
            )
        )
    return out


def parameter_values(m: np.ndarray, index: Sequence[tuple[np.ndarray, np.ndarray]]) -> np.ndarray:
    """λ (..., r) of points m (..., N+1): each λ_k the least-squares ratio
    Σ conj(m_j0) m_j1 / Σ |m_j0|² over its pairs (NaN where every m_j0 is 0)."""
    lam = np.zeros((*m.shape[:-1], len(index)), dtype=m.dtype)
    for k, (j0, j1) in enumerate(index):
        num = np.sum(np.conj(m[..., j0]) * m[..., j1], axis=-1)
        den = np.sum(m[..., j0].real ** 2 + m[..., j0].imag ** 2, axis=-1)
        with np.errstate(divide="ignore", invalid="ignore"):
            lam[..., k] = num / den
    return lam


def refine_near_real(
    stage: Online, mn: np.ndarray, failed: np.ndarray, kernel: np.ndarray, steps: int
) -> np.ndarray:
    """Gauss–Newton on the solutions that are real up to :data:`NEAR_REAL` (the ones RANSAC
    uses), by the online stage ``stage``.

    ``mn`` are the points with their largest entry 1 (:func:`unit_phase`), and so are
    the refined ones.  For real data they are refined in real arithmetic; complex
    solutions are left as the eigenvectors gave them.
    """
    with np.errstate(invalid="ignore"):
        near = np.abs(mn.imag).max(axis=-1) <= NEAR_REAL
    near &= ~failed[:, None]
    b_idx, s_idx = np.nonzero(near)
    if b_idx.size == 0:
        return mn
    real_data = not np.iscomplexobj(kernel) or np.all(kernel.imag == 0)
    start = mn[b_idx, s_idx]
    if real_data:
        start, kernel = start.real, kernel.real
    out = mn.copy()
    out[b_idx, s_idx] = unit_phase(stage.refine(kernel, b_idx, start, steps))
    return out
