"""Theorem 3.2 and Example 3.4 (tropdeg.algebra.chow), against the paper and the tropical engine."""

from __future__ import annotations

import random

import pytest

import tropdeg
from tropdeg.algebra.chow import (
    chow_degree,
    chow_point,
    hypersurface_degree,
    saturate,
    top_components,
)
from tropdeg.errors import MethodError
from tropdeg.models.config import parse_configuration, radial
from tropdeg.models.model import MATRIX_VARIABLES, builtin_model

U = radial(1, 1, shared=True)
V = radial(0, 1)
TABLE_1 = [
    ("F", U, 16),
    ("E", U, 52),
    ("G", U, 68),
    ("Gp", U, 42),
    ("F", V, 8),
    ("E", V, 26),
    ("G", V, 37),
    ("Gp", V, 23),
    ("Gpp", V, 19),  # Errata: Table 1 prints 19 and 23 (README)
]


@pytest.mark.gfan
@pytest.mark.parametrize("name, config, expected", TABLE_1)
def test_table_1_by_theorem_3_2(name, config, expected):
    assert chow_degree(builtin_model(name), config).degree == expected


@pytest.mark.gfan
def test_chow_point_sums_to_degree_times_dimension_plus_one():
    """Σ_j v_j = deg(X)·(dim X + 1) for the Chow point v of any initial ideal of X."""
    for name, dim, deg in (("E", 5, 10), ("G", 6, 15), ("Gp", 6, 9)):
        assert sum(chow_degree(builtin_model(name), U).chow_point) == deg * (dim + 1)


def test_monomial_ideal_toolkit():
    # M = <x0^2, x0 x1> in k[x0, x1, x2]: top component V(x0) with multiplicity 2
    gens = [(2, 0, 0), (1, 1, 0)]
    assert top_components(gens, 3) == {(0,): 1}
    assert saturate(gens, 1) == ((1, 0, 0),)
    assert chow_point([(2, 0, 0)], 3) == (0, 2, 2)
    assert top_components([(3, 0, 0)], 3) == {(0,): 3}


def test_example_3_4_for_the_determinant():
    # deg F_[u] = 3|u| - Psi(u); Psi(u) = min over the six permutation terms
    assert hypersurface_degree(builtin_model("F"), (0, 0, 1, 0, 0, 1, 1, 1, 2)) == 16


def test_non_initial_segments_are_refused_with_a_pointer():
    with pytest.raises(MethodError, match="--method tropical"):
        chow_degree(builtin_model("F"), radial(1, 1))
    config = parse_configuration({"sets": {"x13": [[0], [2]]}}, MATRIX_VARIABLES)
    with pytest.raises(MethodError, match="--method tropical"):
        tropdeg.degree("F", config, method="chow")


def _random_u(rng: random.Random) -> list[int]:
    u = [rng.choice((0, 0, 0, 1, 1, 2, 3)) for _ in range(9)]
    if not any(u):
        u[rng.randrange(9)] = 1
    return u


@pytest.mark.gfan
@pytest.mark.parametrize("name", ["F", "E", "G", "Gp", "Gpp"])
def test_chow_and_tropical_agree_on_random_configurations(name):
    """20 seeded random one-parameter configurations per model (generated, not listed)."""
    rng = random.Random(f"chow-{name}")
    for _ in range(20):
        config = {"u": _random_u(rng)}
        chow = tropdeg.degree(name, config, method="chow")
        tropical = tropdeg.degree(name, config, seeds=(1,))
        assert chow.degree == tropical.degree, config


@pytest.mark.gfan
@pytest.mark.parametrize("name", ["F", "E", "Gp"])
def test_corollary_3_3_decides_when_the_bound_is_attained(name):
    """Prop. 3.1's bound is attained iff V(L_u) ∩ X = ∅ (two computations that must agree)."""
    from tropdeg.algebra.chow import corollary_3_3

    model = builtin_model(name)
    rng = random.Random(f"cor-{name}")
    seen = set()
    for _ in range(12):
        u = _random_u(rng)
        result = tropdeg.degree(name, {"u": u}, method="chow")
        attained = result.bound == result.degree
        assert corollary_3_3(model, u) == attained, u
        seen.add(attained)
    assert seen == {True, False} or name != "F"


@pytest.mark.gfan
def test_proposition_3_1_is_attained_in_general_position(user_cache):
    """After a generic linear change of coordinates the bound deg(X)·(u_c + … + u_n) holds."""
    import sympy

    from tropdeg.algebra.chow import corollary_3_3
    from tropdeg.models.model import model_from_equations

    rng = random.Random(11)
    x = sympy.Matrix(3, 3, sympy.symbols(" ".join(MATRIX_VARIABLES)))
    change = sympy.Matrix(9, 9, lambda i, j: rng.randint(-3, 3))
    y = change * sympy.Matrix(list(x))
    det = sympy.expand(sympy.Matrix(3, 3, list(y)).det())
    model = model_from_equations("F generic", MATRIX_VARIABLES, [str(det)], dim=7, degree=3)
    u = (0, 0, 1, 0, 0, 1, 1, 1, 2)
    result = tropdeg.degree(model, {"u": list(u)}, method="chow")
    assert result.degree == result.bound == 18
    assert corollary_3_3(model, u)


@pytest.mark.gfan
@pytest.mark.parametrize("name, expected", [("F", 24), ("E", 76), ("G", 104), ("Gp", 56)])
def test_table_2_by_proposition_4_2(name, expected):
    """Theorem 3.10 for v, then Theorem 3.2 for w: Table 2 without the tropical engine."""
    assert tropdeg.degree(name, radial(1, 1), method="chow").degree == expected


@pytest.mark.gfan
def test_the_chow_point_is_a_vertex_of_the_cached_chow_polytope():
    from tropdeg.chambers.polytope import chow_polytope

    for name in ("E", "Gp"):
        result = tropdeg.degree(name, U, method="chow")
        assert result.chow_point in set(chow_polytope(name).vertices)
        assert (
            sum(a * b for a, b in zip((0, 0, 1, 0, 0, 1, 1, 1, 2), result.chow_point, strict=True))
            == result.degree
        )
