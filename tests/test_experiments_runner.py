"""The experiment runner: deterministic chunks, resumable files, Dask = local, bad input.

The runner's machinery is tested with a small stand-in solver defined here (it is not a
solver of anything: it returns deterministic pseudo-solutions of the data's shape), passed to
the library as an object (``solver=``; a results file only ever names a built-in solver or a
template's SHA-256).  The real f+E+λ solver is exercised by tests/test_experiments_fel.py and
by the command-line tests.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterator
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from tropdeg.errors import ExperimentError, OutputError
from tropdeg.experiments import report, runner, scenes
from tropdeg.experiments.runner import Experiment
from tropdeg.solvers.camera import focal_squared_27

pytestmark = pytest.mark.pyarrow  # results files are parquet


class StandIn:
    """Deterministic pseudo-solutions: 23 per instance from the null space of C."""

    def solve_batch(
        self, pairs: np.ndarray, residuals: bool = True, refine: int = 0
    ) -> SimpleNamespace:
        ul, vl = pairs[:, :, 0, 0], pairs[:, :, 0, 1]
        ur, vr = pairs[:, :, 1, 0], pairs[:, :, 1, 1]
        r2 = ur**2 + vr**2
        one = np.ones_like(ul)
        c = np.stack(
            [ul * ur, ul * vr, ul, ul * r2, vl * ur, vl * vr, vl, vl * r2, ur, vr, one, r2], -1
        )
        _, _, vt = np.linalg.svd(c)
        null = vt[:, 7:, :]  # (B, 5, 12)
        coeffs = np.cos(np.arange(23 * 5).reshape(23, 5))
        m = np.einsum("sk,bkj->bsj", coeffs, null)
        x = m[..., [0, 1, 2, 4, 5, 6, 8, 9, 10]].reshape(*m.shape[:2], 3, 3)
        lam = m[..., 3] / m[..., 2]
        real = np.sin(1e3 * m[..., 0]) > 0
        failed = np.abs(np.sin(1e4 * ul[:, 0])) < 0.02
        return SimpleNamespace(
            X=x.astype(complex), lam=lam[..., None].astype(complex), real=real, failed=failed
        )


SOLVER = StandIn()


def small(**kw: object) -> Experiment:
    args: dict[str, object] = {
        "scenario": "noise-free",
        "runs": 45,
        "seed": 3,
        "chunk_size": 10,
    }
    args.update(kw)
    return Experiment(**args)  # type: ignore[arg-type]


def test_chunks_do_not_depend_on_order(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The chunks run in reverse and in a shuffled order, in one process, give the file of the
    chunks run in order, byte for byte; and chunk i holds the scenes of the i-th child of
    ``SeedSequence(seed).spawn``, drawn here without the runner."""
    exp = small()  # 5 chunks
    in_order = runner.run(
        exp, tmp_path / "in-order.parquet", workers=1, progress=False, solver=SOLVER
    )
    order: list[int] = []  # the order to run the chunks in
    ran: list[int] = []

    def local(exp: Experiment, todo: list[int], workers: int, solver: object) -> Iterator:
        assert sorted(todo) == sorted(order)
        for i in order:
            ran.append(i)
            yield i, runner.run_chunk(exp, i, solver)

    monkeypatch.setattr(runner, "_local", local)  # the local scheduler, in an order we choose
    for name, chosen in [("reversed", [4, 3, 2, 1, 0]), ("shuffled", [2, 4, 0, 3, 1])]:
        order[:], ran[:] = chosen, []
        out = runner.run(
            exp, tmp_path / f"{name}.parquet", workers=1, progress=False, solver=SOLVER
        )
        assert ran == chosen, name
        assert _bytes(out) == _bytes(in_order), name
    _, cols = runner.load(in_order)
    assert list(cols["scene"]) == list(range(45))
    children = np.random.SeedSequence(3).spawn(exp.n_chunks)
    for i in (0, 2, 4):
        s = scenes.generate("noise-free", len(range(*exp.chunk_range(i))), children[i])
        np.testing.assert_array_equal(cols["f"][10 * i : 10 * i + len(s.f)], s.f)
        np.testing.assert_array_equal(cols["lam"][10 * i : 10 * i + len(s.f)], s.lam)


