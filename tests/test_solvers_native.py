"""The C kernel of the online stage (tropdeg/solvers/_online.c) against the numpy path."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from tropdeg.errors import InternalError
from tropdeg.solvers import BUILTIN, builtin_solver, native
from tropdeg.solvers import camera as cam
from tropdeg.solvers.builtin import template_path
from tropdeg.solvers.online import random_complex_kernels, relative_residuals

pytestmark = pytest.mark.solver_kernels

NAMES = [s.name for s in BUILTIN if template_path(s.name).exists()]


def _kernels(name: str, seed: int, batch: int, complex_: bool) -> np.ndarray:
    solver = builtin_solver(name)
    rng = np.random.default_rng(seed)
    if complex_:
        return random_complex_kernels(solver.problem, rng, batch)
    pairs = rng.uniform(-1, 1, size=(batch, solver.problem.n_pairs, 2, 2))
    return cam.null_space(cam.constraint_matrix(solver.problem, pairs))[0]


def _numpy_path(tpl, kernel, monkeypatch):
    monkeypatch.setenv("TROPDEG_KERNELS", "numpy")
    native.reload()
    try:
        return tpl.solve_kernels(kernel)
    finally:
        monkeypatch.delenv("TROPDEG_KERNELS")
        native.reload()


@pytest.mark.parametrize("name", NAMES)
def test_action_matrices_equal_the_numpy_path(name: str) -> None:
    """The same M_aᵀ up to the rounding of the elimination (both pivot by magnitude), on a
    generic complex L.  (On real point pairs the large templates, Fl1l2 and El, are
    ill-conditioned enough that the two rounding orders differ visibly; the test below
    compares the points there.)"""
    tpl = builtin_solver(name).template
    kernel = _kernels(name, 3, 6, True)
    act, failed = native.run(native.library(), tpl._program, kernel, points=False)
    ref, ref_failed = tpl._action_matrices(kernel, "lu")
    assert not failed.any() and not ref_failed.any()
    scale = np.abs(ref).max(axis=(1, 2))
    assert (np.abs(act - ref).max(axis=(1, 2)) < 1e-6 * scale).all()


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("complex_", [False, True])
def test_points_equal_the_numpy_path(name: str, complex_: bool, monkeypatch) -> None:
    """The same |B| points per instance where they are accurate, and residuals as small as
    the numpy path's overall."""
    tpl = builtin_solver(name).template
    kernel = _kernels(name, 7, 10, complex_)
    m, failed = tpl.solve_kernels(kernel)
    ref, ref_failed = _numpy_path(tpl, kernel, monkeypatch)
    assert not failed.any() and not ref_failed.any()
    assert m.shape == ref.shape == (10, tpl.problem.degree, len(tpl.problem.variables))
    res = np.log10(relative_residuals(tpl.problem, m, tpl.residual_evaluator) + 1e-300)
    ref_res = np.log10(relative_residuals(tpl.problem, ref, tpl.residual_evaluator) + 1e-300)
    assert np.median(res) < np.median(ref_res) + 0.5
    assert (res < -6).mean() > 0.5
    unit = m / np.linalg.norm(m, axis=-1, keepdims=True)
    ref_unit = ref / np.linalg.norm(ref, axis=-1, keepdims=True)
    # |⟨m, m'⟩| = 1 for the same projective point: the closest numpy point to each C point
    # (their order can differ where LAPACK deflates nearly equal eigenvalues apart); where
    # both are accurate (residual < 1e-8) they coincide
    overlap = np.abs(np.einsum("bsj,btj->bst", unit.conj(), ref_unit))
    partner_res = np.take_along_axis(ref_res, overlap.argmax(axis=-1), axis=1)
    both = (res < -8) & (partner_res < -8)
    assert both.sum() >= 0.8 * min((res < -8).sum(), (ref_res < -8).sum())
    assert (overlap.max(axis=-1)[both] > 1 - 1e-10).all()


def test_failures_are_flagged_with_nan_points() -> None:
    tpl = builtin_solver("fEl").template
    for complex_ in (False, True):
        kernel = _kernels("fEl", 1, 3, complex_)
        kernel[1] = 0.0  # every template entry zero: no pivot
        kernel[2, 0, 0] = np.nan
        m, failed = native.run(native.library(), tpl._program, kernel)
        assert failed.tolist() == [False, True, True]
        assert np.isnan(m[1:]).all() and np.isfinite(m[0]).all()


def test_a_corrupted_program_is_refused_before_the_call() -> None:
    tpl = builtin_solver("fEl").template
    program = tpl._program
    width = len(tpl.problem.variables)
    bad_fill = dataclasses.replace(program, fill_pos=program.fill_pos + program.s * program.w)
    bad_var = dataclasses.replace(program, edge_var=program.edge_var + width)
    bad_order = dataclasses.replace(
        program, edge_dst=program.edge_dst[::-1].copy(), edge_src=program.edge_src[::-1].copy()
    )
    for bad in (bad_fill, bad_var, bad_order):
        with pytest.raises(InternalError, match="outside"):
            bad.check(width)
    program.check(width)
    with pytest.raises(InternalError, match="null-space columns"):
        native.run(native.library(), program, np.zeros((1, width, program.k + 1)))


def test_numpy_can_be_chosen(monkeypatch) -> None:
    monkeypatch.setenv("TROPDEG_KERNELS", "numpy")
    native.reload()
    try:
        assert native.library() is None and native.status().startswith("numpy")
    finally:
        monkeypatch.delenv("TROPDEG_KERNELS")
        native.reload()
    assert native.status() == "C kernels"


def test_shared_focal_equals_the_numpy_path(monkeypatch) -> None:
    """f² of the shared-focal model from the C kernel and from numpy, on solutions of fEf,
    on the same with x33 = 0 (the optical axes meet: t = 0 is a spurious common root) and on
    random complex matrices."""
    from tropdeg.solvers import camera

    solver = builtin_solver("fEf")
    rng = np.random.default_rng(4)
    pairs = rng.uniform(-1, 1, size=(40, 6, 2, 2))
    m = solver.solve_batch(pairs, refine=0, residuals=False).m
    xs = m[..., solver._xi].reshape(*m.shape[:-1], 3, 3)
    meet = xs.copy()
    meet[..., 2, 2] = 0
    noise = rng.standard_normal((200, 3, 3)) + 1j * rng.standard_normal((200, 3, 3))
    for x in (xs, meet, noise):
        got = camera._shared_focal(x)
        monkeypatch.setenv("TROPDEG_KERNELS", "numpy")
        native.reload()
        want = camera._shared_focal(x)
        monkeypatch.delenv("TROPDEG_KERNELS")
        native.reload()
        assert np.array_equal(np.isnan(got), np.isnan(want))
        scale = np.maximum(np.abs(want), 1.0)
        assert np.nanmax(np.abs(got - want) / scale) < 1e-12
