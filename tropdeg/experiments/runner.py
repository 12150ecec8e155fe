"""Chunked, resumable real-root experiments on local processes or a Dask cluster.

An :class:`~tropdeg.experiments.experiment.Experiment` is a pure description (scenario, runs,
root seed, solver, chunk size, σ, certified or not).  It is cut into chunks of
``chunk_size`` scenes; chunk i draws its scenes from ``SeedSequence(seed, spawn_key=(i,))``,
exactly the i-th child of ``SeedSequence(seed).spawn(...)``, so the results do not depend on
how many workers run the chunks or in which order they finish.

:func:`run` writes each finished chunk to ``<out>.partial/chunk-NNNNNN.parquet`` (atomically)
beside a ``manifest.json`` that records the experiment; started again with the same
experiment it checks the chunks already there (:func:`tropdeg.experiments.results.read_chunk`:
a chunk that is not exactly chunk i of this experiment is refused, never merged) and skips
them.  When every chunk is done it reads and checks them again, concatenates them in chunk
order into ``out`` (one parquet file; the manifest in its schema metadata), written
atomically, and removes the files it wrote in the ``.partial`` folder, then the folder if
nothing else is in it.  So an interrupted and resumed run gives the same file as an
uninterrupted one.  An existing ``out`` of the same experiment is checked before it is
returned.

Scenes (:mod:`tropdeg.experiments.scenes`): those of the solver's kind
(:attr:`Experiment.kind <tropdeg.experiments.experiment.Experiment.kind>`) — Section 5.2's for
f+E+λ (its first 7 points), :func:`tropdeg.solvers.scenes.two_view`'s of its own camera for
every other solver, with the same pixel noise for ``noise``.

Per scene (:func:`tropdeg.experiments.results.columns`): the number of complex and real
solutions the solver returned; the number of real solutions whose focal length — the
solver's own ``f`` — is finite with f² > 0 (−1 for a problem without one, except in f+E+λ's
columns, which always have one); the errors of the real solution nearest the truth (f+E+λ:
among those with f² > 0, minimising |Δf|/f + |Δλ|, Figure 1's; every other solver:
:func:`tropdeg.solvers.scenes.truth_errors`, and its parts); and the solver's failure flag.
A certified experiment (f+E+λ only) also rounds each scene's data to the dyadic grid of
:mod:`tropdeg.experiments.certified`, solves the rounded data in floating point, and counts
the real solutions and positive f of the same rational system exactly with msolve.

The solver: a built-in name (any of ``tropdeg.solvers.builtin_names()``), or a template named
by its SHA-256 whose :class:`Solver <tropdeg.solvers.Solver>` the caller passes (``solver=``)
and whose kind the experiment records; the runner refuses, before anything is written, a
solver that is not the one the experiment names (:func:`solver_for`), and the experiment
itself refuses what its kind does not have (``sideways``, ``--certify``, ``aim="centre"``
for any kind but f+E+λ's).  Everything the run needs — pyarrow, msolve for a certified run,
the scheduler — is checked before the first file is written.

Output paths: the folder must exist; an existing path that is not a regular file (a
symlink, a FIFO, a device, a folder) is refused, never replaced.
"""

from __future__ import annotations

import os
import re
import stat
import sys
import warnings
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from tropdeg._progress import Progress
from tropdeg.errors import ExperimentError, InternalError, OutputError, TropdegError
from tropdeg.experiments import cluster, results
from tropdeg.experiments import scenes as scene_mod
from tropdeg.experiments.experiment import (
    CERTIFIED_CHUNK_SIZE,
    CHUNK_SIZE,
    FORMAT,
    FORMAT_VERSION,
    Experiment,
    canonical,
    default_chunk_size,
    experiment_of,
    template_id,
    template_sha256,
)
from tropdeg.experiments.kind import FEL, SolverKind, kind_of
from tropdeg.experiments.results import CERTIFIED_COLUMNS, COLUMNS, read_manifest
from tropdeg.jsonio import atomic_write_bytes

