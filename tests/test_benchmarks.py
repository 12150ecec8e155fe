"""Every benchmark runs as documented, ``python benchmarks/NAME.py`` from the repository root,
on a real tiny workload, and prints its numbers.

Benchmarks measure, tests do not: nothing here asserts a speed.  Each smoke run's output is
parsed; every time, rate and ratio must be a finite positive number, and where a benchmark
prints a computed fact the test compares it with the paper (Tables 1 and 3, Section 5) or
another independent source, so a benchmark that runs but prints nonsense fails.
"""

from __future__ import annotations

import json
import math
import os
import re
import shutil
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
BENCHMARKS = sorted(p.name for p in (ROOT / "benchmarks").glob("*.py"))

N = r"([-+]?\d[\d,]*(?:\.\d*)?(?:[eE][-+]?\d+)?)"
"""One printed number (a group)."""


def _float(text: str) -> float:
    value = float(text.replace(",", ""))
    assert math.isfinite(value), text
    return value


def _positive(*texts: str) -> list[float]:
    values = [_float(t) for t in texts]
    assert all(v > 0 for v in values), texts
    return values


def _rows(pattern: str, out: str, count: int | None = None) -> list[tuple[str, ...]]:
    rows = re.findall(pattern, out, flags=re.M)
    assert rows, f"no line matches {pattern!r} in:\n{out}"
    if count is not None:
        assert len(rows) == count, (pattern, rows)
    return rows


def check_accuracy(out: str, tmp: Path) -> None:
    """The truth is found on scenes drawn from the geometry: the 7-point F always (3
    solutions, exact data), the shared focal length on nearly all."""
    rows = _rows(rf"^\| `(\w+)` \| (\d+)×(\d+) \| (\d+) \| {N}% \| {N}% \| {N} \|", out, 2)
    found = {name: _float(f) for name, *_, f, _, _ in rows}
    assert found["F"] == 100.0 and found["fEf"] >= 98.0
    for *_, raw_median in rows:
        assert _float(raw_median) < -9


def check_estimate(out: str, tmp: Path) -> None:
    """tropdeg's and PoseLib's robust shared-focal estimates on the same scenes: errors and
    inlier rates are percentages, times positive, every ratio finite."""
    rows = _rows(
        rf"^\s+0%\s+(tropdeg fEf|PoseLib \(its options\))\s+\|\s+{N}%\s+{N}%\s+\|\s+{N}% {N}%",
        out,
        2,
    )
    for _, err, within, precision, recall in rows:
        assert 0 <= _float(err) < 100
        assert all(0 <= _float(v) <= 100 for v in (within, precision, recall))
    _rows(rf"fEf median error of f / PoseLib's {N}", out, 1)


def check_realroots_all(out: str, tmp: Path) -> None:
    """The 7-point F on 20 scenes: 3 complex solutions, 1 or 3 real ones, no failure."""
    ((sols, scenes, mean, failures),) = _rows(
        rf"^\| F \| (\d+) \| (\d+) \| {N} \| .*\| {N}% \| [-\d.]+ \|$", out, 1
    )
    assert (int(sols), int(scenes)) == (3, 20)
    assert 1 <= _float(mean) <= 3 and _float(failures) == 0
    assert (tmp / "realroots_F.json").exists()


def check_cli(out: str, tmp: Path) -> None:
    timed = _rows(rf"^(\S.*?|  CPU \(user \+ sys\))\s+min\s+{N} s\s+median\s+{N} s", out, 6)
    for _, best, median in timed:
        b, m = _positive(best, median)
        assert b <= m
    assert "target" not in out  # a smoke run's times are not compared with the targets
    assert "  degree 354, engine batched" in out  # Table 3's E: 354
    ((points, pieces, fallbacks),) = _rows(r"^  (\d+) points, (\d+) pieces, (\d+) engine", out)
    assert 1 <= int(points) <= 9 and int(pieces) >= 1 and int(fallbacks) == 0


def check_engine(out: str, tmp: Path) -> None:
    ((raw, *numbers),) = _rows(rf"^T1v:F\s+(\d+)\s+{N}\s+{N}\s+{N}x\s+{N}\s+{N}x$", out)
    assert int(raw) == 8  # Table 1: deg F_[v] = 8, and δ = 1
    _positive(*numbers)  # the C and numpy times, their ratio, the rational time and ratio
    _positive(*_rows(rf"^total: C {N} s, numpy {N} s \({N}x\)$", out, 1)[0])


def check_realroots(out: str, tmp: Path) -> None:
    ((scenes, *rate),) = _rows(rf"^noise-free \(fEl\): {N} scenes in {N} s = {N} scenes/s$", out)
    assert int(scenes) == 20
    _positive(*rate)
    for tv in _rows(rf"^Table [56] \(noise-free, .*\): TV distance {N}$", out, 2):
        assert 0 <= _float(tv) <= 1
    ((err_l, err_f),) = _rows(rf"median log10 rel\. error λ {N}, f {N}$", out, 1)
    assert _float(err_l) < 0 and _float(err_f) < 0  # relative errors below 1
    summary = json.loads((tmp / "nf.json").read_text())
    assert summary["runs"] == 20 and summary["benchmark"]["scenes_per_second"] > 0


