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
from typing import Any

import numpy as np

__all__ = ["Camera", "Coordinate", "Problem", "SparsePoly", "constraint_terms"]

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


@dataclass(frozen=True)
class Problem:
    """A minimal problem: I(X_[u]) in the coordinates of P^N and the camera that cuts L.

    ``generators`` are exact sparse polynomials in ``variables`` (Theorem 3.10 / Prop. 4.2);
    ``coordinates[j]`` says which x_ij·λ^α the j-th variable is; ``n_pairs = dim X_[u]``;
    ``degree = deg X_[u]`` from tropdeg.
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
    camera: Camera
    description: str = ""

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
