"""tropdeg.solvers.solver: synthetic scenes with known truth, PoseLib as a peer, bad input."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest

from tropdeg.errors import SolverError
from tropdeg.experiments.scenes import generate
from tropdeg.solvers import builtin_solver
from tropdeg.solvers.online import relative_residuals


def _errors(out, truth_f: np.ndarray, truth_lam: np.ndarray) -> np.ndarray:  # type: ignore[no-untyped-def]
    """log10 relative errors (λ, f) of the real solution closest to the truth, per scene."""
    errs = []
    for b in range(len(truth_f)):
        sol = out[b]
        if not sol.real.any():
            errs.append((0.0, 0.0))
            continue
        el = np.abs(sol.lam[sol.real, 0] - truth_lam[b]) / abs(truth_lam[b])
        ef = np.abs(sol.f[sol.real] - truth_f[b]) / truth_f[b]
        i = int(np.argmin(el + ef))
        errs.append((np.log10(el[i] + 1e-300), np.log10(ef[i] + 1e-300)))
    return np.array(errs)


def test_f_e_lambda_finds_the_truth_on_noise_free_scenes() -> None:
    """Section 5.2's scenes: the true (f, λ) is among the real solutions (Figure 1)."""
    scenes = generate("noise-free", 300, seed=12)
    out = builtin_solver("fEl").solve_batch(scenes.pairs)
    err = _errors(out, scenes.f, scenes.lam)
    assert np.median(err[:, 0]) <= -9 and np.median(err[:, 1]) <= -9
    assert np.mean(err.max(axis=1) < -6) >= 0.98
    assert not out.failed.any()


def test_f_e_lambda_returns_the_true_x_and_e() -> None:
    scenes = generate("noise-free", 20, seed=3)
    solver = builtin_solver("fEl")
    for b in range(20):
        sol = solver.solve(scenes.pairs[b])
        assert len(sol) == 23
        cos = [abs(np.vdot(sol.X[s], scenes.X[b])) for s in np.flatnonzero(sol.real)]
        best = int(np.flatnonzero(sol.real)[int(np.argmax(cos))])
        assert max(cos) == pytest.approx(1, abs=1e-8)
        assert sol.E is not None
        assert abs(abs(np.vdot(sol.E[best], scenes.E[b])) - 1) < 1e-8
        assert sol.residual[best] < 1e-8


def _shared_focal_pairs(scenes) -> np.ndarray:  # type: ignore[no-untyped-def]
    """The scenes' pairs with the right image undistorted and seen through the left's f."""
    right = scenes.pairs[:, :, 1, :]
    r2 = np.sum(right**2, axis=-1)
    undist = right / (1 + scenes.lam[:, None] * r2)[..., None]
    pairs = scenes.pairs.copy()
    pairs[:, :, 1, :] = undist * scenes.f[:, None, None]
    return pairs


def test_shared_focal_length_finds_the_truth() -> None:
    scenes = generate("noise-free", 100, seed=5, n_points=6)
    pairs = _shared_focal_pairs(scenes)
    out = builtin_solver("fEf").solve_batch(pairs)
    found = 0
    for b in range(100):
        sol = out[b]
        f = sol.f[sol.real]
        if f.size and np.min(np.abs(f - scenes.f[b]) / scenes.f[b]) < 1e-6:
            found += 1
    assert found >= 98


