"""Chow polytopes (Theorem 3.2) and degree landscapes (Corollary 4.5): tropdeg.chambers."""

from __future__ import annotations

import random
from itertools import permutations

import pytest

import tropdeg
from tropdeg.algebra.chow import hypersurface_degree
from tropdeg.chambers.landscape import (
    Piece,
    certified_pieces,
    fit_pieces,
    landscape,
    parse_affine,
    parse_family,
)
from tropdeg.chambers.polytope import DATA_DIR, chow_polytope, support, verify_certificate
from tropdeg.errors import CacheError, ConfigError
from tropdeg.models.model import MATRIX_VARIABLES, builtin_model

MODELS = ["F", "E", "G", "Gp", "Gpp"]
# Both cameras distorted: the right camera's columns by p, the left camera's rows by q.
CAMERAS = {"u": {"x13": "p", "x23": "p", "x31": "q", "x32": "q", "x33": "p+q"}}


def _polytope(name: str):
    """The cached Ch(X); E's is not cached yet (its hull is too large so far, see the README)."""
    try:
        return chow_polytope(name)
    except CacheError:
        pytest.skip(f"no cached Chow polytope for {name}")


def _random_u(rng: random.Random) -> list[int]:
    u = [rng.choice((0, 0, 1, 1, 2, 3)) for _ in range(9)]
    if not any(u):
        u[rng.randrange(9)] = 1
    return u


# ------------------------------------------------------------------------- the cache


@pytest.mark.parametrize("name", MODELS)
def test_cached_polytope_is_consistent(name):
    poly = _polytope(name)
    model = builtin_model(name)
    assert poly.model == model.name and poly.variables == model.variables
    assert poly.provenance["ideal_hash"] == model.ideal_hash()
    for key in ("tropdeg", "date", "seed", "oracle_calls", "seconds"):
        assert key in poly.provenance
    # Σ_j w_j = deg(X)·(dim X + 1) on Ch(X); dim Ch(X) ≤ 8
    assert {sum(v) for v in poly.vertices} == {model.degree * (model.dim + 1)}
    assert poly.dim <= 8 and len(poly.f_vector) == poly.dim
    assert poly.f_vector[0] == len(poly.vertices)
    assert poly.f_vector[-1] == len(poly.facets)
    # Euler–Poincaré: Σ (−1)^i f_i = 1 − (−1)^d
    assert sum((-1) ** i * f for i, f in enumerate(poly.f_vector)) == 1 - (-1) ** poly.dim


@pytest.mark.gfan
@pytest.mark.parametrize("name", ["F", "Gp"])
def test_certificate_rechecked_on_every_facet(name):
    poly = chow_polytope(name)
    calls = verify_certificate(poly)
    assert calls == len(poly.certificate) >= len(poly.facets)


@pytest.mark.gfan
@pytest.mark.parametrize("name", ["E", "G", "Gpp"])
def test_certificate_rechecked_on_a_sample(name):
    """All entries are checked arithmetically; 60 of them are re-queried.

    E's hull (7596 vertices in dimension 8) is not recomputed here: that takes minutes.
    """
    poly = _polytope(name)
    calls = verify_certificate(poly, sample=60, seed=7, check_hull=name != "E")
    assert calls == min(60, len(poly.certificate))


def test_certificate_catches_a_missing_vertex():
    poly = chow_polytope("F")
    from dataclasses import replace

    broken = replace(poly, vertices=poly.vertices[1:])
    with pytest.raises(tropdeg.TropdegError):
        verify_certificate(broken, requery=False)


def test_certificate_refuses_a_supporting_hyperplane_in_place_of_a_facet():
    """A forged file: one facet replaced by a hyperplane that supports Ch(F) in a smaller face,
    with a certificate entry as the oracle would give it; only the facet *set* can tell."""
    from dataclasses import replace

    from tropdeg.chambers.polytope import CertificateEntry, _canonical_direction, generic_query

    poly = chow_polytope("F")
    (a1, _), (a2, _) = poly.facets[0], poly.facets[1]
    forged = _canonical_direction([x + y for x, y in zip(a1, a2, strict=True)])
    assert forged not in {a for a, _ in poly.facets}
    offset = max(sum(x * y for x, y in zip(forged, v, strict=True)) for v in poly.vertices)
    vertex = next(
        v for v in poly.vertices if sum(x * y for x, y in zip(forged, v, strict=True)) == offset
    )
    query, scale, delta = generic_query(forged, poly.coordinate_sum, random.Random(0))
    entry = CertificateEntry("facet", forged, offset, query, vertex, scale, delta)
    broken = replace(
        poly,
        facets=((forged, offset), *poly.facets[1:]),
        certificate=(*poly.certificate, entry),
    )
    verify_certificate(poly, requery=False)  # the real one passes
    with pytest.raises(tropdeg.TropdegError, match="facets"):
        verify_certificate(broken, requery=False)