def test_counts_on_known_solutions() -> None:
    s = scenes.generate("noise-free", 4, seed=1)
    x = np.zeros((4, 5, 3, 3), dtype=complex)
    lam = np.zeros((4, 5), dtype=complex)
    x[:, 0], lam[:, 0] = s.X, s.lam  # the truth, real
    x[:, 1], lam[:, 1] = -s.X, s.lam + 0.1  # real, f² > 0, farther away
    x[:, 2] = s.X.transpose(0, 2, 1) * np.array([1, 1, -1])  # some other real matrix
    x[:, 3:] = s.X[:, None] + 1j  # non-real
    real = np.array([True, True, True, False, False])[None].repeat(4, 0)
    sol = runner.Solutions(x, lam, real, np.ones((4, 5), bool), np.zeros(4, bool))
    cols = runner.count_solutions(sol, s.f, s.lam)
    assert list(cols["n_real"]) == [3] * 4
    f2 = focal_squared_27(x[:, 2].real)
    assert list(cols["n_positive_f"]) == list(2 + (f2 > 0))
    assert np.all(cols["err_f"] < 1e-12)
    assert np.all(cols["err_lambda"] < 1e-12)


def _bytes(p: Path) -> bytes:
    return p.read_bytes()


def test_interrupted_then_resumed_equals_uninterrupted(tmp_path: Path) -> None:
    exp = small()
    whole = runner.run(exp, tmp_path / "whole.parquet", workers=1, progress=False, solver=SOLVER)
    cut = tmp_path / "cut.parquet"

    def stop_after(index: int) -> None:
        if index == 1:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        runner.run(exp, cut, workers=1, progress=False, on_chunk=stop_after, solver=SOLVER)
    assert not cut.exists()
    part = runner.partial_dir(cut)
    assert sorted(p.name for p in part.glob("chunk-*")) == [
        "chunk-000000.parquet",
        "chunk-000001.parquet",
    ]
    seen: list[int] = []
    runner.run(exp, cut, workers=1, progress=False, on_chunk=seen.append, solver=SOLVER)
    assert seen == [2, 3, 4]  # only the missing chunks ran
    assert not part.exists()
    assert _bytes(cut) == _bytes(whole)
    # started again on a finished file: nothing to do, nothing changed
    runner.run(exp, cut, workers=1, progress=False, on_chunk=seen.append, solver=SOLVER)
    assert seen == [2, 3, 4]
    assert _bytes(cut) == _bytes(whole)


def test_worker_count_does_not_change_results(tmp_path: Path) -> None:
    exp = small()
    one = runner.run(exp, tmp_path / "one.parquet", workers=1, progress=False, solver=SOLVER)
    two = runner.run(exp, tmp_path / "two.parquet", workers=2, progress=False, solver=SOLVER)
    assert _bytes(one) == _bytes(two)