def check_section_baseline(out: str, tmp: Path) -> None:
    pattern = rf"^T1v\s+F\s+radial\(0,1\)\s+(\d+)\s+(\d+)\s+{N}\s+{N}$"
    ((paper, raw, seconds, gb),) = _rows(pattern, out)
    assert int(paper) == int(raw) == 8  # Table 1 prints 8, and Macaulay2 counts 8 points
    _positive(seconds)
    assert _float(gb) >= 0  # printed to 0.1 s


def check_solvers(out: str, tmp: Path) -> None:
    pattern = (
        rf"^(fEl|fEf)\s+(\d+)×(\d+)\s+(\S+)\s+(\S+)\s+(\S+)\s+(\d+)\s+([02])\s+{N}µs\s+{N}µs"
        rf"\s+{N}×\s+(\S+)µs\s+(\S+)µs$"
    )
    rows = _rows(pattern, out, 4)
    for name, rows_, cols, _, _, _, basis, refine, call, batched, ratio, _, c_call in rows:
        # |B| is the degree: G'_[v] = 23 (Section 5, erratum 1), deg G = 15 (Table 4)
        assert int(basis) == {"fEl": 23, "fEf": 15}[name]
        if name == "fEl":
            assert (int(rows_), int(cols)) == (103, 126)  # the paper's template size
        _positive(call, batched, ratio)
        if refine == "2" and shutil.which("cc"):
            _positive(c_call)  # the exported C file, compiled and timed
    accuracy = _rows(
        rf"refine ([02]): median log10 rel\. error λ {N}, f {N}; .*\(> 1e-4\) {N}%$", out
    )
    assert len(accuracy) == 2
    for _, err_l, err_f, failures in accuracy:
        assert _float(err_l) < 0 and _float(err_f) < 0 and 0 <= _float(failures) <= 100
    assert len(_rows(rf"^  (?:PoseLib|tropdeg) : median .* {N} µs per call$", out)) == 2
    _positive(*_rows(rf"^  (?:fEl|fEf): one call / one instance of a batch of 8: {N} ", out, 2))
    _positive(*_rows(rf"^  fEf per call / PoseLib per call: {N} \(≤ 2\)$", out, 1))


def check_realroots_msolve(out: str, tmp: Path) -> None:
    rows = _rows(r"^(F|Fl)\s+(\d+)×(\d+)\s+(\d+)\s+(\d+)\s+(\d+)\s+([\d.]+)", out, 2)
    for name, _, _, scenes, _, complete, _ in rows:
        # the experiments' count (solve_batch_complete) counts every real solution
        assert int(scenes) == 3 and int(complete) == 3, name
    doc = json.loads((tmp / "msolve.json").read_text())
    assert [r["solver"] for r in doc["results"]] == ["F", "Fl"]


def check_colpiv(out: str, tmp: Path) -> None:
    rows = _rows(
        rf"^Fl1l2\s+(lu|colpiv|lu-expanded|colpiv-expanded)\s+(\d+)×(\d+)\s+{N}\s+{N}\s+{N}"
        rf"\s+{N}\s+{N}\s+{N}\s+(\d+)/(\d+)$",
        out,
        4,
    )
    for stage, *_, agree, scenes in rows:
        assert int(scenes) == 1 and int(agree) == 1, stage  # msolve's count on one scene
    doc = json.loads((tmp / "colpiv.json").read_text())
    assert [r["stage"] for r in doc["results"]][:2] == ["lu", "colpiv"]
    assert json.loads((tmp / "counts.json").read_text())  # msolve's count, kept


def check_declared(out: str, tmp: Path) -> None:
    rows = _rows(
        rf"^(P4Pfr|F \(declared, a \.\.\. i\))\s+(\d+)×(\d+)\s+(\d+)\s+{N}%\s+{N}%\s+{N}\s+"
        rf"{N}%\s+{N} ms\s+{N} ms\s+{N}$",
        out,
        2,
    )
    for name, _, _, basis, found, *_ in rows:
        assert int(basis) == {"P4Pfr": 12}.get(name, 3)  # the cut's count; deg V(det) = 3
        assert 0 <= _float(found) <= 100
    for row in rows:
        _positive(*row[-3:])


def check_sweep(out: str, tmp: Path) -> None:
    assert _rows(r"^(5) configurations \(seed 2026, exponents <= 3,", out, 1)
    assert _rows(r"^internal errors: (0)$", out, 1)
    assert _rows(r"^second translate agreed on (5) configurations$", out, 1)
    _positive(*_rows(rf"^total: {N} s$", out, 1))
    models = _rows(rf"^  (F|E)\s+(\d+) configurations\s+{N} s$", out, 2)
    assert sum(int(k) for _, k, _ in models) == 5
    _positive(*(s for _, _, s in models))


