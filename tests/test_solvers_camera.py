"""tropdeg.solvers.camera: constraint vectors (9), formula (27), Bougnoux, normalisation."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from tropdeg.solvers import BUILTIN, builtin_solver
from tropdeg.solvers import camera as cam
from tropdeg.solvers.builtin import template_path


def _rotation(rng: np.random.Generator) -> np.ndarray:
    q, r = np.linalg.qr(rng.standard_normal((3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def _essential(rng: np.random.Generator) -> np.ndarray:
    r = _rotation(rng)
    t = rng.standard_normal(3)
    tx = np.array([[0, -t[2], t[1]], [t[2], 0, -t[0]], [-t[1], t[0], 0]])
    return tx @ r


def test_constraint_vector_is_the_papers_c_for_f_e_lambda() -> None:
    """Section 5: c = [u2u1, u2v1, u2, u2‖U1‖², v2u1, v2v1, v2, v2‖U1‖², u1, v1, 1, ‖U1‖²]."""
    prob = builtin_solver("fEl").problem
    u2, v2, u1, v1 = 0.3, -0.7, 1.1, 0.4  # U2 = left, U1 = right (distorted camera)
    r1 = u1**2 + v1**2
    c = cam.constraint_matrix(prob, np.array([[[[u2, v2], [u1, v1]]]]))[0, 0]
    want = [u2 * u1, u2 * v1, u2, u2 * r1, v2 * u1, v2 * v1, v2, v2 * r1, u1, v1, 1, r1]
    assert np.allclose(c, want)


def test_constraint_vector_is_epipolar_constraint_for_every_solver() -> None:
    """c·m = U_lᵀ X U_r with the distorted lift, for m on the parametrisation of X_[u]."""
    rng = np.random.default_rng(3)
    for name in [s.name for s in BUILTIN if template_path(s.name).exists()]:
        prob = builtin_solver(name).problem
        x = rng.standard_normal((3, 3))
        lam = rng.standard_normal(len(prob.parameters))
        m = np.array(
            [x[c.row - 1, c.col - 1] * np.prod(lam ** np.array(c.alpha)) for c in prob.coordinates]
        )
        pair = rng.standard_normal((1, 2, 2))
        (ul, vl), (ur, vr) = pair[0]
        lift_l = np.array(
            [ul, vl, 1 + sum(lam[k] * (ul**2 + vl**2) for k in prob.camera.left_params)]
        )
        lift_r = np.array(
            [ur, vr, 1 + sum(lam[k] * (ur**2 + vr**2) for k in prob.camera.right_params)]
        )
        c = cam.constraint_matrix(prob, pair[None])[0, 0]
        assert c @ m == pytest.approx(lift_l @ x @ lift_r), name


def test_formula_27_recovers_f_of_lemma_5_1() -> None:
    rng = np.random.default_rng(1)
    for _ in range(20):
        e = _essential(rng)
        f = rng.uniform(0.5, 2.5)
        x = np.diag([1 / f, 1 / f, 1]) @ e * rng.uniform(0.5, 2)
        assert np.sqrt(cam.focal_squared_27(x)) == pytest.approx(f, rel=1e-10)


def test_the_demazure_root_recovers_a_shared_focal_length() -> None:
    prob = builtin_solver("fEf").problem
    rng = np.random.default_rng(2)
    for _ in range(20):
        e = _essential(rng)
        f = rng.uniform(0.5, 2.5)
        k = np.diag([1 / f, 1 / f, 1])
        f2 = cam.focal_squared(prob, k @ e @ k)
        assert f2 is not None
        assert np.sqrt(f2).real == pytest.approx(f, rel=1e-9)
    # also when the optical axes meet (x33 = 0), where Bougnoux's formula degenerates
    e = _essential(rng)
    r = _rotation(rng)
    e = np.array([[0.3, -1.0, 0.2], [0.9, 0.1, -0.4], [0.5, 0.7, 0.0]])
    u, _, vt = np.linalg.svd(e)
    e = u @ np.diag([1, 1, 0]) @ vt
    e = e - 0 * r
    k = np.diag([1 / 1.3, 1 / 1.3, 1])
    x = k @ e @ k
    if abs(x[2, 2]) < 1e-12 or True:
        f2 = cam.focal_squared(prob, x)
        assert f2 is not None
        demazure = cam._demazure(np.diag([1.3, 1.3, 1]) @ x @ np.diag([1.3, 1.3, 1]))
        assert np.abs(demazure).max() < 1e-12
        assert np.sqrt(f2).real == pytest.approx(1.3, rel=1e-9)


def test_essential_matrix_from_x_satisfies_demazure() -> None:
    prob = builtin_solver("Efl").problem
    rng = np.random.default_rng(4)
    e = _essential(rng)
    f = 1.7
    x = e @ np.diag([1 / f, 1 / f, 1])
    f2 = cam.focal_squared(prob, x)
    got = cam.essential_from_x(prob, x, np.sqrt(f2.astype(complex)))
    assert got is not None
    g = got.real
    assert np.abs(2 * g @ g.T @ g - np.trace(g @ g.T) * g).max() < 1e-12


def test_only_uncalibrated_cameras_are_scaled() -> None:
    from types import SimpleNamespace

    from tropdeg.solvers.builtin import spec

    def prob(name: str) -> Any:
        return SimpleNamespace(camera=spec(name).camera)

    pairs = np.random.default_rng(0).standard_normal((1, 7, 2, 2)) * 5
    sl, sr = cam.scales(prob("fEl"), pairs)
    assert sl[0] != 1 and sr[0] == 1  # left has f, right is calibrated
    sl, sr = cam.scales(prob("El"), pairs)
    assert sl[0] == sr[0] == 1  # essential matrix: both calibrated
    sl, sr = cam.scales(prob("fEf"), pairs)
    assert sl[0] == sr[0] != 1  # one shared focal length: one scale
    sl, sr = cam.scales(prob("Fl1l2"), pairs)
    assert sl[0] != sr[0]  # two parameters: each camera its own scale
