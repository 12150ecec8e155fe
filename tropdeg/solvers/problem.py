"""A minimal problem X_[u] ∩ L: the ideal of X_[u] and the point-pair constraints that cut L.

Section 5 of Kileel–Kukelova–Pajdla–Sturmfels: a point pair (U_1, U_2) gives one linear
equation c^T m = 0 on X_[u] ⊂ P^N (eqs. (6), (9), (21)); dim X_[u] pairs cut a linear space L
and the minimal problem is X_[u] ∩ L, of deg X_[u] points.

Cameras follow ``tropdeg config radial``: the *left* camera (U_2, here ``pairs[:, 0]``)
multiplies the rows of x from the left and the *right* camera (U_1, ``pairs[:, 1]``) the
columns, so the constraint of one pair is

    (u_l, v_l, 1 + Σ_k λ^L_k r_l^{2k}) · x · (u_r, v_r, 1 + Σ_k λ^R_k r_r^{2k})^T = 0,

and expanding it, the coordinate x_ij·λ^α of P^N has the coefficient
c_(ij, α) = Σ_{β + δ = α} row_i[β] · col_j[δ] with row_1 = u_l, row_2 = v_l,
row_3 = {0: 1, e_k: r_l^{2k}} and the same for the columns (eq. (9) for Table 1's v).

A :class:`Problem` is data: its generators of I(X_[u]) are exact (Theorem 3.10, Prop. 4.2),
sparse, in the coordinates of P^N, and each coordinate is labelled by its matrix entry and its
parameter monomial.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction
from functools import cached_property
from typing import Any

import numpy as np

from tropdeg.errors import SolverError

__all__ = [
    "Camera",
    "Coordinate",
    "CutPoly",
    "DataCut",
    "Problem",
    "Reads",
    "SparsePoly",
    "constraint_terms",
]

SparsePoly = tuple[tuple[Fraction, tuple[int, ...]], ...]
"""A polynomial as ((coefficient, exponent vector), ...) with exact rational coefficients."""


@dataclass(frozen=True)
class Coordinate:
    """One coordinate x_ij · λ^α of P^N: matrix entry (i, j), 1-based, and exponent α."""

    row: int
    col: int
    alpha: tuple[int, ...]


@dataclass(frozen=True)
class Camera:
    """The geometry of a two-view problem.

    ``left_params`` / ``right_params``: for k = 1, 2, ... the index of the parameter that
    multiplies r^{2k} in that camera's third coordinate (division model (5)).  ``focal``: which
    cameras have the unknown focal length f, K = diag(f, f, 1): ``"left"`` (X = K^{-1} E, the
    model G′ of matrix (13)), ``"right"`` (X = E K^{-1}, G″), ``"both"`` (X = K^{-1} E K^{-1},
    G), or ``""``.  ``calibrated``: whether X is an essential matrix up to K (E, G, G′, G″)
    rather than a fundamental matrix (F).
    """

    left_params: tuple[int, ...]
    right_params: tuple[int, ...]
    focal: str
    calibrated: bool

    def scalable(self, side: str) -> bool:
        """Whether that camera's image coordinates may be rescaled (its K is unknown).

        Scaling U by s is X ↦ D X (left) or X D (right), D = diag(1, 1, s), λ ↦ λ/s²: within the
        model exactly when that camera's focal length is unknown or X is a fundamental matrix.
        """
        return (not self.calibrated) or self.focal in (side, "both")


CutPoly = tuple[tuple[tuple[int, ...], Fraction], ...]
"""A polynomial in the datum's entries: ((exponents, coefficient), ...), sorted, no zeros."""