@pytest.mark.dask
def test_dask_local_cluster_equals_local(tmp_path: Path) -> None:
    import distributed

    exp = small()
    local = runner.run(exp, tmp_path / "local.parquet", workers=1, progress=False, solver=SOLVER)
    with (
        distributed.LocalCluster(
            n_workers=2,
            threads_per_worker=1,
            processes=False,
            protocol="tcp",
            dashboard_address=None,
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        assert cluster.scheduler_address.startswith("tcp://")  # as --scheduler tcp://host:port
        via = runner.run(
            exp, tmp_path / "dask.parquet", scheduler=client, progress=False, solver=SOLVER
        )
        by_address = runner.run(
            exp,
            tmp_path / "addr.parquet",
            scheduler=cluster.scheduler_address,
            progress=False,
            solver=SOLVER,
        )
    assert _bytes(via) == _bytes(local)
    assert _bytes(by_address) == _bytes(local)


def test_report_summary_of_a_run(tmp_path: Path) -> None:
    exp = small()
    out = runner.run(exp, tmp_path / "r.parquet", workers=1, progress=False, solver=SOLVER)
    manifest, cols = runner.load(out)
    doc = report.summary(manifest, cols)
    assert doc["runs"] == 45
    ok = ~cols["failed"]
    want = np.bincount(cols["n_real"][ok]) / ok.sum()
    for k, v in doc["real_roots"].items():
        assert v == pytest.approx(want[int(k)])
    assert sum(doc["positive_f"].values()) == pytest.approx(1.0)
    assert doc["even_rate"] == pytest.approx(np.mean(cols["n_real"][ok] % 2 == 0))
    assert 0 <= doc["tv_distance"]["real_roots"] <= 1
    json.dumps(doc)  # serialisable
    assert "Table 5" in report.text(doc)


# --- bad input ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"scenario": "upside-down"}, "unknown scenario"),
        ({"runs": 0}, "runs must be a positive integer"),
        ({"runs": -5}, "runs must be a positive integer"),
        ({"seed": -1}, "seed"),
        ({"chunk_size": 0}, "chunk size"),
    ],
)
def test_bad_experiments(kw: dict[str, object], match: str) -> None:
    with pytest.raises(ExperimentError, match=match):
        small(**kw)


def test_outputs_that_are_refused(tmp_path: Path) -> None:
    exp = small(runs=5)
    target = tmp_path / "precious.parquet"
    target.write_bytes(b"keep me")
    link = tmp_path / "link.parquet"
    link.symlink_to(target)
    fifo = tmp_path / "fifo.parquet"
    os.mkfifo(fifo)
    for bad, match in [
        (link, "symlink"),
        (fifo, "not a regular file"),
        (tmp_path, "folder"),
        (tmp_path / "missing" / "r.parquet", "does not exist"),
    ]:
        with pytest.raises(OutputError, match=match):
            runner.run(exp, bad, workers=1, progress=False, solver=SOLVER)
    assert target.read_bytes() == b"keep me"
    assert not runner.partial_dir(link).exists()


def test_other_experiment_in_the_way_is_left_intact(tmp_path: Path) -> None:
    out = runner.run(small(), tmp_path / "r.parquet", workers=1, progress=False, solver=SOLVER)
    before = _bytes(out)
    with pytest.raises(ExperimentError, match="another experiment"):
        runner.run(small(seed=4), out, workers=1, progress=False, solver=SOLVER)
    assert _bytes(out) == before
    not_results = tmp_path / "notes.parquet"
    not_results.write_text("hello")
    with pytest.raises(ExperimentError, match="not a tropdeg results file"):
        runner.run(small(), not_results, workers=1, progress=False, solver=SOLVER)
    assert not_results.read_text() == "hello"


@pytest.mark.dask
def test_unreachable_scheduler(tmp_path: Path) -> None:
    out = runner.run(small(), tmp_path / "r.parquet", workers=1, progress=False, solver=SOLVER)
    before = _bytes(out)
    with pytest.raises(ExperimentError, match="cannot reach the Dask scheduler"):
        runner.connect("tcp://127.0.0.1:9", timeout=1)
    with pytest.raises(ExperimentError, match="cannot reach"):
        runner.run(
            small(),
            out,
            scheduler="tcp://127.0.0.1:9",
            progress=False,
            connect_timeout=1,
            solver=SOLVER,
        )
    assert _bytes(out) == before


@pytest.mark.msolve
def test_certified_run_compares_with_the_float_side(tmp_path: Path) -> None:
    exp = small(runs=2, chunk_size=1, certify=True)
    out = runner.run(exp, tmp_path / "c.parquet", workers=1, progress=False, solver=SOLVER)
    manifest, cols = runner.load(out)
    assert set(cols) == {"scene", "f", "lam", *runner.CERTIFIED_COLUMNS}
    assert np.all(cols["n_real_exact"] % 2 == 1)
    fl = runner.float_side(manifest, SOLVER)
    np.testing.assert_array_equal(fl["scene"], cols["scene"])
    doc = report.summary(manifest, cols, fl)
    cert = doc["certified"]
    wrong = np.mean(fl["n_real"][~fl["failed"]] != cols["n_real_exact"][~fl["failed"]])
    assert cert["miscount_rate"]["real_roots"] == pytest.approx(wrong)
    assert cert["scenes"] == 2
    assert "exact %" in report.text(doc)


