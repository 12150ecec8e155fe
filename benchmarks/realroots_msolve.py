#!/usr/bin/env python3
"""Every built-in solver's number of real solutions against msolve's exact count.

An independent method for the real-root statistics of every solver: for scenes drawn from
the geometry (:func:`tropdeg.solvers.scenes.two_view`, the solver's own camera), the pairs
are rounded to multiples of 2^-16, so that both methods see the same rational data; msolve
isolates the real roots of the exact system of X_[u] ∩ L (:meth:`Solver.system
<tropdeg.solvers.solver.Solver.system>`: the generators of I(X_[u]) on the null space of the
exact constraints), and the floating-point solver (default refinement) counts its real
solutions.  A scene counts as agreeing when the two numbers are equal.

    python benchmarks/realroots_msolve.py                    # every solver, SCENES each
    python benchmarks/realroots_msolve.py --solvers Fl El --scenes 20

Prints one row per solver (scenes; agreeing: the template's own count, and *complete*: the
count of the experiments, ``Solver.solve_batch_complete``; the scenes that disagree with
both counts; the msolve time) and writes ``benchmarks/results/realroots_msolve.json``
(``--out``) atomically, each row with its command, the commit and the template's SHA-256
(the rows of solvers not run are kept).  msolve's time grows quickly with the degree:
about 0.1 s per scene for F, 1 s for Fl, 5 s for f+E+λ and 30 s for E+λ (52 solutions).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import subprocess
import sys
import time
from fractions import Fraction
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

SCENES = {"F": 100, "fEf": 100, "Fl": 100, "Efl": 50, "fEl": 100, "Fl1l2": 60, "El": 20, "fEfl": 10}
"""Scenes per solver by default (msolve's time per scene grows with the degree)."""

RESULTS = ROOT / "benchmarks" / "results"
SEED = 11
BITS = 16


def compare(name: str, scenes: int, seed: int, timeout: float) -> dict:
    """The counts of ``scenes`` scenes of the built-in ``name``: both methods, scene by scene."""
    import numpy as np

    from tropdeg.backends import msolve, polytext
    from tropdeg.solvers import builtin_solver
    from tropdeg.solvers.builtin import template_path
    from tropdeg.solvers.scenes import two_view

    solver = builtin_solver(name)
    sc = two_view(solver.problem, scenes, seed)
    scale = 2**BITS
    rows, seconds = [], 0.0
    for b in range(scenes):
        ints = np.round(sc.pairs[b] * scale).astype(np.int64)
        exact = [[[Fraction(int(v), scale) for v in pt] for pt in pair] for pair in ints]
        system = solver.system(exact)
        polys = [polytext.parse(q, system.variables) for q in system.polynomials]
        t0 = time.perf_counter()
        roots = msolve.real_roots(system.variables, polys, timeout=timeout)
        seconds += time.perf_counter() - t0
        complete = solver.solve_batch_complete((ints / scale)[None])
        rows.append(
            (
                len(roots),
                int(solver.solve(ints / scale).real.sum()),
                int(complete.real[0].sum()),
            )
        )
        if (b + 1) % 10 == 0:
            print(f"  {name}: {b + 1}/{scenes} scenes", file=sys.stderr, flush=True)
    bad = [[b, exact_n, n] for b, (exact_n, n, _) in enumerate(rows) if exact_n != n]
    # the counts of the experiments: every scene certified complete, or solved again by the
    # complete template (Solver.solve_batch_complete)
    bad_complete = [[b, e, n] for b, (e, _, n) in enumerate(rows) if e != n]
    return {
        "solver": name,
        "template": "×".join(map(str, solver.template.shape)),
        "template_sha256": hashlib.sha256(template_path(name).read_bytes()).hexdigest(),
        "scenes": scenes,
        "seed": seed,
        "grid_bits": BITS,
        "agree": scenes - len(bad),
        "disagree": bad,
        "agree_complete": scenes - len(bad_complete),
        "disagree_complete": bad_complete,
        "msolve_seconds_per_scene": round(seconds / max(scenes, 1), 3),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--solvers", nargs="+", default=list(SCENES), metavar="NAME")
    ap.add_argument("--scenes", type=int, default=None, help="scenes per solver (SCENES)")
    ap.add_argument("--seed", type=int, default=SEED)
    ap.add_argument("--timeout", type=float, default=600.0, help="seconds per msolve run")
    ap.add_argument(
        "--out", type=Path, default=ROOT / "benchmarks" / "results" / "realroots_msolve.json"
    )
    args = ap.parse_args(argv)
    unknown = [s for s in args.solvers if s not in SCENES]
    if unknown:
        ap.error(f"unknown solvers {unknown}; choose from {', '.join(SCENES)}")
    if args.scenes is not None and args.scenes < 1:
        ap.error("--scenes must be at least 1")
    from tropdeg import jsonio

    commit = subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True
    ).stdout.strip()
    results = []
    print(
        f"{'solver':7} {'template':>9} {'scenes':>6} {'agree':>6} {'complete':>8}  "
        "msolve s/scene  disagree"
    )
    try:
        for name in args.solvers:
            r = compare(name, args.scenes or SCENES[name], args.seed, args.timeout)
            results.append(r)
            shown = ", ".join(f"scene {b}: msolve {e}, solver {n}" for b, e, n in r["disagree"][:4])
            print(
                f"{name:7} {r['template']:>9} {r['scenes']:6d} {r['agree']:6d} "
                f"{r['agree_complete']:8d}  "
                f"{r['msolve_seconds_per_scene']:14.2f}  {shown}",
                flush=True,
            )
    except KeyboardInterrupt:
        print("interrupted: nothing written", file=sys.stderr)
        return 130
    command = " ".join(["python", "benchmarks/realroots_msolve.py", *sys.argv[1:]])
    for r in results:
        r.update(commit=commit, command=command)
    kept = []
    if args.out.is_file():  # the other solvers' rows of an earlier run stay
        try:
            old = json.loads(args.out.read_text())["results"]
            kept = [r for r in old if r.get("solver") not in {n["solver"] for n in results}]
        except (ValueError, KeyError, TypeError):
            kept = []
    order = {name: i for i, name in enumerate(SCENES)}
    merged = sorted([*kept, *results], key=lambda r: order.get(r.get("solver"), len(order)))
    doc = {"results": merged}
    jsonio.atomic_write_bytes(args.out, (json.dumps(doc, indent=1) + "\n").encode())
    print(f"wrote {args.out.relative_to(ROOT) if args.out.is_relative_to(ROOT) else args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