@dataclass(frozen=True)
class DataCut:
    """The declared cut of L: ``constraints[k]`` is ((coordinate index, coefficient), ...).

    ``entries``: the names of one datum's entries; ``n_data``: the number of data;
    ``n_coordinates``: N + 1, the coordinates of X_[u].  The constructor checks the shape
    (indices in range and increasing, exponent vectors of the entries' length, nonzero
    rational coefficients), so a half-built cut never exists.
    """

    entries: tuple[str, ...]
    constraints: tuple[tuple[tuple[int, CutPoly], ...], ...]
    n_data: int
    n_coordinates: int

    def __post_init__(self) -> None:
        e = len(self.entries)
        if len(set(self.entries)) != e or e == 0:
            raise SolverError("a cut needs one or more datum entries, each named once")
        if self.n_data < 1 or not self.constraints:
            raise SolverError("a cut needs at least one datum and one constraint")
        for row in self.constraints:
            idx = [j for j, _ in row]
            if not row or idx != sorted(set(idx)) or idx[0] < 0 or idx[-1] >= self.n_coordinates:
                raise SolverError(
                    "a constraint gives coefficients of coordinates 0 ... N, increasing, "
                    "and at least one"
                )
            for _, poly in row:
                if not poly or any(
                    len(m) != e or min(m) < 0 or not isinstance(c, Fraction) or c == 0
                    for m, c in poly
                ):
                    raise SolverError(
                        "a coefficient is a nonzero polynomial: exponent vectors of the "
                        "entries and nonzero Fractions"
                    )

    @property
    def n_constraints(self) -> int:
        """c, the constraints per datum."""
        return len(self.constraints)

    @property
    def n_rows(self) -> int:
        """n·c, the rows of C: dim X_[u] for a minimal problem."""
        return self.n_data * self.n_constraints

    @cached_property
    def _table(self) -> tuple[np.ndarray, np.ndarray]:
        """The monomials of the entries that occur (M, e) and the coefficients (M, c·(N+1)):
        C[d·c + k, j] = Σ_μ monomial_μ(datum d) · coefficient[μ, k·(N+1) + j]."""
        monos: dict[tuple[int, ...], int] = {}
        for row in self.constraints:
            for _, poly in row:
                for m, _ in poly:
                    monos.setdefault(m, len(monos))
        width = self.n_coordinates
        coef = np.zeros((len(monos), self.n_constraints * width))
        for k, row in enumerate(self.constraints):
            for j, poly in row:
                for m, c in poly:
                    coef[monos[m], k * width + j] = float(c)
        return np.array(list(monos), dtype=np.int64).reshape(-1, len(self.entries)), coef

    def evaluate(self, data: np.ndarray) -> np.ndarray:
        """C (B, n·c, N+1) at data (B, n, e): every coefficient at every datum.

        The monomials are products of repeated multiplications (no ``pow``), so data of
        small integers give C exactly.
        """
        arr = np.asarray(data)
        if arr.ndim != 3 or arr.shape[1:] != (self.n_data, len(self.entries)):
            raise SolverError(
                f"data must be an array (B, {self.n_data}, {len(self.entries)}); got shape "
                f"{arr.shape}"
            )
        exps, coef = self._table
        top = int(exps.max()) if exps.size else 0
        powers = [np.ones_like(arr, dtype=np.result_type(arr.dtype, np.float64))]
        for _ in range(top):
            powers.append(powers[-1] * arr)
        stack = np.stack(powers, axis=-1)  # (B, n, e, top + 1)
        values = np.ones((*arr.shape[:2], exps.shape[0]), dtype=stack.dtype)
        for i in range(len(self.entries)):
            values = values * stack[:, :, i, exps[:, i]]
        c = values @ coef
        return c.reshape(arr.shape[0], self.n_rows, self.n_coordinates)

    def evaluate_exact(self, data: Sequence[Sequence[Any]]) -> list[list[Fraction]]:
        """C (n·c rows of N+1 Fractions) at data of rationals (n, e), exactly."""
        rows = _rows(self, data)
        out = []
        for datum in rows:
            point = [Fraction(v) for v in datum]
            for constraint in self.constraints:
                row = [Fraction(0)] * self.n_coordinates
                for j, poly in constraint:
                    row[j] = sum((c * _monomial(point, m) for m, c in poly), Fraction(0))
                out.append(row)
        return out

    def evaluate_mod_p(self, data: Any, p: int) -> np.ndarray:
        """C mod p (n·c, N+1) at integer data (n, e): the rows of one instance over Z/p."""
        rows = _rows(self, data)
        coef: dict[Fraction, int] = {}
        for constraint in self.constraints:
            for _, poly in constraint:
                for _, c in poly:
                    if c.denominator % p == 0:
                        raise SolverError(f"a coefficient of the cut has a denominator 0 mod {p}")
                    coef[c] = c.numerator * pow(c.denominator, -1, p) % p
        out = np.zeros((self.n_rows, self.n_coordinates), dtype=np.int64)
        for d, datum in enumerate(rows):
            point = [int(v) % p for v in datum]
            for k, constraint in enumerate(self.constraints):
                for j, poly in constraint:
                    total = 0
                    for m, c in poly:
                        value = coef[c]
                        for x, a in zip(point, m, strict=True):
                            value = value * pow(x, a, p) % p
                        total += value
                    out[d * self.n_constraints + k, j] = total % p
        return out


