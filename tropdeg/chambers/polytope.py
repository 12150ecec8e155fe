"""Chow polytopes Ch(X) (Theorem 3.2) and degree landscapes (Corollary 4.5).

**Chow polytopes.**  For u ∈ N^{n+1} \\ {0}, Theorem 3.2 says

    deg X_[u] = max { u·w : w ∈ Ch(X) } = support(Ch(X), u),

and the Chow point of in_{−u}(X) (:func:`tropdeg.chow.chow_point`) is a vertex of Ch(X) where
the maximum is attained.  That is a *vertex oracle*, and :func:`compute_chow_polytope` grows
Ch(X) from it: starting from the answers for a few random directions, it queries the oracle
at the outer normal a of every facet of the current hull P (and at ±e for every equation e of
aff P) and adds the answer if it lies beyond.  When no answer lies beyond, P = Ch(X):

    P ⊂ Ch(X) (its vertices are oracle answers), and for every facet a·x ≤ h of P an oracle
    answer v with a·v = h maximises a over Ch(X), so Ch(X) ⊂ {a·x ≤ h}; likewise for ±e,
    so Ch(X) ⊂ aff P.  Hence Ch(X) ⊂ P.

The list of (a, h, query u, answer v) is the *completeness certificate*, stored with the
polytope and re-checked by :func:`verify_certificate`.

The query for a direction a is u = K·a + δ + c·1 with a random δ ∈ [0, D)^{n+1}, the
smallest c ≥ 0 that makes u nonnegative, and K = (max δ − min δ)·B + 1, where
B = deg(X)·(dim X + 1) is the common coordinate sum of all Chow points (so adding c·1 changes
every u·w by the same c·B).  For two Chow points v, v' with a·v > a·v' (integers, so ≥ 1),
|δ·(v − v')| ≤ (max δ − min δ)·B < K, hence u·v > u·v': the maximisers of u are maximisers of
a, whatever δ was drawn.  δ only makes ties unlikely (so that the answer does not depend on
the oracle's tie-breaking term order); the certificate's correctness never depends on it.

Hulls, facets and f-vectors are computed with PyNormaliz, in exact integer arithmetic.
Cached polytopes live in ``tropdeg/data/chow_<name>.json`` and are written by
``scripts/compute_chow_polytopes.py``; :func:`chow_polytope` reads them.

**Degree landscapes.**  A :class:`Family` is a configuration whose exponents are integer
affine functions of two integers p, q.  :func:`landscape` computes deg X_[u(p, q)] over a
grid, in parallel, and splits it into pieces on which the degree is affine,
deg = α + β·p + γ·q.  For a one-parameter family of initial segments,
u(p, q) = u0 + p·a + q·b, Theorem 3.2 gives the pieces exactly: the degree is the maximum of
the affine functions (u0·v) + (a·v)·p + (b·v)·q over the vertices v of Ch(X), so the piece
of f is {f ≥ g for every other such g}; these inequalities certify the regions.  For
multi-parameter families the degree is piecewise linear in the maximal minors of ũ
(Corollary 4.5), which are polynomials in (p, q); each piece reports the certificate terms
(cone, T, m_σ, |det|) of one representative point.
"""

from __future__ import annotations

import datetime
import json
import math
import multiprocessing
import os
import random
import re
import signal
import sys
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from fractions import Fraction
from itertools import pairwise, product
from pathlib import Path
from typing import Any

from tropdeg.config import Configuration, parse_configuration
from tropdeg.errors import CacheError, ConfigError, MethodError, TropdegError
from tropdeg.fan import permutation_group
from tropdeg.models import Model, builtin_model

__all__ = [
    "CertificateEntry",
    "ChowPolytope",
    "Family",
    "Landscape",
    "Piece",
    "chow_polytope",
    "compute_chow_polytope",
    "landscape",
    "parse_family",
    "support",
    "verify_certificate",
    "vertex_oracle",
]

Vector = tuple[int, ...]
DATA_DIR = Path(__file__).parent / "data"
FORMAT = "tropdeg-chow-polytope/1"
PERTURBATION = 16  # δ_j ∈ [0, PERTURBATION)


# ============================================================================================
# Chow polytopes
# ============================================================================================


@dataclass(frozen=True)
class CertificateEntry:
    """One confirmed direction: the oracle's answer for ``query`` maximises ``normal``.

    ``normal``·x ≤ ``offset`` is a facet of the polytope (``kind == "facet"``) or one side of
    an equation of its affine hull (``kind == "equation"``); ``query`` = K·normal + δ + c·1
    with K = ``scale`` and δ = ``perturbation``.
    """

    kind: str
    normal: Vector
    offset: int
    query: Vector
    vertex: Vector
    scale: int
    perturbation: Vector