@pytest.mark.poselib
def test_shared_focal_length_agrees_with_poselib() -> None:
    """PoseLib's shared_focal_relpose_6pt (an independent C++ solver) on the same scenes.

    Every PoseLib solution that fits the six pairs (epipolar residual < 1e-10) is one of
    ours, with the same f and E; PoseLib's other outputs fit the data less well than ours
    (these scenes' optical axes meet, x33 = 0, which its elimination handles less well).
    """
    import poselib  # the test is marked poselib

    scenes = generate("noise-free", 30, seed=8, n_points=6)
    pairs = _shared_focal_pairs(scenes)
    ours = builtin_solver("fEf").solve_batch(pairs)
    fitting = matched = 0
    for b in range(30):
        x_left = np.c_[pairs[b, :, 0, :], np.ones(6)]
        x_right = np.c_[pairs[b, :, 1, :], np.ones(6)]
        mine = ours[b]
        assert mine.f is not None and mine.E is not None
        for ip in poselib.shared_focal_relpose_6pt(x_right, x_left):  # x2ᵀ F x1 = 0, x2 left
            f = ip.camera1.focal()
            rot, t = np.asarray(ip.pose.R), np.asarray(ip.pose.t)
            e = np.array([[0, -t[2], t[1]], [t[2], 0, -t[0]], [-t[1], t[0], 0]]) @ rot
            e /= np.linalg.norm(e)
            k = np.diag([1 / f, 1 / f, 1])
            fmat = k @ e @ k
            epi = np.abs(np.einsum("ni,ij,nj->n", x_left, fmat, x_right)).max()
            if epi / np.linalg.norm(fmat) > 1e-10:
                continue
            fitting += 1
            close = np.abs(mine.f - f) / f < 1e-5
            if any(abs(abs(np.vdot(mine.E[s], e)) - 1) < 1e-6 for s in np.flatnonzero(close)):
                matched += 1
    assert fitting >= 25
    assert matched == fitting


@pytest.mark.parametrize(
    "bad, message",
    [
        (np.zeros((6, 2, 2)), "too few"),
        (np.zeros((8, 2, 2)), "too many"),
        (np.zeros((7, 2)), "shape"),
    ],
)
def test_wrong_shapes_are_refused(bad: np.ndarray, message: str) -> None:
    with pytest.raises(SolverError, match=message):
        builtin_solver("fEl").solve(bad)


def test_nan_repeated_and_rank_deficient_input_is_refused() -> None:
    solver = builtin_solver("fEl")
    pairs = generate("noise-free", 1, seed=1).pairs[0]
    nan = pairs.copy()
    nan[2, 0, 1] = np.nan
    with pytest.raises(SolverError, match="NaN"):
        solver.solve(nan)
    inf = pairs.copy()
    inf[0, 1, 0] = np.inf
    with pytest.raises(SolverError, match="infinite"):
        solver.solve(inf)
    rep = pairs.copy()
    rep[4] = rep[1]
    with pytest.raises(SolverError, match="repeat"):
        solver.solve(rep)
    # seven pairs on one line through the origin in both images: rank-deficient C
    t = np.linspace(0.1, 0.7, 7)
    line = np.stack([np.stack([t, 2 * t], -1), np.stack([t, 2 * t], -1)], axis=1)
    with pytest.raises(SolverError, match="rank-deficient"):
        solver.solve(line)


def test_a_degenerate_batch_instance_is_flagged() -> None:
    solver = builtin_solver("fEl")
    pairs = generate("noise-free", 3, seed=2).pairs
    t = np.linspace(0.1, 0.7, 7)
    pairs[1] = np.stack([np.stack([t, 2 * t], -1), np.stack([t, 2 * t], -1)], axis=1)
    out = solver.solve_batch(pairs)
    assert out.failed.tolist() == [False, True, False]
    assert np.isnan(out.X[1]).all() and not out.real[1].any()


def test_the_exact_system_vanishes_at_the_numerical_solutions() -> None:
    """system(): exact rational equations in γ; the float solver's points satisfy them."""
    rng = np.random.default_rng(4)
    solver = builtin_solver("fEl")
    ints = rng.integers(-9, 10, size=(7, 2, 2))
    rational = [[[Fraction(int(v), 7) for v in pt] for pt in pair] for pair in ints]
    system = solver.system(rational)
    assert system.variables == ("g1", "g2", "g3", "g4")
    assert len(system.polynomials) == len(solver.problem.generators)
    polys = system.sympy()
    kern = np.array([[float(v) for v in row] for row in system.kernel])
    sols = solver.solve(ints / 7.0)
    assert len(sols) == 23
    checked = 0
    coords_of = solver.problem.coordinates
    for s in np.flatnonzero(sols.real):
        x, lam = sols.X[s], sols.lam[s]
        m = np.array(
            [x[c.row - 1, c.col - 1] * np.prod(lam ** np.array(c.alpha)) for c in coords_of]
        )
        coords = np.linalg.lstsq(kern, m, rcond=None)[0]
        gam = coords[:-1] / coords[-1]
        vals = [complex(p.eval(dict(zip(p.gens, gam, strict=True)))) for p in polys[:5]]
        scale = max(1.0, float(np.abs(gam).max())) ** 4
        assert max(abs(v) for v in vals) < 1e-6 * scale
        checked += 1
    assert checked >= 1
    assert relative_residuals(solver.problem, sols.m).max() < 1e-6