def _rows(cut: DataCut, data: Any) -> list[Sequence[Any]]:
    rows = list(data)
    if len(rows) != cut.n_data or any(len(r) != len(cut.entries) for r in rows):
        raise SolverError(f"data must be {cut.n_data} data of {len(cut.entries)} entries each")
    return rows


def _monomial(point: Sequence[Fraction], exps: Sequence[int]) -> Fraction:
    out = Fraction(1)
    for x, a in zip(point, exps, strict=True):
        if a:
            out *= x**a
    return out


@dataclass(frozen=True)
class Reads:
    """What a declared problem reports of a point m of X_[u] ∩ L (a problem file's
    ``"read"``), besides each distortion parameter λ_k = m_{x·λ_k}/m_x.

    ``matrices``: (name, rows of coordinate indices), the matrix read off m, up to scale;
    ``roots``: (name, numerator, denominator), sparse polynomials in the problem's variables
    of equal degree, so that the quotient is a function on P^N; the solver reports the
    non-negative square root of the quotient (as formula (27) does for f), NaN where it is
    negative.
    """

    matrices: tuple[tuple[str, tuple[tuple[int, ...], ...]], ...]
    roots: tuple[tuple[str, SparsePoly, SparsePoly], ...] = ()


@dataclass(frozen=True)
class Problem:
    """A minimal problem: I(X_[u]) in the coordinates of P^N and what cuts L.

    ``generators`` are exact sparse polynomials in ``variables`` (Theorem 3.10 / Prop. 4.2);
    ``coordinates[j]`` says which x_ij·λ^α the j-th variable is; ``n_pairs = dim X_[u]``,
    the rows of C; ``degree = deg X_[u]`` from tropdeg.

    L is cut either by point pairs through a two-view camera ``two_view`` (eq. (9)) or, for
    a declared problem (a problem file, :mod:`tropdeg.solvers.problem_file`), by its
    ``cut`` (then ``two_view`` is None).  A declared problem may name forms that vanish at no true
    solution (``nonzero``, evaluated on the data like a cut: a point of X_[u] ∩ L where one
    vanishes is spurious, such as P4Pfr's points at depth 0) and what a solution reports
    (``reads``).

    A declared cut may have more rows than dim X_[u] (*overdetermined*: constraints that
    hold at every true solution but are not implied by the others off X_[u], such as
    P4Pfr's λ-free row of the cross product).  Then X_[u] ∩ L is not the intersection with
    a generic L of complementary dimension and deg X_[u] does not count it: ``count`` is
    its number of points, found over Z/p by Macaulay2 in the coordinates of P^N
    (:func:`tropdeg.solvers.modp.cut_count`, two independent random instances) when the
    template is built, and :attr:`n_solutions` is ``count``; for a square cut ``count`` is
    None and the solutions are deg X_[u].
    """

    name: str
    model: str
    config: dict[str, Any]
    parameters: tuple[str, ...]
    variables: tuple[str, ...]
    coordinates: tuple[Coordinate, ...]
    generators: tuple[SparsePoly, ...]
    n_pairs: int
    degree: int
    two_view: Camera | None
    description: str = ""
    cut: DataCut | None = None
    nonzero: DataCut | None = None
    reads: Reads | None = None
    count: int | None = None

    @property
    def n_rows(self) -> int:
        """The rows of C: the cut's (at least dim X_[u]), or dim X_[u] for two views."""
        return self.n_pairs if self.cut is None else self.cut.n_rows

    @property
    def overdetermined(self) -> bool:
        """Whether the data cut more rows than dim X_[u] (class docstring)."""
        return self.n_rows > self.n_pairs

    @property
    def n_solutions(self) -> int:
        """The number of points of X_[u] ∩ L: ``count`` for an overdetermined cut, else
        deg X_[u] (Section 2)."""
        return self.degree if self.count is None else self.count

    @property
    def camera(self) -> Camera:
        """The two-view camera; a declared problem has none (a ValueError: the code that
        asks is two-view code, reached with a declared problem by mistake)."""
        if self.two_view is None:
            raise ValueError(f"{self.name} is a declared problem: it has a cut, not a camera")
        return self.two_view

    @property
    def n_unknowns(self) -> int:
        """The number of affine unknowns γ: N + 1 − dim X_[u] − 1 = codim X_[u] (eq. (26))."""
        return len(self.variables) - self.n_pairs - 1

    def matrix_index(self) -> list[int]:
        """The positions in m of the undistorted entries x11, x12, ..., x33 (row-major)."""
        zero = tuple(0 for _ in self.parameters)
        where = {(c.row, c.col): j for j, c in enumerate(self.coordinates) if c.alpha == zero}
        return [where[(i, j)] for i in (1, 2, 3) for j in (1, 2, 3)]

    def parameter_pairs(self, k: int) -> list[tuple[int, int]]:
        """Pairs (j0, j1) of positions with m[j1] = λ_k · m[j0] on X_[u] (same entry)."""
        unit = tuple(1 if i == k else 0 for i in range(len(self.parameters)))
        out = []
        for j1, c in enumerate(self.coordinates):
            if sum(c.alpha) == 1 and c.alpha == unit:
                base = tuple(0 for _ in self.parameters)
                for j0, d in enumerate(self.coordinates):
                    if (d.row, d.col, d.alpha) == (c.row, c.col, base):
                        out.append((j0, j1))
        return out


