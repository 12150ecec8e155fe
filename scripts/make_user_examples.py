#!/usr/bin/env python3
"""Write the user-model examples of issue 14: Grassmannians with their symmetry, and the
essential variety E typed in as a user model, with a parametrisation and its symmetry.

* ``examples/grassmannian_2_5.json`` and ``examples/grassmannian_3_6.json``: the Plücker
  ideal of G(k, n) in the variables ``p<i1><i2>...`` (1-based, increasing), a basis of the
  quadratic Plücker relations (5 and 35 quadrics), and the symmetry group S_n acting on the
  indices, declared as two signed permutations of the variables: sigma(p_I) = sign * p_J with
  J = sigma(I) sorted and sign the sign of the sorting permutation.  The generators are the
  transposition (1 2) and the cycle (1 2 ... n).
* ``examples/essential_user.json``: the ten cubics of E (det x and the nine entries of
  2 x x^T x - tr(x x^T) x, Example 2.2 of Kileel-Kukelova-Pajdla-Sturmfels), the symmetry
  group of order 72 (row and column permutations, the transpose), and the parametrisation
  x = [t]_x R(q) with R(q) |q|^2 times the rotation of the quaternion q = (a, b, c, d).

Nothing here uses tropdeg's built-in models: the equations are derived from their formulas
(exact rational linear algebra for the Plücker basis, sympy for E).

Usage: python scripts/make_user_examples.py [--out examples]
"""

from __future__ import annotations

import argparse
import itertools
import json
from fractions import Fraction
from pathlib import Path

import sympy

ROOT = Path(__file__).resolve().parent.parent


def _sort_sign(seq: list[int]) -> tuple[tuple[int, ...], int]:
    """The sorted tuple and the sign of the permutation that sorts ``seq`` (0 if repeated)."""
    if len(set(seq)) < len(seq):
        return tuple(sorted(seq)), 0
    inversions = sum(1 for i, j in itertools.combinations(range(len(seq)), 2) if seq[i] > seq[j])
    return tuple(sorted(seq)), -1 if inversions % 2 else 1


def plucker_relations(k: int, n: int) -> tuple[list[str], list[str]]:
    """(variables, a basis of the quadratic Plücker relations of G(k, n)), exactly.

    The relations sum_{j in J} sign * p_{I+j} p_{J-j} for |I| = k-1, |J| = k+1 span the
    degree-2 part of the Plücker ideal; a basis is chosen by exact Gaussian elimination.
    """
    subsets = list(itertools.combinations(range(n), k))
    names = ["p" + "".join(str(i + 1) for i in s) for s in subsets]
    index = {s: i for i, s in enumerate(subsets)}
    rows: list[dict[tuple[int, int], Fraction]] = []
    for small in itertools.combinations(range(n), k - 1):
        for big in itertools.combinations(range(n), k + 1):
            rel: dict[tuple[int, int], Fraction] = {}
            for pos, j in enumerate(big):
                a, sa = _sort_sign([*small, j])
                if sa == 0:
                    continue
                rest = big[:pos] + big[pos + 1 :]
                lo, hi = sorted((index[a], index[rest]))
                key = (lo, hi)
                sign = sa * (-1) ** pos
                rel[key] = rel.get(key, Fraction(0)) + sign
            rel = {m: c for m, c in rel.items() if c}
            if rel:
                rows.append(rel)
    # exact row echelon form: keep the relations that are independent of the earlier ones
    basis: list[dict[tuple[int, int], Fraction]] = []
    pivots: list[tuple[int, int]] = []
    kept: list[dict[tuple[int, int], Fraction]] = []
    for rel in rows:
        r = dict(rel)
        for piv, row in zip(pivots, basis, strict=True):
            if piv in r:
                c = r[piv] / row[piv]
                for m, v in row.items():
                    r[m] = r.get(m, Fraction(0)) - c * v
                    if not r[m]:
                        del r[m]
        if r:
            basis.append(r)
            pivots.append(min(r))
            kept.append(rel)
    eqs = []
    for rel in kept:
        terms = []
        for (i, j), c in sorted(rel.items()):
            mono = f"{names[i]}^2" if i == j else f"{names[i]}*{names[j]}"
            terms.append(("- " if c < 0 else "+ ") + (mono if abs(c) == 1 else f"{abs(c)}*{mono}"))
        eqs.append(" ".join(terms).lstrip("+ ").replace("- ", "-", 1 if terms[0][0] == "-" else 0))
    return names, eqs


