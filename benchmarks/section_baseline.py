"""Time the finite-field section count (``method="section"``) on every entry of Tables 1-3.

Usage::

    python benchmarks/section_baseline.py [--seeds 0] [--timeout 900]
        [--primes 65521 65519] [--only T3:E,T3:G] [--jsonl out.jsonl]

For each entry (model, configuration) it runs :func:`tropdeg.algebra.section.section_count` once per
seed (run j at ``primes[j % len(primes)]``), one run at a time, and prints one row: the raw
count δ·deg X_[u] per seed, the paper's printed degree, and the wall-clock and Gröbner-basis
seconds.  The raw count is *not* divided by δ here (δ = 1 for every radial configuration,
since 0 ∈ u_i for all i, but that is for ``tropdeg.models.torus.fibre_degree`` to say).  ``--jsonl``
appends one JSON object per run, so a partial sweep keeps its results; the rows can later be
joined with the tropical engine's timings on the key ``(table, model)``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable
from pathlib import Path

sys.path.insert(
    0, str(Path(__file__).resolve().parent.parent)
)  # python benchmarks/... from the root

from tropdeg.algebra.section import DEFAULT_PRIME, section_count
from tropdeg.errors import TropdegError
from tropdeg.models.config import Configuration, radial
from tropdeg.models.model import builtin_model

#: (table, configuration label, builder) in the paper's order.
CONFIGS: dict[str, tuple[str, Callable[[], Configuration]]] = {
    "T1u": ("radial(1,1,shared=True)", lambda: radial(1, 1, shared=True)),
    "T1v": ("radial(0,1)", lambda: radial(0, 1)),
    "T2": ("radial(1,1)", lambda: radial(1, 1)),
    "T3": ("radial(2,2)", lambda: radial(2, 2)),
}
MODELS = ("F", "E", "G", "Gp", "Gpp")

#: Degrees as printed in the paper (text copy; None where the table has no entry).  Table 3's
#: G and G' values may be garbled in the copy.
PAPER: dict[tuple[str, str], int | None] = {
    ("T1u", "F"): 16,
    ("T1u", "E"): 52,
    ("T1u", "G"): 68,
    ("T1u", "Gp"): 42,
    ("T1u", "Gpp"): None,
    ("T1v", "F"): 8,
    ("T1v", "E"): 26,
    ("T1v", "G"): 37,
    ("T1v", "Gp"): 19,
    ("T1v", "Gpp"): 23,
    ("T2", "F"): 24,
    ("T2", "E"): 76,
    ("T2", "G"): 104,
    ("T2", "Gp"): 56,
    ("T2", "Gpp"): None,
    ("T3", "F"): 115,
    ("T3", "E"): 354,
    ("T3", "G"): 245,
    ("T3", "Gp"): 475,
    ("T3", "Gpp"): None,
}


def _entries(only: str | None) -> list[tuple[str, str]]:
    if only:
        out = []
        for item in only.split(","):
            table, _, model = item.strip().partition(":")
            if table not in CONFIGS or model not in MODELS:
                raise SystemExit(
                    f"bad --only entry {item!r}; use e.g. T3:E (tables "
                    f"{', '.join(CONFIGS)}; models {', '.join(MODELS)})"
                )
            out.append((table, model))
        return out
    return [(t, m) for t in CONFIGS for m in MODELS]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0])
    ap.add_argument(
        "--primes",
        type=int,
        nargs="+",
        default=[DEFAULT_PRIME],
        help="run j uses primes[j %% len(primes)] (default: %(default)s)",
    )
    ap.add_argument("--timeout", type=float, default=900.0, help="seconds per M2 run")
    ap.add_argument("--only", help="comma-separated TABLE:MODEL entries, run in that order")
    ap.add_argument("--jsonl", help="append one JSON object per run to this file")
    args = ap.parse_args(argv)

    header = (
        f"{'table':5} {'model':5} {'config':26} {'paper':>6} {'raw counts':>16} "
        f"{'seconds':>16} {'gb s':>16}"
    )
    print(header)
    print("-" * len(header))
    for table, name in _entries(args.only):
        label, build = CONFIGS[table]
        model, config = builtin_model(name), build()
        counts, secs, gbs = [], [], []
        for j, seed in enumerate(args.seeds):
            prime = args.primes[j % len(args.primes)]
            start = time.monotonic()
            try:
                res = section_count(model, config, seed=seed, prime=prime, timeout=args.timeout)
            except TropdegError as exc:
                record = {
                    "table": table,
                    "model": name,
                    "config": label,
                    "seed": seed,
                    "prime": prime,
                    "error": str(exc),
                    "seconds": time.monotonic() - start,
                }
                counts.append("ERR")
                secs.append(f"{record['seconds']:.1f}")
                gbs.append("-")
                print(f"  {table}:{name} seed {seed}: {exc}", file=sys.stderr)
            else:
                record = {
                    "table": table,
                    "model": name,
                    "config": label,
                    "seed": seed,
                    "raw_count": res.raw_count,
                    "prime": res.prime,
                    "linear_forms": res.linear_forms,
                    "seconds": round(res.seconds, 3),
                    "gb_seconds": round(res.gb_seconds, 3),
                    "engine": res.engine,
                }
                counts.append(str(res.raw_count))
                secs.append(f"{res.seconds:.1f}")
                gbs.append(f"{res.gb_seconds:.1f}")
            if args.jsonl:
                with open(args.jsonl, "a", encoding="utf-8") as fh:
                    fh.write(json.dumps(record) + "\n")
        paper = PAPER[(table, name)]
        print(
            f"{table:5} {name:5} {label:26} {paper if paper is not None else '-':>6} "
            f"{'/'.join(counts):>16} {'/'.join(secs):>16} {'/'.join(gbs):>16}",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
