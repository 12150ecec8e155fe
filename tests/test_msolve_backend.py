"""The msolve runner: serializer, parser, and real roots of systems with known answers."""

from __future__ import annotations

from fractions import Fraction

import pytest

from tropdeg.backends import msolve
from tropdeg.errors import ToolError


def _have_msolve() -> bool:
    try:
        msolve.MSOLVE.path()
    except ToolError:
        return False
    return True


needs_msolve = pytest.mark.skipif(not _have_msolve(), reason="msolve not installed")

CIRCLE = {(2, 0): 1, (0, 2): 1, (0, 0): -4}  # x² + y² = 4
HYPERBOLA = {(1, 1): 2, (0, 0): -1}  # 2xy = 1


def test_serialize_exact_rationals() -> None:
    text = msolve.serialize(("x", "y"), [CIRCLE, {(1, 0): Fraction(-3, 2), (0, 1): 1}])
    assert text == "x,y\n0\n1*x^2+1*y^2-4,\n-3/2*x+1*y\n"


@pytest.mark.parametrize(
    ("variables", "polys", "match"),
    [
        (("x", "x"), [CIRCLE], "distinct"),
        (("x", "y;rm"), [CIRCLE], "variable name"),
        (("x", "y"), [], "no polynomials"),
        (("x", "y"), [{(1,): 1}], "exponent"),
        (("x", "y"), [{(1, 0): 0.5}], "exact rational"),
    ],
)
def test_serialize_refuses(variables: tuple[str, ...], polys: list, match: str) -> None:
    with pytest.raises(ToolError, match=match):
        msolve.serialize(variables, polys)


def test_parse_formats() -> None:
    text = "[0, [1,\n[[[-3 / 2^1, -1], [5, 23 / 2^2]], [[1, 2], [0, 0]]]\n]]:\n"
    roots = msolve.parse(text, ("x", "y"))
    assert len(roots) == 2
    assert roots.boxes[0] == ((Fraction(-3, 2), Fraction(-1)), (Fraction(5), Fraction(23, 4)))
    assert len(msolve.parse("[0, [1,\n[]\n]]:", ("x", "y"))) == 0
    assert len(msolve.parse("[-1]:", ("x", "y"))) == 0
    with pytest.raises(ToolError, match="infinitely many"):
        msolve.parse("[1, 2, -1, []]:", ("x", "y"))
    with pytest.raises(ToolError, match="parse"):
        msolve.parse("[0, [1, [x]]]:", ("x", "y"))


@needs_msolve
def test_real_roots_of_known_systems() -> None:
    # circle ∩ hyperbola: 4 real points; the boxes contain them.
    roots = msolve.real_roots(("x", "y"), [CIRCLE, HYPERBOLA])
    assert len(roots) == 4
    for (xl, xh), (yl, yh) in roots.boxes:
        x, y = (xl + xh) / 2, (yl + yh) / 2
        assert abs(float(x * x + y * y - 4)) < 1e-6
        assert abs(float(2 * x * y - 1)) < 1e-6
    # x² + y² = -1, x = y: two complex, no real solutions.
    none = msolve.real_roots(
        ("x", "y"), [{(2, 0): 1, (0, 2): 1, (0, 0): 1}, {(1, 0): 1, (0, 1): -1}]
    )
    assert len(none) == 0
    # no complex solution at all
    assert len(msolve.real_roots(("x",), [{(2,): 1, (0,): 1}, {(1,): 1, (0,): -1}])) == 0
    with pytest.raises(ToolError, match="infinitely many"):
        msolve.real_roots(("x", "y"), [CIRCLE])


def test_missing_binary_is_one_line(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("TROPDEG_MSOLVE", "/nonexistent/msolve")
    msolve.MSOLVE.clear()
    try:
        with pytest.raises(ToolError, match="TROPDEG_MSOLVE") as info:
            msolve.real_roots(("x", "y"), [CIRCLE, HYPERBOLA])
        assert "\n" not in str(info.value)
    finally:
        monkeypatch.delenv("TROPDEG_MSOLVE")
        msolve.MSOLVE.clear()