def plucker_symmetry(k: int, n: int) -> list[list[str]]:
    """S_n on the indices as signed permutations of the Plücker coordinates: (1 2), (1 ... n)."""
    subsets = list(itertools.combinations(range(n), k))
    name = {s: "p" + "".join(str(i + 1) for i in s) for s in subsets}
    gens = []
    for sigma in ([1, 0, *range(2, n)], [*range(1, n), 0]):
        images = []
        for s in subsets:
            t, sign = _sort_sign([sigma[i] for i in s])
            images.append(("-" if sign < 0 else "") + name[t])
        gens.append(images)
    return gens


def grassmannian(k: int, n: int) -> dict[str, object]:
    names, eqs = plucker_relations(k, n)
    return {
        "name": f"Grassmannian G({k},{n})",
        "description": (
            f"The Plücker embedding of G({k},{n}) in P^{len(names) - 1}: {len(eqs)} quadrics, "
            f"with the symmetric group S_{n} acting on the indices (signed permutations)."
        ),
        "variables": names,
        "equations": eqs,
        "dim": k * (n - k),
        "symmetry": plucker_symmetry(k, n),
        "provenance": {"source": "scripts/make_user_examples.py (Plücker relations)"},
    }


def essential() -> dict[str, object]:
    xs = sympy.symbols("x11 x12 x13 x21 x22 x23 x31 x32 x33")
    x = sympy.Matrix(3, 3, xs)
    cubic = 2 * x * x.T * x - (x * x.T).trace() * x
    eqs = [str(sympy.expand(x.det()))] + [str(sympy.expand(e)) for e in cubic]
    names = [str(v) for v in xs]

    def perm(f: object) -> list[str]:
        return [names[f(i, j)] for i in range(3) for j in range(3)]  # type: ignore[operator]

    symmetry = [
        perm(lambda i, j: 3 * [1, 0, 2][i] + j),  # swap rows 1, 2
        perm(lambda i, j: 3 * [1, 2, 0][i] + j),  # cycle the rows
        perm(lambda i, j: 3 * i + [1, 0, 2][j]),  # swap columns 1, 2
        perm(lambda i, j: 3 * i + [1, 2, 0][j]),  # cycle the columns
        perm(lambda i, j: 3 * j + i),  # transpose
    ]
    # x = [t]_x R(q): R(q) is |q|^2 times the rotation of the quaternion q = (a, b, c, d)
    skew = [["0", "-t3", "t2"], ["t3", "0", "-t1"], ["-t2", "t1", "0"]]
    rot = [
        ["a^2+b^2-c^2-d^2", "2*(b*c-a*d)", "2*(b*d+a*c)"],
        ["2*(b*c+a*d)", "a^2-b^2+c^2-d^2", "2*(c*d-a*b)"],
        ["2*(b*d-a*c)", "2*(c*d+a*b)", "a^2-b^2-c^2+d^2"],
    ]
    coords = []
    for i in range(3):
        for j in range(3):
            parts = [f"{skew[i][k]}*({rot[k][j]})" for k in range(3) if skew[i][k] != "0"]
            coords.append(" + ".join(parts).replace("+ -", "- "))
    return {
        "name": "essential matrices (user file)",
        "description": (
            "E: det x and the nine entries of 2 x x^T x - tr(x x^T) x (Example 2.2), typed in "
            "as a user model; symmetry: row and column permutations and the transpose (order "
            "72); parametrisation x = [t]_x R(q), R(q) = |q|^2 times the rotation of q."
        ),
        "variables": names,
        "equations": eqs,
        "dim": 5,
        "symmetry": symmetry,
        "parametrization": {
            "parameters": ["t1", "t2", "t3", "a", "b", "c", "d"],
            "coordinates": coords,
        },
        "provenance": {"source": "scripts/make_user_examples.py (Example 2.2)"},
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "examples")
    args = ap.parse_args()
    files = {
        "grassmannian_2_5.json": grassmannian(2, 5),
        "grassmannian_3_6.json": grassmannian(3, 6),
        "essential_user.json": essential(),
    }
    for name, data in files.items():
        (args.out / name).write_text(json.dumps(data, indent=1, ensure_ascii=False) + "\n")
        print(f"wrote {args.out / name}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