def _cli(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    from tropdeg.cli import main

    code = main(argv)
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_cli_run_and_report(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "r.parquet"
    base = [
        "experiment",
        "realroots",
        "--scenario",
        "noise-free",
        "--seed",
        "3",
        "--chunk-size",
        "10",
        "--workers",
        "1",
        "--quiet",
    ]
    code, text, _ = _cli([*base, "--runs", "45", "--out", str(out), "--json"], capsys)
    assert code == 0
    doc = json.loads(text)
    assert doc["runs"] == 45
    assert set(doc) >= {
        "runs",
        "real_roots",
        "positive_f",
        "even_rate",
        "failure_rate",
        "median_log10_error",
    }
    code, again, _ = _cli(["experiment", "report", str(out), "--json"], capsys)
    assert code == 0 and json.loads(again) == doc
    before = out.read_bytes()
    for bad, match in [
        (["--runs", "0", "--out", str(out)], "runs must be a positive integer"),
        (["--runs", "-3", "--out", str(out)], "runs must be a positive integer"),
        (["--runs", "45", "--out", str(tmp_path / "no" / "r.parquet")], "does not exist"),
        (["--runs", "46", "--out", str(out)], "another experiment"),
    ]:
        code, _, err = _cli([*base, *bad], capsys)
        assert code == 2, bad
        assert err.count("\n") == 1 and match in err, err
    code, _, err = _cli(
        [*base[:3], "sideways-ish", *base[4:], "--runs", "5", "--out", str(out)], capsys
    )
    assert code == 2 and "unknown scenario" in err and err.count("\n") == 1
    assert out.read_bytes() == before
    code, _, err = _cli(["experiment", "report", str(tmp_path / "none.parquet")], capsys)
    assert code == 2 and "no results file" in err


@pytest.mark.dask
def test_cli_unreachable_scheduler_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "r.parquet"
    argv = ["experiment", "realroots", "--scenario", "noise-free", "--seed", "3", "--runs", "45"]
    argv += ["--workers", "1", "--out", str(out), "--quiet"]
    code, _, err = _cli(
        [*argv, "--scheduler", "tcp://127.0.0.1:9", "--connect-timeout", "1"], capsys
    )
    assert code == 2
    assert err.count("\n") == 1 and "cannot reach the Dask scheduler" in err, err
    assert not out.exists() and not runner.partial_dir(out).exists()


def test_manifests_round_trip_and_old_files_aim_at_the_centre() -> None:
    cube = small()
    assert runner.experiment_of(cube.manifest()) == cube
    assert cube.manifest()["experiment"]["aim"] == "cube"
    centre = small(aim="centre")
    old = centre.manifest()
    assert "aim" not in old["experiment"]  # as files written before aim existed
    assert runner.experiment_of(old) == centre
    assert "grid_bits" not in old["experiment"]
    assert small(certify=True).manifest()["experiment"]["grid_bits"] == 12
    with pytest.raises(ExperimentError, match="aim"):
        small(aim="sky")


def test_a_solver_with_a_complete_template_counts_every_real_solution() -> None:
    """Fl's 28×39 gives a spurious complex pair for two real solutions on this scene (see
    tests/test_solvers_solver.py); the experiments count by solve_batch_complete, which
    solves it again by the 194×210: 12 real, as the 194×210 alone and msolve count."""
    from tropdeg.solvers import builtin_solver
    from tropdeg.solvers.scenes import two_view

    solver = builtin_solver("Fl")
    pairs = two_view(solver.problem, 500, seed=4).pairs[230:235]
    counted = runner.solve_batch(solver, pairs)
    alone = solver.complete.solve_batch(pairs)
    assert np.array_equal(counted.real.sum(axis=1), alone.real.sum(axis=1))
    assert int(counted.real[2].sum()) == 12
