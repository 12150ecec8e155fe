"""Certified real-root counts for f+E+λ: the same system over Q, isolated by msolve.

For a scene's 7 point pairs, rounded to the dyadic grid 2^-``GRID_BITS`` (so that the
floating-point solver sees exactly the same rationals), this module builds the system of
Section 5.1 exactly, independently of the numerical solver:

1. the 7 × 12 constraint matrix C of (9), with rows
   ``[u_l u_r, u_l v_r, u_l, u_l r², v_l u_r, v_l v_r, v_l, v_l r², u_r, v_r, 1, r²]``
   (r² = u_r² + v_r², the right camera distorted) for the unknowns
   ``m = (x11, x12, x13, y13, x21, x22, x23, y23, x31, x32, x33, y33)``;
2. an integer basis n_1, …, n_5 of its null space (FLINT), and m = γ1 n1 + … + γ4 n4 + n5
   as in (26) (an affine chart of L'; for generic data no solution lies at its infinity);
3. the 3 × 3 minors of the matrix (25) and the 2 × 2 minors of its last two columns, the
   generators of the prime ideal of G''_[v];
4. one more unknown s = f², with s · den(X) − num(X) = 0 from formula (27).

msolve then isolates the real roots in (γ, s).  Their number is the number of real points
of G''_[v] ∩ L' and the roots whose s-interval lies in (0, ∞) are the positive real f;
an s-interval that contains 0 is refined at higher precision.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import numpy as np
from numpy.typing import NDArray

from tropdeg.errors import ToolError
from tropdeg.solvers.camera import formula_27

GRID_BITS = 12
"""Data are rounded to multiples of 2^-12 (2.4e-4 units, 0.12 pixels; the rounding error's
RMS is 0.035 pixels) before certifying.  The floating-point solver is run on the same rounded
data, so the comparison is of one rational instance.  msolve's time grows with the size of
the coefficients: one scene takes about 1.6 s at 12 bits, 4.4 s at 24 bits here."""

VARIABLES = ("g1", "g2", "g3", "g4", "s")


def round_pairs(pairs: NDArray[np.float64], bits: int = GRID_BITS) -> NDArray[np.float64]:
    """``pairs`` rounded to the nearest multiple of 2^-bits (exact in float64)."""
    scale = float(2**bits)
    return np.round(np.asarray(pairs, dtype=np.float64) * scale) / scale


def constraint_rows(pairs: NDArray[np.float64]) -> list[list[Fraction]]:
    """The exact rows c of (9) for (n, 2, 2) pairs ``[[u_l, v_l], [u_r, v_r]]``."""
    rows = []
    for (ul, vl), (ur, vr) in np.asarray(pairs, dtype=np.float64):
        a, b, c, d = (Fraction(float(t)) for t in (ul, vl, ur, vr))
        r2 = c * c + d * d
        rows.append([a * c, a * d, a, a * r2, b * c, b * d, b, b * r2, c, d, Fraction(1), r2])
    return rows


@dataclass(frozen=True)
class FelSystem:
    """The exact f+E+λ system of one instance: polynomials in (γ1, γ2, γ3, γ4, s)."""

    polynomials: tuple[dict[tuple[int, ...], int], ...]
    null_basis: tuple[tuple[int, ...], ...]


def fel_system(pairs: NDArray[np.float64]) -> FelSystem:
    """The exact system of :mod:`this module <tropdeg.experiments.certified>` for 7 pairs.

    ``pairs`` must already be rational (e.g. :func:`round_pairs`); every float is taken at
    its exact value.  Raises ToolError if C does not have rank 7.
    """
    import flint

    rows = constraint_rows(pairs)
    den = 1
    for row in rows:
        for q in row:
            den = den * q.denominator // _gcd(den, q.denominator)
    c_int = flint.fmpz_mat([[int(q * den) for q in row] for row in rows])
    null, nullity = c_int.nullspace()
    if nullity != 12 - len(rows):
        raise ToolError(f"the constraint matrix has rank {12 - nullity}, not {len(rows)}")
    basis = [[int(null[i, j]) for i in range(12)] for j in range(nullity)]
    ctx = flint.fmpz_mpoly_ctx.get(VARIABLES, "degrevlex")
    g1, g2, g3, g4, s = ctx.gens()
    gammas = [g1, g2, g3, g4]
    m: list[Any] = []
    for i in range(12):
        entry = ctx.from_dict({(0, 0, 0, 0, 0): basis[4][i]}) if basis[4][i] else ctx.from_dict({})
        for k in range(4):
            if basis[k][i]:
                entry = entry + basis[k][i] * gammas[k]
        m.append(entry)
    x11, x12, x13, y13, x21, x22, x23, y23, x31, x32, x33, y33 = m
    zero = ctx.from_dict({})
    col3 = [
        x21 * x31 + x22 * x32 + x23 * x33,
        -(x11 * x31) - x12 * x32 - x13 * x33,
        zero,
    ]
    cols = [[x11, x21, x31], [x12, x22, x32], col3, [x13, x23, x33], [y13, y23, y33]]
    polys: list[Any] = []
    for i in range(3):
        for j in range(i + 1, 3):
            polys.append(cols[3][i] * cols[4][j] - cols[3][j] * cols[4][i])
    for a in range(5):
        for b in range(a + 1, 5):
            for c in range(b + 1, 5):
                polys.append(_det3(cols[a], cols[b], cols[c]))
    num, dnm = formula_27(x11, x12, x13, x21, x22, x23, x31, x32, x33)
    polys.append(s * dnm - num)
    out = []
    for p in polys:
        d = {tuple(int(e) for e in k): int(v) for k, v in p.to_dict().items() if int(v)}
        if d:
            g = 0
            for v in d.values():
                g = _gcd(g, abs(v))
            out.append({k: v // g for k, v in d.items()})
    return FelSystem(tuple(out), tuple(tuple(b) for b in basis))


def _gcd(a: int, b: int) -> int:
    import math

    return math.gcd(a, b)


def _det3(a: list[Any], b: list[Any], c: list[Any]) -> Any:
    return (
        a[0] * (b[1] * c[2] - b[2] * c[1])
        - b[0] * (a[1] * c[2] - a[2] * c[1])
        + c[0] * (a[1] * b[2] - a[2] * b[1])
    )


@dataclass(frozen=True)
class CertifiedCount:
    """The exact number of real solutions and of positive real f for one instance."""

    n_real: int
    n_positive_f: int
    seconds: float


def certified_count(
    pairs: NDArray[np.float64], *, timeout: float = 120.0, precision: int = 64
) -> CertifiedCount:
    """Exact counts for 7 rational pairs (see the module docstring); ToolError on failure.

    An s-interval that straddles 0 is refined by rerunning at 4× the precision, up to
    1024 bits; if it still straddles, ToolError.
    """
    from tropdeg.backends import msolve

    system = fel_system(pairs)
    seconds = 0.0
    bits = precision
    while True:
        roots = msolve.real_roots(VARIABLES, system.polynomials, timeout=timeout, precision=bits)
        seconds += roots.seconds
        s_boxes = [box[4] for box in roots.boxes]
        if all(lo > 0 or hi < 0 or lo == hi for lo, hi in s_boxes):
            break
        if bits >= 1024:
            raise ToolError("msolve: the sign of f² stays undecided at 1024 bits")
        bits *= 4
    positive = sum(1 for lo, hi in s_boxes if lo > 0)
    return CertifiedCount(len(roots), positive, seconds)
