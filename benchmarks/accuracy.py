"""Accuracy of every built-in solver on scenes drawn from the geometry (issue 20's measure).

Usage::

    python benchmarks/accuracy.py [--scenes 10000] [--seed 12345] [--only Fl,fEl]

For each solver, ``--scenes`` scenes of its own camera (:func:`tropdeg.solvers.scenes.two_view`:
points in front of both cameras, f ∈ [0.5, 2.5], λ ∈ [−0.7, 0]); *found*: the fraction whose
truth is within a relative 1e-6 after the default refinement (two Gauss–Newton steps); *raw
median*: the largest of the median log10 errors of X, f and each λ without refinement.
Prints the table of docs/solvers.md ("What it reaches").
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # run from the root


def main(argv: list[str] | None = None) -> int:
    from tropdeg.solvers import builtin_names, builtin_solver
    from tropdeg.solvers.generator import scene_accuracy
    from tropdeg.solvers.scenes import two_view

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--scenes", type=int, default=10000)
    ap.add_argument("--seed", type=int, default=12345)
    ap.add_argument("--only", default=None, help="comma-separated solver names")
    args = ap.parse_args(argv)
    names = args.only.split(",") if args.only else list(builtin_names())
    print("| solver | template | |B| | found | raw found | raw median |")
    print("|---|---|---|---|---|---|")
    for name in names:
        solver = builtin_solver(name)
        sc = two_view(solver.problem, args.scenes, args.seed)
        # the generator's own measure (found, raw found, raw median), the same one it keeps
        acc = scene_accuracy(solver.template, sc)
        shape = "×".join(map(str, solver.template.shape))
        print(
            f"| `{name}` | {shape} | {len(solver.template.basis)} | {acc['found']:.2%} "
            f"| {acc['raw_found']:.2%} | {acc['raw_median']:.1f} |",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