__all__ = [
    "CERTIFIED_CHUNK_SIZE",
    "CERTIFIED_COLUMNS",
    "CHUNK_SIZE",
    "COLUMNS",
    "FORMAT",
    "FORMAT_VERSION",
    "MINIMAL_POINTS",
    "Experiment",
    "check_output_path",
    "connect",
    "count_solutions",
    "count_two_view",
    "default_chunk_size",
    "experiment_of",
    "finish",
    "float_columns",
    "float_side",
    "kind_of",
    "load",
    "partial_dir",
    "read_manifest",
    "run",
    "run_chunk",
    "solve_batch",
    "solver_for",
    "solver_id",
]

MINIMAL_POINTS = FEL.pairs
"""The points of a Section 5.2 scene the f+E+λ solver is given (sideways has 100)."""


@dataclass
class Solutions:
    """A batch's solutions, padded to k per instance.

    ``X`` (B, k, 3, 3) complex; ``lam`` (B, k, r) complex, the r parameters (or (B, k) for
    one); ``real`` (B, k) and ``valid`` (B, k) bool; ``failed`` (B,) bool; ``f`` (B, k)
    complex, the solver's focal length, or None (a problem without one, or a stand-in
    solver that gives none).
    """

    X: np.ndarray
    lam: np.ndarray
    real: np.ndarray
    valid: np.ndarray
    failed: np.ndarray
    f: np.ndarray | None = None

    @property
    def params(self) -> np.ndarray:
        """λ as (B, k, r)."""
        return self.lam[..., None] if self.lam.ndim == 2 else self.lam


# --- the solver ----------------------------------------------------------------------------


def solver_id(solver: Any) -> str:
    """The :attr:`Experiment.solver` of a :class:`~tropdeg.solvers.Solver` read from a
    template file: ``"sha256:"`` and its template's checksum."""
    checksum = getattr(getattr(solver, "template", None), "checksum", "")
    return template_id(checksum)


def solver_for(exp: Experiment, solver: Any = None) -> Any:
    """The solver object that runs ``exp``: ``solver`` if given, else the built-in
    ``exp.solver``.

    A :class:`~tropdeg.solvers.Solver` must be the one ``exp`` names (its template's
    checksum: the built-in's, or the recorded SHA-256) and of the kind ``exp`` records.  Any
    other object with ``solve_batch`` (a test's stand-in) is taken on the caller's word; the
    results file records ``exp.solver`` only.
    """
    from tropdeg.solvers import Solver, builtin_solver

    digest = template_sha256(exp.solver)
    if solver is None:
        if digest is not None:
            raise ExperimentError(
                f"the experiment's solver is the template with SHA-256 {digest[:12]}…; give "
                "that template file with --solver FILE"
            )
        return builtin_solver(exp.solver)
    if isinstance(solver, Solver):
        want = digest if digest is not None else builtin_solver(exp.solver).template.checksum
        if solver.template.checksum != want:
            named = f"the built-in {exp.solver}" if digest is None else exp.solver_label
            raise ExperimentError(
                f"the solver given ({solver.template.checksum[:12]}…) is not the one the "
                f"experiment records ({named}); give the template the run used"
            )
        kind = kind_of(solver)
        if kind != exp.kind:
            raise ExperimentError(
                f"the solver given has {kind.describe()}, but the experiment records "
                f"{exp.kind.describe()}; the results file was not written by tropdeg"
            )
    elif not callable(getattr(solver, "solve_batch", None)):
        raise ExperimentError(f"{type(solver).__name__} is not a solver (it has no solve_batch)")
    return solver