# ----------------------------------------------------------- Theorem 3.2: two ways


@pytest.mark.gfan
@pytest.mark.parametrize("name", MODELS)
def test_support_function_is_the_degree(name):
    """50 seeded random one-parameter configurations: support(Ch(X), u) = deg X_[u]."""
    poly = _polytope(name)
    rng = random.Random(f"chambers-{name}")
    for _ in range(50):
        u = _random_u(rng)
        assert support(poly, u) == tropdeg.degree(name, {"u": u}, seeds=(1,)).degree, u


def test_table_1_from_the_polytopes():
    u, v = [0, 0, 1, 0, 0, 1, 1, 1, 2], [0, 0, 1, 0, 0, 1, 0, 0, 1]
    expected = {"F": (16, 8), "E": (52, 26), "G": (68, 37), "Gp": (42, 23), "Gpp": (42, 19)}
    # Table 1 with the Errata (README): G'_[v] = 23, G''_[v] = 19
    for name, (du, dv) in expected.items():
        if name == "E" and not (DATA_DIR / "chow_E.json").exists():
            continue
        poly = chow_polytope(name)
        assert (support(poly, u), support(poly, v)) == (du, dv)


def test_F_is_d_times_ones_minus_the_newton_polytope_of_det():
    """Example 3.4: Ch(V(ψ)) = d·1 − Newt(ψ); for det, 3·1 − the Birkhoff polytope B_3."""
    poly = chow_polytope("F")
    (psi,) = builtin_model("F").sympy_polys()
    newton = {tuple(3 - e for e in m) for m in psi.monoms()}
    assert set(poly.vertices) == newton
    birkhoff = {
        tuple(3 - (1 if sigma[i] == j else 0) for i in range(3) for j in range(3))
        for sigma in permutations(range(3))
    }
    assert newton == birkhoff
    assert poly.f_vector == (6, 15, 18, 9)  # B_3: 6 vertices, 9 facets x_ij ≥ 0
    rng = random.Random("F-newton")
    for _ in range(50):
        u = _random_u(rng)
        assert support(poly, u) == hypersurface_degree(builtin_model("F"), u)


def test_symmetric_models_have_equal_polytopes_up_to_transpose():
    """G'' is the transpose of G': Ch(G'') = transpose of Ch(G')."""

    def transpose(v):
        return tuple(v[3 * j + i] for i in range(3) for j in range(3))

    gp, gpp = chow_polytope("Gp"), chow_polytope("Gpp")
    assert {transpose(v) for v in gp.vertices} == set(gpp.vertices)


# ------------------------------------------------------------------- families


def test_affine_expressions():
    assert parse_affine("2p - q + 1") == (1, 2, -1)
    assert parse_affine("-p") == (0, -1, 0)
    assert parse_affine("p+q") == (0, 1, 1)
    assert parse_affine(4) == (4, 0, 0)
    for bad in ("p*q", "2x", "", "p q", 1.5):
        with pytest.raises(ConfigError):
            parse_affine(bad)


def test_family_evaluates_to_configurations():
    fam = parse_family(CAMERAS, MATRIX_VARIABLES)
    assert fam.vector(1, 1) == (0, 0, 1, 0, 0, 1, 1, 1, 2)
    assert fam.vector(1, 0) == (0, 0, 1, 0, 0, 1, 0, 0, 1)
    assert fam.at(1, 1).initial_segment_vector() == (0, 0, 1, 0, 0, 1, 1, 1, 2)
    with pytest.raises(ConfigError, match="negative"):
        parse_family({"u": {"x11": "p-1"}}, MATRIX_VARIABLES).at(0, 0)
    sets = parse_family(
        {"sets": {"x13": [[0, 0], ["p", 0]], "x33": [[0, 0], [0, "q"]]}}, MATRIX_VARIABLES
    )
    assert not sets.is_one_parameter
    cfg = sets.at(0, 2)  # (p, 0) coincides with (0, 0) at p = 0 and is merged
    assert cfg.r == 2 and cfg.N == 9  # 10 distorted coordinates


