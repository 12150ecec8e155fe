#!/usr/bin/env python3
"""Solvers of declared problems (problem files, docs/problems.md; issue 22): the truth found
on scenes drawn by the file, and the time per instance, one call against a batch.

For each (model, problem, template) triple, on ``--scenes`` scenes drawn by the problem
file's ``"scenes"`` (:func:`tropdeg.solvers.declared.draw_scenes`, the truth from the
model's parametrisation, never from the solver): the truth found after the default
refinement (sin of the angle to the true point of P^N below 1e-6) and without it, the raw
median log10 error, the wrong parity of the number of real solutions
(:func:`tropdeg.solvers.declared.scene_accuracy`), then the time of ``solve_batch`` per
instance and of one ``solve`` call, and their ratio (the baseline is the batch, measured in
the same run).

    python benchmarks/declared.py                    # P4Pfr and the declared 7-point F
    python benchmarks/declared.py --scenes 10000

One BLAS thread (OPENBLAS_NUM_THREADS=1 before numpy loads); wall clock.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"
CASES = {
    "P4Pfr": ("p4pfr.json", "p4pfr_problem.json", "p4pfr_solver.json"),
    "F (declared, a ... i)": ("rank2_abc.json", "rank2_abc_problem.json", None),
}


def main(argv: list[str] | None = None) -> int:
    from tropdeg.solvers.declared import DeclaredSolver, draw_scenes, scene_accuracy
    from tropdeg.solvers.generator import build_template
    from tropdeg.solvers.problem_file import load_problem
    from tropdeg.tropical.variety import resolve_model

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--scenes", type=int, default=2000)
    ap.add_argument("--calls", type=int, default=300)
    ap.add_argument("--seed", type=int, default=12345)
    args = ap.parse_args(argv)
    print(
        f"{'problem':22} {'template':>9} {'|B|':>4} {'found':>7} {'raw':>7} {'median':>7} "
        f"{'parity':>7} {'batch/inst':>11} {'call':>9} {'call/batch':>10}"
    )
    for name, (model_file, problem_file, template_file) in CASES.items():
        spec = load_problem(EXAMPLES / problem_file, resolve_model(str(EXAMPLES / model_file)))
        if template_file is None:  # small enough to build here, from the files alone
            tpl = build_template(spec.problem, scene_spec=spec.scenes, scenes=200)
        else:
            tpl = DeclaredSolver.from_file(EXAMPLES / template_file).template
        scenes = draw_scenes(tpl.problem, spec.scenes, args.scenes, args.seed)
        acc = scene_accuracy(tpl, scenes)
        solver = DeclaredSolver(tpl)
        solver.solve_batch(scenes.data[:10])  # warm the caches
        t0 = time.perf_counter()
        solver.solve_batch(scenes.data)
        batch = (time.perf_counter() - t0) / args.scenes
        calls = min(args.calls, args.scenes)
        t0 = time.perf_counter()
        for i in range(calls):
            solver.solve(scenes.data[i])
        call = (time.perf_counter() - t0) / calls
        shape = f"{tpl.shape[0]}×{tpl.shape[1]}"
        print(
            f"{name:22} {shape:>9} {len(tpl.basis):>4} {acc['found']:>7.2%} "
            f"{acc['raw_found']:>7.2%} {acc['raw_median']:>7.1f} {acc['wrong_parity']:>7.2%} "
            f"{batch * 1e3:>8.3f} ms {call * 1e3:>6.3f} ms {call / batch:>10.2f}",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
