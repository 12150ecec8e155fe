"""Exact Laurent polynomials in s and random points of the two-view models over Q{{s}}.

A point of X over the field of Puiseux series has a valuation vector (lowest exponents of s,
min convention) that lies in trop(X).  This gives starting points for gfan's tropical traversal
without ``_tropicalstartingcone``:

* E:   e = [t]_x R1 R2, with R1, R2 rotations from quaternions (Cayley-type parametrisation,
  scaled by |q|^2 so that every entry is a polynomial) -- Example 2.2.
* G:   x = D e D with D = diag(1, 1, f); then k x k = f^2 e for k = diag(f, f, 1) (Example 2.3).
* Gp:  x = D e  (k x = f e, Example 2.4);   Gpp: x = e D  (transpose of Gp).
* F:   x = a b^T + c d^T (a rank-2 matrix).

Every parameter is a random integer times a random power s^e.  All arithmetic is exact.
"""

from __future__ import annotations

import random
from collections.abc import Iterable, Sequence
from fractions import Fraction

import sympy

__all__ = [
    "Laurent",
    "evaluate",
    "gfan_weight",
    "random_point",
    "valuation_vector",
]


class Laurent:
    """A Laurent polynomial in s with rational coefficients: a dict exponent -> Fraction."""

    __slots__ = ("terms",)

    def __init__(self, terms: dict[int, Fraction] | None = None) -> None:
        self.terms = {e: Fraction(c) for e, c in (terms or {}).items() if c != 0}

    @classmethod
    def monomial(cls, coeff: int | Fraction, exp: int) -> Laurent:
        return cls({exp: Fraction(coeff)})

    @classmethod
    def const(cls, c: int | Fraction) -> Laurent:
        return cls({0: Fraction(c)})

    def __add__(self, other: Laurent | int) -> Laurent:
        o = other if isinstance(other, Laurent) else Laurent.const(other)
        out = dict(self.terms)
        for e, c in o.terms.items():
            out[e] = out.get(e, Fraction(0)) + c
        return Laurent(out)

    __radd__ = __add__

    def __neg__(self) -> Laurent:
        return Laurent({e: -c for e, c in self.terms.items()})

    def __sub__(self, other: Laurent | int) -> Laurent:
        o = other if isinstance(other, Laurent) else Laurent.const(other)
        return self + (-o)

    def __rsub__(self, other: int) -> Laurent:
        return Laurent.const(other) - self

    def __mul__(self, other: Laurent | int | Fraction) -> Laurent:
        if not isinstance(other, Laurent):
            return Laurent({e: c * other for e, c in self.terms.items()})
        out: dict[int, Fraction] = {}
        for e1, c1 in self.terms.items():
            for e2, c2 in other.terms.items():
                out[e1 + e2] = out.get(e1 + e2, Fraction(0)) + c1 * c2
        return Laurent(out)

    __rmul__ = __mul__

    def __pow__(self, n: int) -> Laurent:
        out = Laurent.const(1)
        for _ in range(n):
            out = out * self
        return out

    def is_zero(self) -> bool:
        return not self.terms

    def valuation(self) -> int:
        """The lowest exponent of s (min convention); raises ValueError for 0."""
        if not self.terms:
            raise ValueError("the zero series has valuation +infinity")
        return min(self.terms)

    def __repr__(self) -> str:
        body = " + ".join(f"({c})*s^{e}" for e, c in sorted(self.terms.items()))
        return f"Laurent({body or '0'})"


Matrix = list[list[Laurent]]


def _matmul(a: Matrix, b: Matrix) -> Matrix:
    n, m, p = len(a), len(b), len(b[0])
    return [
        [sum((a[i][k] * b[k][j] for k in range(m)), Laurent()) for j in range(p)] for i in range(n)
    ]


def _skew(t: Sequence[Laurent]) -> Matrix:
    z = Laurent()
    return [[z, -t[2], t[1]], [t[2], z, -t[0]], [-t[1], t[0], z]]


def _rotation(q: Sequence[Laurent]) -> Matrix:
    """|q|^2 times the rotation of the quaternion q = (a, b, c, d); entries are quadratic."""
    a, b, c, d = q
    return [
        [a * a + b * b - c * c - d * d, 2 * (b * c - a * d), 2 * (b * d + a * c)],
        [2 * (b * c + a * d), a * a - b * b + c * c - d * d, 2 * (c * d - a * b)],
        [2 * (b * d - a * c), 2 * (c * d + a * b), a * a - b * b - c * c + d * d],
    ]


def _diag(entries: Sequence[Laurent]) -> Matrix:
    z = Laurent()
    return [[entries[i] if i == j else z for j in range(3)] for i in range(3)]


def _rand(rng: random.Random, emax: int, cmax: int) -> Laurent:
    c = 0
    while c == 0:
        c = rng.randint(-cmax, cmax)
    return Laurent.monomial(c, rng.randint(-emax, emax))


def random_essential(rng: random.Random, emax: int = 40, cmax: int = 30) -> Matrix:
    """A random point [t]_x R1 R2 of E over Q{{s}} (up to scaling)."""
    t = [_rand(rng, emax, cmax) for _ in range(3)]
    r1 = _rotation([_rand(rng, emax, cmax) for _ in range(4)])
    r2 = _rotation([_rand(rng, emax, cmax) for _ in range(4)])
    return _matmul(_matmul(_skew(t), r1), r2)


def random_point(model: str, rng: random.Random, emax: int = 40, cmax: int = 30) -> Matrix:
    """A random 3x3 point of the built-in model ``model`` (F, E, G, Gp, Gpp) over Q{{s}}."""
    if model == "F":
        vecs = [[_rand(rng, emax, cmax) for _ in range(3)] for _ in range(4)]
        a, b, c, d = vecs
        return [[a[i] * b[j] + c[i] * d[j] for j in range(3)] for i in range(3)]
    e = random_essential(rng, emax, cmax)
    if model == "E":
        return e
    one = Laurent.const(1)
    dmat = _diag([one, one, _rand(rng, emax, cmax)])
    if model == "G":
        return _matmul(_matmul(dmat, e), dmat)
    if model == "Gp":
        return _matmul(dmat, e)
    if model == "Gpp":
        return _matmul(e, dmat)
    raise ValueError(f"no random-point parametrisation for model {model!r}")


def valuation_vector(x: Matrix) -> tuple[int, ...]:
    """Lowest s-exponents of the entries, row-major (min convention); a point of trop(X)."""
    return tuple(entry.valuation() for row in x for entry in row)


def gfan_weight(valuation: Iterable[int]) -> tuple[int, ...]:
    """The valuation vector converted to gfan's max convention and shifted to be positive."""
    v = list(valuation)
    top = max(v)
    return tuple(top - vi + 1 for vi in v)


def evaluate(poly: sympy.Poly, values: Sequence[Laurent]) -> Laurent:
    """Evaluate a sympy Poly (generators in order) at Laurent polynomials, exactly."""
    total = Laurent()
    for monom, coeff in poly.terms():
        term = Laurent.const(Fraction(int(coeff.p), int(coeff.q)))
        for val, k in zip(values, monom, strict=True):
            if k:
                term = term * (val**k)
        total = total + term
    return total
