"""Weighted fans: parsing, conventions, derived data, balancing (tropdeg.tropical.fan)."""

from __future__ import annotations

import pytest
import sympy

from tropdeg.errors import FanError
from tropdeg.models.model import builtin_model
from tropdeg.tropical.cache import builtin_fan_path, read_fan
from tropdeg.tropical.fan import Convention, FaceLattice, Fan

# Table 4 of the paper, in R^9/R1 (dimension, lineality, f-vector, multiplicities).  The text
# copy's OCR is damaged; the rows of G and G' are printed the other way round (see README,
# Errata): the fan with 1380 maximal cones has tropical degree 15 = deg G, computed by the
# engine in tests/test_degree.py, and gfan computed it from G's ideal, checked in Macaulay2.
TABLE_4 = {
    "F": (7, 4, (9, 18, 15), {1: 15}),
    "E": (5, 0, (591, 4506, 12588, 15102, 6498), {2: 6426, 4: 72}),
    "G": (6, 1, (100, 746, 2158, 2800, 1380), {1: 800, 2: 572, 4: 8}),
    "Gp": (6, 1, (32, 213, 603, 780, 390), {1: 336, 2: 54}),
    "Gpp": (6, 1, (32, 213, 603, 780, 390), {1: 336, 2: 54}),
}


@pytest.mark.parametrize("name", sorted(TABLE_4))
def test_cached_fans_match_table_4(name):
    record = read_fan(builtin_fan_path(name))
    fan = record.fan
    dim, lin, fvec, mults = TABLE_4[name]
    assert fan.convention is Convention.MAX
    assert fan.dim - 1 == dim
    assert fan.lineality_dim - 1 == lin
    assert fan.face_lattice().f_vector() == fvec
    assert fan.multiplicity_distribution() == mults
    assert record.summary["f_vector"] == list(fvec)


@pytest.mark.parametrize("name", sorted(TABLE_4))
def test_cached_fans_are_balanced(name):
    fan = read_fan(builtin_fan_path(name)).fan
    assert fan.balancing_defects() == []


def test_cached_face_lattice_equals_recomputed():
    fan = read_fan(builtin_fan_path("Gp")).fan
    recomputed = FaceLattice.of(Fan.from_dict(fan.to_dict()))
    assert recomputed == fan.face_lattice()


def test_f_multiplicities_from_the_newton_polytope():
    """trop(det) is dual to the Newton polytope of det: every edge has lattice length 1.

    The maximal cones of trop(F) are the normal cones of the edges of Newt(det) (the Birkhoff
    polytope B_3): two vertices (permutations) span an edge iff their difference is primitive
    and no third vertex lies on the segment; the multiplicity is the lattice length.  Here we
    recompute, for every maximal cone of the cached fan, the set of terms of det that attain
    the maximum at an interior point, and check it is an edge of length 1.
    """
    fan = read_fan(builtin_fan_path("F")).fan
    x = builtin_model("F").sympy_polys()[0]
    monomials = [m for m, _ in x.terms()]
    for idx, cone in enumerate(fan.maximal_cones):
        w = [sum(fan.rays[i][c] for i in cone) for c in range(9)]
        values = [sum(a * b for a, b in zip(m, w, strict=True)) for m in monomials]
        top = max(values)
        attained = [m for m, v in zip(monomials, values, strict=True) if v == top]
        assert len(attained) == 2  # an edge of the Newton polytope
        diff = [a - b for a, b in zip(attained[0], attained[1], strict=True)]
        length = abs(sympy.igcd(*diff))
        assert fan.multiplicities[idx] == length == 1


def test_convention_switch_negates_rays_only():
    fan = read_fan(builtin_fan_path("F")).fan
    low = fan.in_convention(Convention.MIN)
    assert low.convention is Convention.MIN
    assert low.rays == tuple(tuple(-x for x in r) for r in fan.rays)
    assert low.in_convention(Convention.MAX) == fan
    assert low.balancing_defects() == []


def test_gfan_text_round_trip():
    fan = read_fan(builtin_fan_path("F")).fan
    assert Fan.from_gfan_text(fan.to_gfan_text()) == fan


def test_unbalanced_fan_is_detected():
    # three rays of the tropical line in R^3/R1 with one weight changed
    rays = [(1, 0, 0), (0, 1, 0), (0, 0, 1)]
    good = Fan.create(3, rays, [(1, 1, 1)], [[0], [1], [2]], [1, 1, 1], Convention.MAX)
    assert good.balancing_defects() == []
    bad = Fan.create(3, rays, [(1, 1, 1)], [[0], [1], [2]], [1, 2, 1], Convention.MAX)
    with pytest.raises(FanError, match="not balanced"):
        bad.check_balanced()


def test_impure_fan_is_rejected():
    rays = [(1, 0, 0), (0, 1, 0)]
    fan = Fan.create(3, rays, [(1, 1, 1)], [[0, 1], [0]], [1, 1], Convention.MAX)
    with pytest.raises(FanError, match="not pure"):
        _ = fan.dim


@pytest.mark.parametrize(
    "text, message",
    [
        ("AMBIENT_DIM\n3\n", "MAXIMAL_CONES"),
        ("AMBIENT_DIM\n3\nRAYS\n1 0\nMAXIMAL_CONES\n{0}\n", "ray"),
        ("AMBIENT_DIM\n3\nRAYS\n1 0 0\nMAXIMAL_CONES\n{5}\n", "out of range"),
        ("AMBIENT_DIM\n3\nRAYS\n1 0 0\nMAXIMAL_CONES\n{0}\nMULTIPLICITIES\n0\n", "positive"),
    ],
)
def test_malformed_gfan_text(text, message):
    with pytest.raises(FanError, match=message):
        Fan.from_gfan_text(text)


def _only_orbits(text: str) -> str:
    """gfan --symmetry output without the full CONES / MAXIMAL_CONES / MULTIPLICITIES lists."""
    import re

    out, skip = [], False
    for line in text.splitlines():
        head = line.split("#", 1)[0].strip()
        if re.fullmatch(r"[A-Z_]+", head or "-"):
            skip = head in ("CONES", "MAXIMAL_CONES", "MULTIPLICITIES")
            if skip:
                continue
        if not skip:
            out.append(line)
    return "\n".join(out)


@pytest.mark.gfan
def test_symmetry_orbits_expand_to_the_full_fan():
    """gfan's orbit representatives, expanded by its symmetry generators, give every cone."""
    import importlib.util
    from pathlib import Path

    script = Path(__file__).resolve().parent.parent / "scripts" / "compute_fans.py"
    spec = importlib.util.spec_from_file_location("compute_fans", script)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    text, _, _ = module.compute_one("Gp", 300)
    full = Fan.from_gfan_text(text)
    orbits = Fan.from_gfan_text(_only_orbits(text))
    assert "MAXIMAL_CONES_ORBITS" in text
    assert dict(zip(orbits.maximal_cones, orbits.multiplicities, strict=True)) == dict(
        zip(full.maximal_cones, full.multiplicities, strict=True)
    )
    assert full == read_fan(builtin_fan_path("Gp")).fan


def test_lattice_basis_is_a_saturated_basis_of_the_span():
    from tropdeg import lattice

    fan = read_fan(builtin_fan_path("G")).fan
    for idx in (0, 100, 1379):
        basis = fan.lattice_basis(idx)
        gens = fan.cone_generators(fan.maximal_cones[idx])
        assert len(basis) == fan.dim == lattice.rank([*basis, *gens], fan.ambient_dim)
        assert lattice.lattice_index(basis, fan.ambient_dim) == 1