def check_tables(out: str, tmp: Path) -> None:
    _positive(*_rows(rf"^start-up \(Python, import tropdeg\): {N} s$", out, 1))
    rows = _rows(rf"^(T1v:F|T1v:E)\s+(\d+)\s+{N}\s+{N}\s+{N}$", out, 2)
    for entry, degree, tropical, m2, ratio in rows:
        assert int(degree) == {"T1v:F": 8, "T1v:E": 26}[entry]  # Table 1
        _positive(tropical, m2, ratio)
    _positive(*_rows(rf"^Macaulay2 / tropical: min {N}x, max {N}x$", out, 1)[0])


def check_user_fans(out: str, tmp: Path) -> None:
    pattern = (
        rf"^  G25: {N} s in all \({N} s of CPU, tropdeg and gfan\); f-vector \(10, 15\); "
        rf"multiplicities \{{'1': 15\}}; degree 5 \({N} s\); group of order 120$"
    )
    # trop G(2,5): the space of phylogenetic trees on 5 leaves, 10 rays and 15 cones, all of
    # multiplicity 1 (Speyer-Sturmfels); deg G(2,5) = 5; S_5 has order 120
    ((seconds, cpu, degree_seconds),) = _rows(pattern, out)
    _positive(seconds)
    assert _float(cpu) >= 0 and _float(degree_seconds) >= 0  # printed to 0.1 s
    for s in _rows(rf"^\s+{N} s  gfan _tropical", out):
        assert _float(s) >= 0


#: The smoke run of each benchmark: its arguments ({tmp} is a temporary folder), what it
#: needs, and the check of its output.
SMOKE: dict[str, tuple[list[str], list[pytest.MarkDecorator], Callable[[str, Path], None]]] = {
    "cli.py": (["--quick"], [pytest.mark.slow], check_cli),
    "engine.py": (["--only", "T1v:F", "--repeat", "1"], [pytest.mark.kernels], check_engine),
    "realroots.py": (
        ["--runs", "20", "--chunk-size", "10", "--workers", "1", "--out", "{tmp}/nf.parquet"],
        [pytest.mark.pyarrow],
        check_realroots,
    ),
    "section_baseline.py": (
        ["--only", "T1v:F", "--seeds", "0"],
        [pytest.mark.macaulay2, pytest.mark.slow],
        check_section_baseline,
    ),
    "solvers.py": (
        ["--only", "fEl,fEf", "--scenes", "20", "--batch", "8", "--calls", "2"],
        [pytest.mark.poselib],
        check_solvers,
    ),
    "accuracy.py": (["--scenes", "100", "--only", "F,fEf"], [], check_accuracy),
    "estimate.py": (
        ["--scenes", "2", "--points", "60", "--rates", "0", "--only", "fEf"],
        [pytest.mark.poselib],
        check_estimate,
    ),
    "realroots_all.py": (
        ["--solvers", "F", "--runs", "20", "--out-dir", "{tmp}"],
        [pytest.mark.pyarrow],
        check_realroots_all,
    ),
    "realroots_msolve.py": (
        ["--solvers", "F", "Fl", "--scenes", "3", "--out", "{tmp}/msolve.json"],
        [pytest.mark.msolve],
        check_realroots_msolve,
    ),
    "colpiv.py": (
        [
            "--solvers",
            "Fl1l2",
            "--scenes",
            "3",
            "--msolve",
            "1",
            "--old",
            "HEAD",
            "--out",
            "{tmp}/colpiv.json",
            "--counts",
            "{tmp}/counts.json",
        ],
        [pytest.mark.msolve],
        check_colpiv,
    ),
    "declared.py": (
        ["--scenes", "20", "--calls", "3"],
        [pytest.mark.gfan, pytest.mark.macaulay2],
        check_declared,
    ),
    "sweep.py": (
        ["--count", "5", "--models", "F,E", "--max-exponent", "3", "--check-every", "1"],
        [],
        check_sweep,
    ),
    "tables.py": (
        ["--only", "T1v:F", "T1v:E"],
        [pytest.mark.macaulay2, pytest.mark.slow],
        check_tables,
    ),
    "user_fans.py": (["--only", "G25"], [pytest.mark.gfan], check_user_fans),
}


def test_every_benchmark_has_a_smoke_run():
    assert sorted(SMOKE) == BENCHMARKS


@pytest.mark.parametrize(
    "name", [pytest.param(name, marks=marks) for name, (_, marks, _) in SMOKE.items()]
)
def test_benchmark_runs_a_tiny_workload_from_the_repository_root(name, tmp_path):
    args, _, check = SMOKE[name]
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["TROPDEG_CACHE_DIR"] = str(tmp_path / "cache")
    done = subprocess.run(
        [sys.executable, f"benchmarks/{name}", *(a.format(tmp=tmp_path) for a in args)],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr
    check(done.stdout, tmp_path)
