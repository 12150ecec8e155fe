"""Theorem 3.10 and Proposition 4.2 (tropdeg.algebra.ideals), against the paper and Macaulay2."""

from __future__ import annotations

from fractions import Fraction
from itertools import combinations_with_replacement
from math import comb
from pathlib import Path

import pytest
import sympy

from tropdeg.algebra.ideals import (
    Poly,
    decompose,
    distort,
    distortion,
    ideal_of_distortion,
    ideal_summary,
    is_standard,
    iterated_degree,
    iterated_ideal,
    matches_elimination,
    parametrisation_image,
    scroll_initial_terms,
    scroll_minors,
)
from tropdeg.errors import MethodError
from tropdeg.models.config import parse_configuration, radial
from tropdeg.models.model import builtin_model, model_from_equations

U = radial(1, 1, shared=True)  # u = (0,0,1,0,0,1,1,1,2), Table 1
V = radial(0, 1)  # v = (0,0,1,0,0,1,0,0,1), Table 1 and Example 2.5
ABC = parse_configuration({"u": [1, 2, 3]}, ("a", "b", "c"))  # Example 2.1
ABC_NAMES = ("a0", "a1", "b0", "b1", "b2", "c0", "c1", "c2", "c3")


def mono(text: str) -> tuple[int, ...]:
    """'a0^3*b0^2*c0*c1' as an exponent vector on a0, ..., c3."""
    exps = [0] * len(ABC_NAMES)
    for factor in text.split("*"):
        name, _, power = factor.partition("^")
        exps[ABC_NAMES.index(name)] += int(power or 1)
    return tuple(exps)


def words(text: str) -> list[str]:
    return text.split()


# ---------------------------------------------------------------------------- Lemma 3.6 / 3.7


def test_initial_ideal_19():
    """The diagonal initial terms for u = (1, 2, 3) are exactly the 15 monomials of (19)."""
    printed = (
        "a0*b1 a0*b2 a0*c1 a0*c2 a0*c3 b0*b2 b0*c1 b0*c2 b0*c3 b1*c1 b1*c2 b1*c3 c0*c2 c0*c3 c1*c3"
    )
    assert sorted(scroll_initial_terms(ABC)) == sorted(mono(m) for m in printed.split())


@pytest.mark.parametrize(
    "u, count",
    [((1, 2, 3), 15), ((0, 0, 1, 0, 0, 1, 1, 1, 2), 15), ((0, 0, 1, 0, 0, 1, 0, 0, 1), 3)],
)
def test_scroll_minor_count_and_vanishing(u, count):
    """C(N - n, 2) = C(|u|, 2) minors, each mapping to 0 under the parametrisation (10)."""
    config = parse_configuration({"u": list(u)}, [f"x{i}" for i in range(len(u))])
    minors = scroll_minors(config)
    assert len(minors) == comb(sum(u), 2) == count
    for p in minors:
        (m1, c1), (m2, c2) = p.items()
        assert parametrisation_image(m1, config) == parametrisation_image(m2, config)
        assert c1 == -c2


@pytest.mark.parametrize("order", ["diagonal", "antidiagonal"])
@pytest.mark.parametrize("u, top", [((1, 2, 3), 4), ((0, 1, 0, 2), 3)])
def test_unique_standard_monomial(order, u, top):
    """Lemma 3.7 by brute force: in each degree ≤ top, every (ν, i) with 0 ≤ i ≤ ν·u has
    exactly one standard monomial, and it is the greedy distortion.  Since the standard
    monomials then span each graded piece of k[S_u], this also proves Lemma 3.6 (the minors
    are a Gröbner basis for both orders): S-pairs of quadrics live in degree ≤ 4."""
    config = parse_configuration({"u": list(u)}, [f"x{i}" for i in range(len(u))])
    n = len(config.columns)
    for d in range(1, top + 1):
        found: dict[tuple[tuple[int, ...], int], list[tuple[int, ...]]] = {}
        for combo in combinations_with_replacement(range(n), d):
            m = tuple(combo.count(j) for j in range(n))
            if is_standard(m, config, order):
                found.setdefault(parametrisation_image(m, config), []).append(m)
        expected = {
            (nu, i)
            for combo in combinations_with_replacement(range(len(u)), d)
            for nu in [tuple(combo.count(j) for j in range(len(u)))]
            for i in range(sum(a * b for a, b in zip(nu, u, strict=True)) + 1)
        }
        assert set(found) == expected
        for (nu, i), ms in found.items():
            assert ms == [distortion(nu, i, config, order)]