def _undistorted_right(scenes) -> np.ndarray:  # type: ignore[no-untyped-def]
    right = scenes.pairs[:, :, 1, :]
    r2 = np.sum(right**2, axis=-1)
    return right / (1 + scenes.lam[:, None] * r2)[..., None]


def _found(out, want: np.ndarray, k: int, tol: float = 1e-6) -> float:  # type: ignore[no-untyped-def]
    """The fraction of scenes whose true parameter vector is among the real solutions."""
    hits = 0
    for b in range(len(want)):
        sol = out[b]
        lam = sol.lam[sol.real][:, :k].real
        if lam.size and np.min(np.max(np.abs(lam - want[b]) / np.abs(want[b]), axis=1)) < tol:
            hits += 1
    return hits / len(want)


def test_eight_point_f_lambda_finds_the_truth() -> None:
    """Both images distorted by one λ (Example 1.1): the left points distorted like the right."""
    from tropdeg.experiments.scenes import distort

    scenes = generate("noise-free", 60, seed=31, n_points=8)
    pairs = scenes.pairs.copy()
    pairs[:, :, 0, :] = distort(scenes.pairs[:, :, 0, :], scenes.lam)
    out = builtin_solver("Fl").solve_batch(pairs)
    assert _found(out, scenes.lam[:, None], 1) >= 0.95


def test_e_f_lambda_finds_the_truth() -> None:
    """E+fλ: the right camera has f and λ; the scene's cameras swapped (E ↦ Eᵀ)."""
    from tropdeg.experiments.scenes import distort

    scenes = generate("noise-free", 60, seed=32)
    pairs = np.empty_like(scenes.pairs)
    pairs[:, :, 0, :] = _undistorted_right(scenes)  # calibrated, f = 1, undistorted
    pairs[:, :, 1, :] = distort(scenes.pairs[:, :, 0, :], scenes.lam)  # focal f, distorted
    out = builtin_solver("Efl").solve_batch(pairs)
    assert _found(out, scenes.lam[:, None], 1) >= 0.95
    hits = 0
    for b in range(60):
        sol = out[b]
        assert sol.f is not None
        f = sol.f[sol.real].real
        if f.size and np.min(np.abs(f - scenes.f[b]) / scenes.f[b]) < 1e-6:
            hits += 1
    assert hits >= 57


def test_nine_point_f_lambda1_lambda2_finds_the_truth() -> None:
    """One λ per camera (eq. (21)): l1 the right camera's (the scene's λ), l2 the left's."""
    from tropdeg.experiments.scenes import distort

    scenes = generate("noise-free", 60, seed=33, n_points=9)
    lam2 = np.random.default_rng(33).uniform(-0.7, 0, 60)
    pairs = scenes.pairs.copy()
    pairs[:, :, 0, :] = distort(scenes.pairs[:, :, 0, :], lam2)
    out = builtin_solver("Fl1l2").solve_batch(pairs)
    assert _found(out, np.stack([scenes.lam, lam2], axis=1), 2) >= 0.9


def test_six_point_e_lambda_finds_the_truth() -> None:
    """E+λ (Example 2.2): both cameras calibrated and distorted by one λ."""
    from tropdeg.experiments.scenes import distort

    scenes = generate("noise-free", 40, seed=34, n_points=6)
    pairs = scenes.pairs.copy()
    pairs[:, :, 0, :] = distort(scenes.pairs[:, :, 0, :] / scenes.f[:, None, None], scenes.lam)
    out = builtin_solver("El").solve_batch(pairs)
    assert _found(out, scenes.lam[:, None], 1) >= 0.8  # 89% on 300 scenes
    hits = 0
    for b in range(40):
        sol = out[b]
        assert sol.E is not None
        cos = [abs(np.vdot(sol.E[s], scenes.E[b])) for s in np.flatnonzero(sol.real)]
        hits += bool(cos) and max(cos) > 1 - 1e-8
    assert hits >= 32


# ---- completeness: the degree as a certificate -----------------------------------------------