@dataclass(frozen=True)
class ChowPolytope:
    """The Chow polytope Ch(X) ⊂ R^{n+1} of a model, with its completeness certificate.

    It lies in the hyperplane Σ_j w_j = deg(X)·(dim X + 1) (``coordinate_sum``).
    """

    model: str
    variables: tuple[str, ...]
    vertices: tuple[Vector, ...]
    dim: int
    f_vector: tuple[int, ...]
    facets: tuple[tuple[Vector, int], ...]  # (a, h): a·x ≤ h
    equations: tuple[tuple[Vector, int], ...]  # (e, c): e·x = c on aff Ch(X)
    certificate: tuple[CertificateEntry, ...]
    provenance: dict[str, Any] = field(default_factory=dict, compare=False, hash=False)

    @property
    def coordinate_sum(self) -> int:
        return sum(self.vertices[0])

    def support(self, u: Sequence[int]) -> int:
        """max over the vertices v of u·v (Theorem 3.2: deg X_[u] for u ∈ N^{n+1} \\ {0})."""
        return support(self, u)

    def maximisers(self, u: Sequence[int]) -> tuple[Vector, ...]:
        """The vertices of the face of Ch(X) where u·w is maximal."""
        best = self.support(u)
        return tuple(v for v in self.vertices if _dot(u, v) == best)

    def to_json(self) -> dict[str, Any]:
        return {
            "format": FORMAT,
            "model": self.model,
            "variables": list(self.variables),
            "dim": self.dim,
            "coordinate_sum": self.coordinate_sum,
            "n_vertices": len(self.vertices),
            "f_vector": list(self.f_vector),
            "vertices": [list(v) for v in self.vertices],
            "facets": [{"normal": list(a), "offset": h} for a, h in self.facets],
            "equations": [{"normal": list(e), "value": c} for e, c in self.equations],
            "certificate": [
                {
                    "kind": c.kind,
                    "normal": list(c.normal),
                    "offset": c.offset,
                    "query": list(c.query),
                    "vertex": list(c.vertex),
                    "scale": c.scale,
                    "perturbation": list(c.perturbation),
                }
                for c in self.certificate
            ],
            "provenance": self.provenance,
        }

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> ChowPolytope:
        if data.get("format") != FORMAT:
            raise CacheError(f"not a Chow polytope file (format {data.get('format')!r})")
        poly = cls(
            model=data["model"],
            variables=tuple(data["variables"]),
            vertices=tuple(tuple(v) for v in data["vertices"]),
            dim=data["dim"],
            f_vector=tuple(data["f_vector"]),
            facets=tuple((tuple(f["normal"]), f["offset"]) for f in data["facets"]),
            equations=tuple((tuple(e["normal"]), e["value"]) for e in data["equations"]),
            certificate=tuple(
                CertificateEntry(
                    c["kind"],
                    tuple(c["normal"]),
                    c["offset"],
                    tuple(c["query"]),
                    tuple(c["vertex"]),
                    c["scale"],
                    tuple(c["perturbation"]),
                )
                for c in data["certificate"]
            ),
            provenance=dict(data.get("provenance", {})),
        )
        if len(poly.vertices) != data["n_vertices"]:
            raise CacheError(f"Chow polytope of {poly.model}: vertex count does not match")
        return poly


def support(polytope: ChowPolytope, u: Sequence[int]) -> int:
    """The support function h(u) = max over the vertices v of Ch(X) of u·v.

    By Theorem 3.2 this is deg X_[u] for a one-parameter configuration of initial segments
    u ∈ N^{n+1} \\ {0}.

    >>> support(chow_polytope("F"), [0, 0, 1, 0, 0, 1, 1, 1, 2])
    16
    """
    if len(u) != len(polytope.variables):
        raise ConfigError(f"u has {len(u)} entries; {polytope.model} has {len(polytope.variables)}")
    return max(_dot(u, v) for v in polytope.vertices)


def chow_polytope(name: str) -> ChowPolytope:
    """The cached Chow polytope of a built-in model (``tropdeg/data/chow_<name>.json``)."""
    key = builtin_model(name).name
    path = DATA_DIR / f"chow_{key}.json"
    if not path.exists():
        raise CacheError(
            f"no cached Chow polytope for {key}; run scripts/compute_chow_polytopes.py {key}"
        )
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise CacheError(f"{path}: corrupted JSON ({exc})") from None
    return ChowPolytope.from_json(data)


def vertex_oracle(model: Model, u: Sequence[int]) -> Vector:
    """The Chow point of in_{−u}(X) (−u refined by reverse lex): a vertex maximising u·w."""
    from tropdeg.chow import chow_point, initial_monomial_ideal

    n = len(model.variables)
    if any(x < 0 for x in u) or len(u) != n:
        raise ConfigError(f"the vertex oracle needs a nonnegative integer vector of length {n}")
    if not model.equations:
        return (1,) * n
    return chow_point(initial_monomial_ideal(model, u), n)


def generic_query(a: Sequence[int], bound: int, rng: random.Random) -> tuple[Vector, int, Vector]:
    """(u, K, δ): u = K·a + δ + c·1 ≥ 0 whose maximisers over Ch(X) maximise a.

    δ is drawn from [0, PERTURBATION)^{n+1}, K = (max δ − min δ)·bound + 1 and c ≥ 0 is the
    smallest shift making u nonnegative (module docstring).
    """
    delta = tuple(rng.randrange(PERTURBATION) for _ in a)
    k = (max(delta) - min(delta)) * bound + 1
    raw = [k * x + d for x, d in zip(a, delta, strict=True)]
    shift = max(0, -min(raw))
    return tuple(x + shift for x in raw), k, delta


def query_is_faithful(entry: CertificateEntry, bound: int) -> bool:
    """True if query = K·normal + δ + c·1 with δ ≥ 0, K > (max δ − min δ)·bound, c an integer."""
    k, delta = entry.scale, entry.perturbation
    if min(delta) < 0 or k <= (max(delta) - min(delta)) * bound:
        return False
    rest = {u - k * a - d for u, a, d in zip(entry.query, entry.normal, delta, strict=True)}
    return len(rest) == 1 and min(entry.query) >= 0


def _dot(a: Sequence[int], b: Sequence[int]) -> int:
    return sum(x * y for x, y in zip(a, b, strict=True))