def test_example_3_8_distortions():
    """The 14 distortions of x0^3 x1^2 x2^2 printed in Example 3.8.

    The printed list is standard for the *antidiagonal* order (it contains c0*c2 and b0*c3,
    which lie in (19)); its 7th entry is printed a0^3 b0^2 c2^2 (weight 4), which must be
    a0^3 b0^2 c3^2 (weight 6) — corrected here.  The diagonal order of (19) fills the weight
    from the first block instead.
    """
    printed = words(
        "a0^3*b0^2*c0^2 a0^3*b0^2*c0*c1 a0^3*b0^2*c0*c2 a0^3*b0^2*c0*c3 a0^3*b0^2*c1*c3 "
        "a0^3*b0^2*c2*c3 a0^3*b0^2*c3^2 a0^3*b0*b1*c3^2 a0^3*b0*b2*c3^2 a0^3*b1*b2*c3^2 "
        "a0^3*b2^2*c3^2 a0^2*a1*b2^2*c3^2 a0*a1^2*b2^2*c3^2 a1^3*b2^2*c3^2"
    )
    assert [distortion((3, 2, 2), i, ABC, "antidiagonal") for i in range(14)] == [
        mono(m) for m in printed
    ]
    diagonal = words(
        "a0^3*b0^2*c0^2 a0^2*a1*b0^2*c0^2 a0*a1^2*b0^2*c0^2 a1^3*b0^2*c0^2 a1^3*b0*b1*c0^2 "
        "a1^3*b1^2*c0^2 a1^3*b1*b2*c0^2 a1^3*b2^2*c0^2 a1^3*b2^2*c0*c1 a1^3*b2^2*c1^2 "
        "a1^3*b2^2*c1*c2 a1^3*b2^2*c2^2 a1^3*b2^2*c2*c3 a1^3*b2^2*c3^2"
    )
    assert [distortion((3, 2, 2), i, ABC) for i in range(14)] == [mono(m) for m in diagonal]
    with pytest.raises(MethodError, match="0 <= i <= ν·u = 13"):
        distortion((3, 2, 2), 14, ABC)


def test_example_3_9_distortions():
    """p = a^6 + a^2 b^2 c^2: p_[0], p_[1], p_[5], p_[6] as printed (diagonal order (19))."""
    p: Poly = {(6, 0, 0): Fraction(1), (2, 2, 2): Fraction(1)}
    printed = {
        0: ("a0^6", "a0^2*b0^2*c0^2"),
        1: ("a0^5*a1", "a0*a1*b0^2*c0^2"),
        5: ("a0*a1^5", "a1^2*b1*b2*c0^2"),
        6: ("a1^6", "a1^2*b2^2*c0^2"),
    }
    for i, terms in printed.items():
        got = distort(p, i, ABC)
        assert got is not None
        assert got == {mono(t): 1 for t in terms}
        for m in got:  # both map to λ^i p
            assert parametrisation_image(m, ABC)[1] == i
    assert distort(p, 7, ABC) is None  # a^6 has weight at most 6


# ---------------------------------------------------------------------------- Theorem 3.10


