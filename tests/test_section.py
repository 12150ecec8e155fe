"""tropdeg.algebra.section (finite-field linear-section counts) and its Macaulay2 runner."""

from __future__ import annotations

import shutil

import pytest

from tropdeg.algebra.section import (
    DEFAULT_PRIME,
    SectionResult,
    section_count,
    section_degree_checked,
    section_script,
)
from tropdeg.backends import macaulay2
from tropdeg.errors import ConfigError, MethodError, ToolError
from tropdeg.models.config import parse_configuration, radial
from tropdeg.models.model import builtin_model, model_from_equations

HAVE_M2 = shutil.which("M2") is not None
needs_m2 = pytest.mark.skipif(not HAVE_M2, reason="Macaulay2 (M2) not installed")


@pytest.fixture
def fresh_lookup():
    macaulay2.clear_cache()
    yield
    macaulay2.clear_cache()


def _conic():
    model = model_from_equations("conic", ["x0", "x1", "x2"], ["x1^2 - x0*x2"], dim=1, degree=2)
    config = parse_configuration({"sets": {"x1": [[1]]}}, model.variables)
    return model, config


# --------------------------------------------------------------------------- no M2 needed


def test_missing_m2_is_one_line_error_with_install_hint(monkeypatch, tmp_path, fresh_lookup):
    monkeypatch.setenv("TROPDEG_M2", str(tmp_path / "no-such-M2"))
    monkeypatch.setenv("PATH", "")
    with pytest.raises(ToolError) as exc:
        section_count(builtin_model("F"), radial(0, 1))
    msg = str(exc.value)
    assert "\n" not in msg
    assert "apt-get install macaulay2" in msg and "TROPDEG_M2" in msg


def test_missing_m2_on_path(monkeypatch, tmp_path, fresh_lookup):
    monkeypatch.delenv("TROPDEG_M2", raising=False)
    monkeypatch.setenv("PATH", str(tmp_path))
    with pytest.raises(ToolError, match="apt-get install macaulay2"):
        macaulay2.find_m2()


def test_script_is_determined_by_seed_and_imposes_torus_and_chart():
    model, config = builtin_model("F"), radial(0, 1)
    a = section_script(model, config, 8, seed=3)
    assert a == section_script(model, config, 8, seed=3)
    assert a != section_script(model, config, 8, seed=4)
    assert f"ZZ/{DEFAULT_PRIME}" in a
    assert "T = ideal(w*t1 - 1);" in a
    assert 'Strategy => "F4"' in a
    # one coefficient per distorted coordinate in each of the 8 linear forms
    body = a.split("L = ideal(")[1].split(");")[0]
    forms = [ln for ln in body.splitlines() if ln.strip()]
    assert len(forms) == 8
    assert all(f.count(" + ") == config.N for f in forms)
    assert "x8*t1" in forms[0]


def test_degree_divides_raw_count_by_delta():
    res = SectionResult(2, DEFAULT_PRIME, 0, 2, 0.1, 0.0, "Macaulay2 test", "")
    assert res.degree(2) == 1
    with pytest.raises(MethodError, match="not divisible"):
        SectionResult(3, DEFAULT_PRIME, 0, 2, 0.1, 0.0, "x", "").degree(2)


def test_mismatched_coordinates_rejected():
    model, _ = _conic()
    with pytest.raises(ConfigError, match="not the variables"):
        section_script(model, radial(0, 1), 2)


# --------------------------------------------------------------------------- real M2 runs

CASES = [
    ("F", parse_configuration({"sets": {}}, builtin_model("F").variables), 3),
    ("F", radial(0, 1), 8),
    ("F", radial(1, 1, shared=True), 16),
    ("E", radial(0, 1), 26),
]


@pytest.mark.macaulay2
@needs_m2
@pytest.mark.parametrize(("name", "config", "expected"), CASES, ids=["F-none", "F-v", "F-u", "E-v"])
def test_known_raw_counts(name, config, expected):
    res = section_count(builtin_model(name), config, seed=0, timeout=120)
    assert res.raw_count == expected
    assert res.engine.startswith("Macaulay2 ")
    assert res.seconds < 30, f"{name}: {res.seconds:.1f} s"


@pytest.mark.macaulay2
@needs_m2
def test_conic_raw_count_is_delta_times_degree():
    model, config = _conic()
    res = section_count(model, config, seed=0, timeout=60)
    # (x0 : x1 λ : x2) with x1² = x0 x2 gives the whole plane; λ and -λ give one point: δ = 2
    assert res.raw_count == 2
    assert res.degree(2) == 1
    assert section_degree_checked(model, config, 2, seeds=(0, 1), timeout=60) == 1
    with pytest.raises(MethodError, match="not divisible"):
        section_degree_checked(model, config, 3, seeds=(0, 1), timeout=60)


@pytest.mark.macaulay2
@needs_m2
def test_dimension_computed_by_m2_when_model_has_none():
    model = model_from_equations("conic", ["x0", "x1", "x2"], ["x1^2 - x0*x2"])
    config = parse_configuration({"sets": {"x1": [[1]]}}, model.variables)
    res = section_count(model, config, seed=5, timeout=60)
    assert (res.raw_count, res.linear_forms) == (2, 2)


@pytest.mark.macaulay2
@needs_m2
def test_m2_failure_shows_command_and_error_line(fresh_lookup):
    with pytest.raises(ToolError) as exc:
        macaulay2.run_script("R = QQ[a];\nx = foo(3);\n", timeout=60, name="broken")
    msg = str(exc.value)
    assert "\n" not in msg
    assert "M2 --script broken.m2" in msg and "error:" in msg


@pytest.mark.macaulay2
@needs_m2
def test_m2_timeout_kills_and_raises(fresh_lookup):
    with pytest.raises(ToolError, match="timed out after 1 s"):
        macaulay2.run_script("while true do sleep 1;\n", timeout=1, name="loop")


def test_checked_rejects_disagreeing_seeds(monkeypatch):
    from tropdeg.algebra import section

    def fake(model, config, *, seed, prime, timeout):
        return SectionResult(10 + seed, prime, seed, 2, 0.0, 0.0, "fake", "")

    monkeypatch.setattr(section, "section_count", fake)
    model, config = _conic()
    with pytest.raises(MethodError, match="disagree"):
        section_degree_checked(model, config, 1, seeds=(0, 1))
    with pytest.raises(MethodError, match="two distinct seeds"):
        section_degree_checked(model, config, 1, seeds=(0,))
