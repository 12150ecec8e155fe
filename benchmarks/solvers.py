"""Speed and accuracy of the minimal solvers (issues 12, 20, 21), as ratios in one run.

Usage::

    python benchmarks/solvers.py [--scenes 10000] [--batch 500] [--calls 200] [--seed 1]
        [--only fEl,fEf] [--old COMMIT]
    TROPDEG_KERNELS=numpy python benchmarks/solvers.py ...   # the numpy path, for comparison

``--scenes 0`` times the solvers only.

Everything runs on one core: the BLAS thread pool is limited to one thread (threadpoolctl,
else OPENBLAS_NUM_THREADS=1 set before numpy loads).  Times are CPU time
(``time.process_time``, so that other processes on the machine do not count), the best of
three interleaved rounds.

* Speed, for every built-in solver, on scenes drawn from the geometry
  (:func:`tropdeg.solvers.scenes.two_view`): the template's size beside the one shipped at
  ``--old`` (the last commit before this round's templates) and the published ones
  (autogen, Martyushev et al.); the time of one ``solve`` call (the checks, normalisation,
  template, eigenvectors, residuals: with the C kernels one C call) and per instance of
  ``solve_batch`` on ``--batch`` instances with the same outputs (residuals included); the
  old template's time per instance; and the time per call of the solver exported as one C99
  file (``tropdeg solver export``, compiled with ``cc -O2``, timed by its driver).  Both
  for the raw solver (``refine=0``) and the default (``refine=2``, two Gauss–Newton steps on
  the real solutions).
* Accuracy of f+E+λ on ``--scenes`` noise-free scenes of Section 5.2
  (:mod:`tropdeg.experiments.scenes`): the real solution closest to the truth; the median and
  99th percentile of log10 of the relative errors of λ and f, and the failure rate (no real
  solution within 1e-4 of the truth), with and without refinement.
* PoseLib's ``shared_focal_relpose_6pt`` (C++, via its Python bindings) against ``fEf``,
  one call each on the same 6-point scenes: the accuracy of f and the time per call.
* The targets of issue 21 as ratios: one call / one instance of a batch (≤ 1.5), fEf per
  call / PoseLib per call (≤ 2), and today's templates against the old ones (< 1: faster).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # run from the root

import numpy as np

ROOT = Path(__file__).resolve().parent.parent


def _limit_threads() -> None:
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        return
    threadpool_limits(1)


def _errors(out, f_true, lam_true):  # type: ignore[no-untyped-def]
    """log10 relative errors (λ, f) of the real solution closest to the truth, per scene."""
    errs = np.zeros((len(f_true), 2))
    for b in range(len(f_true)):
        sol = out[b]
        if not sol.real.any():
            errs[b] = 0.0
            continue
        el = np.abs(sol.lam[sol.real, 0] - lam_true[b]) / abs(lam_true[b])
        ef = np.abs(sol.f[sol.real] - f_true[b]) / f_true[b]
        i = int(np.argmin(el + ef))
        errs[b] = (np.log10(el[i] + 1e-300), np.log10(ef[i] + 1e-300))
    return errs


def _shared_focal_pairs(scenes):  # type: ignore[no-untyped-def]
    right = scenes.pairs[:, :, 1, :]
    r2 = np.sum(right**2, axis=-1)
    pairs = scenes.pairs.copy()
    pairs[:, :, 1, :] = right / (1 + scenes.lam[:, None] * r2)[..., None] * scenes.f[:, None, None]
    return pairs


OLD = "8632ebf"
"""The commit whose templates are "old": the last before this round's templates (issue 20)."""