@pytest.mark.gfan
def test_example_1_1_cubics():
    """F_[u]: the 15 minors of (2) and the three cubics (3), exactly as printed (up to sign).

    (3) puts λ on the last coordinates (x13*x22*y31, not y13*x22*x31), i.e. it uses the
    antidiagonal order like Example 3.8; with the diagonal order of (19) the cubics differ
    from (3) by multiples of the minors (2).
    """
    ideal = ideal_of_distortion(builtin_model("F"), U, order="antidiagonal")
    assert ideal.counts() == {2: 15, 3: 3}
    paper = {"x13_l": "y13", "x23_l": "y23", "x31_l": "y31", "x32_l": "y32", "x33_l": "y33"}
    paper["x33_l_l"] = "z33"
    names = {v: sympy.Symbol(paper.get(v, v)) for v in ideal.variables}
    ours = {
        sympy.expand(sympy.sympify(g.replace("^", "**"), locals=names))
        for g in ideal.by_degree()[3]
    }
    printed = [
        "x11*x22*x33 - x11*x23*x32 - x12*x21*x33 + x12*x23*x31 + x13*x21*x32 - x13*x22*x31",
        "x13*x22*y31 - x12*x23*y31 - x13*x21*y32 + x11*x23*y32 + x12*x21*y33 - x11*x22*y33",
        "x22*y13*y31 - x12*y23*y31 - x21*y13*y32 + x11*y23*y32 + x12*x21*z33 - x11*x22*z33",
    ]
    symbols = {s.name: s for s in names.values()}
    for text in printed:
        q = sympy.expand(sympy.sympify(text, locals=symbols))
        assert q in ours or -q in ours


@pytest.mark.gfan
def test_model_without_equations_is_the_scroll():
    p8 = builtin_model("P8")
    ideal = ideal_of_distortion(
        p8, parse_configuration({"u": [0, 0, 1, 0, 0, 1, 1, 1, 2]}, p8.variables)
    )
    assert ideal.counts() == {2: 15} and ideal.n_scroll == 15


def test_theorem_3_10_needs_one_parameter_initial_segments():
    with pytest.raises(MethodError, match="iterated_ideal"):
        ideal_of_distortion(builtin_model("F"), radial(1, 1))
    gaps = parse_configuration({"sets": {"x33": [[0], [2]]}}, builtin_model("F").variables)
    with pytest.raises(MethodError, match="initial segments"):
        ideal_of_distortion(builtin_model("F"), gaps)


# Minimal generators of I(X_[u]) (Macaulay2, QQ and ZZ/32003) and deg/dim of the generated
# ideal against Table 1.  Examples 1.1, 2.2, 2.3, 2.4 print the u counts.  Example 2.5 prints
# "3 quadrics, 2 cubics, 5 quartics" and degree 23 for G''_[v]; with G' the minors of (13)
# (tropdeg's Gp) that is Gp_[v], as Section 5's matrix (25) = (13) plus a y-column says.
# Gpp_[v] (degree 19) has 3, 2, 9 — the paper prints no count for it; pinned to the value
# computed here over QQ and ZZ/32003 and checked against elimination (test below).
TABLE_1_IDEALS = [
    ("F", U, 8, 16, {2: 15, 3: 3}),
    ("E", U, 6, 52, {2: 15, 3: 18}),
    ("G", U, 7, 68, {2: 15, 3: 3, 5: 5}),
    ("Gp", U, 7, 42, {2: 15, 3: 3, 4: 11}),
    ("F", V, 8, 8, {2: 3, 3: 2}),
    ("E", V, 6, 26, {2: 3, 3: 14}),
    ("G", V, 7, 37, {2: 3, 3: 2, 5: 2}),
    ("Gp", V, 7, 23, {2: 3, 3: 2, 4: 5}),
    ("Gpp", V, 7, 19, {2: 3, 3: 2, 4: 9}),
]


@pytest.mark.gfan
@pytest.mark.macaulay2
@pytest.mark.parametrize("name, config, dim, degree, mingens", TABLE_1_IDEALS)
def test_table_1_ideals(name, config, dim, degree, mingens):
    ideal = ideal_of_distortion(builtin_model(name), config)
    summary = ideal_summary(ideal, "QQ")
    assert (summary.dim, summary.degree, summary.mingens) == (dim, degree, mingens)
    if name == "Gpp":  # not printed in the paper: verify a second time, mod p
        again = ideal_summary(ideal, "ZZ/32003")
        assert (again.dim, again.degree, again.mingens) == (dim, degree, mingens)


