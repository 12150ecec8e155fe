"""Speed and accuracy of the minimal solvers (issue 12), as ratios in one run.

Usage::

    python benchmarks/solvers.py [--scenes 10000] [--batch 1000] [--calls 200] [--seed 1]
        [--only fEl,fEf]
    TROPDEG_KERNELS=numpy python benchmarks/solvers.py ...   # the numpy path, for comparison

``--scenes 0`` times the solvers only.

Everything runs on one core: the BLAS thread pool is limited to one thread (threadpoolctl,
else OPENBLAS_NUM_THREADS=1 set before numpy loads).

* Speed: for every built-in solver, the mean CPU time (``time.process_time``, so that other
  processes on the machine do not count) of one ``solve`` call (validation, normalisation,
  template, eigenvectors, residuals) and the CPU time per instance of ``solve_batch`` on
  ``--batch`` instances (``residuals=False``), on random point pairs in [−1, 1]⁴; both for
  the raw solver (``refine=0``, the paper's 1 ms figure) and the default (``refine=2``, two
  Gauss–Newton steps on the real solutions).
* Accuracy of f+E+λ on ``--scenes`` noise-free scenes of Section 5.2
  (:mod:`tropdeg.experiments.scenes`): the real solution closest to the truth; the median and
  99th percentile of log10 of the relative errors of λ and f, and the failure rate (no real
  solution within 1e-4 of the truth), with and without refinement.
* PoseLib's ``shared_focal_relpose_6pt`` (C++, via its Python bindings) against ``fEf`` on
  the same 6-point scenes (the scenes' right image undistorted and seen through the left
  camera's f): accuracy of f for both and the speed ratio.
* The issue's targets as ratios, raw and default: f+E+λ per call / 1 ms, 5000 per second /
  f+E+λ batched throughput, fEf batched per instance / (3 × PoseLib per call, CPU time).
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


def speed(
    names: list[str], batch: int, calls: int, seed: int
) -> dict[str, dict[int, tuple[float, float]]]:
    """CPU time (time.process_time) per call and per instance batched, raw and refined."""
    from tropdeg.solvers import builtin_solver

    rng = np.random.default_rng(seed)
    out: dict[str, dict[int, tuple[float, float]]] = {}
    print(
        f"{'solver':7} {'template':>9} {'|B|':>4} {'refine':>6} {'per call':>10} "
        f"{'batched':>10} {'ratio':>6}"
    )
    for name in names:
        solver = builtin_solver(name)
        n = solver.problem.n_pairs
        pairs = rng.uniform(-1, 1, size=(batch, n, 2, 2))
        out[name] = {}
        for refine in (0, 2):
            for b in range(3):
                solver.solve(pairs[b], refine=refine)
            times = []
            for b in range(calls):
                t0 = time.process_time()
                solver.solve(pairs[b % batch], refine=refine)
                times.append(time.process_time() - t0)
            # process_time ticks coarsely on some systems: the mean, not the median
            per_call = float(np.mean(times))
            solver.solve_batch(pairs[:8], residuals=False, refine=refine)
            t0 = time.process_time()
            solver.solve_batch(pairs, residuals=False, refine=refine)
            per_inst = (time.process_time() - t0) / batch
            shape = "×".join(map(str, solver.template.shape))
            print(
                f"{name:7} {shape:>9} {solver.n_solutions:4d} {refine:6d} "
                f"{per_call * 1e6:8.0f}µs {per_inst * 1e6:8.0f}µs {per_call / per_inst:5.1f}×"
            )
            out[name][refine] = (per_call, per_inst)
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


def poselib_peer(n_scenes: int, seed: int) -> float | None:
    try:
        import poselib
    except ImportError:
        print("\nPoseLib is not installed (pip install poselib): peer comparison skipped")
        return None
    from tropdeg.experiments.scenes import generate
    from tropdeg.solvers import builtin_solver

    n = min(n_scenes, 2000)
    scenes = generate("noise-free", n, seed=seed + 1, n_points=6)
    pairs = _shared_focal_pairs(scenes)
    left = np.concatenate([pairs[:, :, 0, :], np.ones((n, 6, 1))], axis=-1)
    right = np.concatenate([pairs[:, :, 1, :], np.ones((n, 6, 1))], axis=-1)
    t0 = time.process_time()
    theirs = [poselib.shared_focal_relpose_6pt(right[b], left[b]) for b in range(n)]
    pl_call = (time.process_time() - t0) / n
    solver = builtin_solver("fEf")
    t0 = time.process_time()
    ours = solver.solve_batch(pairs)
    our_batch = (time.process_time() - t0) / n
    err_pl, err_ours = [], []
    for b in range(n):
        fs = np.array([ip.camera1.focal() for ip in theirs[b]])
        err_pl.append(
            np.log10(np.min(np.abs(fs - scenes.f[b])) / scenes.f[b] + 1e-300) if fs.size else 0
        )
        sol = ours[b]
        f = sol.f[sol.real] if sol.f is not None else np.zeros(0)
        err_ours.append(
            np.log10(np.min(np.abs(f - scenes.f[b])) / scenes.f[b] + 1e-300) if f.size else 0
        )
    ep, eo = np.array(err_pl), np.array(err_ours)
    print(f"\n6pt shared focal length on {n} scenes: PoseLib vs tropdeg fEf")
    print(
        f"  PoseLib : median log10 rel. error of f {np.median(ep):.2f}, 99th pct "
        f"{np.percentile(ep, 99):.2f}, failures (> 1e-4) {100 * np.mean(ep > -4):.2f}%, "
        f"{pl_call * 1e6:.0f} µs per call"
    )
    print(
        f"  tropdeg : median log10 rel. error of f {np.median(eo):.2f}, 99th pct "
        f"{np.percentile(eo, 99):.2f}, failures (> 1e-4) {100 * np.mean(eo > -4):.2f}%, "
        f"{our_batch * 1e6:.0f} µs per instance batched (with residuals)"
    )
    print(f"  speed ratio tropdeg batched / PoseLib per call: {our_batch / pl_call:.1f}")
    return pl_call


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--scenes", type=int, default=10000, help="noise-free scenes for accuracy")
    ap.add_argument("--batch", type=int, default=1000, help="instances per batched call")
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
    times = speed(names, args.batch, args.calls, args.seed)
    if "fEl" in names and args.scenes > 0:
        accuracy(args.scenes, args.seed)
    pl = poselib_peer(args.scenes, args.seed) if args.scenes > 0 else None
    print("\ntargets (ratios < 1 meet them; refine 0 is the raw solver, 2 the default)")
    if "fEl" in times:
        for refine in (0, 2):
            call, inst = times["fEl"][refine]
            print(f"  refine {refine}: f+E+λ per call / 1 ms: {call / 1e-3:.2f}")
            print(
                f"  refine {refine}: 5000 per second / f+E+λ batched throughput "
                f"({1 / inst:.0f}/s): {5000 * inst:.2f}"
            )
    if pl is not None and "fEf" in times:
        for refine in (0, 2):
            inst = times["fEf"][refine][1]
            print(
                f"  refine {refine}: fEf batched ({inst * 1e6:.0f} µs) / (3 × PoseLib per call, "
                f"{pl * 1e6:.0f} µs): {inst / (3 * pl):.2f}"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
