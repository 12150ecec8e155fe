"""What both engines share: the problem trop(X_[u]) ∩ (ξ + L), its start vertex and its terms.

Everything here is in the **min** convention.  By Theorem 4.4 of the paper,

    trop(X_[u]) = trop(X) + rowspace(ũ) = Φ_*(trop(X) × R^r),   Φ(w, s)_{(i,a)} = w_i + ⟨a, s⟩,

and δ·deg X_[u] is the number of points, with multiplicity, of Φ_*(trop(X) × R^r) ∩ (ξ + L) for
generic ξ, where L ⊂ R^{N+1} is the standard tropical linear space of codimension k = dim X_[u]:
the points whose minimum coordinate is attained at least k + 1 times [Maclagan–Sturmfels,
Cor. 3.6.16], and δ is the degree of X × (C*)^r → X_[u] (:mod:`tropdeg.models.torus`).

**The points.**  For a cone G of trop(X), put A_G = Φ·(B_G ⊕ I_r) for a basis B_G of span(G),
and P_G = {z : A_G z ≥ ξ}, a pointed polyhedron (Φ is injective on span(G) × R^r) which is
simple for generic ξ.  The points of Φ(relint σ × R^r) ∩ (ξ + L) are the vertices of P_σ in
relint σ: the tie set T of k + 1 rows on which A_σ z − ξ attains its minimum 0.  Each such
(σ, T) contributes m_σ·|det A_σ[T]| for a lattice basis B_σ of span(σ) ∩ Z^n (the
pushforward weight times the lattice index of the transversal intersection).

**Finding them without enumerating subsets.**  Let V(G) be the vertices of P_G in relint G.
An edge of P_σ that leaves relint σ crosses the boundary in the relative interior of a facet
F (generic ξ avoids the codimension-two faces), and the crossing point is an element of V(F);
conversely every element of V(F) lies on such an edge.  Every connected component of the graph
of vertices in relint σ is joined to the boundary by an edge, because the graph of the pointed
polyhedron P_σ ∩ σ is connected and always has vertices over the lineality space.  Hence V(σ)
is found by walking from each point of V(F), for each facet F, along its edge into σ, and
continuing breadth-first along the edges that stay in σ.  Doing this by dimension, from the
lineality space (where V is every vertex of P) up to the maximal cones, visits each point of
each V(G) once per coface instead of re-walking the boundary of every cone.

All arithmetic is exact (python-flint rationals).  A tie in a ratio test, or a point on a wall,
means that ξ is not generic: :class:`NotGeneric` is raised and the caller draws another ξ.

**One translate suffices (a lexicographic perturbation).**  Both engines decide only signs of
linear forms in ξ whose coefficients depend on the combinatorial state alone: the slacks
c·(Φ(v) − ξ)_j and the coordinates c·w(v) of a vertex v with tie set T are linear in ξ (v solves
A_T z = ξ_T), a ratio comparison S_j/a_j < S_j'/a_j' is sign(S_j·a_j' − S_j'·a_j) with rates a
that do not depend on ξ, and a relint test is the sign of h·w(v).  (The descent to the first
vertex starts at t·1 with t = max ξ + 1, which is linear in ξ where the maximum is attained;
that choice only places the start, whose vertex is then verified exactly.)  Every such sign is
computed exactly, and a zero raises NotGeneric.  (Slacks need no separate check: a walk keeps
its tie rows tight, a strict ratio test makes exactly one new row tight, and the start has
every other slack positive, so every vertex met has exactly |T| zero slacks;
:mod:`tropdeg.engine.batched` checks it as an internal error.)
Let ξ(ε) = ξ + (ε, ε², …, ε^{N+1}).  A run that finishes has
made finitely many decisions, all strict, so for every small ε > 0 the run for ξ(ε) makes the
same decisions and returns the same terms (the determinants do not depend on ξ).  The
translates that are not generic — for the stable intersection, and for what the walk assumes:
every P_G simple, edges crossing the boundary of a cone in the relative interior of a facet —
lie in a finite union of hyperplanes α·ξ = β, and α·ξ(ε) − β is a nonzero polynomial in ε for
α ≠ 0, so ξ(ε) is generic for every small ε > 0.  Hence the terms of a finished run are the
stable intersection for a generic translate: one ξ is a proof, and a second ξ is an
independent check of the implementation, not of genericity.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import flint

from tropdeg import lattice
from tropdeg.errors import DimensionError, InternalError
from tropdeg.lattice import IntMatrix
from tropdeg.models.config import Configuration
from tropdeg.tropical.fan import Face, Fan


class NotGeneric(Exception):
    """The translate ξ is not generic for this fan and configuration (a tie occurred)."""


@dataclass(frozen=True)
class Term:
    """One point of trop(X_[u]) ∩ (ξ + L): the maximal cone σ, the tie set T, its weight."""

    cone: int
    rows: tuple[int, ...]
    multiplicity: int
    det: int

    @property
    def weight(self) -> int:
        return self.multiplicity * self.det


@dataclass(frozen=True)
class IntersectionCount:
    """The stable intersection number Σ m_σ |det A_σ[T]| for one generic ξ, with its terms."""

    xi: tuple[int, ...]
    terms: tuple[Term, ...]
    # which engine found the terms: "batched (C kernels)", "batched (numpy …)" or "rational"
    engine: str = field(default="rational", compare=False)
    # why the fast engine was not used (a CapacityLimit), or None when it was, or not tried
    fallback: str | None = field(default=None, compare=False)

    @property
    def total(self) -> int:
        return sum(t.weight for t in self.terms)


# A point of some V(G): its tie set T and its coordinates (w, s) ∈ Q^{n+1+r} as a column.
Point = tuple[tuple[int, ...], flint.fmpq_mat]


class Problem:
    """The data shared by all faces: the matrix of Φ and the translate ξ."""

    def __init__(self, fan: Fan, config: Configuration, xi: Sequence[int]) -> None:
        self.fan = fan
        self.n1 = fan.ambient_dim
        self.r = config.r
        self.rows = config.N + 1
        phi = []
        for i, a in zip(config.coordinate_index, config.exponents, strict=True):
            phi.append([int(c == i) for c in range(self.n1)] + list(a))
        self.phi_rows = phi
        self.phi = flint.fmpq_mat(self.rows, self.n1 + self.r, [x for row in phi for x in row])
        self.xi = [flint.fmpq(int(x)) for x in xi]

    def embedding(self, face: Face) -> flint.fmpq_mat:
        """The (n+1+r) × (dim G + r) matrix B_G^T ⊕ I_r from z-coordinates to (w, s)."""
        basis = face_generators(self.fan, face.basis)
        g, n1, r = len(basis), self.n1, self.r
        entries = []
        for row in range(n1 + r):
            for col in range(g + r):
                if row < n1 and col < g:
                    entries.append(basis[col][row])
                elif row >= n1 and col >= g:
                    entries.append(int(row - n1 == col - g))
                else:
                    entries.append(0)
        return flint.fmpq_mat(n1 + r, g + r, entries)

    def slacks(self, point: flint.fmpq_mat) -> list[flint.fmpq]:
        values = self.phi * point
        return [values[j, 0] - self.xi[j] for j in range(self.rows)]

    def in_relint(self, face: Face, point: flint.fmpq_mat) -> bool:
        """Whether the w-part of the point lies in relint G (strictly inside every facet)."""
        for h in face.normals:
            val = sum((point[i, 0] * h[i] for i in range(self.n1) if h[i]), flint.fmpq(0))
            if val == 0:
                raise NotGeneric("a point lies on a wall of the fan")
            if val < 0:
                return False
        return True

    def walk(
        self,
        point: flint.fmpq_mat,
        slack: list[flint.fmpq],
        tied: set[int],
        direction: flint.fmpq_mat,
    ) -> tuple[int, flint.fmpq_mat] | None:
        """Move from ``point`` along ``direction`` to the first new tight row (None: a ray)."""
        rates = self.phi * direction
        best: flint.fmpq | None = None
        best_j, tie = -1, False
        for j in range(self.rows):
            if j in tied:
                continue
            rate = rates[j, 0]
            if rate < 0:
                t = slack[j] / (-rate)
                if best is None or t < best:
                    best, best_j, tie = t, j, False
                elif t == best:
                    tie = True
        if tie:  # a tie at the minimum (one above it does not matter)
            raise NotGeneric("tie in a ratio test")
        if best is None:
            return None
        return best_j, point + direction * best


def face_generators(fan: Fan, basis: Sequence[int]) -> IntMatrix:
    """B_G: the lineality basis and the rays ``basis`` of G (its face lattice's choice, the
    same for both engines), a basis of span(G)."""
    return tuple(fan.lineality) + tuple(fan.rays[i] for i in basis)


def terms_of(
    fan: Fan,
    xi: Sequence[int],
    found: Sequence[tuple[int, tuple[int, ...], int]],
    engine: str,
) -> IntersectionCount:
    """The terms m_σ·|det A_σ[T]| from (cone, T, |det| in the face basis of σ).

    The face basis (:func:`face_generators` of the face lattice's ``basis``) spans a
    sublattice of span(σ) ∩ Z^n of some index q, and the determinant in a lattice basis is
    |det| / q.
    """
    terms = []
    index: dict[int, int] = {}
    top = fan.face_lattice().arrays[-1]
    for idx, tied, det in sorted(found):
        if idx not in index:
            index[idx] = lattice.lattice_index(
                face_generators(fan, top.basis[idx].tolist()), fan.ambient_dim
            )
        if det % index[idx]:
            raise InternalError("a determinant is not divisible by the lattice index")
        terms.append(Term(idx, tied, fan.multiplicities[idx], det // index[idx]))
    return IntersectionCount(tuple(int(x) for x in xi), tuple(terms), engine)


def dimension_error(config: Configuration) -> DimensionError:
    return DimensionError(
        "dim X_[u] is smaller than dim X + r: Φ(w, s)_(i,a) = w_i + <a, s> is not "
        f"injective on span(σ) × R^{config.r} for any maximal cone σ of trop(X); "
        "remove dependent parameters or distort more coordinates"
    )


def some_cone_injective(problem: Problem, top: Sequence[Face]) -> bool:
    for face in top:
        emb = problem.embedding(face)
        if (problem.phi * emb).rank() == emb.ncols():
            return True
    return False


def submatrix(a: flint.fmpq_mat, rows: Sequence[int]) -> flint.fmpq_mat:
    cols = a.ncols()
    return flint.fmpq_mat(len(rows), cols, [a[j, c] for j in rows for c in range(cols)])


def nullspace_vector(m: flint.fmpq_mat) -> flint.fmpq_mat:
    """A nonzero vector of the null space of an integer matrix m (the first basis vector)."""
    cols = m.ncols()
    ints = flint.fmpz_mat(m.nrows(), cols, [int(x) for x in m.entries()])
    basis, nullity = ints.nullspace()
    if nullity == 0:
        raise NotGeneric("the tight rows leave no direction to move")
    return flint.fmpq_mat(cols, 1, [basis[c, 0] for c in range(cols)])


def first_vertex(problem: Problem, a_face: flint.fmpq_mat, emb: flint.fmpq_mat) -> Point:
    """A vertex of P_G for the lineality face, by descent from a feasible point.

    Start at w = t·(1, ..., 1), s = 0 with t > max ξ (so A z ≥ ξ), and repeatedly move in the
    null space of the tight rows until dim + r independent rows are tight.
    """
    n1, r = problem.n1, problem.r
    top = max(problem.xi) + 1
    point = flint.fmpq_mat(n1 + r, 1, [top] * n1 + [0] * r)
    cols = emb.ncols()
    tied: list[int] = []
    while len(tied) < cols:
        if tied:
            z = nullspace_vector(submatrix(a_face, tied))
        else:
            z = flint.fmpq_mat(cols, 1, [int(c == 0) for c in range(cols)])
        direction = emb * z
        rates = problem.phi * direction
        if not any(rates[j, 0] < 0 for j in range(problem.rows) if j not in tied):
            direction = -direction
        step = problem.walk(point, problem.slacks(point), set(tied), direction)
        if step is None:
            raise InternalError("the polyhedron P is not pointed")
        j, point = step
        tied.append(j)
    return tuple(sorted(tied)), point