@pytest.mark.gfan
@pytest.mark.macaulay2
@pytest.mark.parametrize("name, config, field", [("F", U, "QQ"), ("Gpp", V, "ZZ/32003")])
def test_theorem_3_10_equals_elimination(name, config, field):
    """The generated ideal is the kernel of the parametrisation restricted to X."""
    model = builtin_model(name)
    assert matches_elimination(model, config, ideal_of_distortion(model, config), field)


# ---------------------------------------------------------------------------- Proposition 4.2


def test_example_4_3_decomposition():
    dec = decompose(radial(1, 1))
    assert dec.parameter_order == (0, 1)
    assert dec.nested() == [
        [0, 0, 1, 0, 0, 1, 0, 0, 1],
        [0, 0, [0, 0], 0, 0, [0, 0], 1, 1, [1, 1]],
    ]


def test_non_decomposable_configuration():
    """x33 ↦ {1, λ1λ2}: the fibre over λ1 = 1 is {1}, not an initial segment, in both orders."""
    model = builtin_model("F")
    bad = parse_configuration({"sets": {"x33": [[0, 0], [1, 1]]}}, model.variables)
    with pytest.raises(MethodError, match=r"coordinate x33: .*--method tropical"):
        decompose(bad)
    with pytest.raises(MethodError, match=r"Proposition 4\.2"):
        iterated_degree(model, bad)


@pytest.mark.gfan
@pytest.mark.macaulay2
def test_other_parameter_order():
    """x33 ↦ {1, λ2, λ1λ2} fails in the order λ1, λ2 and decomposes in the order λ2, λ1;
    the degree by Theorem 3.10 + 3.2 agrees with Macaulay2 on the iterated ideal, which
    equals the elimination ideal."""
    model = builtin_model("F")
    config = parse_configuration(
        {"sets": {"x13": [[0, 0], [1, 0]], "x33": [[0, 0], [0, 1], [1, 1]]}}, model.variables
    )
    assert decompose(config).parameter_order == (1, 0)
    ideal = iterated_ideal(model, config)
    assert ideal_summary(ideal, "ZZ/32003").degree == iterated_degree(model, config)
    assert matches_elimination(model, config, ideal, "ZZ/32003")


TABLE_2 = [
    ("F", 24, {2: 11, 3: 4}),
    ("E", 76, {2: 11, 3: 20}),
    ("G", 104, {2: 11, 3: 4, 5: 4}),
    ("Gp", 56, {2: 11, 3: 4, 4: 15}),
]


@pytest.mark.gfan
@pytest.mark.parametrize("name, degree, mingens", TABLE_2)
def test_table_2_degree(name, degree, mingens):
    assert iterated_degree(builtin_model(name), radial(1, 1)) == degree


@pytest.mark.gfan
@pytest.mark.macaulay2
@pytest.mark.parametrize("name, degree, mingens", TABLE_2)
def test_table_2_ideals(name, degree, mingens):
    """Table 2's last column: generators of degree 2, 3, 4, 5 of (X_[v])_[w]."""
    summary = ideal_summary(iterated_ideal(builtin_model(name), radial(1, 1)), "ZZ/32003")
    assert (summary.degree, summary.mingens) == (degree, mingens)
    assert summary.dim == {"F": 9, "E": 7, "G": 8, "Gp": 8}[name]  # Table 2


# Table 3 (radial(2, 2), r = 4, four successive one-parameter distortions).  F and E agree
# with the paper.  The paper's rows G (245; 51, 9, 42 quartics) and G' (475; 51, 9, 0, 9
# quintics) are swapped: G has a quintic and no quartic generator, and tropdeg's G / Gp give
# 475 / 245 with those generator counts (Macaulay2 on the iterated ideal; the Gp ideal also
# equals the elimination ideal mod 32003).
TABLE_3 = [("F", 115), ("E", 354), ("G", 475), ("Gp", 245)]


@pytest.mark.gfan
@pytest.mark.slow
@pytest.mark.parametrize("name, degree", TABLE_3)
def test_table_3_degree(name, degree):
    assert iterated_degree(builtin_model(name), radial(2, 2)) == degree


