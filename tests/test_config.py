"""tropdeg.models.config: distortion configurations u and the matrix ũ (paper Sect. 2, 4)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tropdeg.errors import ConfigError
from tropdeg.models.config import (
    CAMERA_COORDINATES,
    Configuration,
    load_configuration,
    parse_configuration,
    radial,
)

C = CAMERA_COORDINATES
EXAMPLES = Path(__file__).resolve().parent.parent / "examples"

TABLE1_U = (0, 0, 1, 0, 0, 1, 1, 1, 2)
TABLE1_V = (0, 0, 1, 0, 0, 1, 0, 0, 1)
TABLE2 = {
    "parameters": ["l1", "l2"],
    "sets": {
        "x13": [[0, 0], [1, 0]],
        "x23": [[0, 0], [1, 0]],
        "x31": [[0, 0], [0, 1]],
        "x32": [[0, 0], [0, 1]],
        "x33": [[0, 0], [1, 0], [0, 1], [1, 1]],
    },
}


def parse(obj: object) -> Configuration:
    return parse_configuration(obj, C)


def config_error(obj: object) -> str:
    """Parse obj, expect a ConfigError, and return its (one-line) message."""
    with pytest.raises(ConfigError) as info:
        parse(obj)
    message = str(info.value)
    assert "\n" not in message
    return message


# ---- parsing and defaults ----------------------------------------------------------------


def test_table2_parse() -> None:
    c = parse(TABLE2)
    assert c.r == 2
    assert c.parameters == ("l1", "l2")
    assert c.n_coordinates == 9
    assert c.N == 15
    assert c.sets[0] == ((0, 0),)
    assert c.sets[8] == ((0, 0), (1, 0), (0, 1), (1, 1))


def test_u_tilde_table2() -> None:
    c = parse(TABLE2)
    ut = c.u_tilde()
    assert len(ut) == 3
    assert all(len(row) == 16 for row in ut)
    # columns: x11 x12 x13 x13*l1 x21 x22 x23 x23*l1 x31 x31*l2 x32 x32*l2 x33 ... (eq. (21))
    assert ut[0] == (0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 0, 0, 1, 0, 1)
    assert ut[1] == (0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 1, 0, 0, 1, 1)
    assert ut[2] == (1,) * 16
    assert c.exponent_matrix() == ut[:2]
    assert c.coordinate_index == (0, 1, 2, 2, 3, 4, 5, 5, 6, 6, 7, 7, 8, 8, 8, 8)
    assert c.exponents[3] == (1, 0)
    assert c.columns[15] == (8, (1, 1))
    assert c.distorted_names()[:4] == ("x11", "x12", "x13", "x13*l1")
    assert c.distorted_names()[-1] == "x33*l1*l2"


def test_distorted_names_powers() -> None:
    c = parse({"parameters": ["l1", "l2"], "sets": {"x33": [[0, 0], [1, 2]]}})
    assert c.distorted_names()[-2:] == ("x33", "x33*l1*l2^2")


def test_default_parameter_names() -> None:
    c = parse({"sets": {"x33": [[0, 0, 0], [1, 0, 2]]}})
    assert c.parameters == ("t1", "t2", "t3")
    assert c.sets[0] == ((0, 0, 0),)


def test_no_distortion() -> None:
    c = parse({"sets": {}})
    assert c.r == 0
    assert c.parameters == ()
    assert c.N == 8
    assert c.sets == (((),),) * 9
    assert c.u_tilde() == ((1,) * 9,)
    assert c.distorted_names() == C
    assert "no distortion" in str(c)
    assert parse(c.to_json()) == c
    assert radial(0, 0) == c
    assert radial(0, 0, shared=True) == c


def test_parameters_without_sets_give_zero_sets() -> None:
    c = parse({"parameters": ["a"], "sets": {}})
    assert c.r == 1
    assert c.sets == (((0,),),) * 9


def test_u_shorthand() -> None:
    c = parse({"u": list(TABLE1_U)})
    assert c.parameters == ("t1",)
    assert c.N == 14  # P^14, eq. (8)
    assert c.sets[8] == ((0,), (1,), (2,))
    assert c.is_one_parameter_initial_segments()
    assert c.initial_segment_vector() == TABLE1_U
    named = parse({"u": list(TABLE1_U), "parameters": ["lambda"]})
    assert named.parameters == ("lambda",)
    assert named.distorted_names()[-1] == "x33*lambda^2"


def test_initial_segments_checked_as_sets() -> None:
    c = parse({"sets": {"x33": [[2], [0], [1]]}})
    assert c.initial_segment_vector() == (0, 0, 0, 0, 0, 0, 0, 0, 2)
    gap = parse({"sets": {"x33": [[0], [2]]}})
    assert not gap.is_one_parameter_initial_segments()
    with pytest.raises(ConfigError, match="initial segments"):
        gap.initial_segment_vector()
    with pytest.raises(ConfigError):
        parse(TABLE2).initial_segment_vector()
    assert not parse({"sets": {}}).is_one_parameter_initial_segments()


def test_str_mentions_sets() -> None:
    s = str(parse(TABLE2))
    assert "\n" not in s
    assert "x33 {1, l1, l2, l1*l2}" in s
    assert "P^15" in s


# ---- validation --------------------------------------------------------------------------


def test_not_an_object() -> None:
    assert "JSON object" in config_error([1, 2])


def test_unknown_key() -> None:
    assert "'set'" in config_error({"set": {}})


def test_neither_sets_nor_u() -> None:
    assert "neither" in config_error({"parameters": ["l"]})


def test_both_u_and_sets() -> None:
    assert "both" in config_error({"u": list(TABLE1_U), "sets": {}})


def test_unknown_coordinate() -> None:
    msg = config_error({"sets": {"x44": [[0], [1]]}})
    assert "x44" in msg
    assert "x11" in msg and "x33" in msg


def test_mixed_lengths() -> None:
    msg = config_error({"sets": {"x13": [[0], [1]], "x33": [[0, 0], [1, 1]]}})
    assert "x33" in msg and "[0, 0]" in msg and "length 2" in msg


def test_length_differs_from_parameters() -> None:
    msg = config_error({"parameters": ["l1", "l2"], "sets": {"x13": [[0, 0], [1]]}})
    assert "x13" in msg and "[1]" in msg and "expected 2" in msg


def test_negative_exponent() -> None:
    msg = config_error({"sets": {"x23": [[0], [-1]]}})
    assert "x23" in msg and "-1" in msg and "negative" in msg


@pytest.mark.parametrize("bad", [1.0, True, "1", None, 0.5])
def test_non_integer_exponent(bad: object) -> None:
    msg = config_error({"sets": {"x31": [[0], [bad]]}})
    assert "x31" in msg and "non-integer" in msg
    assert json.dumps(bad) in msg


def test_vector_not_a_list() -> None:
    msg = config_error({"sets": {"x31": [0, 1]}})
    assert "x31" in msg and "not a list" in msg


def test_duplicate_vector() -> None:
    msg = config_error({"sets": {"x33": [[0, 0], [1, 0], [1, 0]]}})
    assert "x33" in msg and "[1, 0]" in msg and "twice" in msg


def test_empty_set() -> None:
    msg = config_error({"parameters": ["l"], "sets": {"x12": []}})
    assert "x12" in msg and "empty" in msg


def test_sets_not_a_mapping() -> None:
    assert "'sets'" in config_error({"sets": [[0]]})


def test_u_wrong_length() -> None:
    msg = config_error({"u": [0, 1, 2]})
    assert "3 entries" in msg and "9 coordinates" in msg


@pytest.mark.parametrize("bad", [-1, 1.0, True])
def test_u_bad_entry(bad: object) -> None:
    u: list[object] = [0, 0, 1, 0, 0, 1, 1, 1, 2]
    u[4] = bad
    msg = config_error({"u": u})
    assert "x22" in msg and json.dumps(bad) in msg


def test_u_with_two_parameters() -> None:
    assert "one parameter" in config_error({"u": list(TABLE1_U), "parameters": ["a", "b"]})


def test_duplicate_parameter_names() -> None:
    msg = config_error({"parameters": ["l", "l"], "sets": {"x33": [[0, 0], [1, 1]]}})
    assert "duplicate" in msg and "'l'" in msg


def test_bad_parameter_name() -> None:
    assert "invalid" in config_error({"parameters": ["a b"], "sets": {}})
    assert "coordinate" in config_error({"parameters": ["x11"], "sets": {}})


def test_direct_construction_is_validated() -> None:
    with pytest.raises(ConfigError, match="x12"):
        Configuration(("x11", "x12"), ("l",), (((0,),), ((0,), (-2,))))
    with pytest.raises(ConfigError, match="one set per coordinate"):
        Configuration(("x11", "x12"), ("l",), (((0,),),))


def test_load_malformed_json(tmp_path: Path) -> None:
    p = tmp_path / "bad.json"
    p.write_text('{"sets": {"x33": [[0], [1]]}', encoding="utf-8")
    with pytest.raises(ConfigError, match="not valid JSON") as info:
        load_configuration(p, C)
    assert "\n" not in str(info.value)


def test_load_missing_file(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="cannot read"):
        load_configuration(tmp_path / "nope.json", C)


def test_load_reports_path(tmp_path: Path) -> None:
    p = tmp_path / "neg.json"
    p.write_text('{"sets": {"x33": [[0], [-3]]}}', encoding="utf-8")
    with pytest.raises(ConfigError, match=r"neg\.json.*x33.*-3"):
        load_configuration(p, C)


# ---- radial builder (eqs. (5), (6), (21), (22)) -----------------------------------------


def test_radial_shared_is_table1_u() -> None:
    c = radial(1, 1, shared=True)
    assert c.parameters == ("l",)
    assert c.initial_segment_vector() == TABLE1_U
    assert c.same_sets(parse({"u": list(TABLE1_U)}))


def test_radial_right_only_is_table1_v() -> None:
    c = radial(0, 1)
    assert c.parameters == ("l1",)
    assert c.initial_segment_vector() == TABLE1_V
    assert c.same_sets(parse({"u": list(TABLE1_V)}))
    left = radial(1, 0)
    assert left.parameters == ("l2",)
    assert left.initial_segment_vector() == (0, 0, 0, 0, 0, 0, 1, 1, 1)


def test_radial_table2() -> None:
    c = radial(1, 1)
    assert c == parse(TABLE2)  # same order as the paper's listing after (21)
    assert c.N + 1 == 16


def test_radial_table3() -> None:
    c = radial(2, 2)
    assert c.parameters == ("l1", "l2", "m1", "m2")  # (λ1, λ2, μ1, μ2)
    assert c.r == 4
    assert c.N + 1 == 25
    e1, e2, e3, e4 = (1, 0, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0), (0, 0, 0, 1)
    zero = (0, 0, 0, 0)
    for name in ("x11", "x12", "x21", "x22"):
        assert c.sets[C.index(name)] == (zero,)
    for name in ("x13", "x23"):
        assert set(c.sets[C.index(name)]) == {zero, e1, e3}
    for name in ("x31", "x32"):
        assert set(c.sets[C.index(name)]) == {zero, e2, e4}
    add = lambda a, b: tuple(x + y for x, y in zip(a, b, strict=True))  # noqa: E731
    expected33 = {add(a, b) for a in (zero, e2, e4) for b in (zero, e1, e3)}
    assert len(expected33) == 9
    assert set(c.sets[8]) == expected33


def test_radial_shared_two_terms() -> None:
    c = radial(2, 2, shared=True)
    assert c.parameters == ("l", "m")
    assert set(c.sets[8]) == {(0, 0), (1, 0), (0, 1), (2, 0), (1, 1), (0, 2)}


def test_radial_unequal_and_higher_terms() -> None:
    c = radial(3, 1)
    assert c.parameters == ("l1", "l2", "m2", "l2_3")
    assert len(c.sets[C.index("x31")]) == 4
    assert len(c.sets[C.index("x13")]) == 2
    assert len(c.sets[8]) == 8


def test_radial_errors() -> None:
    with pytest.raises(ConfigError, match="left == right"):
        radial(1, 2, shared=True)
    with pytest.raises(ConfigError, match="left=-1"):
        radial(-1, 0)
    with pytest.raises(ConfigError, match="right=True"):
        radial(1, True)


def test_radial_transpose_symmetry() -> None:
    # x_ij -> x_ji swaps the cameras: radial(a, b) becomes radial(b, a) up to renaming
    transpose = [3 * (k % 3) + k // 3 for k in range(9)]
    c = radial(1, 2).permuted(transpose)
    d = radial(2, 1)
    # radial(1,2) parameters (l1, l2, m1); radial(2,1): (l1, l2, m2); swap the two cameras
    assert c.permuted_parameters([1, 0, 2]).same_sets(d)


# ---- round trip and transformations -----------------------------------------------------


@pytest.mark.parametrize(
    "cfg",
    [radial(1, 1), radial(2, 2), radial(1, 1, shared=True), radial(0, 0), radial(0, 3)],
    ids=["table2", "table3", "table1u", "none", "right3"],
)
def test_round_trip(cfg: Configuration) -> None:
    obj = cfg.to_json()
    assert set(obj) == {"parameters", "sets"}
    assert "x11" not in obj["sets"]
    assert parse(json.loads(json.dumps(obj))) == cfg


def test_to_json_table2() -> None:
    assert radial(1, 1).to_json() == TABLE2


def test_shifted() -> None:
    c = parse(TABLE2)
    s = c.shifted((1, 2))
    assert s.sets[0] == ((1, 2),)
    assert s.sets[8] == ((1, 2), (2, 2), (1, 3), (2, 3))
    assert s.shifted((-1, -2)) == c
    # ũ of a shift differs by multiples of the ones row: same row space
    assert s.u_tilde()[0] == tuple(x + 1 for x in c.u_tilde()[0])
    with pytest.raises(ConfigError, match="negative"):
        c.shifted((-1, 0))
    with pytest.raises(ConfigError, match="2 integers"):
        c.shifted((1,))


def test_scaled_parameter() -> None:
    c = parse({"u": list(TABLE1_U)})
    d = c.scaled_parameter(0, 2)  # λ -> λ²
    assert d.sets[8] == ((0,), (2,), (4,))
    assert not d.is_one_parameter_initial_segments()
    assert c.scaled_parameter("t1", 1) == c
    t2 = parse(TABLE2).scaled_parameter("l2", 3)
    assert t2.sets[8] == ((0, 0), (1, 0), (0, 3), (1, 3))
    with pytest.raises(ConfigError, match="positive integer"):
        c.scaled_parameter(0, 0)
    with pytest.raises(ConfigError, match="out of range"):
        c.scaled_parameter(1, 2)
    with pytest.raises(ConfigError, match="unknown parameter"):
        c.scaled_parameter("mu", 2)


def test_permuted() -> None:
    c = parse({"u": list(TABLE1_V)})
    rev = c.permuted(list(range(8, -1, -1)))
    assert rev.initial_segment_vector() == tuple(reversed(TABLE1_V))
    assert rev.coordinates == C
    assert rev.permuted(list(range(8, -1, -1))) == c
    with pytest.raises(ConfigError, match="permutation"):
        c.permuted([0, 0, 1, 2, 3, 4, 5, 6, 7])


def test_same_sets_ignores_order_and_names() -> None:
    a = parse(TABLE2)
    b = parse(
        {
            "sets": {
                "x13": [[1, 0], [0, 0]],
                "x23": [[0, 0], [1, 0]],
                "x31": [[0, 1], [0, 0]],
                "x32": [[0, 0], [0, 1]],
                "x33": [[1, 1], [0, 1], [1, 0], [0, 0]],
            }
        }
    )
    assert a != b
    assert a.same_sets(b)
    assert a.canonical().sets == b.canonical().sets
    assert b.parameters == ("t1", "t2")
    assert not a.same_sets(radial(2, 2))


def test_hashable_and_frozen() -> None:
    c = radial(1, 1)
    assert hash(c) == hash(radial(1, 1))
    with pytest.raises(AttributeError):
        c.parameters = ("a", "b")  # type: ignore[misc]


# ---- example files ----------------------------------------------------------------------


def test_examples_parse() -> None:
    load = lambda name: load_configuration(EXAMPLES / name, C)  # noqa: E731
    assert load("table1_u.json").initial_segment_vector() == TABLE1_U
    assert load("table1_v.json").initial_segment_vector() == TABLE1_V
    assert load("table2.json") == radial(1, 1)
    assert load("table3.json") == radial(2, 2)
    assert load("none.json").r == 0
    assert load("table1_u.json").same_sets(radial(1, 1, shared=True))
    assert load("table1_v.json").same_sets(radial(0, 1))