def _canonical_direction(a: Sequence[int]) -> Vector:
    """a modulo the all-ones vector, shifted to min 0 and made primitive."""
    low = min(a)
    shifted = [x - low for x in a]
    g = math.gcd(*shifted)
    return tuple(x // g for x in shifted) if g else tuple(shifted)


@dataclass
class _Hull:
    vertices: list[Vector]
    facets: list[tuple[Vector, int]]
    equations: list[tuple[Vector, int]]
    rank: int


def _hull(points: Iterable[Vector]) -> _Hull:
    """conv(points) by PyNormaliz: vertices, facets a·x ≤ h, equations e·x = c (exact)."""
    try:
        import PyNormaliz
    except ImportError:  # pragma: no cover
        raise TropdegError(
            "Chow polytopes need PyNormaliz: pip install 'tropdeg[normaliz]'"
        ) from None
    pts = sorted(set(points))
    cone = PyNormaliz.Cone(polytope=[list(p) for p in pts])
    verts = [tuple(r[:-1]) for r in cone.ExtremeRays() if r[-1] == 1]
    if len(verts) != len(cone.ExtremeRays()):
        raise MethodError("internal: a non-integral vertex in a hull of integer points")
    facets = []
    for row in cone.SupportHyperplanes():  # row·(x, 1) ≥ 0, i.e. (−row[:-1])·x ≤ row[-1]
        a = tuple(-x for x in row[:-1])
        facets.append((a, row[-1]))
    equations = [(tuple(row[:-1]), -row[-1]) for row in cone.Equations()]
    return _Hull(sorted(verts), facets, equations, cone.Rank())


def _f_vector(vertices: Sequence[Vector]) -> tuple[int, ...]:
    """(f_0, f_1, ..., f_{d−1}): the numbers of faces of each dimension (PyNormaliz)."""
    import PyNormaliz

    if len(vertices) == 1:
        return (1,)
    cone = PyNormaliz.Cone(polytope=[list(v) for v in vertices])
    fv = cone.FVector()  # [1, f_0, f_1, ..., f_{d-1}, 1]: the empty face ... the polytope
    return tuple(fv[1:-1])


def symmetry_group(model: Model) -> tuple[Vector, ...]:
    """The coordinate permutations of X recorded with its cached fan, closed under products.

    Ch(X) is invariant under them: the permuted Chow point of in_{−u}(X) is the Chow point
    of in_{−σu}(X).  Only used to grow the hull faster; the certificate never relies on it.
    """
    gens: list[Vector] = []
    try:
        from tropdeg.variety import tropical_variety

        gens = [tuple(g) for g in tropical_variety(model).provenance.get("symmetry_generators", [])]
    except TropdegError:
        gens = []
    return tuple(sorted(permutation_group(gens, len(model.variables))))


def _act(g: Vector, v: Sequence[int]) -> Vector:
    return tuple(v[g[i]] for i in range(len(v)))


def compute_chow_polytope(
    model: Model | str,
    *,
    seed: int = 0,
    start: int = 200,
    patience: int = 1000,
    max_start: int = 20000,
    batch: int = 400,
    workers: int = 2,
    log: Callable[[str], None] | None = None,
) -> ChowPolytope:
    """Ch(X) from the vertex oracle, with its completeness certificate (module docstring).

    Growth: at least ``start`` random directions, continued until ``patience`` directions in
    a row find no new vertex orbit (at most ``max_start``), then rounds of at most ``batch``
    unconfirmed facet directions (one per symmetry orbit), adding every answer beyond its
    facet together with its orbit under :func:`symmetry_group`, and recomputing the hull.
    When no orbit representative finds anything new, every remaining facet and equation direction is
    queried; the polytope is complete when all of them are confirmed.
    """
    mdl = builtin_model(model) if isinstance(model, str) else model
    if mdl.dim is None or mdl.degree is None:
        raise MethodError(f"model {mdl.name}: dim and degree must be known for Ch(X)")
    n = len(mdl.variables)
    bound = mdl.degree * (mdl.dim + 1)
    group = symmetry_group(mdl)
    rng = random.Random(seed)
    t0 = time.perf_counter()
    # canonical direction -> ((query, K, δ), vertex)
    answers: dict[Vector, tuple[tuple[Vector, int, Vector], Vector]] = {}
    calls = 0

    def ask(directions: Sequence[Vector]) -> None:
        nonlocal calls
        todo = [d for d in dict.fromkeys(directions) if d not in answers]
        queries = [generic_query(d, bound, rng) for d in todo]
        with ThreadPoolExecutor(max_workers=max(1, workers)) as pool:
            verts = list(pool.map(lambda q: vertex_oracle(mdl, q[0]), queries))
        calls += len(todo)
        for d, q, v in zip(todo, queries, verts, strict=True):
            if sum(v) != bound:
                raise MethodError(f"internal: a Chow point of {mdl.name} sums to {sum(v)}")
            answers[d] = (q, v)

    def orbit(points: Iterable[Vector]) -> set[Vector]:
        return {_act(g, v) for v in points for g in group}

    # Saturation: random directions until ``patience`` in a row find no new orbit of
    # vertices (intermediate hulls of a few vertices have far more facets than Ch(X)).
    found: set[Vector] = set()
    since_new = 0
    sampled = 0
    while sampled < max(start, 1) or (since_new < patience and sampled < max_start):
        block = [
            _canonical_direction([rng.randrange(1, 10**6) for _ in range(n)]) for _ in range(200)
        ]
        ask(block)
        sampled += len(block)
        fresh = {min(_act(g, answers[d][1]) for g in group) for d in block} - found
        since_new = 0 if fresh else since_new + len(block)
        found |= fresh
    if log:
        log(f"{mdl.name}: saturation: {sampled} random directions, {len(found)} vertex orbits")
    points = orbit(found)
    rounds = 0
    while True:
        rounds += 1
        hull = _hull(points)
        directions: list[tuple[str, Vector]] = [
            ("facet", _canonical_direction(a)) for a, _ in hull.facets
        ]
        for e, _ in hull.equations:
            for sign in (1, -1):
                d = _canonical_direction([sign * x for x in e])
                if any(d):
                    directions.append(("equation", d))
        open_dirs = [d for _, d in directions if d not in answers]
        reps = list({min(_canonical_direction(_act(g, d)) for g in group): d for d in open_dirs})
        phase = "growth"
        if reps:
            chosen = rng.sample(reps, min(len(reps), batch))
            ask(chosen)
        offset = _offsets([d for _, d in directions], hull.vertices)
        beyond = {
            answers[d][1]
            for _, d in directions
            if d in answers and _dot(d, answers[d][1]) > offset[d]
        }
        if not beyond and open_dirs:
            phase = "check"
            ask(open_dirs)
            beyond = {answers[d][1] for d in open_dirs if _dot(d, answers[d][1]) > offset[d]}
        if log:
            log(
                f"{mdl.name}: round {rounds} ({phase}): {len(hull.vertices)} vertices, "
                f"{len(hull.facets)} facets, dim {hull.rank - 1}, {len(beyond)} new, "
                f"{calls} oracle calls, {time.perf_counter() - t0:.1f}s"
            )
        if not beyond:
            break
        points |= orbit(beyond)
    entries = []
    for kind, d in directions:
        (q, k, delta), v = answers[d]
        entries.append(CertificateEntry(kind, d, offset[d], q, v, k, delta))
    seconds = time.perf_counter() - t0
    from tropdeg import __version__

    return ChowPolytope(
        model=mdl.name,
        variables=mdl.variables,
        vertices=tuple(hull.vertices),
        dim=hull.rank - 1,
        f_vector=_f_vector(hull.vertices),
        facets=tuple(_rehomed(hull)),
        equations=tuple(hull.equations),
        certificate=tuple(dict.fromkeys(entries)),
        provenance={
            "tropdeg": __version__,
            "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
            "seed": seed,
            "random_directions": sampled,
            "patience": patience,
            "batch": batch,
            "symmetry_group_order": len(group),
            "oracle_calls": calls,
            "rounds": rounds,
            "seconds": round(seconds, 2),
            "oracle": "Chow point of in_{-u}(X), gfan _buchberger -w -r (tropdeg.chow)",
            "hull": "PyNormaliz",
            "ideal_hash": mdl.ideal_hash(),
        },
    )


def _rehomed(hull: _Hull) -> list[tuple[Vector, int]]:
    """Facets a·x ≤ h with a in canonical form (mod 1, min 0, primitive) and h recomputed."""
    dirs = [_canonical_direction(a) for a, _ in hull.facets]
    offset = _offsets(dirs, hull.vertices)
    return [(d, offset[d]) for d in dirs]


def _offsets(directions: Sequence[Vector], vertices: Sequence[Vector]) -> dict[Vector, int]:
    """max over the vertices of d·v for each direction d (numpy, exact in int64 here)."""
    import numpy as np

    dirs = list(dict.fromkeys(directions))
    if not dirs:
        return {}
    a = np.array(dirs, dtype=np.int64)
    v = np.array(vertices, dtype=np.int64)
    if np.abs(a).max() * np.abs(v).max() * a.shape[1] >= 2**62:
        return {d: max(_dot(d, w) for w in vertices) for d in dirs}
    best = (a @ v.T).max(axis=1)
    return {d: int(h) for d, h in zip(dirs, best, strict=True)}


def verify_certificate(
    polytope: ChowPolytope,
    model: Model | None = None,
    *,
    sample: int | None = None,
    seed: int = 0,
    requery: bool = True,
    check_hull: bool = True,
) -> int:
    """Re-check the completeness certificate; return the number of oracle calls made.

    Pure arithmetic, for every entry: all vertices satisfy normal·x ≤ offset, the answer lies
    on it (normal·v = offset), the query is faithful to the normal (:func:`query_is_faithful`),
    every facet and both sides of every nontrivial equation have an entry.  With ``requery``,
    the oracle is asked again (all entries, or a seeded sample of ``sample`` of them) and must
    return the stored answer.  With ``check_hull`` (about 2 minutes for E's 7596 vertices),
    PyNormaliz recomputes conv(vertices) and its facets must be the stored ones.  Raises
    :class:`MethodError` on the first failure.
    """
    mdl = model or builtin_model(polytope.model)
    bound = polytope.coordinate_sum
    verts = polytope.vertices
    vset = set(verts)
    covered = set()
    for c in polytope.certificate:
        if max(_dot(c.normal, v) for v in verts) != c.offset:
            raise MethodError(f"{polytope.model}: {c.normal} is not supported at {c.offset}")
        if _dot(c.normal, c.vertex) != c.offset or c.vertex not in vset:
            raise MethodError(f"{polytope.model}: the answer for {c.normal} is off the face")
        if not query_is_faithful(c, bound):
            raise MethodError(f"{polytope.model}: the query for {c.normal} is not faithful")
        covered.add(c.normal)
    needed = {a for a, _ in polytope.facets}
    for e, _ in polytope.equations:
        for sign in (1, -1):
            d = _canonical_direction([sign * x for x in e])
            if any(d):
                needed.add(d)
    if not needed <= covered:
        raise MethodError(
            f"{polytope.model}: {len(needed - covered)} directions lack a certificate"
        )
    hull = _hull(verts) if check_hull else None
    if hull is not None and (
        len(hull.vertices) != len(verts) or len(hull.facets) != len(polytope.facets)
    ):
        raise MethodError(f"{polytope.model}: the stored vertices and facets do not match the hull")
    if not requery:
        return 0
    entries = list(polytope.certificate)
    if sample is not None and sample < len(entries):
        entries = random.Random(seed).sample(entries, sample)
    with ThreadPoolExecutor(max_workers=2) as pool:
        got = list(pool.map(lambda c: vertex_oracle(mdl, c.query), entries))
    for c, v in zip(entries, got, strict=True):
        if v != c.vertex:
            raise MethodError(f"{polytope.model}: the oracle now answers {v} for {c.normal}")
    return len(entries)


def write_chow_polytope(polytope: ChowPolytope, path: Path | None = None) -> Path:
    """Write the cache file atomically (temporary file in the same folder, then rename)."""
    from tropdeg.cache import atomic_write_bytes

    target = path or DATA_DIR / f"chow_{polytope.model}.json"
    text = json.dumps(polytope.to_json(), indent=1, sort_keys=False) + "\n"
    atomic_write_bytes(Path(target), text.encode("utf-8"))
    return Path(target)


# ============================================================================================
# Families and landscapes
# ============================================================================================

Affine = tuple[int, int, int]  # c0 + cp·p + cq·q
_AFFINE_TERM = re.compile(r"([+-]?)\s*(\d*)\s*\*?\s*([pq]?)")


def parse_affine(value: object) -> Affine:
    """An integer affine function of p, q: an int, or a string such as ``"2p - q + 1"``.

    >>> parse_affine("2p - q + 1"), parse_affine(3), parse_affine("p+q")
    ((1, 2, -1), (3, 0, 0), (0, 1, 1))
    """
    if isinstance(value, int) and not isinstance(value, bool):
        return (value, 0, 0)
    if not isinstance(value, str) or not value.strip():
        raise ConfigError(f"an exponent must be an integer or an affine expression, not {value!r}")
    text = value.replace(" ", "")
    coeffs = [0, 0, 0]
    pos = 0
    while pos < len(text):
        m = _AFFINE_TERM.match(text, pos)
        if m is None or m.end() == pos or not (m.group(2) or m.group(3)):
            raise ConfigError(f"cannot read the affine expression {value!r} (use e.g. '2p-q+1')")
        if pos > 0 and not m.group(1):
            raise ConfigError(f"cannot read the affine expression {value!r} (missing + or -)")
        c = int(m.group(2) or 1) * (-1 if m.group(1) == "-" else 1)
        coeffs[{"": 0, "p": 1, "q": 2}[m.group(3)]] += c
        pos = m.end()
    return (coeffs[0], coeffs[1], coeffs[2])


def _eval(a: Affine, p: int, q: int) -> int:
    return a[0] + a[1] * p + a[2] * q


def _show_affine(a: Affine) -> str:
    """``2p - q + 1`` for (1, 2, -1); ``0`` for (0, 0, 0).

    >>> _show_affine((1, 2, -1)), _show_affine((-3, 0, 1)), _show_affine((0, 0, 0))
    ('2p - q + 1', 'q - 3', '0')
    """
    terms = [(a[1], "p"), (a[2], "q"), (a[0], "")]
    out = ""
    for c, name in terms:
        if not c:
            continue
        mag = "" if abs(c) == 1 and name else str(abs(c))
        if not out:
            out = f"{'-' if c < 0 else ''}{mag}{name}"
        else:
            out += f" {'-' if c < 0 else '+'} {mag}{name}"
    return out or "0"


@dataclass(frozen=True)
class Family:
    """A configuration whose exponents are integer affine functions of (p, q).

    JSON (or a dict), one of

    * ``{"u": {"x13": "p", "x23": "p", "x31": "q", "x32": "q", "x33": "p+q"}}`` — one parameter
      with initial segments, u(p, q) = u0 + p·a + q·b (missing coordinates get 0; a list in
      coordinate order works too);
    * ``{"parameters": ["l1", "l2"], "sets": {"x13": [[0, 0], ["p", 0]], ...}}`` — exponent sets
      whose entries are affine in (p, q); vectors that coincide at some (p, q) are merged.
    """

    coordinates: tuple[str, ...]
    u: tuple[Affine, ...] | None = None
    sets: tuple[tuple[tuple[Affine, ...], ...], ...] | None = None
    parameters: tuple[str, ...] | None = None

    @property
    def is_one_parameter(self) -> bool:
        return self.u is not None

    def vector(self, p: int, q: int) -> Vector:
        """u(p, q) for a one-parameter family of initial segments."""
        if self.u is None:
            raise ConfigError("this family has exponent sets, not one-parameter initial segments")
        return tuple(_eval(a, p, q) for a in self.u)

    def directions(self) -> tuple[Vector, Vector, Vector]:
        """(u0, a, b) with u(p, q) = u0 + p·a + q·b (one-parameter families)."""
        if self.u is None:
            raise ConfigError("this family has exponent sets, not one-parameter initial segments")
        return tuple(tuple(a[k] for a in self.u) for k in range(3))  # type: ignore[return-value]

    def at(self, p: int, q: int) -> Configuration:
        """The configuration u(p, q); a ConfigError if an exponent is negative."""
        if self.u is not None:
            vec = self.vector(p, q)
            if min(vec) < 0:
                raise ConfigError(f"u({p}, {q}) = {list(vec)} has a negative entry")
            return parse_configuration({"u": list(vec)}, self.coordinates)
        assert self.sets is not None
        sets: dict[str, list[list[int]]] = {}
        for name, vecs in zip(self.coordinates, self.sets, strict=True):
            values = [tuple(_eval(a, p, q) for a in vec) for vec in vecs]
            if any(x < 0 for v in values for x in v):
                raise ConfigError(f"the set of {name} at ({p}, {q}) has a negative exponent")
            sets[name] = [list(v) for v in dict.fromkeys(values)]
        obj: dict[str, Any] = {"sets": sets}
        if self.parameters is not None:
            obj["parameters"] = list(self.parameters)
        return parse_configuration(obj, self.coordinates)

    def to_json(self) -> dict[str, Any]:
        if self.u is not None:
            return {
                "u": {
                    c: _show_affine(a)
                    for c, a in zip(self.coordinates, self.u, strict=True)
                    if any(a)
                }
            }
        assert self.sets is not None
        out: dict[str, Any] = {
            "sets": {
                c: [[_show_affine(a) for a in vec] for vec in vecs]
                for c, vecs in zip(self.coordinates, self.sets, strict=True)
            }
        }
        if self.parameters is not None:
            out["parameters"] = list(self.parameters)
        return out


def parse_family(obj: object, coordinates: Sequence[str]) -> Family:
    """A :class:`Family` from its JSON form (see there)."""
    coords = tuple(coordinates)
    if isinstance(obj, Family):
        return obj
    if not isinstance(obj, Mapping):
        raise ConfigError("a family is a JSON object with 'u' or 'sets'")
    unknown = set(obj) - {"u", "sets", "parameters", "description"}
    if unknown or ("u" in obj) == ("sets" in obj):
        raise ConfigError("a family has exactly one of 'u' and 'sets' (and optional 'parameters')")
    if "u" in obj:
        raw = obj["u"]
        if isinstance(raw, Mapping):
            bad = set(raw) - set(coords)
            if bad:
                raise ConfigError(f"unknown coordinates {sorted(bad)} in the family")
            u = tuple(parse_affine(raw.get(c, 0)) for c in coords)
        elif isinstance(raw, Sequence) and not isinstance(raw, str) and len(raw) == len(coords):
            u = tuple(parse_affine(x) for x in raw)
        else:
            raise ConfigError(f"'u' must map coordinates to expressions or list {len(coords)}")
        return Family(coords, u=u)
    raw_sets = obj["sets"]
    if not isinstance(raw_sets, Mapping) or set(raw_sets) - set(coords):
        raise ConfigError("'sets' must map coordinates of the model to lists of vectors")
    lengths = {len(v) for vecs in raw_sets.values() for v in vecs}
    if len(lengths) != 1:
        raise ConfigError("all exponent vectors of a family must have the same length")
    (r,) = lengths
    sets = tuple(
        tuple(tuple(parse_affine(x) for x in v) for v in raw_sets.get(c, [[0] * r])) for c in coords
    )
    params = obj.get("parameters")
    return Family(coords, sets=sets, parameters=tuple(params) if params is not None else None)


@dataclass(frozen=True)
class Piece:
    """A region of the grid where deg = α + β·p + γ·q.

    ``points`` are all grid points where the formula gives the degree (closed regions, so a
    boundary point may lie in two pieces).  ``inequalities`` (c0, cp, cq), meaning
    c0 + cp·p + cq·q ≥ 0, certify the region when known (one-parameter families, from Ch(X));
    ``vertex`` is then a vertex of Ch(X) where u(p, q) is maximal on the piece.  ``terms`` are
    the (cone, T, m_σ, |det|) certificate terms of ``representative`` (Corollary 4.5).
    """

    alpha: Fraction
    beta: Fraction
    gamma: Fraction
    points: tuple[tuple[int, int], ...]
    representative: tuple[int, int]
    inequalities: tuple[Affine, ...] | None = None
    vertex: Vector | None = None
    terms: tuple[dict[str, Any], ...] = ()

    @property
    def formula(self) -> str:
        return f"deg = {_coef(self.alpha)} + {_coef(self.beta)}·p + {_coef(self.gamma)}·q"

    def __call__(self, p: int, q: int) -> Fraction:
        return self.alpha + self.beta * p + self.gamma * q

    def region(self) -> str:
        """The certified region as text, e.g. ``p - q ≥ 0, q ≥ 1``; else the point count."""
        if self.inequalities is None:
            return f"{len(self.points)} grid points"
        return ", ".join(_show_inequality(c) for c in self.inequalities)

    def to_json(self) -> dict[str, Any]:
        return {
            "formula": self.formula,
            "alpha": str(self.alpha),
            "beta": str(self.beta),
            "gamma": str(self.gamma),
            "region": self.region(),
            "inequalities": None
            if self.inequalities is None
            else [list(c) for c in self.inequalities],
            "vertex": None if self.vertex is None else list(self.vertex),
            "representative": list(self.representative),
            "points": [list(x) for x in self.points],
            "terms": list(self.terms),
        }


def _show_inequality(c: Affine) -> str:
    """c0 + cp·p + cq·q ≥ 0 as ``p - q ≥ 0`` or ``p ≤ 2`` (fewest minus signs in front)."""
    lin = (0, c[1], c[2])
    if c[1] <= 0 and c[2] <= 0:
        return f"{_show_affine((0, -c[1], -c[2]))} ≤ {c[0]}"
    if c[1] < 0 < c[2]:  # write q - p rather than -p + q
        return f"{_show_affine((0, 0, c[2]))} - {_show_affine((0, -c[1], 0))} ≥ {-c[0]}"
    return f"{_show_affine(lin)} ≥ {-c[0]}"


def _coef(x: Fraction) -> str:
    return str(x) if x.denominator == 1 else f"({x})"


@dataclass(frozen=True)
class Landscape:
    """deg X_[u(p, q)] over a grid and its affine pieces."""

    model: str
    family: Family
    degrees: dict[tuple[int, int], int]
    pieces: tuple[Piece, ...]
    unresolved: tuple[tuple[int, int], ...]  # grid points no full-triangle piece explains
    method: str
    seconds: float
    terms: dict[tuple[int, int], tuple[dict[str, Any], ...]] = field(
        default_factory=dict, repr=False
    )

    def piece_at(self, p: int, q: int) -> Piece | None:
        for piece in self.pieces:
            if (p, q) in piece.points:
                return piece
        return None

    def to_json(self) -> dict[str, Any]:
        return {
            "model": self.model,
            "family": self.family.to_json(),
            "method": self.method,
            "seconds": round(self.seconds, 3),
            "grid": [[p, q, d] for (p, q), d in sorted(self.degrees.items())],
            "pieces": [piece.to_json() for piece in self.pieces],
            "unresolved": [list(x) for x in self.unresolved],
        }

    def table(self) -> str:
        """The pieces as lines ``deg = α + β·p + γ·q   on <region>``."""
        return "\n".join(f"{piece.formula:32s} on {piece.region()}" for piece in self.pieces)


def _grid_points(grid: object) -> list[tuple[int, int]]:
    """A pair of ranges (their product) or an iterable of points (p, q)."""
    if isinstance(grid, tuple) and len(grid) == 2 and all(isinstance(g, range) for g in grid):
        return list(product(grid[0], grid[1]))
    if not isinstance(grid, Iterable):
        raise ConfigError("a grid is a pair of ranges or a list of points (p, q)")
    pts = []
    for item in grid:
        p, q = item
        pts.append((int(p), int(q)))
    return list(dict.fromkeys(pts))


def _ignore_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _degree_task(
    args: tuple[Any, Family, int, int, str],
) -> tuple[int, int, int, tuple[dict[str, Any], ...]]:
    model, family, p, q, method = args
    import tropdeg

    result = tropdeg.degree(model, family.at(p, q), method=method, seeds=(1,))
    terms: tuple[dict[str, Any], ...] = ()
    if result.counts:
        terms = tuple(
            {"cone": t.cone, "T": list(t.rows), "multiplicity": t.multiplicity, "det": t.det}
            for t in result.counts[0].terms
        )
    return p, q, result.degree, terms


class _Progress:
    """A one-line progress bar on stderr."""

    def __init__(self, total: int, label: str, enabled: bool) -> None:
        self.total, self.label, self.enabled = total, label, enabled
        self.done = 0
        self.t0 = time.perf_counter()

    def step(self) -> None:
        self.done += 1
        if self.enabled:
            width = 30
            filled = width * self.done // max(1, self.total)
            bar = "#" * filled + "." * (width - filled)
            sys.stderr.write(
                f"\r{self.label} [{bar}] {self.done}/{self.total} "
                f"{time.perf_counter() - self.t0:.1f}s"
            )
            sys.stderr.flush()

    def close(self, note: str = "") -> None:
        if self.enabled:
            sys.stderr.write(f"{' ' + note if note else ''}\n")
            sys.stderr.flush()


def _sweep(
    model: str | Model,
    family: Family,
    points: Sequence[tuple[int, int]],
    method: str,
    workers: int,
    progress: bool,
) -> tuple[dict[tuple[int, int], int], dict[tuple[int, int], tuple[dict[str, Any], ...]]]:
    name = model if isinstance(model, str) else model.name
    bar = _Progress(len(points), f"landscape {name}", progress)
    degrees: dict[tuple[int, int], int] = {}
    terms: dict[tuple[int, int], tuple[dict[str, Any], ...]] = {}
    tasks = [(model, family, p, q, method) for p, q in points]
    if method == "support":
        poly = chow_polytope(name)
        for p, q in points:
            degrees[(p, q)] = support(poly, family.vector(p, q))
            bar.step()
        bar.close()
        return degrees, terms
    if workers <= 1:
        try:
            for task in tasks:
                p, q, d, t = _degree_task(task)
                degrees[(p, q)], terms[(p, q)] = d, t
                bar.step()
        except KeyboardInterrupt:
            bar.close("interrupted")
            raise
        bar.close()
        return degrees, terms
    ctx = multiprocessing.get_context("fork" if sys.platform != "win32" else "spawn")
    pool = ctx.Pool(workers, initializer=_ignore_sigint)
    try:
        chunk = max(1, len(tasks) // (8 * workers))
        for p, q, d, t in pool.imap_unordered(_degree_task, tasks, chunksize=chunk):
            degrees[(p, q)], terms[(p, q)] = d, t
            bar.step()
        pool.close()
    except KeyboardInterrupt:
        pool.terminate()
        bar.close("interrupted")
        raise
    except BaseException:
        pool.terminate()
        bar.close("failed")
        raise
    finally:
        pool.join()
    bar.close()
    return degrees, terms


def _triangles(points: Iterable[tuple[int, int]]) -> list[tuple[tuple[int, int], ...]]:
    """The two triangles of every cell of the grid spanned by consecutive p and q values."""
    pts = set(points)
    ps = sorted({p for p, _ in pts})
    qs = sorted({q for _, q in pts})
    out: list[tuple[tuple[int, int], ...]] = []
    for p0, p1 in pairwise(ps):
        for q0, q1 in pairwise(qs):
            for tri in (((p0, q0), (p1, q0), (p0, q1)), ((p1, q1), (p0, q1), (p1, q0))):
                if all(t in pts for t in tri):
                    out.append(tri)
    return out


def _interpolate(tri: Sequence[tuple[int, int]], values: Sequence[int]) -> tuple[Fraction, ...]:
    """(α, β, γ) of the affine function through three grid points."""
    (p0, q0), (p1, q1), (p2, q2) = tri
    f0, f1, f2 = (Fraction(v) for v in values)
    det = (p1 - p0) * (q2 - q0) - (p2 - p0) * (q1 - q0)
    beta = ((f1 - f0) * (q2 - q0) - (f2 - f0) * (q1 - q0)) / det
    gamma = ((p1 - p0) * (f2 - f0) - (p2 - p0) * (f1 - f0)) / det
    return (f0 - beta * p0 - gamma * q0, beta, gamma)


def fit_pieces(
    degrees: Mapping[tuple[int, int], int],
) -> tuple[list[tuple[tuple[Fraction, ...], tuple[tuple[int, int], ...]]], list[tuple[int, int]]]:
    """Split a grid function into affine pieces: [(α, β, γ), points], and unexplained points.

    Candidates are the affine interpolants of the grid's cells' triangles; a candidate's
    region is every grid point where it gives the degree.  Candidates are taken in the order
    of the number of triangles they interpolate (then region size), each if it explains a
    point not yet explained.  A triangle straddling two pieces yields an interpolant that
    holds on few triangles, so it comes late and is usually not needed.  This is a heuristic:
    a piece too thin to contain a triangle of the grid is missed (its points are then
    explained by a straddling interpolant, or listed as unresolved).
    """
    candidates: dict[tuple[Fraction, ...], set[tuple[int, int]]] = {}
    triangles: dict[tuple[Fraction, ...], int] = {}
    for tri in _triangles(degrees):
        coeffs = _interpolate(tri, [degrees[t] for t in tri])
        triangles[coeffs] = triangles.get(coeffs, 0) + 1
        if coeffs not in candidates:
            a, b, c = coeffs
            candidates[coeffs] = {x for x, d in degrees.items() if a + b * x[0] + c * x[1] == d}
    explained: set[tuple[int, int]] = set()
    for pts in candidates.values():
        explained |= pts
    chosen = []
    covered: set[tuple[int, int]] = set()
    order = sorted(candidates, key=lambda k: (-triangles[k], -len(candidates[k]), k))
    for coeffs in order:
        pts = candidates[coeffs]
        if pts - covered:
            chosen.append((coeffs, tuple(sorted(pts))))
            covered |= pts
    unresolved = sorted(set(degrees) - explained)
    return chosen, unresolved


def certified_pieces(
    polytope: ChowPolytope, family: Family
) -> list[tuple[tuple[int, int, int], tuple[Affine, ...], Vector]]:
    """The exact pieces of p, q ↦ support(Ch(X), u0 + p·a + q·b) on {u(p, q) ≥ 0}.

    Each vertex v gives f_v = (u0·v) + (a·v)·p + (b·v)·q; the degree is max_v f_v, and the
    piece of f is {f − g ≥ 0 for all other g} ∩ {u(p, q) ≥ 0}.  Returns, for each f with a
    two-dimensional piece: its coefficients, the irredundant inequalities (c0, cp, cq) and
    one vertex giving f.
    """
    import PyNormaliz

    u0, a, b = family.directions()
    forms: dict[tuple[int, int, int], Vector] = {}
    for v in polytope.vertices:
        forms.setdefault((_dot(u0, v), _dot(a, v), _dot(b, v)), v)
    out: list[tuple[tuple[int, int, int], tuple[Affine, ...], Vector]] = []
    domain = [(u0[j], a[j], b[j]) for j in range(len(u0)) if any((u0[j], a[j], b[j]))]
    for f, v in forms.items():
        ineqs = [(f[0] - g[0], f[1] - g[1], f[2] - g[2]) for g in forms if g != f] + domain
        rows = [[c[1], c[2], c[0]] for c in ineqs if any(c)]
        if any(c[0] < 0 for c in ineqs if not c[1] and not c[2]):
            continue
        cone = PyNormaliz.Cone(inhom_inequalities=rows) if rows else None
        if cone is None:
            out.append((f, (), v))
            continue
        if cone.AffineDim() < 2:
            continue
        support_rows = [r for r in cone.SupportHyperplanes() if r[:2] != [0, 0]]
        out.append((f, tuple(sorted((r[2], r[0], r[1]) for r in support_rows)), v))
    return out


def landscape(
    model: str | Model,
    family: Family | Mapping[str, Any],
    grid: object,
    *,
    method: str = "tropical",
    workers: int | None = None,
    progress: bool | None = None,
) -> Landscape:
    """deg X_[u(p, q)] over a grid, split into affine pieces ``deg = α + β·p + γ·q``.

    ``grid`` is a pair of ranges (their product) or an iterable of points (p, q).  ``method``
    is passed to :func:`tropdeg.degree` ("tropical" or "chow"), or is "support" to evaluate
    the cached Chow polytope (built-in models, one-parameter families).  The sweep runs on
    ``workers`` processes (default: min(2, CPUs)) with a progress bar on stderr (default: when
    stderr is a terminal); Ctrl-C terminates the pool and re-raises KeyboardInterrupt.

    For one-parameter families of a built-in model with a cached Chow polytope, every fitted
    piece is matched with an exact piece of :func:`certified_pieces` (a mismatch raises
    MethodError), and gets its inequalities and vertex.  Grid points where the family distorts
    no coordinate (such as p = q = 0 for u = (…, p, …, q, …)) are left out.
    """
    t0 = time.perf_counter()
    mdl = builtin_model(model) if isinstance(model, str) else model
    fam = parse_family(family, mdl.variables)
    # validate every point before starting the pool; a point where no coordinate is
    # distorted at all has dim X_[u] < dim X + r and is left out of the landscape
    points = [pt for pt in _grid_points(grid) if any(any(a) for a in fam.at(*pt).exponents)]
    if not points:
        raise ConfigError("the family distorts no coordinate at any grid point")
    if method == "support" and not fam.is_one_parameter:
        raise MethodError("method 'support' needs a one-parameter family of initial segments")
    workers = workers if workers is not None else min(2, os.cpu_count() or 1)
    show = sys.stderr.isatty() if progress is None else progress
    spec: str | Model = model if isinstance(model, str) else mdl
    degrees, terms = _sweep(spec, fam, points, method, workers, show)
    poly: ChowPolytope | None = None
    if fam.is_one_parameter:
        try:
            poly = chow_polytope(mdl.name)
        except TropdegError:
            poly = None
        if poly is not None and poly.variables != mdl.variables:
            poly = None
    pieces = []
    unresolved: list[tuple[int, int]] = []
    if poly is not None:
        # Exact pieces from Ch(X); the computed degrees must be the support function.
        for (p, q), d in degrees.items():
            if support(poly, fam.vector(p, q)) != d:
                raise MethodError(f"{mdl.name}: deg at ({p}, {q}) is {d}, not the support of Ch(X)")
        for f, ineq, vertex in certified_pieces(poly, fam):
            pts = tuple(sorted(x for x, d in degrees.items() if _eval(f, *x) == d))
            if not pts:
                continue
            rep = pts[len(pts) // 2]
            pieces.append(
                Piece(
                    Fraction(f[0]),
                    Fraction(f[1]),
                    Fraction(f[2]),
                    pts,
                    rep,
                    inequalities=ineq,
                    vertex=vertex,
                    terms=terms.get(rep, ()),
                )
            )
        pieces.sort(key=lambda pc: (-len(pc.points), pc.beta, pc.gamma))
    else:
        fitted, unresolved = fit_pieces(degrees)
        for coeffs, pts in fitted:
            rep = pts[len(pts) // 2]
            alpha, beta, gamma = coeffs
            pieces.append(Piece(alpha, beta, gamma, pts, rep, terms=terms.get(rep, ())))
    name = mdl.name
    return Landscape(
        name,
        fam,
        dict(sorted(degrees.items())),
        tuple(pieces),
        tuple(unresolved),
        method,
        time.perf_counter() - t0,
        terms,
    )