@pytest.mark.gfan
@pytest.mark.macaulay2
def test_table_3_swapped_rows_mingens():
    for name, degree, mingens in (
        ("Gp", 245, {2: 51, 3: 9, 4: 42}),
        ("G", 475, {2: 51, 3: 9, 5: 9}),
    ):
        summary = ideal_summary(iterated_ideal(builtin_model(name), radial(2, 2)), "ZZ/32003")
        assert (summary.degree, summary.mingens) == (degree, mingens)


@pytest.mark.gfan
def test_more_than_ten_variables():
    """A user model in 12 variables: gfan 0.6.2 misreads x11 as x1 in a ring x0..x11, so
    tropdeg.algebra.ideals renames to x00..x11 (here the degree 8 of F_[v] is the checked value)."""
    ideal = ideal_of_distortion(builtin_model("F"), V)
    model = model_from_equations("Fv", ideal.variables, ideal.generators, dim=8)
    w = parse_configuration({"u": [0] * 8 + [1] * 4, "parameters": ["l2"]}, model.variables)
    assert iterated_degree(model, w) == 24  # = Table 2's F, via X_[u] = (X_[v])_[w]


def test_the_order_search_prunes_prefixes():
    """Issue 18: decompose tried the r! orders one by one (hours for r = 10).  x33 ↦ the
    chain 0, e9, e9 + e8, ..., e9 + ... + e0 decomposes only in the order t9, t8, ..., t0, the
    last of the 10! orders; a step fails as soon as a later parameter follows an earlier one,
    so the search meets 2^10 prefixes, not 10! orders."""
    from tropdeg._signals import deadline

    model = builtin_model("F")
    chain = [[0] * 10]
    for k in range(9, -1, -1):
        chain.append([*chain[-1][:k], 1, *chain[-1][k + 1 :]])
    config = parse_configuration(
        {"parameters": [f"t{k}" for k in range(10)], "sets": {"x33": chain}}, model.variables
    )
    with deadline(20, "the order search of the test"):
        dec = decompose(config)
        assert dec.parameter_order == tuple(range(9, -1, -1))
        assert dec.steps[0] == (0, 0, 0, 0, 0, 0, 0, 0, 1)
        bad = parse_configuration(
            {"parameters": [f"t{k}" for k in range(10)], "sets": {"x33": [[0] * 10, [1] * 10]}},
            model.variables,
        )
        with pytest.raises(MethodError, match=r"^coordinate x33: the exponents of t1 over \(t0\)"):
            decompose(bad)  # no order decomposes it: the given order's failure is reported


@pytest.mark.macaulay2
@pytest.mark.gfan
def test_components_find_the_degenerate_component_of_the_orthogonality_quadrics(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    """P4Pfr's four quadrics (rows of M orthogonal, the first two of equal length) cut the
    cameras, degree 10, and a component of degree 6 where f = 0; with the five cubics of
    examples/p4pfr.json one component is left, of tropdeg's degree 10 (an independent
    second method: gfan and the engine)."""
    import json

    from tropdeg import degree
    from tropdeg.algebra.ideals import Component, components
    from tropdeg.cli import main
    from tropdeg.models.model import load_model

    path = Path(__file__).resolve().parent.parent / "examples" / "p4pfr.json"
    model = load_model(path)
    assert components(model.variables, model.equations[:4]) == (
        Component(7, 10),
        Component(7, 6),
    )
    assert components(model.variables, model.equations) == (Component(7, 10),)
    assert degree(model).degree == 10
    assert main(["ideal", "--model", str(path), "--components", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["components"] == [{"dim": 7, "degree": 10}]
    quadrics = tmp_path / "quadrics.json"
    doc = json.loads(path.read_text())
    doc["equations"] = doc["equations"][:4]
    quadrics.write_text(json.dumps(doc))
    assert main(["ideal", "--model", str(quadrics), "--components"]) == 0
    out = capsys.readouterr().out
    assert "dim 7, degree 10; dim 7, degree 6" in out
    assert "2 components of top dimension 7: tropdeg's degree is their sum, 16" in out