def test_fit_pieces_of_a_maximum_of_affine_functions():
    forms = [(0, 2, 1), (3, 1, 1), (1, 1, 2)]
    grid = {(p, q): max(a + b * p + c * q for a, b, c in forms) for p in range(8) for q in range(8)}
    pieces, unresolved = fit_pieces(grid)
    got = {tuple(int(c) for c in coeffs) for coeffs, _ in pieces}
    assert got == set(forms) and not unresolved
    for coeffs, pts in pieces:
        assert all(coeffs[0] + coeffs[1] * p + coeffs[2] * q == grid[p, q] for p, q in pts)


# ------------------------------------------------------------------ landscapes


MIXED = {"u": {"x11": "p", "x12": "q", "x21": "q", "x23": 2, "x33": 5}}
MIXED_PIECES = {  # deg G'_[u(p, q)] on [0, 10]^2, from Ch(G') (Theorem 3.2)
    "deg = 61 + 8·p + 18·q": "q ≥ 2, q - p ≥ 0, p ≥ 0, p ≤ 5",
    "deg = 56 + 9·p + 18·q": "q ≥ 5, p ≥ 5",
    "deg = 63 + 9·p + 16·q": "q ≥ 0, p - q ≥ 0, q ≤ 2",
    "deg = 61 + 9·p + 17·q": "q ≥ 2, p - q ≥ 0, q ≤ 5",
    "deg = 63 + 8·p + 17·q": "q - p ≥ 0, p ≥ 0, q ≤ 2",
}


@pytest.mark.gfan
def test_two_parameter_landscape_of_G_prime():
    """121 grid points (p, q) ∈ [0, 10]^2, tropical degrees on 2 processes, five pieces."""
    land = landscape("Gp", MIXED, (range(11), range(11)), workers=2, progress=False)
    assert len(land.degrees) == 121 and not land.unresolved
    assert {pc.formula: pc.region() for pc in land.pieces} == MIXED_PIECES
    for (p, q), d in land.degrees.items():
        piece = land.piece_at(p, q)
        assert piece is not None and piece(p, q) == d
        assert piece.inequalities is not None
        assert all(c0 + cp * p + cq * q >= 0 for c0, cp, cq in piece.inequalities)
        # the formula is the max of all pieces' formulas (a convex piecewise-linear function)
        assert d == max(pc(p, q) for pc in land.pieces)
    rng = random.Random("landscape-Gp")
    for p, q in rng.sample(sorted(land.degrees), 3):
        direct = tropdeg.degree("Gp", land.family.at(p, q), seeds=(1,)).degree
        assert direct == land.degrees[p, q]


def test_grid_fit_recovers_the_certified_pieces():
    """The grid fit alone (used when there is no Chow polytope) finds the same five formulas."""
    land = landscape("Gp", MIXED, (range(11), range(11)), method="support", progress=False)
    fitted, unresolved = fit_pieces(land.degrees)
    got = {Piece(*c, pts, pts[0]).formula for c, pts in fitted}
    assert got == set(MIXED_PIECES) and not unresolved


def test_support_landscape_matches_certified_pieces():
    fam = parse_family(
        {"u": {"x13": "p", "x23": "p", "x31": "q", "x32": "q", "x33": "p+q+1"}}, MATRIX_VARIABLES
    )
    land = landscape("G", fam, (range(0, 12), range(0, 12)), method="support", progress=False)
    exact = {f for f, _, _ in certified_pieces(chow_polytope("G"), fam)}
    assert {tuple(int(c) for c in (pc.alpha, pc.beta, pc.gamma)) for pc in land.pieces} <= exact


@pytest.mark.gfan
def test_multi_parameter_landscape_reports_certificate_terms():
    """Two parameters λ1, λ2 (Table 2's radial distortion) with x33's λ1λ2 replaced by λ1^p λ2^q."""
    family = {
        "parameters": ["l1", "l2"],
        "sets": {
            "x13": [[0, 0], [1, 0]],
            "x23": [[0, 0], [1, 0]],
            "x31": [[0, 0], [0, 1]],
            "x32": [[0, 0], [0, 1]],
            "x33": [[0, 0], [1, 0], [0, 1], ["p", "q"]],
        },
    }
    grid = [(p, q) for p in range(1, 4) for q in range(1, 4)]
    land = landscape("F", family, grid, workers=1, progress=False)
    assert land.degrees[1, 1] == 24  # Table 2
    assert land.pieces
    for piece in land.pieces:
        assert piece.inequalities is None  # not one-parameter: no Chow polytope certificate
        assert piece.terms and {"cone", "T", "multiplicity", "det"} <= set(piece.terms[0])
        weights = sum(t["multiplicity"] * t["det"] for t in piece.terms)
        assert weights % land.degrees[piece.representative] == 0