def solve_batch(solver: Any, pairs: np.ndarray, refine: int = 0) -> Solutions:
    """Run ``solver.solve_batch`` on (B, n, 2, 2) pairs and normalise what comes back.

    The solver's result (``tropdeg.solvers.BatchSolutions``) has ``X`` (B, S, 3, 3),
    ``lam`` (B, S, r) or (B, S), ``f`` (B, S) or None, ``real`` (B, S) and ``failed`` (B,).
    A solution is valid if X and every λ are finite.  A solver with a complete template
    (a built-in whose template may lose real solutions) solves by ``solve_batch_complete``:
    the counts need every real solution, and the scenes its template does not certify
    complete are solved again by the complete one.
    """
    if getattr(solver, "complete", None) is not None:
        result = solver.solve_batch_complete(pairs, refine=refine)
    else:
        result = solver.solve_batch(pairs, residuals=False, refine=refine)
    x = np.asarray(result.X)
    lam = np.asarray(result.lam)
    if lam.ndim == 2:
        lam = lam[..., None]
    f = getattr(result, "f", None)
    f = None if f is None else np.asarray(f)
    real = np.asarray(result.real, dtype=bool)
    b = pairs.shape[0]
    if (
        x.ndim != 4
        or x.shape[0] != b
        or x.shape[-2:] != (3, 3)
        or lam.ndim != 3
        or lam.shape[:2] != x.shape[:2]
        or (f is not None and f.shape != x.shape[:2])
    ):
        shown = None if f is None else f.shape
        raise InternalError(
            f"the solver returned X of shape {x.shape}, λ of {lam.shape}, f of {shown}"
        )
    valid = np.isfinite(x).all(axis=(-1, -2)) & np.isfinite(lam).all(axis=-1)
    failed = np.asarray(result.failed, dtype=bool)
    return Solutions(x, lam, real & valid, valid, failed.reshape(b), f)


