#!/usr/bin/env python3
"""Write the problem-file examples of issue 22 (docs/problems.md): minimal problems declared
by files alone, a model file and a problem file each.

* ``examples/rank2_abc.json`` and ``examples/rank2_abc_problem.json``: the 7-point
  fundamental matrix in the user's names a ... i, declared rather than two-view: X = V(det)
  with the parametrisation x = u vᵀ + s tᵀ (rank 2); one datum (ul, vl, ur, vr), one
  constraint (ul, vl, 1) x (ur, vr, 1)ᵀ = 0; 7 data; the scenes: ul, vl, ur free and vr
  solved from the constraint (linear in vr), so the data lie on it exactly.

The P4Pfr example, a problem that is not two-view:

Absolute pose with an unknown focal length and radial distortion from four 2D-3D
correspondences (P4Pfr, Bujnak-Kukelova-Pajdla).  The camera matrices P = diag(f, f, 1)[R | t]
form a variety X in P^11 (the rows of the left 3x3 block M are orthogonal and the first two
have equal length, and five cubics remove the components where those two rows are
isotropic; deg X = 10, dim 7); the division model (u, v, 1 + l (u^2 + v^2)) ∝ P Y
multiplies the first two rows by {1, l}, so X_[u] ⊂ P^19 (docs/problems.md).

* ``examples/p4pfr.json``: X as a user model: the variables p11 ... p34, the four quadrics
  and the five cubics,
  its 3×4 "matrix", and the parametrisation P = [diag(f, f, 1) R(q) | (f t1, f t2, t3)] with
  R(q) = |q|^2 times the rotation of the quaternion q = (a, b, c, d).
* ``examples/p4pfr_problem.json``: u; one datum (u, v, y1, y2, y3), an image point and a 3D
  point, with the three rows of (u, v, w) × P (Y, 1) = 0 as its constraints; 4 data, so 12
  constraints for dim X_[u] = 8: an overdetermined cut.  The first two rows alone cut
  deg X_[u] = 52 points, 40 of them at depth 0 (w = 0 there, and the third row, λ-free, is
  u·row1 − v·row2 divided by w); all three cut the 12 true ones; the depth
  P3·(Y, 1) as the form that vanishes at no true solution; the reads P, f² =
  (p11² + p12² + p13²)/(p31² + p32² + p33²) and l; and the scenes: a free image point
  (u, v) at depth s, Y = M⁻¹(s (u, v, w) − p4), rational in the parameters, so that the
  data lie on the constraints exactly and no inverse of the division model is needed.

Usage: python scripts/make_problem_examples.py [--out examples]
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

VARIABLES = [f"p{i}{j}" for i in (1, 2, 3) for j in (1, 2, 3, 4)]
QUADRICS = [
    "p11*p21+p12*p22+p13*p23",
    "p11*p31+p12*p32+p13*p33",
    "p21*p31+p22*p32+p23*p33",
    "p11^2+p12^2+p13^2-p21^2-p22^2-p23^2",
]
"""The rows of M orthogonal, the first two of equal length.  Their variety has degree 16 and
is not irreducible: beside the cameras it holds a component of degree 6 (over Q) where m1 and m2
lie on one isotropic line of m3^⊥ (m1 · m1 = 0, so f = 0)."""
CUBICS = [
    "p13^2*p32-p21^2*p32-p22^2*p32-p12*p13*p33-p22*p23*p33",
    "p12*p13*p32+p22*p23*p32-p12^2*p33+p21^2*p33+p23^2*p33",
    "p11*p13*p32+p21*p23*p32-p11*p12*p33-p21*p22*p33",
    "p13^2*p31-p22^2*p31+p21*p22*p32-p11*p13*p33",
    "p12*p13*p31+p22*p23*p31-p11*p12*p33-p21*p22*p33",
]
"""With the quadrics, the saturation ⟨QUADRICS⟩ : (p11² + p12² + p13²)^∞ (Macaulay2's
mingens): the ideal of the cameras alone, prime, of degree 10 (scripts/count_p4pfr.py checks
both and the degrees)."""
EQUATIONS = QUADRICS + CUBICS
# |q|^2 R(q) for q = (a, b, c, d), row by row
ROTATION = [
    ["a^2+b^2-c^2-d^2", "2*(b*c-a*d)", "2*(b*d+a*c)"],
    ["2*(b*c+a*d)", "a^2-b^2+c^2-d^2", "2*(c*d-a*b)"],
    ["2*(b*d-a*c)", "2*(c*d+a*b)", "a^2-b^2-c^2+d^2"],
]
Y = ["y1", "y2", "y3", "1"]
R2 = "(u^2+v^2)"


def model() -> dict[str, object]:
    coordinates = []
    for i in range(3):
        scale = "f*" if i < 2 else ""
        coordinates += [f"{scale}({ROTATION[i][j]})" for j in range(3)]
        coordinates.append(["f*t1", "f*t2", "t3"][i])
    return {
        "name": "P4Pfr cameras",
        "description": (
            "Camera matrices P = diag(f, f, 1)[R | t] in P^11: the rows of the left 3x3 block "
            "are orthogonal and the first two have equal length, and the cubics that remove "
            "the components where the first two rows are isotropic "
            "(scripts/make_problem_examples.py)."
        ),
        "variables": VARIABLES,
        "equations": EQUATIONS,
        "matrix": [VARIABLES[0:4], VARIABLES[4:8], VARIABLES[8:12]],
        "parametrization": {
            "parameters": ["a", "b", "c", "d", "f", "t1", "t2", "t3"],
            "coordinates": coordinates,
        },
    }


def problem() -> dict[str, object]:
    first = {f"p3{j}": f"v*{Y[j - 1]}" for j in (1, 2, 3, 4)}  # v P3.Y - w P2.Y
    first |= {f"p2{j}": f"-{Y[j - 1]}" for j in (1, 2, 3, 4)}
    first |= {f"p2{j}*l": f"-{R2}*{Y[j - 1]}" for j in (1, 2, 3, 4)}
    second = {f"p1{j}": Y[j - 1] for j in (1, 2, 3, 4)}  # w P1.Y - u P3.Y
    second |= {f"p1{j}*l": f"{R2}*{Y[j - 1]}" for j in (1, 2, 3, 4)}
    second |= {f"p3{j}": f"-u*{Y[j - 1]}" for j in (1, 2, 3, 4)}
    third = {f"p2{j}": f"u*{Y[j - 1]}" for j in (1, 2, 3, 4)}  # u P2.Y - v P1.Y, λ-free
    third |= {f"p1{j}": f"-v*{Y[j - 1]}" for j in (1, 2, 3, 4)}
    # Y = M^-1 (s (u, v, w) - p4), M = diag(f, f, 1) |q|^2 R: M^-1 = R^T diag(1/f, 1/f, 1)/|q|^4
    z = ["(s*u-f*t1)", "(s*v-f*t2)", f"f*(s*(1+l*{R2})-t3)"]
    den = "f*(a^2+b^2+c^2+d^2)^2"
    datum = {"u": "u", "v": "v"}
    for i in range(3):
        datum[f"y{i + 1}"] = [
            "+".join(f"({ROTATION[k][i]})*{z[k]}" for k in range(3)),
            den,
        ]
    return {
        "name": "P4Pfr",
        "description": (
            "Absolute pose with unknown focal length and radial distortion (division model) "
            "from four 2D-3D correspondences (Bujnak-Kukelova-Pajdla); "
            "scripts/make_problem_examples.py."
        ),
        "configuration": {
            "parameters": ["l"],
            "sets": {v: [[0], [1]] for v in VARIABLES[:8]},
        },
        "datum": ["u", "v", "y1", "y2", "y3"],
        "constraints": [first, second, third],
        "data": 4,
        "nonzero": [{f"p3{j}": Y[j - 1] for j in (1, 2, 3, 4)}],
        "read": {
            "P": [VARIABLES[0:4], VARIABLES[4:8], VARIABLES[8:12]],
            "f": ["p11^2+p12^2+p13^2", "p31^2+p32^2+p33^2"],
        },
        "scenes": {
            "parameters": {
                "a": [-1, 1],
                "b": [-1, 1],
                "c": [-1, 1],
                "d": [-1, 1],
                "f": [0.5, 2.5],
                "t1": [-0.5, 0.5],
                "t2": [-0.5, 0.5],
                "t3": [2, 4],
                "l": [-0.7, 0],
            },
            "free": {"u": [-0.7, 0.7], "v": [-0.7, 0.7], "s": [1, 4]},
            "datum": datum,
        },
    }


ABC = ["a", "b", "c", "d", "e", "f", "g", "h", "i"]


def rank2_model() -> dict[str, object]:
    entries = [f"u{i}*v{j}+s{i}*t{j}" for i in (1, 2, 3) for j in (1, 2, 3)]
    return {
        "name": "rank-2 matrices a ... i",
        "description": "F = V(det) in the names a ... i, with the parametrisation x = u v^T + "
        "s t^T (scripts/make_problem_examples.py).",
        "variables": ABC,
        "equations": ["a*e*i - a*f*h - b*d*i + b*f*g + c*d*h - c*e*g"],
        "matrix": [ABC[0:3], ABC[3:6], ABC[6:9]],
        "parametrization": {
            "parameters": [f"{n}{k}" for n in "uvst" for k in (1, 2, 3)],
            "coordinates": entries,
        },
    }


def rank2_problem() -> dict[str, object]:
    row = ["ul", "vl", "1"]
    x = [[f"(u{i}*v{j}+s{i}*t{j})" for j in (1, 2, 3)] for i in (1, 2, 3)]
    num = "-(" + "+".join(f"{row[i]}*({x[i][0]}*ur+{x[i][2]})" for i in range(3)) + ")"
    den = "+".join(f"{row[i]}*{x[i][1]}" for i in range(3))
    cols = ["ur", "vr", "1"]
    constraint = {}
    for i in range(3):
        for j in range(3):
            factors = [f for f in (row[i], cols[j]) if f != "1"]
            constraint[ABC[3 * i + j]] = "*".join(factors) or "1"
    return {
        "name": "F declared",
        "description": "The 7-point fundamental matrix as a declared problem in the names "
        "a ... i (scripts/make_problem_examples.py).",
        "configuration": {"parameters": [], "sets": {}},
        "datum": ["ul", "vl", "ur", "vr"],
        "constraints": [constraint],
        "data": 7,
        "read": {"F": [ABC[0:3], ABC[3:6], ABC[6:9]]},
        "scenes": {
            "parameters": {f"{n}{k}": [-1, 1] for n in "uvst" for k in (1, 2, 3)},
            "free": {"ul": [-1, 1], "vl": [-1, 1], "ur": [-1, 1]},
            "datum": {"ul": "ul", "vl": "vl", "ur": "ur", "vr": [num, den]},
        },
    }


def _write(path: Path, data: object) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    with os.fdopen(fd, "w") as fh:
        fh.write(json.dumps(data, indent=1, ensure_ascii=False) + "\n")
    os.replace(tmp, path)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--out", type=Path, default=ROOT / "examples")
    args = ap.parse_args(argv)
    files = {
        "rank2_abc.json": rank2_model(),
        "rank2_abc_problem.json": rank2_problem(),
        "p4pfr.json": model(),
        "p4pfr_problem.json": problem(),
    }
    for name, data in files.items():
        _write(args.out / name, data)
    print("wrote " + ", ".join(str(args.out / name) for name in files))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