def _fl_scenes(n: int, seed: int) -> np.ndarray:
    from tropdeg.solvers.scenes import two_view

    return two_view(builtin_solver("Fl").problem, n, seed).pairs


def test_certified_takes_every_point_distinct_and_a_zero() -> None:
    """An instance is certified only with deg X_[u] distinct zeros and real ones of the
    right parity: a point repeated, one that is no zero, or a real one dropped is not."""
    from dataclasses import replace

    from tropdeg.solvers.solver import certified

    solver = builtin_solver("Fl")
    pairs = _fl_scenes(40, 5)
    out = solver.solve_batch_complete(pairs)
    assert out.certified is not None and out.certified.mean() >= 0.95
    b = int(np.flatnonzero(out.certified)[0])
    one = {k: getattr(out, k)[b : b + 1].copy() for k in ("m", "real", "failed")}
    # the residuals of the refined points (solve_batch_complete certifies those)
    base = replace(out, **one, residual=np.zeros((1, 16)))
    assert certified(base, 16)[0]
    m = one["m"].copy()
    m[0, 1] = m[0, 0]
    assert not certified(replace(base, m=m), 16)[0]
    res = np.zeros((1, 16))
    res[0, 3] = 1e-3
    assert not certified(replace(base, residual=res), 16)[0]
    real = one["real"].copy()
    real[0, int(np.flatnonzero(real[0])[0])] = False
    assert not certified(replace(base, real=real), 16)[0]
    assert not certified(replace(base, failed=np.ones(1, dtype=bool)), 16)[0]
    assert not certified(base, 15)[0]  # the count is the degree's


def test_the_complete_path_counts_what_the_complete_template_counts() -> None:
    """8pt F+λ's 28×39 loses real solutions of |λ| in the hundreds on some scenes; the
    counting path certifies the others and solves those again by the 194×210 (the paper's
    construction, another formulation), so its real counts are the 194×210's on every
    scene, while the 28×39's own differ on some."""
    solver = builtin_solver("Fl")
    assert solver.template.shape[0] <= 32 and solver.template.shape[1] <= 50  # autogen's
    pairs = _fl_scenes(300, 777)
    out = solver.solve_batch_complete(pairs)
    alone = solver.solve_batch(pairs)
    ref = solver.complete.solve_batch(pairs)
    n_out, n_alone, n_ref = (o.real.sum(axis=1) for o in (out, alone, ref))
    assert out.certified is not None and out.certified.mean() >= 0.99
    assert np.array_equal(n_out[out.certified], n_ref[out.certified])
    assert np.any(n_alone != n_ref)  # the finding the complete template answers
    assert alone.certified is None


def test_a_spurious_complex_pair_in_place_of_two_real_solutions_is_not_certified() -> None:
    """On this scene the 28×39 returns λ = 26.87 ± 1.75i where the two real solutions
    λ = 24.56 and 29.49 are (msolve counts 12 real on its rounded pairs): the pair's
    unrefined residual, 9e-7, is as small as a true pair's, so the certificate refines every
    point first; the scene is solved again by the complete template."""
    from tropdeg.solvers.scenes import two_view

    solver = builtin_solver("Fl")
    pairs = two_view(solver.problem, 500, seed=4).pairs[232:233]
    alone = solver.solve_batch(pairs)
    every = solver.solve_batch_complete(pairs)
    # 10 real here (the pair); another BLAS may round it otherwise, never to more than 12
    assert int(alone.real.sum()) <= 12 and int(every.real.sum()) == 12
    assert every.certified is not None and every.certified[0]
    lam = np.sort(every.lam[0, every.real[0], 0].real)
    assert np.any(np.abs(lam - 24.56) < 0.01) and np.any(np.abs(lam - 29.49) < 0.01)


def test_a_solver_without_a_complete_template_only_certifies() -> None:
    solver = builtin_solver("fEf")
    assert solver.complete is None
    from tropdeg.solvers.scenes import two_view

    pairs = two_view(solver.problem, 50, 3).pairs
    out = solver.solve_batch_complete(pairs)
    plain = solver.solve_batch(pairs)
    assert out.certified is not None and out.certified.mean() >= 0.95
    assert np.array_equal(out.real, plain.real)
    with pytest.raises(SolverError, match="fEf has no complete template"):
        from tropdeg.solvers.builtin import template_path

        template_path("fEf", complete=True)
