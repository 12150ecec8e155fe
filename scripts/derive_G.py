#!/usr/bin/env python3
"""Derive the prime ideal of G (Example 2.3) by elimination in Macaulay2 and store it.

G is the closure in P^8 of {x : k x k in E for some f}, k = diag(f, f, 1).  The Macaulay2 script
``scripts/derive_G.m2`` substitutes k x k into the ten Demazure cubics of E, saturates by f and
eliminates f.  It also checks the four maximal minors of the matrix (13) defining G'.

This script runs it, checks the expected facts (G = V(det, quintic), dim 6, degree 15, prime;
G' prime of dim 6 and degree 9, equal to the elimination ideal of {x : k x in E}) and writes
``tropdeg/data/G.json`` with provenance.

Usage: python scripts/derive_G.py [--m2 M2] [--out tropdeg/data/G.json]
"""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
M2_SCRIPT = ROOT / "scripts" / "derive_G.m2"
VARIABLES = [f"x{i}{j}" for i in range(1, 4) for j in range(1, 4)]


def run_m2(m2: str, timeout: float) -> tuple[str, float, str]:
    """Run the Macaulay2 script; return (stdout, seconds, version)."""
    version = subprocess.run(
        [m2, "--version"], capture_output=True, text=True, timeout=60, check=True
    ).stdout.strip()
    start = time.monotonic()
    proc = subprocess.run(
        [m2, "--script", str(M2_SCRIPT)], capture_output=True, text=True, timeout=timeout
    )
    seconds = time.monotonic() - start
    if proc.returncode != 0:
        first = (proc.stderr.strip().splitlines() or ["(no stderr)"])[0]
        raise SystemExit(f"error: {m2} --script {M2_SCRIPT} failed: {first}")
    return proc.stdout, seconds, version


def parse(stdout: str) -> dict[str, list[str]]:
    out: dict[str, list[str]] = {}
    for line in stdout.splitlines():
        key, sep, value = line.partition(": ")
        if sep:
            out.setdefault(key.strip(), []).append(value.strip())
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--m2", default=os.environ.get("TROPDEG_M2", "M2"))
    ap.add_argument("--out", type=Path, default=ROOT / "tropdeg" / "data" / "G.json")
    ap.add_argument("--timeout", type=float, default=600.0)
    args = ap.parse_args(argv)

    stdout, seconds, version = run_m2(args.m2, args.timeout)
    r = parse(stdout)
    checks = {
        "G_DIM": "6",
        "G_DEGREE": "15",
        "G_CODIM": "2",
        "G_PRIME": "true",
        "G_DEGREES": "{3, 5}",
        "GP_DIM": "6",
        "GP_DEGREE": "9",
        "GP_PRIME": "true",
        "GP_EQUALS_KX": "true",
    }
    for key, want in checks.items():
        got = r.get(key, ["<missing>"])[0]
        if got != want:
            raise SystemExit(f"error: Macaulay2 reported {key} = {got}, expected {want}")
    for model, order in (("E", 72), ("G", 8), ("Gp", 12), ("Gpp", 12)):
        got = r.get(f"SYM_{model}", ["<missing>"])[0]
        if not got.startswith(f"order {order};"):
            raise SystemExit(f"error: symmetry group of {model}: {got}, expected order {order}")
    generators = r["G_GEN"]
    data = {
        "name": "G",
        "variables": VARIABLES,
        "equations": generators,
        "dim": 6,
        "degree": 15,
        "description": (
            "Essential matrices plus two equal unknown focal lengths (Example 2.3): the closure "
            "of {x : k x k in E for some f}, k = diag(f, f, 1). Complete intersection of det(x) "
            "and a quintic."
        ),
        "provenance": {
            "tool": "Macaulay2",
            "tool_version": version,
            "command": "M2 --script scripts/derive_G.m2  (run by scripts/derive_G.py)",
            "method": "saturate(I_E(k*x*k), f), then eliminate f",
            "verified": {
                "dim": r["G_DIM"][0],
                "degree": r["G_DEGREE"][0],
                "codim": r["G_CODIM"][0],
                "isPrime": r["G_PRIME"][0],
                "generator_degrees": r["G_DEGREES"][0],
            },
            "Gp_check": {
                "four_maximal_minors_of_(13)_prime": r["GP_PRIME"][0],
                "dim": r["GP_DIM"][0],
                "degree": r["GP_DEGREE"][0],
                "generator_degrees": r["GP_DEGREES"][0],
                "equals_closure_of_{x : k x in E}": r["GP_EQUALS_KX"][0],
                "equals_closure_of_{x : x k in E}": r["GP_EQUALS_XK"][0],
            },
            "symmetry_groups": {m: r[f"SYM_{m}"][0] for m in ("E", "G", "Gp", "Gpp")},
            "seconds": round(seconds, 3),
            "date": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        },
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=args.out.parent, suffix=".tmp")
    with os.fdopen(fd, "w") as fh:
        json.dump(data, fh, indent=2)
        fh.write("\n")
    os.replace(tmp, args.out)
    print(f"wrote {args.out} ({seconds:.2f} s in Macaulay2)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