def constraint_terms(problem: Problem) -> list[list[tuple[int, int]]]:
    """For each coordinate m_j the pairs (left term, right term) whose products sum to c_j.

    A camera's terms are (u, v, 1, r², r⁴, ...): indices 0, 1 for rows/columns 1 and 2, and
    for row/column 3 the term 2 (the 1) or 2 + k (r^{2k}, parameter ``*_params[k-1]``).
    """
    cam = problem.camera
    r = len(problem.parameters)

    def factor(index: int, params: Sequence[int]) -> dict[tuple[int, ...], int]:
        if index < 3:
            return {tuple(0 for _ in range(r)): index - 1}
        out = {tuple(0 for _ in range(r)): 2}
        for k, p in enumerate(params, start=1):
            out[tuple(1 if i == p else 0 for i in range(r))] = 2 + k
        return out

    terms: list[list[tuple[int, int]]] = []
    for c in problem.coordinates:
        rows = factor(c.row, cam.left_params)
        cols = factor(c.col, cam.right_params)
        here = []
        for beta, li in rows.items():
            for delta, ri in cols.items():
                if tuple(b + d for b, d in zip(beta, delta, strict=True)) == c.alpha:
                    here.append((li, ri))
        terms.append(here)
    return terms


def camera_terms(points: np.ndarray, k: int) -> np.ndarray:
    """(..., 2) image points → (..., 3 + k) terms (u, v, 1, r², ..., r^{2k})."""
    u, v = points[..., 0], points[..., 1]
    r2 = u * u + v * v
    cols = [u, v, np.ones_like(u)]
    power = np.ones_like(u)
    for _ in range(k):
        power = power * r2
        cols.append(power)
    return np.stack(cols, axis=-1)


def exact_camera_terms(point: Sequence[Fraction], k: int) -> list[Fraction]:
    """The terms (u, v, 1, r², ..., r^{2k}) of one point, exactly."""
    u, v = point
    r2 = u * u + v * v
    out = [u, v, Fraction(1)]
    power = Fraction(1)
    for _ in range(k):
        power *= r2
        out.append(power)
    return out
