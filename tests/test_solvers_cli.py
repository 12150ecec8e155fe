"""tropdeg/cli/solvers.py: tropdeg solver build, solver list, solve."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from tropdeg.cli import main
from tropdeg.experiments.scenes import generate


def _pairs_file(tmp_path: Path, pairs: object) -> Path:
    path = tmp_path / "pairs.json"
    path.write_text(json.dumps({"pairs": pairs}))
    return path


@pytest.mark.parametrize(
    "command", [["solver"], ["solver", "build"], ["solver", "list"], ["solve"]]
)
def test_every_command_has_help(command: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main([*command, "--help"])
    assert exc.value.code == 0
    assert "usage:" in capsys.readouterr().out


def test_solver_list_shows_sizes_and_published_ones(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["solver", "list"]) == 0
    out = capsys.readouterr().out
    assert "fEl" in out and "103×126" in out and "paper 103×126" in out
    assert main(["solver", "list", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    names = [s["name"] for s in data["solvers"]]
    assert names[:2] == ["fEl", "Fl"]
    el = next(s for s in data["solvers"] if s["name"] == "El")
    # El by column pivoting on eq. (26): its standard basis has deg X_[u] = 52 monomials
    assert el["formulation"] == "nullspace (26)" and el["basis"] == el["solutions"] == 52
    assert el["template"] == [493, 495]
    assert el["seconds_per_instance"] is None  # timed only when asked
    fl = next(s for s in data["solvers"] if s["name"] == "Fl")
    # an elimination within autogen's 32×50, the paper's construction as its complete one
    assert fl["template"][0] <= 32 and fl["template"][1] <= 50
    assert fl["complete_template"] == [194, 210] and el["complete_template"] is None


def test_solver_list_times_each_solver_when_asked(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["solver", "list", "--time", "5", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert all(s["seconds_per_instance"] > 0 for s in data["solvers"])


def test_solve_prints_the_true_solution(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    scene = generate("noise-free", 1, seed=21)
    path = _pairs_file(tmp_path, scene.pairs[0].tolist())
    assert main(["solve", "--solver", "fEl", "--points", str(path), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["complex_solutions"] == 23
    best = min(data["solutions"], key=lambda s: abs(s["lambda"][0] - scene.lam[0]))
    assert best["lambda"] == [pytest.approx(scene.lam[0], rel=1e-8)]
    assert best["f"] == pytest.approx(scene.f[0], rel=1e-8)
    assert best["residual"] < 1e-8
    assert np.abs(np.abs(np.vdot(np.array(best["E"]), scene.E[0])) - 1) < 1e-8
    assert data["certified"] is True  # 23 distinct zeros: every solution (solve_batch_complete)
    assert main(["solve", "--solver", "fEl", "--points", str(path)]) == 0
    assert "real of 23 complex solutions, all certified" in capsys.readouterr().out


def test_solve_counts_fls_real_solutions_with_its_complete_template(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The scene where Fl's 28×39 gives a spurious complex pair for two real solutions
    (tests/test_solvers_solver.py): tropdeg solve prints all 12 real ones, certified."""
    from tropdeg.solvers import builtin_solver
    from tropdeg.solvers.scenes import two_view

    pairs = two_view(builtin_solver("Fl").problem, 500, seed=4).pairs[232]
    path = _pairs_file(tmp_path, pairs.tolist())
    assert main(["solve", "--solver", "Fl", "--points", str(path), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["certified"] is True and len(data["solutions"]) == 12


@pytest.mark.parametrize(
    "pairs, message",
    [
        ([[[0, 0], [1, 1]]] * 2, "too few"),
        ("nonsense", "every pair"),
        ([[[0, 0], [1, "x"]]], "every pair"),
    ],
)
def test_bad_points_are_one_line_errors(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], pairs: object, message: str
) -> None:
    path = _pairs_file(tmp_path, pairs)
    assert main(["solve", "--solver", "fEl", "--points", str(path)]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def test_repeated_and_degenerate_points_are_one_line_errors(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    pairs = generate("noise-free", 1, seed=2).pairs[0].tolist()
    pairs[3] = pairs[0]
    assert main(["solve", "--solver", "fEl", "--points", str(_pairs_file(tmp_path, pairs))]) == 2
    assert "repeat" in capsys.readouterr().err
    t = np.linspace(0.1, 0.7, 7)
    line = [[[v, 2 * v], [v, 2 * v]] for v in t]
    assert main(["solve", "--solver", "fEl", "--points", str(_pairs_file(tmp_path, line))]) == 2
    assert "rank-deficient" in capsys.readouterr().err
    nan = tmp_path / "nan.json"
    nan.write_text('{"pairs": [[[NaN, 0], [1, 1]]]}')
    assert main(["solve", "--solver", "fEl", "--points", str(nan)]) == 2
    capsys.readouterr()


def test_unknown_solver_and_tampered_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    pairs = _pairs_file(tmp_path, generate("noise-free", 1, seed=2).pairs[0].tolist())
    assert main(["solve", "--solver", "nope.json", "--points", str(pairs)]) == 2
    assert capsys.readouterr().err.count("\n") == 1
    from tropdeg.solvers.builtin import template_path

    data = json.loads(template_path("fEl").read_text())
    data["basis"][0] = [9, 9, 9, 9]
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(data))
    assert main(["solve", "--solver", str(bad), "--points", str(pairs)]) == 2
    assert "checksum" in capsys.readouterr().err


@pytest.mark.macaulay2
@pytest.mark.skipif(shutil.which("M2") is None, reason="needs Macaulay2")
def test_solver_build_then_solve(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Build the 7pt F solver from the model, then solve with the file."""
    out = tmp_path / "f7.json"
    assert main(["solver", "build", "--model", "F", "--out", str(out), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["template"] == [1, 4] and data["basis"] == data["degree"] == 3
    rng = np.random.default_rng(0)
    pairs = _pairs_file(tmp_path, rng.uniform(-1, 1, (7, 2, 2)).tolist())
    assert main(["solve", "--solver", str(out), "--points", str(pairs), "--json"]) == 0
    sol = json.loads(capsys.readouterr().out)
    assert sol["complex_solutions"] == 3
    for s in sol["solutions"]:
        assert abs(np.linalg.det(np.array(s["X"]))) < 1e-10
        assert s["f"] is None and s["lambda"] == [] and s["E"] is None


def test_a_template_name_cannot_rewrite_the_terminal(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Issue 18: template names were printed raw (escape sequences); and a template whose
    model is not built in says that its equations are taken on trust."""
    from tropdeg.solvers.builtin import template_path
    from tropdeg.solvers.template import Template

    data = json.loads(template_path("fEf").read_text())
    data["problem"]["name"] = "evil\x1b[2J\rname"
    data["problem"]["model"] = "someone_elses_model.json"
    payload = {k: v for k, v in data.items() if k != "sha256"}
    tpl = tmp_path / "t.json"
    tpl.write_text(json.dumps({**payload, "sha256": Template._digest(payload)}))
    pairs = np.random.default_rng(3).uniform(-1, 1, (6, 2, 2)).tolist()
    assert main(["solve", "--solver", str(tpl), "--points", str(_pairs_file(tmp_path, pairs))]) == 0
    out = capsys.readouterr().out
    assert "\x1b" not in out and "\r" not in out
    assert out.startswith("evil\\x1b[2J\\rname: ")
    assert "taken on trust" in out


def test_points_beyond_floats_are_a_one_line_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Issue 18: an integer too large for a float in a points file was an internal error."""
    path = _pairs_file(tmp_path, [[[10**400, 1], [1, 1]]] * 6)
    assert main(["solve", "--solver", "fEf", "--points", str(path)]) == 2
    err = capsys.readouterr().err
    assert "finite numbers" in err and len(err.strip().splitlines()) == 1


def test_a_negative_seed_is_a_one_line_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Issue 18: ``solver build --seed -1`` was an internal error."""
    out = tmp_path / "t.json"
    assert main(["solver", "build", "--model", "F", "--out", str(out), "--seed", "-1"]) == 2
    assert "--seed must be an integer ≥ 0" in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.macaulay2
@pytest.mark.slow
def test_solver_build_parses_its_configuration_once(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """Issue 19: ``solver build`` parsed the configuration three ways (for the camera, the
    problem and the degree).  It is parsed once, at the boundary, and passed down."""
    import tropdeg.models.config as config_mod

    calls = []
    real = config_mod.parse_configuration

    def counting(obj, coordinates):  # type: ignore[no-untyped-def]
        calls.append(obj)
        return real(obj, coordinates)

    monkeypatch.setattr(config_mod, "parse_configuration", counting)
    out = tmp_path / "t.json"
    code = main(
        ["solver", "build", "--model", "Gp", "--u", "examples/table1_v.json",
         "--formulation", "nullspace", "--basis", "standard", "--out", str(out), "--json"]
    )  # fmt: skip
    assert code == 0, capsys.readouterr().err
    assert len(calls) == 1
    assert json.loads(capsys.readouterr().out)["template"] == [103, 126]
