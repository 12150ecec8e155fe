#!/usr/bin/env python3
"""Time every degree of Tables 1-3 with the tropical engine, against Macaulay2 in the same run.

Run from a cold process (``python benchmarks/tables.py``): the start-up (Python, importing
tropdeg) is printed on its own line and counted in the total, and the first entry of each
model pays for loading its fan from ``fans/``.  For each entry
it prints the tropical time (the full ``tropdeg.degree`` call as users make it: one translate
ξ, certified generic by the run) and, where Macaulay2 is installed, the time of the fastest
finite-field baseline we know for one random
linear section of the same X_[u] (F4 over Z/65521 with the torus imposed by a Rabinowitsch
variable, :mod:`tropdeg.algebra.section`) and the ratio baseline / tropical.

    python benchmarks/tables.py              # all 17 entries, with the Macaulay2 baseline
    python benchmarks/tables.py --no-m2      # tropical only
    python benchmarks/tables.py --only T3:E T3:G
"""

from __future__ import annotations

import argparse
import shutil
import sys
import time
from pathlib import Path

START = time.perf_counter()
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import tropdeg  # noqa: E402
from tropdeg.engine import native  # noqa: E402
from tropdeg.models.config import radial  # noqa: E402

CONFIGS = {
    "T1u": radial(1, 1, shared=True),
    "T1v": radial(0, 1),
    "T2": radial(1, 1),
    "T3": radial(2, 2),
}
ENTRIES = (
    [("T1u", m) for m in ("F", "E", "G", "Gp")]
    + [("T1v", m) for m in ("F", "E", "G", "Gp", "Gpp")]
    + [("T2", m) for m in ("F", "E", "G", "Gp")]
    + [("T3", m) for m in ("F", "E", "G", "Gp")]
)


def main() -> int:
    startup = time.perf_counter() - START
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--no-m2", action="store_true", help="skip the Macaulay2 baseline")
    parser.add_argument("--only", nargs="+", metavar="TABLE:MODEL", help="e.g. T3:E")
    args = parser.parse_args()
    entries = ENTRIES
    if args.only:
        wanted = {tuple(x.split(":")) for x in args.only}
        entries = [e for e in ENTRIES if e in wanted]
    use_m2 = not args.no_m2 and shutil.which("M2") is not None
    if use_m2:
        from tropdeg.algebra.section import section_count
    print(f"engine inner loops: {native.status()}")
    print(f"start-up (Python, import tropdeg): {startup:.3f} s")
    print(f"{'entry':<9}{'degree':>7}{'tropical s':>12}{'M2 s':>9}{'M2/trop':>9}")
    total = startup
    ratios = []
    for table, model in entries:
        t0 = time.perf_counter()
        result = tropdeg.degree(model, CONFIGS[table])
        seconds = time.perf_counter() - t0
        total += seconds
        m2_cell = ratio_cell = ""
        if use_m2:
            base = section_count(tropdeg.builtin_model(model), CONFIGS[table], seed=0)
            if base.raw_count != result.raw:
                print(f"{table}:{model}: Macaulay2 counts {base.raw_count}, tropdeg {result.raw}")
                return 1
            ratios.append(base.seconds / seconds)
            m2_cell = f"{base.seconds:9.2f}"
            ratio_cell = f"{base.seconds / seconds:9.1f}"
        print(
            f"{table + ':' + model:<9}{result.degree:>7}{seconds:12.3f}{m2_cell}{ratio_cell}",
            flush=True,
        )
    print(f"all {len(entries)} entries: {total:.2f} s tropical (including the start-up)")
    if ratios:
        print(f"Macaulay2 / tropical: min {min(ratios):.1f}x, max {max(ratios):.1f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
