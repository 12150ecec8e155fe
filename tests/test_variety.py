"""trop(X) of a model: shipped fans, user models computed with gfan and cached."""

from __future__ import annotations

import json

import pytest

from tropdeg.backends import gfan
from tropdeg.cli import main
from tropdeg.errors import CacheError, ModelError, ToolError
from tropdeg.tropical.fan import Convention
from tropdeg.tropical.variety import describe, tropical_variety

CUBIC = {
    "name": "twisted cubic",
    "variables": ["a", "b", "c", "d"],
    "equations": ["b^2 - a*c", "b*c - a*d", "c^2 - b*d"],
}
CONIC = {"name": "conic", "variables": ["x", "y", "z"], "equations": ["x^2 + y^2 - z^2"]}


def _write(tmp_path, name, data):
    path = tmp_path / name
    path.write_text(json.dumps(data))
    return path


def test_builtin_fans_are_in_the_min_convention():
    variety = tropical_variety("E")
    assert variety.fan.convention is Convention.MIN
    assert variety.summary["f_vector"] == [591, 4506, 12588, 15102, 6498]
    assert describe("E").summary == variety.summary


def test_whole_space():
    variety = tropical_variety("P8")
    assert variety.fan.dim == 9 and variety.stabilizer == ()


@pytest.mark.gfan
def test_user_model_is_computed_once_then_cached(tmp_path, user_cache, monkeypatch, capsys):
    path = _write(tmp_path, "cubic.json", CUBIC)
    assert main(["fan", "--ideal", str(path), "--json"]) == 0
    first = json.loads(capsys.readouterr().out)
    assert first["provenance"]["commands"][0].startswith("gfan _tropicalstartingcone")
    assert first["provenance"]["checks"]["prime"].startswith("not checked")
    cached = list((user_cache / "fans").iterdir())
    assert len(cached) == 1
    # the second time gfan is not needed
    monkeypatch.setenv("TROPDEG_GFAN", str(tmp_path / "no-gfan"))
    gfan.clear_cache()
    try:
        assert main(["degree", "--model", str(path), "--json"]) == 0
        assert json.loads(capsys.readouterr().out)["degree"] == 3
    finally:
        gfan.clear_cache()


@pytest.mark.gfan
def test_user_hypersurface_degree_from_gfan(tmp_path, user_cache):
    path = _write(tmp_path, "conic.json", CONIC)
    variety = tropical_variety(str(path))
    assert variety.provenance["checks"]["prime"].startswith("irreducible")
    from tropdeg import degree

    assert degree(str(path), {"sets": {"z": [[0], [1], [2]]}}).degree == 4  # 2·|u| - Ψ(u)


def test_missing_gfan_is_a_one_line_error(tmp_path, user_cache, monkeypatch, capsys):
    path = _write(tmp_path, "cubic.json", CUBIC)
    monkeypatch.setenv("TROPDEG_GFAN", str(tmp_path / "no-gfan"))
    monkeypatch.setenv("PATH", str(tmp_path))
    gfan.clear_cache()
    try:
        with pytest.raises(ToolError):
            tropical_variety(str(path))
        assert main(["fan", "--ideal", str(path)]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "apt-get install gfan" in err
    finally:
        gfan.clear_cache()
    assert not (user_cache / "fans").exists() or not list((user_cache / "fans").iterdir())


@pytest.mark.parametrize(
    "data, fragment",
    [
        ({"name": "bad", "variables": ["a", "b"], "equations": ["a^2 - b"]}, "not homogeneous"),
        ({"name": "bad", "variables": ["a", "b"], "equations": ["a^2 - c^2"]}, "c"),
        (
            {"name": "two lines", "variables": ["a", "b", "c"], "equations": ["a^2 - b^2"]},
            "not irreducible",
        ),
    ],
)
def test_bad_user_models_change_nothing(tmp_path, user_cache, capsys, data, fragment):
    path = _write(tmp_path, "bad.json", data)
    with pytest.raises(ModelError, match=fragment):
        tropical_variety(str(path))
    assert main(["fan", "--ideal", str(path)]) == 2
    assert capsys.readouterr().err.count("\n") == 1
    assert not (user_cache / "fans").exists() or not list((user_cache / "fans").iterdir())


@pytest.mark.gfan
def test_corrupted_user_cache_is_reported_not_recomputed(tmp_path, user_cache, capsys):
    path = _write(tmp_path, "conic.json", CONIC)
    tropical_variety(str(path))
    (cached,) = (user_cache / "fans").iterdir()
    cached.write_bytes(cached.read_bytes()[:100])
    with pytest.raises(CacheError, match="corrupted or truncated"):
        tropical_variety(str(path))
    assert main(["fan", "--ideal", str(path)]) == 2
    assert "delete it" in capsys.readouterr().err
