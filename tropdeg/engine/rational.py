"""The exact rational engine: V(G) for every face G of trop(X), by dimension, in python-flint
rationals (the reference of :mod:`tropdeg.engine.batched`, and its fallback at a capacity limit).

The mathematics — the points, the walk without enumerating subsets, and why one translate
suffices — is in :mod:`tropdeg.engine.problem`.  Every ratio test and relint test is exact; a
tie raises :class:`~tropdeg.engine.problem.NotGeneric`.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Sequence

import flint

from tropdeg.engine.problem import (
    IntersectionCount,
    NotGeneric,
    Point,
    Problem,
    dimension_error,
    first_vertex,
    nullspace_vector,
    some_cone_injective,
    submatrix,
    terms_of,
)
from tropdeg.models.config import Configuration
from tropdeg.tropical.fan import Face, Fan


def count(
    fan: Fan,
    config: Configuration,
    xi: Sequence[int],
    progress: Callable[[int, int], None] | None,
) -> IntersectionCount:
    problem = Problem(fan, config, xi)
    levels = fan.face_lattice().levels
    total_faces = sum(len(lvl) for lvl in levels)
    done = 0
    below: list[list[Point]] = []
    injective_top = 0
    for j, level in enumerate(levels):
        current: list[list[Point]] = []
        for face in level:
            points: list[Point] = []
            if j == 0 or any(below[f] for f in face.facets):
                emb = problem.embedding(face)
                a_face = problem.phi * emb
                # Φ not injective on span(G) × R^r: G contributes nothing of dimension k + 1,
                # and neither do its cofaces (which contain span(G)).
                if a_face.rank() == emb.ncols():
                    points = _face_points(problem, face, a_face, emb, below, j == 0)
                    injective_top += j == len(levels) - 1
            current.append(points)
            done += 1
            if progress is not None:
                progress(done, total_faces)
        below = current
    if injective_top == 0 and not some_cone_injective(problem, levels[-1]):
        raise dimension_error(config)
    found: list[tuple[int, tuple[int, ...], int]] = []
    for idx, points in enumerate(below):
        if points:
            a_face = problem.phi * problem.embedding(levels[-1][idx])
            found.extend((idx, tied, abs(int(submatrix(a_face, tied).det()))) for tied, _ in points)
    return terms_of(fan, xi, found, "rational")


def _face_points(
    problem: Problem,
    face: Face,
    a_face: flint.fmpq_mat,
    emb: flint.fmpq_mat,
    below: list[list[Point]],
    whole: bool,
) -> list[Point]:
    """V(G): from a vertex of P (lineality face) or from the points of V(F) on the facets."""
    if whole:
        entering = [first_vertex(problem, a_face, emb)]
    else:
        entering = []
        for facet, normal in zip(face.facets, face.normals, strict=True):
            for tied, point in below[facet]:
                step = _enter(problem, a_face, emb, tied, point, normal)
                if step is not None:
                    entering.append(step)
    return _vertices_in_relint(problem, face, a_face, emb, entering, whole)


def _enter(
    problem: Problem,
    a_face: flint.fmpq_mat,
    emb: flint.fmpq_mat,
    tied: tuple[int, ...],
    point: flint.fmpq_mat,
    normal: Sequence[int],
) -> Point | None:
    """From a point of V(F) on the facet F, follow the edge of P_G into G to its first vertex."""
    direction = emb * nullspace_vector(submatrix(a_face, tied))
    into = sum((direction[i, 0] * normal[i] for i in range(problem.n1) if normal[i]), flint.fmpq(0))
    if into == 0:
        raise NotGeneric("an edge runs inside a wall")
    if into < 0:
        direction = -direction
    step = problem.walk(point, problem.slacks(point), set(tied), direction)
    if step is None:
        return None
    j, vertex = step
    return tuple(sorted((*tied, j))), vertex


def _vertices_in_relint(
    problem: Problem,
    face: Face,
    a_face: flint.fmpq_mat,
    emb: flint.fmpq_mat,
    entering: list[Point],
    whole: bool,
) -> list[Point]:
    """Breadth-first search over the vertices of P_G in relint G, from the given vertices."""
    seen: dict[tuple[int, ...], flint.fmpq_mat] = {}
    queue: deque[Point] = deque()
    for tied, vertex in entering:
        if tied not in seen and (whole or problem.in_relint(face, vertex)):
            seen[tied] = vertex
            queue.append((tied, vertex))
    while queue:
        tied, vertex = queue.popleft()
        square = submatrix(a_face, tied)
        if square.det() == 0:
            raise NotGeneric("a singular tie set")
        directions = emb * square.inv()  # column p leaves the tie tied[p]
        slack = problem.slacks(vertex)
        tied_set = set(tied)
        for p in range(len(tied)):
            column = flint.fmpq_mat(
                directions.nrows(), 1, [directions[i, p] for i in range(directions.nrows())]
            )
            step = problem.walk(vertex, slack, tied_set, column)
            if step is None:
                continue
            j, nxt = step
            key = tuple(sorted((*(q for q in tied if q != tied[p]), j)))
            if key in seen:
                continue
            if whole or problem.in_relint(face, nxt):
                seen[key] = nxt
                queue.append((key, nxt))
    return list(seen.items())