def _old_solver(name: str, rev: str, folder: Path):  # type: ignore[no-untyped-def]
    """The built-in's template at commit ``rev`` if it differs from today's, else None."""
    import json
    import subprocess

    from tropdeg.solvers import Solver
    from tropdeg.solvers.builtin import template_path

    done = subprocess.run(
        ["git", "show", f"{rev}:tropdeg/solvers/builtin/{name}.json"],
        cwd=ROOT,
        capture_output=True,
    )
    if done.returncode != 0:
        return None
    then, now = json.loads(done.stdout), json.loads(template_path(name).read_bytes())
    if all(
        then.get(k) == now.get(k)
        for k in ("problem", "rows", "excessive", "reducible", "basis", "action")
    ):
        return None  # the same template, rebuilt (its provenance may differ)
    path = folder / f"old_{name}.json"
    path.write_bytes(done.stdout)
    return Solver.from_file(path)


def _exported_per_call(solver, pairs: np.ndarray, folder: Path) -> float | None:  # type: ignore[no-untyped-def]
    """CPU seconds per call of the solver exported as C (tropdeg solver export), compiled
    with cc -std=c99 -O2 and timed by its driver (clock) on ``pairs``; None without cc."""
    import shutil
    import subprocess

    from tropdeg.solvers import export

    if shutil.which("cc") is None:
        return None
    name = solver.problem.name
    c = folder / f"{name}.c"
    symbol = export.write_c(solver, c)
    lay = export.layout(solver)
    driver = folder / f"driver_{name}.c"
    driver.write_text(
        export.driver_source(symbol, solver.problem.n_pairs, lay["row"], solver.problem.degree)
    )
    exe = folder / f"driver_{name}"
    subprocess.run(
        ["cc", "-std=c99", "-O2", str(c), str(driver), "-o", str(exe), "-lm"],
        check=True,
        capture_output=True,
    )
    src = folder / f"in_{name}.bin"
    with src.open("wb") as fh:
        np.array([len(pairs)], dtype=np.int64).tofile(fh)
        np.ascontiguousarray(pairs, dtype=np.float64).tofile(fh)
    repeats = max(1, 2000 // len(pairs))
    done = subprocess.run(
        [str(exe), str(src), str(folder / "out.bin"), str(repeats)],
        capture_output=True,
        text=True,
        check=True,
    )
    return float(done.stdout.split()[-1])


def speed(
    names: list[str], batch: int, calls: int, seed: int, old: str
) -> dict[str, dict[str, float]]:
    """Per built-in: the template sizes (today's, at commit ``old``, published), the CPU time
    (time.process_time) of one ``solve`` call and per instance of ``solve_batch`` on
    ``batch`` instances (raw, refine 0, and the default, refine 2), the old template's time
    per instance, and the exported C file's time per call; on scenes drawn from the
    geometry (:func:`tropdeg.solvers.scenes.two_view`)."""
    import tempfile

    from tropdeg.solvers import builtin_solver
    from tropdeg.solvers.builtin import spec
    from tropdeg.solvers.scenes import two_view

    out: dict[str, dict[str, float]] = {}
    print(
        f"{'solver':7} {'template':>9} {'old':>9} {'autogen':>8} {'Martyushev':>10} {'|B|':>4}"
        f" {'refine':>6} {'per call':>10} {'batched':>10} {'ratio':>6} {'old batched':>12}"
        f" {'C export':>10}"
    )
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        for name in names:
            solver = builtin_solver(name)
            pub = spec(name).published
            sc = two_view(solver.problem, max(batch, calls), seed)
            pairs = sc.pairs
            before = _old_solver(name, old, folder) if old else None
            out[name] = {}
            for refine in (0, 2):
                for b in range(3):
                    solver.solve(pairs[b], refine=refine)
                solver.solve_batch(pairs[:8], refine=refine)
                per_call, per_inst, old_inst = np.inf, np.inf, float("nan")
                # the best of three rounds of each, interleaved, so that a busy moment on
                # the machine does not count for one side only
                for _ in range(3):
                    t0 = time.process_time()
                    for b in range(calls):
                        solver.solve(pairs[b % len(pairs)], refine=refine)
                    per_call = min(per_call, (time.process_time() - t0) / calls)
                    t0 = time.process_time()
                    solver.solve_batch(pairs[:batch], refine=refine)
                    per_inst = min(per_inst, (time.process_time() - t0) / batch)
                if before is not None:
                    before.solve_batch(pairs[:8], refine=refine)
                    t0 = time.process_time()
                    before.solve_batch(pairs[:batch], refine=refine)
                    old_inst = (time.process_time() - t0) / batch
                c_call = float("nan")
                if refine == 2:
                    got = _exported_per_call(solver, pairs[: min(len(pairs), 500)], folder)
                    c_call = float("nan") if got is None else got
                shape = "×".join(map(str, solver.template.shape))
                old_shape = "×".join(map(str, before.template.shape)) if before else "same"
                print(
                    f"{name:7} {shape:>9} {old_shape:>9} {pub.get('autogen', '–'):>8} "
                    f"{pub.get('martyushev', '–'):>10} {len(solver.template.basis):4d} {refine:6d} "
                    f"{per_call * 1e6:8.0f}µs {per_inst * 1e6:8.0f}µs {per_call / per_inst:5.2f}×"
                    f" {old_inst * 1e6:10.0f}µs {c_call * 1e6:8.0f}µs"
                )
                out[name][f"call{refine}"] = per_call
                out[name][f"inst{refine}"] = per_inst
                out[name][f"old{refine}"] = old_inst
                if refine == 2:
                    out[name]["c_call"] = c_call
    return out


def accuracy(n_scenes: int, seed: int) -> None:
    from tropdeg.experiments.scenes import generate
    from tropdeg.solvers import builtin_solver

    solver = builtin_solver("fEl")
    scenes = generate("noise-free", n_scenes, seed=seed)
    print(f"\nf+E+λ on {n_scenes} noise-free scenes (Section 5.2), real solution nearest the truth")
    for refine in (0, 2):
        errs = np.zeros((0, 2))
        chunk = 2000
        for a in range(0, n_scenes, chunk):
            out = solver.solve_batch(scenes.pairs[a : a + chunk], residuals=False, refine=refine)
            errs = np.vstack(
                [errs, _errors(out, scenes.f[a : a + chunk], scenes.lam[a : a + chunk])]
            )
        med = np.median(errs, axis=0)
        p99 = np.percentile(errs, 99, axis=0)
        fail = np.mean(errs.max(axis=1) > -4)
        print(
            f"  refine {refine}: median log10 rel. error λ {med[0]:.2f}, f {med[1]:.2f}; "
            f"99th percentile λ {p99[0]:.2f}, f {p99[1]:.2f}; failures (> 1e-4) {100 * fail:.2f}%"
        )


def poselib_peer(n_scenes: int, seed: int) -> dict[str, float] | None:
    """PoseLib's shared_focal_relpose_6pt against tropdeg's fEf, call by call, on the same
    scenes of the shared focal length (:func:`tropdeg.solvers.scenes.two_view`): the CPU
    time per call of each, and the log10 relative error of the real f nearest the truth."""
    try:
        import poselib
    except ImportError:
        print("\nPoseLib is not installed (pip install poselib): peer comparison skipped")
        return None
    from tropdeg.solvers import builtin_solver
    from tropdeg.solvers.scenes import two_view

    solver = builtin_solver("fEf")
    n = min(n_scenes, 2000)
    sc = two_view(solver.problem, n, seed + 1)
    ones = np.ones((n, 6, 1))
    left = np.concatenate([sc.pairs[:, :, 0, :], ones], axis=-1)
    right = np.concatenate([sc.pairs[:, :, 1, :], ones], axis=-1)
    x1 = [[np.ascontiguousarray(right[b, i]) for i in range(6)] for b in range(n)]
    x2 = [[np.ascontiguousarray(left[b, i]) for i in range(6)] for b in range(n)]
    pairs = [np.ascontiguousarray(sc.pairs[b]) for b in range(n)]
    theirs = [poselib.shared_focal_relpose_6pt(x1[b], x2[b]) for b in range(n)]
    ours = [solver.solve(pairs[b]) for b in range(n)]
    pl_call = our_call = our_real = np.inf
    # the best of three interleaved rounds of each, so that the machine's load counts alike
    for _ in range(3):
        t0 = time.process_time()
        for b in range(n):
            poselib.shared_focal_relpose_6pt(x1[b], x2[b])
        pl_call = min(pl_call, (time.process_time() - t0) / n)
        t0 = time.process_time()
        for b in range(n):
            solver.solve(pairs[b])
        our_call = min(our_call, (time.process_time() - t0) / n)
        t0 = time.process_time()
        for b in range(n):
            solver.solve_real(pairs[b])
        our_real = min(our_real, (time.process_time() - t0) / n)
    err_pl, err_ours = [], []
    for b in range(n):
        fs = np.array([ip.camera1.focal() for ip in theirs[b]])
        err_pl.append(np.log10(np.min(np.abs(fs - sc.f[b])) / sc.f[b] + 1e-300) if fs.size else 0)
        sol = ours[b]
        f = sol.f[sol.real] if sol.f is not None else np.zeros(0)
        err_ours.append(np.log10(np.min(np.abs(f - sc.f[b])) / sc.f[b] + 1e-300) if f.size else 0)
    ep, eo = np.array(err_pl), np.array(err_ours)
    print(f"\n6pt shared focal length on {n} scenes, one call each: PoseLib vs tropdeg fEf")
    for who, e, t in (("PoseLib", ep, pl_call), ("tropdeg", eo, our_call)):
        print(
            f"  {who:8}: median log10 rel. error of f {np.median(e):.2f}, 99th pct "
            f"{np.percentile(e, 99):.2f}, failures (> 1e-4) {100 * np.mean(e > -4):.2f}%, "
            f"{t * 1e6:.0f} µs per call"
        )
    print(f"  tropdeg solve_real (real solutions only, as RANSAC uses it): {our_real * 1e6:.0f} µs")
    return {"poselib": pl_call, "solve": our_call, "solve_real": our_real}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--scenes", type=int, default=10000, help="noise-free scenes for accuracy")
    ap.add_argument("--batch", type=int, default=500, help="instances per batched call")
    ap.add_argument(
        "--old", default=OLD, help=f"the commit of the old templates ('' for none; {OLD})"
    )
    ap.add_argument("--calls", type=int, default=200, help="single calls timed per solver")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--only", default=None, help="comma-separated built-in solvers")
    args = ap.parse_args(argv)
    _limit_threads()
    from tropdeg.solvers.builtin import BUILTIN, template_path

    names = [s.name for s in BUILTIN if template_path(s.name).exists()]
    if args.only:
        names = [n for n in names if n in args.only.split(",")]
    from tropdeg.solvers import native

    print(f"online stage: {native.status()}")
    times = speed(names, args.batch, args.calls, args.seed, args.old)
    if "fEl" in names and args.scenes > 0:
        accuracy(args.scenes, args.seed)
    pl = poselib_peer(args.scenes, args.seed) if args.scenes > 0 and "fEf" in names else None
    print("\ntargets (ratios ≤ the bound meet them; refine 2 is the default solver)")
    for name, t in times.items():
        print(
            f"  {name}: one call / one instance of a batch of {args.batch}: "
            f"{t['call2'] / t['inst2']:.2f} (≤ 1.5)"
        )
    if pl is not None:
        print(f"  fEf per call / PoseLib per call: {pl['solve'] / pl['poselib']:.2f} (≤ 2)")
        print(
            f"  fEf solve_real per call / PoseLib per call: {pl['solve_real'] / pl['poselib']:.2f}"
        )
        c_call = times.get("fEf", {}).get("c_call", float("nan"))
        print(f"  fEf exported C per call / PoseLib per call: {c_call / pl['poselib']:.2f}")
    for name, t in times.items():
        if not np.isnan(t["old2"]):
            print(
                f"  {name}: today's template / the one at {args.old}, per instance batched: "
                f"{t['inst2'] / t['old2']:.2f} (< 1: faster)"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
