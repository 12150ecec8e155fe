#!/usr/bin/env python3
"""Write ``tropdeg/data/models.json``: the equations of F, E, G' and G'' from their formulas.

F = V(det x) (Example 1.1); E = det x and the entries of 2 x x^T x - tr(x x^T) x (Example
2.2); G' = the maximal minors of matrix (13) (Example 2.4); G'' = its transpose.  G comes from
an elimination in Macaulay2 instead (``scripts/derive_G.py`` writes ``tropdeg/data/G.json``).
``tests/test_models.py`` re-derives these equations and compares them with the file.

    python scripts/derive_models.py [--check]
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path
from typing import Any

import sympy

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "tropdeg" / "data" / "models.json"
VARIABLES = [f"x{i}{j}" for i in range(1, 4) for j in range(1, 4)]


def _matrix() -> sympy.Matrix:
    return sympy.Matrix(3, 3, [sympy.Symbol(v) for v in VARIABLES])


def _gp_minors() -> list[str]:
    x11, x12, x13, x21, x22, x23, x31, x32, x33 = (sympy.Symbol(v) for v in VARIABLES)
    m = sympy.Matrix(
        [
            [x11, x12, x13, x21 * x31 + x22 * x32 + x23 * x33],
            [x21, x22, x23, -x11 * x31 - x12 * x32 - x13 * x33],
            [x31, x32, x33, 0],
        ]
    )
    return [str(sympy.expand(m[:, [c for c in range(4) if c != drop]].det())) for drop in range(4)]


def _normal(eq: str) -> str:
    """The form tropdeg stores: sympy's printing of the polynomial over QQ."""
    gens = [sympy.Symbol(v) for v in VARIABLES]
    return str(sympy.Poly(sympy.sympify(eq), *gens, domain="QQ").as_expr())


def models() -> dict[str, dict[str, Any]]:
    """The built-in models other than G, from their defining formulas."""
    raw = _formulas()
    for entry in raw.values():
        entry["equations"] = [_normal(eq) for eq in entry["equations"]]
    return raw


def _formulas() -> dict[str, dict[str, Any]]:
    x = _matrix()
    demazure = 2 * x * x.T * x - (x * x.T).trace() * x
    gp = _gp_minors()
    return {
        "F": {
            "equations": [str(sympy.expand(x.det()))],
            "dim": 7,
            "degree": 3,
            "description": "Fundamental matrices: the determinantal cubic hypersurface "
            "(Example 1.1).",
            "provenance": {"source": "paper, Example 1.1", "formula": "det(x)"},
        },
        "E": {
            "equations": [str(sympy.expand(x.det()))] + [str(sympy.expand(e)) for e in demazure],
            "dim": 5,
            "degree": 10,
            "description": "Essential matrices: det(x) and the nine Demazure cubics (Example 2.2).",
            "provenance": {
                "source": "paper, Example 2.2",
                "formula": "det(x), entries of 2 x x^T x - trace(x x^T) x",
            },
        },
        "Gp": {
            "equations": gp,
            "dim": 6,
            "degree": 9,
            "description": "G': essential matrices plus one unknown focal length (Example "
            "2.4): the four maximal minors of the matrix (13); closure of "
            "{x : diag(f,f,1) x in E}.",
            "provenance": {
                "source": "paper, Example 2.4, matrix (13)",
                "verified": "Macaulay2 1.21 (scripts/derive_G.m2): prime, dim 6, degree 9, "
                "equal to the elimination ideal of {x : diag(f,f,1) x in E}",
            },
        },
        "Gpp": {
            "equations": [re.sub(r"x([123])([123])", r"x\2\1", eq) for eq in gp],
            "dim": 6,
            "degree": 9,
            "description": "G'': the transpose of G' (Example 2.5): closure of "
            "{x : x diag(f,f,1) in E}.",
            "provenance": {"source": "paper, Example 2.5: the image of G' under x -> x^T"},
        },
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="compare instead of writing")
    args = parser.parse_args()
    data = {"variables": VARIABLES, "generated_by": "scripts/derive_models.py", "models": models()}
    text = json.dumps(data, indent=1, sort_keys=True) + "\n"
    if args.check:
        same = OUT.read_text(encoding="utf-8") == text
        print("up to date" if same else f"{OUT} differs; rerun scripts/derive_models.py")
        return 0 if same else 1
    OUT.write_text(text, encoding="utf-8")
    print(f"wrote {OUT}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
