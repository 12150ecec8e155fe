"""tropdeg.solvers.online: every built-in solver finds deg X_[u] solutions on random data."""

from __future__ import annotations

import numpy as np
import pytest

from tropdeg.solvers import BUILTIN, builtin_solver
from tropdeg.solvers.builtin import template_path
from tropdeg.solvers.checks import random_complex_constraints, random_complex_kernels
from tropdeg.solvers.online import online, refine, relative_residuals

NAMES = [s.name for s in BUILTIN if template_path(s.name).exists()]


@pytest.mark.parametrize("name", NAMES)
def test_all_solutions_on_random_complex_data(name: str) -> None:
    """deg X_[u] distinct solutions, each with residual < 1e-8 in the generators of I(X_[u])."""
    solver = builtin_solver(name)
    tpl = solver.template
    rng = np.random.default_rng(11)
    c = random_complex_constraints(solver.problem, rng, 12)
    m, failed, kernels = online(tpl).solve_constraints(c)
    assert not failed.any()
    m = refine(online(tpl).evaluator, kernels, m, 2)
    res = relative_residuals(solver.problem, m)
    good = 0
    for b in range(len(m)):
        mn = m[b] / np.linalg.norm(m[b], axis=-1, keepdims=True)
        mn = mn * np.exp(-1j * np.angle(mn[:, :1]))
        dist = np.linalg.norm(mn[:, None, :] - mn[None, :, :], axis=-1) + np.eye(len(mn))
        if (res[b] < 1e-8).all() and dist.min() > 1e-6:
            good += 1
    assert m.shape[1] == solver.n_solutions == solver.problem.degree
    assert good >= 11, f"{name}: {good}/12 instances with all {solver.n_solutions} solutions"


@pytest.mark.parametrize("name", ["fEl", "fEf", "Efl"])
def test_raw_solutions_without_refinement(name: str) -> None:
    """Before Gauss–Newton, the median residual is already below 1e-8."""
    solver = builtin_solver(name)
    kernels = random_complex_kernels(solver.problem, np.random.default_rng(5), 20)
    m, _ = online(solver.template).solve_kernels(kernels)
    assert np.median(relative_residuals(solver.problem, m)) < 1e-8


def test_a_degenerate_instance_is_flagged_not_guessed() -> None:
    solver = builtin_solver("fEl")
    kernels = random_complex_kernels(solver.problem, np.random.default_rng(1), 3)
    kernels[1] = 0.0  # every template entry zero: elimination must fail
    kernels[2, 0, 0] = np.nan
    m, failed = online(solver.template).solve_kernels(kernels)
    assert failed.tolist() == [False, True, True]
    assert np.isnan(m[1:]).all() and np.isfinite(m[0]).all()


