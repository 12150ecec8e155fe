"""Minimal solvers for X_[u] ∩ L: elimination templates over Z/p and a numpy online solver.

Section 5 of Kileel–Kukelova–Pajdla–Sturmfels turns one degree into a solver: dim X_[u] point
pairs give linear constraints c^T m = 0 (eqs. (6), (9)); m = γ_1 n_1 + … + n_k on their null
space (26); an elimination template built once over Z/p (:mod:`tropdeg.solvers.generator`)
gives, online, the action matrix on the quotient basis B (|B| = deg X_[u]) whose eigenvectors
are the solutions (:mod:`tropdeg.solvers.online`).  Focal lengths come from (27) and
Lemma 5.1, distortions from the ratio of duplicated coordinates (:mod:`tropdeg.solvers.camera`).

API (one calling shape for all solvers, PoseLib-like)::

    import tropdeg.solvers as ts
    solver = ts.builtin_solver("fEl")          # or ts.Solver.from_file("my_solver.json")
    sols = solver.solve(pairs)                 # pairs: (n, 2, 2) [[u_l, v_l], [u_r, v_r]]
    sols.X, sols.E, sols.f, sols.lam           # (S, 3, 3), (S, 3, 3)|None, (S,)|None, (S, r)
    sols.real, sols.residual                   # (S,) bool, (S,) relative residual in I(X_[u])
    sols.real_solutions()                      # [RealSolution(X, E, f, lam, parameters, residual)]
    real = solver.solve_real(pairs)            # the real ones as arrays, for RANSAC:
    real.X, real.f, real.lam, real.residual    # (R, 3, 3), (R,)|None, (R, r), (R,); E on request
    batch = solver.solve_batch(pairs_b)        # pairs_b: (B, n, 2, 2); the same arrays with a
    batch.failed                               # leading B, and (B,) failure flags
    every = solver.solve_batch_complete(pairs_b)   # for counting real solutions: each
    every.certified                            # instance certified to hold all deg X_[u]
                                               # points (ts.certified), else solved again
                                               # by the solver's complete template
    system = solver.system(pairs_rational)     # exact equations of X_[u] ∩ L (for msolve):
    system.variables, system.polynomials       # names g1..gn, polynomial strings over QQ

The left camera (``pairs[:, 0]``) multiplies the rows of X, the right one the columns, as in
``tropdeg config radial``; for f+E+λ the left camera has f and the right one λ:
(u_l, v_l, 1) X (u_r, v_r, 1 + λ(u_r² + v_r²))ᵀ = 0 with X = diag(1/f, 1/f, 1) E.

Built-in solvers (:func:`builtin_names`): ``fEl`` (f+E+λ, G′_[v], 7 pairs, 23), ``Fl``
(8pt F+λ, 16), ``Fl1l2`` (9pt F+λ1λ2, 24), ``El`` (6pt E+λ, 52), ``Efl`` (7pt E+fλ, G″_[v],
19), ``fEf`` (6pt shared focal length, G, 15), ``fEfl`` (7pt f+E+fλ, G_[v], 37), ``F`` (7pt F,
3).  Bad input (repeated points,
a wrong number of pairs, NaN/inf, rank-deficient constraints) raises
:class:`~tropdeg.errors.SolverError`; a degenerate instance where the elimination fails
returns no solutions with ``failed`` set; a template file whose checksum fails is refused.

With the C kernels ``solve`` and ``solve_real`` are one C call each, from the pairs to the
solutions (``_pipeline.h``); :mod:`tropdeg.solvers.export` writes the same solver as one
standalone C99 file (``tropdeg solver export``).

Modules, bottom first (each imports only those before it; ``tests/test_layers.py``):
:mod:`~tropdeg.solvers.problem` (X_[u] ∩ L, the constraints (6), (9), the declared cut of
L: data → C), :mod:`~tropdeg.solvers.cut` (the cut of two views, and a problem's own),
:mod:`~tropdeg.solvers.expand` (g(T Φ)), :mod:`~tropdeg.solvers.native` (the C stage),
:mod:`~tropdeg.solvers.camera` (point pairs, (27), Lemma 5.1), :mod:`~tropdeg.solvers.scenes`,
:mod:`~tropdeg.solvers.modp` (instances over Z/p), :mod:`~tropdeg.solvers.formulation` (eq.
(26) and the eliminations), :mod:`~tropdeg.solvers.colpiv` (the elimination with column
pivoting), :mod:`~tropdeg.solvers.template` (the template as data),
:mod:`~tropdeg.solvers.online`, :mod:`~tropdeg.solvers.checks`,
:mod:`~tropdeg.solvers.from_model` (the problem of a model; a template's tie to it),
:mod:`~tropdeg.solvers.problem_file` (a declared problem's file: u, cut, reads, scenes),
:mod:`~tropdeg.solvers.solver` (the API), :mod:`~tropdeg.solvers.declared` (the solver of
a declared problem, and its scenes), :mod:`~tropdeg.solvers.macaulay`,
:mod:`~tropdeg.solvers.standard` and :mod:`~tropdeg.solvers.generator` (the offline stage),
:mod:`~tropdeg.solvers.builtin` (one home per shipped solver), and robust estimation:
:mod:`~tropdeg.solvers.sampson`, :mod:`~tropdeg.solvers.ransac`,
:mod:`~tropdeg.solvers.refine`, :mod:`~tropdeg.solvers.robust`; and
:mod:`~tropdeg.solvers.export` (a solver as one C99 file).
"""

from __future__ import annotations

from tropdeg.solvers.builtin import BUILTIN, builtin_names, builtin_solver
from tropdeg.solvers.declared import DeclaredSolver
from tropdeg.solvers.ransac import RansacOptions, RansacStats
from tropdeg.solvers.robust import RobustEstimate, estimate
from tropdeg.solvers.solver import (
    BatchSolutions,
    PolynomialSystem,
    RealSolution,
    RealSolutions,
    Solutions,
    Solver,
    certified,
)

__all__ = [
    "BUILTIN",
    "BatchSolutions",
    "DeclaredSolver",
    "PolynomialSystem",
    "RansacOptions",
    "RansacStats",
    "RealSolution",
    "RealSolutions",
    "RobustEstimate",
    "Solutions",
    "Solver",
    "builtin_names",
    "builtin_solver",
    "certified",
    "estimate",
]
