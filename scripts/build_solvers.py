#!/usr/bin/env python3
"""Regenerate every shipped solver template (tropdeg/solvers/builtin/*.json).

Each built-in solver (``tropdeg/solvers/builtin/<name>.py``) records in its ``SPEC.build`` the
options of ``tropdeg.solvers.generator.build_template`` that made its template: the
formulation (eq. (26), or an elimination by its unknowns and chart), the basis (the paper's
standard one, or a solving set), the actions, the time budget.  The generator works over
Z/p (Macaulay2 for the number of solutions, python-flint for the ranks) and keeps a template
only if it finds the truth on scenes drawn from the geometry; the same prime, seed and
options give the same template wherever the row removal completes within its budget.

    python scripts/build_solvers.py               # all
    python scripts/build_solvers.py Fl fEf        # some
    python scripts/build_solvers.py El --budget 300    # another time budget per action
    python scripts/build_solvers.py Fl --no-complete   # not its complete template

A solver whose template may lose real solutions that no scene gives (``SPEC.complete``) has
a second, complete template, ``<name>_complete.json``, built with those options.
"""

from __future__ import annotations

import argparse
import sys
import time


def main(argv: list[str] | None = None) -> int:
    from tropdeg.solvers.builtin import BUILTIN, spec, template_path
    from tropdeg.solvers.from_model import problem_from_model
    from tropdeg.solvers.generator import PRIME, build_template

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("names", nargs="*", help="built-in solvers (default: all)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--prime", type=int, default=PRIME)
    ap.add_argument(
        "--budget", type=float, default=None, help="seconds per action (default: the spec's)"
    )
    ap.add_argument(
        "--no-complete", action="store_true", help="do not rebuild the complete templates"
    )
    args = ap.parse_args(argv)
    names = args.names or [s.name for s in BUILTIN]
    for name in names:
        s = spec(name)
        prob = problem_from_model(s.name, s.model, s.config, s.camera, s.description)
        builds = [(s.build, False)]
        if s.complete is not None and not args.no_complete:
            builds.append((s.complete, True))
        for build, complete in builds:
            t0 = time.monotonic()
            options = dict(build)
            if args.budget is not None:
                options["budget"] = args.budget
            tpl = build_template(
                prob, p=args.prime, seed=args.seed, log=lambda msg: print(msg, flush=True),
                **options,
            )  # fmt: skip
            tpl.write(template_path(name, complete=complete))
            published = ", ".join(f"{k} {v}" for k, v in s.published.items())
            print(
                f"{name}{' (complete)' if complete else ''}: template "
                f"{tpl.shape[0]}×{tpl.shape[1]}, |B| = {len(tpl.basis)}, "
                f"{time.monotonic() - t0:.1f} s"
                + (f" (published: {published})" if published else ""),
                flush=True,
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