@pytest.mark.parametrize("name", ["fEl", "fEf", "Efl", "F"])
@pytest.mark.parametrize("refine_steps", [0, 2])
def test_batched_equals_per_call(name: str, refine_steps: int) -> None:
    """solve_batch gives, instance by instance, the solutions of solve (same order)."""
    solver = builtin_solver(name)
    pairs = np.random.default_rng(31).uniform(-1, 1, size=(9, solver.problem.n_pairs, 2, 2))
    batch = solver.solve_batch(pairs, refine=refine_steps)
    assert not batch.failed.any()
    for b in range(len(pairs)):
        one = solver.solve(pairs[b], refine=refine_steps)
        assert np.array_equal(one.real, batch.real[b])
        np.testing.assert_allclose(one.m, batch.m[b], rtol=0, atol=1e-12)
        np.testing.assert_allclose(one.lam, batch.lam[b], rtol=1e-9, atol=1e-12)
        if one.f is not None:
            np.testing.assert_allclose(one.f**2, batch.f[b] ** 2, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(one.residual, batch.residual[b], rtol=1e-6, atol=1e-15)


@pytest.mark.msolve
@pytest.mark.parametrize("name", ["F", "fEf", "Fl", "fEl"])
def test_the_count_of_real_solutions_is_msolves(name: str) -> None:
    """An independent method: msolve isolates the real roots of the exact system of the same
    rational data (:meth:`Solver.system`); the floating-point solver finds as many real
    solutions.  (Issue 19: this replaces a comparison with the solutions of an earlier
    implementation, which only showed that nothing had changed.)"""
    from fractions import Fraction

    from tropdeg.backends import msolve, polytext

    solver = builtin_solver(name)
    rng = np.random.default_rng(2026)
    for _ in range(2):
        ints = rng.integers(-900, 900, size=(solver.problem.n_pairs, 2, 2))
        exact = [[[Fraction(int(v), 1024) for v in pt] for pt in pair] for pair in ints]
        system = solver.system(exact)
        polys = [polytext.parse(q, system.variables) for q in system.polynomials]
        roots = msolve.real_roots(system.variables, polys, timeout=120)
        numeric = solver.solve(ints / 1024.0)
        assert int(numeric.real.sum()) == len(roots), name


@pytest.mark.msolve
@pytest.mark.slow
@pytest.mark.parametrize(("name", "scenes"), [("Fl", 16), ("Efl", 5)])
def test_the_count_of_real_solutions_is_msolves_on_scenes(name: str, scenes: int) -> None:
    """The same independent count on scenes drawn from the geometry (the scenes' pairs
    rounded to multiples of 2^-16, so that msolve sees the same data), by the counting path
    of the experiments (``solve_batch_complete``).  8pt F+λ's template (28×39) finds the
    truth on 99.8% of scenes and loses real solutions on 23 of these 400 — 4 of the first
    16 (scenes 3, 12, 13, 15: 9, 9, 7, 8 real where msolve has 10, 10, 8, 10); those are
    not certified complete, so its complete template (194×210) solves them again, and every
    count must be msolve's."""
    from fractions import Fraction

    from tropdeg.backends import msolve, polytext
    from tropdeg.solvers.scenes import two_view

    solver = builtin_solver(name)
    sc = two_view(solver.problem, 400, seed=11)  # the finding's scenes; the first ones here
    scale = 2**16
    for b in range(scenes):
        ints = np.round(sc.pairs[b] * scale).astype(np.int64)
        exact = [[[Fraction(int(v), scale) for v in pt] for pt in pair] for pair in ints]
        system = solver.system(exact)
        polys = [polytext.parse(q, system.variables) for q in system.polynomials]
        roots = msolve.real_roots(system.variables, polys, timeout=120)
        out = solver.solve_batch_complete((ints / scale)[None])
        assert out.certified is not None and out.certified[0], (name, b)
        assert int(out.real[0].sum()) == len(roots), (name, b)


def test_a_failed_template_write_leaves_the_old_file_byte_identical(tmp_path) -> None:
    """A write cut short by the file-size limit (as by a full disk) is a one-line error, and
    the file that was there is left as it was (issue 18)."""
    import subprocess
    import sys

    old = tmp_path / "existing.json"
    old.write_bytes(b'{"kept": true}\n' * 10)
    before = old.read_bytes()
    script = (
        "import resource, signal, sys\n"
        "from tropdeg.errors import TropdegError\n"
        "from tropdeg.solvers import builtin_solver\n"
        "tpl = builtin_solver('fEl').template\n"
        "signal.signal(signal.SIGXFSZ, signal.SIG_IGN)\n"
        "resource.setrlimit(resource.RLIMIT_FSIZE, (4096, 4096))\n"
        "try:\n"
        "    tpl.write(sys.argv[1])\n"
        "except TropdegError as exc:\n"
        "    print(exc); sys.exit(2)\n"
    )
    run = subprocess.run(
        [sys.executable, "-c", script, str(old)], capture_output=True, text=True, timeout=120
    )
    assert run.returncode == 2, run.stderr
    assert "cannot write template file" in run.stdout
    assert old.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["existing.json"]


def test_a_template_written_to_a_full_device_is_a_one_line_error() -> None:
    from tropdeg.errors import OutputError

    with pytest.raises(OutputError, match="cannot write template file"):
        builtin_solver("F").template.write("/dev/full")
