#!/usr/bin/env python3
"""Compute the Chow polytopes Ch(X) of the two-view models and cache them.

Writes ``tropdeg/data/chow_<M>.json`` for each model M (default: F E G Gp Gpp) through
:func:`tropdeg.chambers.compute_chow_polytope`: the hull is grown from the vertex oracle of
Theorem 3.2 (the Chow point of in_{−u}(X), via gfan) until every facet is confirmed, and the
file stores the vertices, facets, equations, f-vector, the completeness certificate and the
provenance (tropdeg version, date, seed, oracle calls, seconds).  Each file is checked with
:func:`tropdeg.chambers.verify_certificate` (without re-querying) and then written atomically.

Usage: python scripts/compute_chow_polytopes.py [F E G Gp Gpp] [--seed S] [--workers K]
       [--out DIR]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from tropdeg.chambers.polytope import DATA_DIR, compute_chow_polytope, verify_certificate
from tropdeg.chambers.polytope import write_chow_polytope as write


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("models", nargs="*", default=["F", "E", "G", "Gp", "Gpp"])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=2, help="parallel oracle calls")
    parser.add_argument("--out", type=Path, default=DATA_DIR)
    args = parser.parse_args(argv)
    for name in args.models:
        poly = compute_chow_polytope(
            name,
            seed=args.seed,
            workers=args.workers,
            log=lambda line: print(line, file=sys.stderr),
        )
        verify_certificate(poly, requery=False)
        path = write(poly, args.out / f"chow_{poly.model}.json")
        prov = poly.provenance
        print(
            f"{poly.model}: dim {poly.dim}, {len(poly.vertices)} vertices, f-vector "
            f"{poly.f_vector}, {prov['oracle_calls']} oracle calls, {prov['seconds']}s -> {path}"
        )
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except KeyboardInterrupt:
        print("interrupted; no partial files written", file=sys.stderr)
        sys.exit(130)
