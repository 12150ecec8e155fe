"""The counts behind docs/problems.md's P4Pfr: deg X, deg X_[u], and the solutions that four
2D-3D correspondences cut, before and after saturating by their depths (issue 22, phase 2).

X: camera matrices P = diag(f, f, 1)[R | t] in P^11 (the rows of the left 3x3 block are
orthogonal, the first two of equal length, and five cubics: without them the four quadrics
also hold a component where the first two rows are isotropic, and degree 16); u: the
division model on the first two rows.
tropdeg gives dim and degree (gfan, then the engine); one random instance over Z/p, in
Macaulay2 through tropdeg's serializer, gives the number of points of X_[u] ∩ L for L cut by
data by the first two rows of the cross product, of its saturation by the depths P3·Y_d,
and of the cut by all three rows (the λ-free third added: the problem file's overdetermined
cut).  Seeded; needs gfan and Macaulay2.

    python scripts/count_p4pfr.py    # deg X 10 (16 without the cubics), deg X_[u] 52,
                                     # cut 52, saturated 12, three rows 12
"""

from __future__ import annotations

import argparse
import json
import random
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
MODEL = ROOT / "examples" / "p4pfr.json"
PROBLEM = ROOT / "examples" / "p4pfr_problem.json"
"""X and u are the example files' (scripts/make_problem_examples.py); the cut is written
here again, from the cross product, so that the counts do not rest on the file's cut."""


def main(argv: list[str] | None = None) -> int:
    from tropdeg.algebra.ideals import iterated_ideal
    from tropdeg.api import degree
    from tropdeg.backends import macaulay2
    from tropdeg.models.config import parse_configuration
    from tropdeg.models.model import load_model

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--seed", type=int, default=5)
    ap.add_argument("--prime", type=int, default=32003)
    args = ap.parse_args(argv)
    model = load_model(MODEL)
    config = parse_configuration(json.loads(PROBLEM.read_text())["configuration"], model.variables)
    plain, distorted = degree(model), degree(model, config)
    print(f"X: dim {plain.dim}, degree {plain.degree}; X_[u]: dim {distorted.dim}, "
          f"degree {distorted.degree} in P^{config.N}")  # fmt: skip

    # X itself: the four quadrics cut deg 16, the cameras and a component where m1, m2
    # are isotropic; saturating by |m1|^2 leaves the cameras, the model's ideal (prime)
    xs = [f"y{k}" for k in range(len(model.variables))]
    quadrics = macaulay2.parse_polynomials(model.equations[:4], model.variables, xs)
    every = macaulay2.parse_polynomials(model.equations, model.variables, xs)
    norm = macaulay2.parse_polynomials(["p11^2+p12^2+p13^2"], model.variables, xs)[0]
    x_script = (
        f"R = QQ[{','.join(xs)}];\n"
        f"Q = ideal {{{', '.join(quadrics)}}};\n"
        f"S = saturate(Q, {norm});\n"
        f"M = ideal {{{', '.join(every)}}};\n"
        'print("TROPDEG_X quadrics=" | toString(degree Q) | " saturated=" | toString(degree S)'
        ' | " same=" | toString(S == M) | " prime=" | toString(isPrime M));\n'
    )
    x_found = macaulay2.parse_marked(
        macaulay2.run_script(x_script, timeout=1800, name="count_p4pfr_x"), "TROPDEG_X"
    )
    assert x_found["same"] == "true" and x_found["prime"] == "true", x_found
    print(f"the four quadrics: degree {x_found['quadrics']}; saturated by |m1|^2: degree "
          f"{x_found['saturated']}, the model's ideal, prime")  # fmt: skip

    ideal = iterated_ideal(model, config)
    labels = list(ideal.labels)
    width, p = len(labels), args.prime
    rnd = random.Random(args.seed)

    def linear(coefficients: dict[str, int]) -> dict[tuple[int, ...], int]:
        out = {}
        for label, c in coefficients.items():
            e = [0] * width
            e[labels.index(label)] = 1
            out[tuple(e)] = c % p
        return out

    cut, depths, third = [], [], []
    for _ in range(4):  # one datum: an image point (u, v) and a 3D point Y, random mod p
        u, v, *xyz = (rnd.randrange(1, p) for _ in range(5))
        y, r2 = [*xyz, 1], u * u + v * v
        first, second, free = {}, {}, {}  # v P3.Y - w P2.Y, w P1.Y - u P3.Y (w = 1 + l r2)
        for j in range(4):
            first |= {f"p3{j + 1}": v * y[j], f"p2{j + 1}": -y[j], f"p2{j + 1}*l": -r2 * y[j]}
            second |= {f"p1{j + 1}": y[j], f"p1{j + 1}*l": r2 * y[j], f"p3{j + 1}": -u * y[j]}
            free |= {f"p2{j + 1}": u * y[j], f"p1{j + 1}": -v * y[j]}  # u P2.Y - v P1.Y
        cut += [linear(first), linear(second)]
        third.append(linear(free))
        depths.append(linear({f"p3{j + 1}": y[j] for j in range(4)}))
    names = [f"x{k}" for k in range(width)]
    gens = macaulay2.parse_polynomials(ideal.generators, ideal.variables, names)
    rows = macaulay2.polynomials(cut, names)
    depth = "*".join(f"({d})" for d in macaulay2.polynomials(depths, names))
    script = (
        f"R = ZZ/{p}[{','.join(names)}];\n"
        f"I = ideal {{{', '.join(gens)}}};\n"
        f"J = I + ideal {{{', '.join(rows)}}};\n"
        f"S = saturate(J, ideal({depth}));\n"
        f"T = J + ideal {{{', '.join(macaulay2.polynomials(third, names))}}};\n"
        'print("TROPDEG_COUNT cut=" | toString(degree J) | " dim=" | toString(dim J) | '
        '" saturated=" | toString(degree S) | " three=" | toString(degree T) | '
        '" threedim=" | toString(dim T));\n'
    )
    run = macaulay2.run_script(script, timeout=1800, name="count_p4pfr")
    found = macaulay2.parse_marked(run, "TROPDEG_COUNT")
    assert found["dim"] == "1", found  # affine dimension 1: finitely many points of P^19
    assert found["threedim"] == "1", found
    cut_count, saturated, three = int(found["cut"]), int(found["saturated"]), int(found["three"])
    print(f"4 correspondences over Z/{p} (seed {args.seed}): {cut_count} points; "
          f"saturated by the depths: {saturated}; spurious {cut_count - saturated} "
          f"= 4 x deg X = {4 * plain.degree}; with the third rows: {three}")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