def _positive_f(sol: Solutions, real: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The real solutions with a real positive focal length, and f² (B, k): the solver's
    f, finite with Re f² > 0 (as ``Solutions.real_solutions`` reads it).  A stand-in solver
    that gives no f on f+E+λ's scenes has f² from formula (27) on X — what the f+E+λ
    solver's f is (its counts agree on every scene tried)."""
    with np.errstate(invalid="ignore", over="ignore"):
        if sol.f is not None:
            f2 = np.where(real, (sol.f**2).real, np.nan)
        else:
            from tropdeg.solvers.camera import focal_squared_27

            f2 = focal_squared_27(np.where(real[..., None, None], sol.X.real, np.nan))
        positive = real & np.isfinite(f2) & (f2 > 0)
    return positive, f2


def _counts(sol: Solutions, real: np.ndarray) -> dict[str, np.ndarray]:
    return {
        "n_solutions": np.where(sol.failed, 0, sol.valid.sum(axis=1)).astype(np.int16),
        "n_real": real.sum(axis=1).astype(np.int16),
    }


def count_solutions(sol: Solutions, f_true: np.ndarray, lam_true: np.ndarray) -> dict[str, Any]:
    """Per-scene counts and nearest-solution errors of f+E+λ's columns (module docstring)."""
    real = sol.real & ~sol.failed[:, None]
    lam = np.where(real, sol.params[..., 0].real, np.nan)
    positive, f2 = _positive_f(sol, real)
    with np.errstate(invalid="ignore"):
        f = np.where(positive, np.sqrt(np.where(positive, f2, 1.0)), np.nan)
        ef = np.abs(f - f_true[:, None]) / f_true[:, None]
        el = np.abs(lam - lam_true[:, None])
        score = np.where(positive, ef + el, np.inf)
    best = np.argmin(score, axis=1)
    rows = np.arange(len(best))
    has = np.isfinite(score[rows, best])
    err_f = np.where(has, ef[rows, best], np.nan)
    with np.errstate(divide="ignore", invalid="ignore"):
        err_l = np.where(has, el[rows, best] / np.abs(lam_true), np.nan)
    return {
        **_counts(sol, real),
        "n_positive_f": positive.sum(axis=1).astype(np.int16),
        "err_lambda": err_l.astype(np.float64),
        "err_f": err_f.astype(np.float64),
        "failed": sol.failed.copy(),
    }


def count_two_view(sol: Solutions, kind: SolverKind, truth: Any) -> dict[str, np.ndarray]:
    """Per-scene counts and errors of every other kind's columns
    (:func:`tropdeg.experiments.results.two_view_columns`) for the scenes ``truth`` (a
    :class:`~tropdeg.solvers.scenes.TwoViewScenes`).

    The errors are :func:`tropdeg.solvers.scenes.truth_error_parts` of the real solutions:
    ``err`` its ``"error"`` (that of :func:`~tropdeg.solvers.scenes.truth_errors`), and
    ``err_X``, ``err_f``, ``err_lambda…`` its parts at the same nearest solution; NaN where
    there is none (or no focal length, for ``err_f``).
    """
    from types import SimpleNamespace

    from tropdeg.experiments.results import lambda_suffixes
    from tropdeg.solvers.scenes import truth_error_parts

    real = sol.real & ~sol.failed[:, None]
    cols: dict[str, np.ndarray] = dict(_counts(sol, real))
    if kind.has_focal:
        if sol.f is None:
            raise InternalError("the solver returned no focal length for a problem with one")
        positive, _ = _positive_f(sol, real)
        cols["n_positive_f"] = positive.sum(axis=1).astype(np.int16)
    else:
        cols["n_positive_f"] = np.full(len(real), -1, dtype=np.int16)
    problem = kind.scene_problem()
    out = SimpleNamespace(X=sol.X, real=real, failed=sol.failed, lam=sol.params, f=sol.f)
    parts = truth_error_parts(problem, truth, out)
    err = np.asarray(parts["error"], dtype=np.float64)
    has = np.isfinite(err)

    def column(name: str) -> np.ndarray:
        return np.where(has, np.asarray(parts[name], dtype=np.float64), np.nan)

    cols["err"] = column("error")
    cols["err_X"] = column("X")
    cols["err_f"] = column("f") if kind.has_focal else np.full(len(err), np.nan)
    for name, x in zip(problem.parameters, lambda_suffixes(kind.parameters), strict=True):
        cols[f"err_lambda{x}"] = column(name)
    cols["failed"] = sol.failed.copy()
    cols["f"] = np.asarray(truth.f, dtype=np.float64)
    for j, x in enumerate(lambda_suffixes(kind.parameters)):
        cols[f"lam{x}"] = np.asarray(truth.lam[:, j], dtype=np.float64)
    return cols


def chunk_scenes(exp: Experiment, index: int) -> tuple[Any, np.ndarray]:
    """The scenes of chunk ``index`` and their minimal samples (B, n, 2, 2): Section 5.2's
    :class:`~tropdeg.experiments.scenes.Scenes` and their first 7 points for f+E+λ's kind,
    else :func:`~tropdeg.experiments.scenes.generate_two_view`'s scenes and all their points;
    for a certified experiment the samples are rounded to the dyadic grid of
    :mod:`tropdeg.experiments.certified`."""
    start, stop = exp.chunk_range(index)
    seq = exp.chunk_seed(index)
    if not exp.kind.section_52:
        scenes = scene_mod.generate_two_view(
            exp.kind, exp.scenario, stop - start, seq, sigma=exp.sigma
        )
        return scenes, np.ascontiguousarray(scenes.pairs)
    batch = scene_mod.generate(exp.scenario, stop - start, seq, sigma=exp.sigma, aim=exp.aim)
    pairs = np.ascontiguousarray(batch.pairs[:, :MINIMAL_POINTS])
    if exp.certify:
        from tropdeg.experiments import certified

        pairs = certified.round_pairs(pairs, exp.grid_bits)
    return batch, pairs


def float_columns(exp: Experiment, index: int, solver: Any = None) -> dict[str, np.ndarray]:
    """The floating-point solver's columns for chunk ``index``
    (:func:`tropdeg.experiments.results.columns` of a run that is not certified); ``solver``
    as for :func:`solver_for`."""
    start, stop = exp.chunk_range(index)
    batch, pairs = chunk_scenes(exp, index)
    sol = solve_batch(solver_for(exp, solver), pairs, exp.refine)
    if exp.kind.section_52:
        cols = count_solutions(sol, batch.f, batch.lam)
        cols["f"] = batch.f
        cols["lam"] = batch.lam
        names: list[str] = list(COLUMNS)
    else:
        cols = count_two_view(sol, exp.kind, batch)
        names = list(results.columns(exp))
    cols["scene"] = np.arange(start, stop, dtype=np.int64)
    return {name: cols[name] for name in names}


def exact_columns(exp: Experiment, index: int) -> dict[str, np.ndarray]:
    """msolve's exact counts for chunk ``index`` (:data:`CERTIFIED_COLUMNS`; −1 where msolve
    failed or timed out)."""
    from tropdeg.backends import msolve
    from tropdeg.experiments import certified

    msolve.MSOLVE.path()  # a missing msolve is a ToolError, not a chunk of failed scenes
    start, stop = exp.chunk_range(index)
    batch, pairs = chunk_scenes(exp, index)
    exact = np.full((stop - start, 3), -1.0)
    for k in range(stop - start):
        try:
            c = certified.certified_count(pairs[k], timeout=exp.msolve_timeout)
        except TropdegError:
            continue
        exact[k] = (c.n_real, c.n_positive_f, c.seconds)
    return {
        "scene": np.arange(start, stop, dtype=np.int64),
        "f": batch.f,
        "lam": batch.lam,
        "n_real_exact": exact[:, 0].astype(np.int16),
        "n_positive_f_exact": exact[:, 1].astype(np.int16),
        "seconds_exact": exact[:, 2],
    }


def run_chunk(exp: Experiment, index: int, solver: Any = None) -> dict[str, np.ndarray]:
    """The columns of chunk ``index`` of ``exp`` — a pure function of its arguments.

    A certified experiment stores only the exact counts (the expensive, solver-independent
    part); :func:`float_columns` recomputes the floating-point side of the same rounded
    scenes in a fraction of a second when the report compares them.  ``solver``: as for
    :func:`solver_for` (None: the built-in ``exp.solver``).
    """
    return exact_columns(exp, index) if exp.certify else float_columns(exp, index, solver)


# --- output files -------------------------------------------------------------------------


def check_output_path(path: str | Path) -> Path:
    """``path`` as a results file: its folder exists and is writable, and the path is absent
    or a regular file (OutputError otherwise: never replace what a path points at)."""
    p = Path(path)
    try:
        st = os.lstat(p)
    except FileNotFoundError:
        st = None
    except OSError as err:
        raise OutputError(f"cannot write results file {str(p)!r}: {err.strerror}") from None
    if st is not None and not stat.S_ISREG(st.st_mode):
        kind = (
            "a symlink"
            if stat.S_ISLNK(st.st_mode)
            else "a folder"
            if stat.S_ISDIR(st.st_mode)
            else "not a regular file"
        )
        raise OutputError(
            f"results file {str(p)!r} is {kind}; tropdeg does not replace it, give a file name"
        )
    parent = p.parent
    if not parent.is_dir():
        problem = "is not a folder" if parent.exists() else "does not exist"
        raise OutputError(f"cannot write results file {str(p)!r}: {str(parent)!r} {problem}")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputError(f"cannot write results file {str(p)!r}: {str(parent)!r} is read-only")
    return p


def partial_dir(out: Path) -> Path:
    return out.with_name(out.name + ".partial")


MANIFEST = "manifest.json"

#: the temporary files of jsonio.atomic_write for the partial folder's files (a run killed
#: with SIGKILL can leave one)
_TEMPORARY = re.compile(r"\.(?:chunk-\d{6}\.parquet|manifest\.json)\.[A-Za-z0-9_]{8}\.tmp\Z")


def _chunk_path(part: Path, index: int) -> Path:
    return part / f"chunk-{index:06d}.parquet"


def _prepare(exp: Experiment, out: Path) -> tuple[Path, set[int]] | None:
    """Check ``out`` and its partial folder; the chunks already done (None: all done).

    An existing ``out`` must be a consistent results file of ``exp``; each chunk file in
    the partial folder must be exactly that chunk of ``exp`` (ExperimentError naming it).
    """
    if out.exists():
        if canonical(read_manifest(out)) != canonical(exp.manifest()):
            raise ExperimentError(
                f"{str(out)!r} holds the results of another experiment; give another --out "
                "(it is left as it is)"
            )
        try:
            results.read_file(out)
        except ExperimentError as exc:
            raise ExperimentError(
                f"{exc}; or, if it is yours, delete it to run the experiment again"
            ) from None
        return None
    part = partial_dir(out)
    manifest = part / MANIFEST
    try:
        st = os.lstat(part)
    except FileNotFoundError:
        st = None
    if st is not None:
        if not stat.S_ISDIR(st.st_mode):
            raise OutputError(f"{str(part)!r} exists and is not a folder; move it away")
        _check_partial_manifest(exp, manifest, part)
    else:
        try:
            part.mkdir()
        except OSError as err:
            raise OutputError(f"cannot create {str(part)!r}: {err.strerror}") from None
        text = canonical_text(exp)
        atomic_write_bytes(manifest, text.encode("utf-8"))
    done = set()
    for i in range(exp.n_chunks):
        chunk = _chunk_path(part, i)
        if os.path.lexists(chunk):
            results.read_chunk(chunk, exp, i)
            done.add(i)
    return part, done


def canonical_text(exp: Experiment) -> str:
    """The text of a partial folder's ``manifest.json``."""
    import json

    return json.dumps(exp.manifest(), sort_keys=True, indent=1) + "\n"


def _check_partial_manifest(exp: Experiment, manifest: Path, part: Path) -> None:
    from tropdeg.jsonio import read_json

    try:
        if not stat.S_ISREG(os.lstat(manifest).st_mode):
            raise OSError("not a regular file")
        old = read_json(manifest, "manifest", ExperimentError)
    except (OSError, ExperimentError):
        raise ExperimentError(
            f"{str(part)!r} has no readable manifest.json; move it away to start again"
        ) from None
    if canonical(old) != canonical(exp.manifest()):
        raise ExperimentError(
            f"{str(part)!r} holds a partial run of another experiment; resume it with the "
            "same options or give another --out"
        )


# --- schedulers ---------------------------------------------------------------------------


def _local(
    exp: Experiment, todo: list[int], workers: int, solver: Any
) -> Iterator[tuple[int, dict]]:
    if workers <= 1 or len(todo) <= 1:
        for i in todo:
            yield i, run_chunk(exp, i, solver)
        return
    import concurrent.futures as cf
    import multiprocessing as mp

    ctx = mp.get_context("fork" if sys.platform.startswith("linux") else "spawn")
    with cf.ProcessPoolExecutor(max_workers=min(workers, len(todo)), mp_context=ctx) as pool:
        futures = {pool.submit(run_chunk, exp, i, solver): i for i in todo}
        try:
            for fut in cf.as_completed(futures):
                yield futures[fut], fut.result()
        except BaseException:
            for fut in futures:
                fut.cancel()
            raise


def connect(scheduler: str, timeout: float = 10.0) -> Any:
    """A ``dask.distributed.Client`` for ``scheduler``
    (:func:`tropdeg.experiments.cluster.connect`)."""
    return cluster.connect(scheduler, timeout)


# --- the driver ---------------------------------------------------------------------------


def _check_workers(workers: object) -> None:
    if workers is not None and (
        isinstance(workers, bool) or not isinstance(workers, int) or workers <= 0
    ):
        raise ExperimentError(f"--workers must be a positive integer, not {workers!r}")


def run(
    exp: Experiment,
    out: str | Path,
    *,
    workers: int | None = None,
    scheduler: str | Any | None = None,
    progress: bool = True,
    on_chunk: Callable[[int], None] | None = None,
    connect_timeout: float = 10.0,
    solver: Any = None,
) -> Path:
    """Run (or resume) ``exp`` into the results file ``out``; see the module docstring.

    ``workers`` local processes (default: the CPU count), or the Dask cluster at
    ``scheduler`` (an address, or a ``Client``).  ``on_chunk(index)`` is called after each
    chunk is stored (a KeyboardInterrupt there stops the run cleanly, as Ctrl-C does).
    ``solver``: the solver object for ``exp.solver`` (:func:`solver_for`; needed for a
    template), never recorded in the file.
    """
    path = check_output_path(out)
    results.pyarrow()
    _check_workers(workers)
    cluster.check_connect_timeout(connect_timeout)
    chosen = solver_for(exp, solver)
    if exp.certify:
        from tropdeg.backends import msolve

        msolve.MSOLVE.path()  # ToolError with the fix, before anything is written
    # the workers load a built-in solver by its name; a template's solver is sent to them
    shipped = None if solver is None else chosen
    client = None
    owns_client = False
    if scheduler is not None:
        if isinstance(scheduler, str):
            client = cluster.connect(scheduler, connect_timeout)
            owns_client = True
        else:
            client = scheduler
    try:
        state = _prepare(exp, path)
        if state is None:
            return path
        part, done = state
        todo = [i for i in range(exp.n_chunks) if i not in done]
        already = sum(exp.chunk_range(i)[1] - exp.chunk_range(i)[0] for i in done)
        bar = Progress(exp.runs, " ", "scenes", done=already, enabled=progress, rate=True)
        source = (
            cluster.chunks(run_chunk, exp, todo, shipped, client)
            if client is not None
            else _local(exp, todo, workers or os.cpu_count() or 1, shipped)
        )
        try:
            for index, cols in source:
                problem = results.check_columns(exp, cols, index, index + 1)
                if problem and client is not None:
                    raise ExperimentError(
                        f"chunk {index} from the Dask cluster is inconsistent: {problem}; "
                        "check the cluster's workers"
                    )
                if problem:
                    raise InternalError(f"chunk {index} computed here is inconsistent: {problem}")
                results.write(_chunk_path(part, index), results.table(exp, cols))
                start, stop = exp.chunk_range(index)
                bar.update(stop - start)
                if on_chunk is not None:
                    on_chunk(index)
        finally:
            close = getattr(source, "close", None)
            if close is not None:
                close()
            bar.close()
        finish(exp, path)
        return path
    finally:
        if owns_client and client is not None:
            cluster.close(client)


def finish(exp: Experiment, out: Path) -> None:
    """Check the chunks of ``out``'s partial folder, concatenate them into ``out``, then
    remove the files tropdeg wrote there, and the folder if nothing else is in it (else a
    warning says what is left)."""
    pa = results.pyarrow()
    part = partial_dir(out)
    tables = []
    for i in range(exp.n_chunks):
        chunk = _chunk_path(part, i)
        if not os.path.lexists(chunk):
            raise ExperimentError(f"chunk {i} of {str(out)!r} is missing; run again to resume")
        tables.append(
            results.read_chunk(chunk, exp, i).replace_schema_metadata(results.schema(exp).metadata)
        )
    table = pa.concat_tables(tables).combine_chunks()
    results.write(out, table)
    _clean(exp, part)


def _clean(exp: Experiment, part: Path) -> None:
    """Remove the manifest, the chunks and the temporary files tropdeg wrote in ``part``,
    then ``part`` if it is empty; warn about anything else, which is left as it is."""
    ours = {MANIFEST} | {_chunk_path(part, i).name for i in range(exp.n_chunks)}
    left = []
    for child in sorted(part.iterdir()):
        if (child.name in ours or _TEMPORARY.match(child.name)) and not child.is_dir():
            child.unlink()
        else:
            left.append(child.name)
    if left:
        shown = ", ".join(left[:5]) + (f" and {len(left) - 5} more" if len(left) > 5 else "")
        warnings.warn(
            f"left {str(part)!r} in place: it holds files tropdeg did not write ({shown}); "
            "move them and remove the folder yourself",
            stacklevel=3,
        )
        return
    part.rmdir()


def load(path: str | Path) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """The manifest and the columns (numpy arrays) of a results file, checked
    (:func:`tropdeg.experiments.results.read_file`)."""
    exp, cols = results.read_file(path)
    return exp.manifest(), cols


def float_side(manifest: dict[str, Any] | Experiment, solver: Any = None) -> dict[str, np.ndarray]:
    """The floating-point columns of every chunk of the experiment (or its manifest);
    ``solver`` as for :func:`solver_for`."""
    exp = manifest if isinstance(manifest, Experiment) else experiment_of(manifest)
    chosen = solver_for(exp, solver)
    parts = [float_columns(exp, i, chosen) for i in range(exp.n_chunks)]
    return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
