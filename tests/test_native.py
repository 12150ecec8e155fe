"""The C kernels (tropdeg/_kernels.c) against the numpy code they replace."""

from __future__ import annotations

import random

import numpy as np
import pytest

from tropdeg.degree import random_translate
from tropdeg.engine import batched, native
from tropdeg.engine.count import count
from tropdeg.errors import CapacityLimit, InternalError
from tropdeg.models.config import radial
from tropdeg.tropical.variety import tropical_variety

pytestmark = pytest.mark.kernels


@pytest.mark.parametrize(
    ("name", "config"),
    [("E", radial(1, 1)), ("G", radial(2, 2)), ("E", radial(1, 1).shifted((1, 1)))],
    ids=["E-t2", "G-t3", "E-t2-shifted"],
)
def test_kernels_and_numpy_find_the_same_terms(name, config, monkeypatch):
    fan = tropical_variety(name).fan
    xi = random_translate(config, random.Random(11))
    compiled = count(fan, config, xi)
    monkeypatch.setattr(native, "library", lambda: None)
    plain = count(fan, config, xi)
    assert compiled.terms == plain.terms


def _ratio_inputs(rng, k, d, rows):
    slack = rng.integers(1, 10**6, size=(k, rows)).astype(np.int64)
    rates = rng.integers(-(10**6), 10**6, size=(k, d, rows)).astype(np.int64)
    return slack, rates


def test_ratio_test_matches_numpy():
    lib = native.library()
    rng = np.random.default_rng(0)
    slack, rates = _ratio_inputs(rng, 50, 4, 30)
    rates[3, 2] = np.abs(rates[3, 2])  # a ray
    expected = batched.Engine._ratio_test_numpy(slack, rates)
    assert np.array_equal(native.ratio_test(lib, slack, rates), expected)
    assert expected[3, 2] == -1


def test_ratio_test_tie_is_not_generic():
    lib = native.library()
    slack = np.array([[6, 9, 5]], dtype=np.int64)
    rates = np.array([[[-2, -3, 1]]], dtype=np.int64)  # 6/2 = 9/3
    with pytest.raises(native.KernelError) as refused:
        native.ratio_test(lib, slack, rates)
    assert refused.value.code == native.TIE
    with pytest.raises(batched.NotGenericBatch):
        batched._kernel(native.ratio_test, slack, rates)
    with pytest.raises(batched.NotGenericBatch):
        batched.Engine._ratio_test_numpy(slack, rates)


@pytest.mark.parametrize("small", [True, False])
def test_rank_one_divides_exactly(small):
    lib = native.library()
    rng = np.random.default_rng(1)
    k, cols, width = 40, 5, 7
    div = rng.integers(1, 50, size=k).astype(np.int64) * np.array([1, 2, 4, 6] * 10)
    a = rng.integers(1, 100, size=k).astype(np.int64)
    m1 = rng.integers(-(10**6), 10**6, size=(k, cols, width)).astype(np.int64)
    u1 = rng.integers(-100, 100, size=(k, cols)).astype(np.int64)
    v = rng.integers(-100, 100, size=(k, width)).astype(np.int64)
    # M = div·M1 and u = div·u1, so (a·M + u ⊗ v) / div = a·M1 + u1 ⊗ v exactly
    m, u = div[:, None, None] * m1, div[:, None] * u1
    target = a[:, None, None] * m1 + u1[:, :, None] * v[:, None, :]
    out = np.empty((k, cols + 1, width), dtype=np.int64)
    idx = np.arange(k)
    bounds = native.rank_one(lib, idx, a, m, u, v, div, out, small)
    assert np.array_equal(out[:, :cols], target)
    assert bounds == (int(np.abs(target[:, 0]).max()), int(np.abs(target[:, 1:]).max()))


def test_rank_one_refuses_a_remainder_and_an_overflow():
    lib = native.library()
    one = np.ones(1, dtype=np.int64)
    m = np.array([[[3]]], dtype=np.int64)
    zero = np.zeros((1, 1), dtype=np.int64)
    out = np.empty((1, 1, 1), dtype=np.int64)
    for small in (True, False):
        for div in (2, 6, 7):  # 3/2 and 3/6 fail the low bits, 3/7 the multiplication back
            with pytest.raises(native.KernelError) as refused:
                native.rank_one(lib, np.zeros(1), one, m, zero, zero, div * one, out, small)
            assert refused.value.code == native.REMAINDER
    huge = np.array([[[2**61]]], dtype=np.int64)
    with pytest.raises(CapacityLimit, match="overflow"):
        batched._kernel(native.rank_one, np.zeros(1), 4 * one, huge, zero, zero, one, out, False)


def test_numpy_can_be_chosen(monkeypatch):
    monkeypatch.setenv("TROPDEG_KERNELS", "numpy")
    native.reload()
    try:
        assert native.library() is None
        assert native.status().startswith("numpy")
    finally:
        monkeypatch.delenv("TROPDEG_KERNELS")
        native.reload()
    assert native.status() == "C kernels"


def test_a_tie_above_the_minimum_is_no_tie():
    lib = native.library()
    slack = np.array([[3, 3, 1]], dtype=np.int64)
    rates = np.array([[[-1, -1, -1]]], dtype=np.int64)  # 3 = 3 > 1: row 2 blocks first
    assert native.ratio_test(lib, slack, rates).tolist() == [[2]]
    assert batched.Engine._ratio_test_numpy(slack, rates).tolist() == [[2]]


def test_out_of_range_arguments_are_refused_before_the_call():
    lib = native.library()
    one = np.ones(1, dtype=np.int64)
    m = np.zeros((1, 1, 1), dtype=np.int64)
    zero = np.zeros((1, 1), dtype=np.int64)
    out = np.empty((1, 1, 1), dtype=np.int64)
    with pytest.raises(InternalError, match="index"):
        native.rank_one(lib, 5 * one, one, m, zero, zero, one, out, True)


def test_stale_kernels_are_not_used(monkeypatch):
    monkeypatch.setattr(native, "ABI", native.ABI + 1)
    native.reload()
    try:
        assert native.library() is None
        assert "out of date" in native.status()
    finally:
        monkeypatch.undo()
        native.reload()
    assert native.library() is not None


def test_key_set_finds_first_occurrences_across_inserts(monkeypatch):
    """The C hash set against the numpy sort-based bookkeeping it replaces."""
    rng = np.random.default_rng(2)
    hashed = batched._Seen()
    assert hashed.hashed is not None
    monkeypatch.setattr(native, "library", lambda: None)
    plain = batched._Seen()
    assert plain.hashed is None
    for size in (5, 300, 4000, 20000):  # the table grows several times
        keys = rng.integers(0, 3 * size, size=size).astype(np.int64) << 20
        assert np.array_equal(hashed.fresh(keys), plain.fresh(keys))


def test_key_counts_match_the_sorting_route(monkeypatch):
    rng = np.random.default_rng(3)
    keys = rng.integers(0, 5000, size=6000).astype(np.int64)
    keys = keys[np.bincount(keys)[keys] <= 2]  # at most twice each
    thrice = np.array([7, 3, 7, 7], dtype=np.int64)
    single = batched._unique_mask(keys)
    with pytest.raises(InternalError, match="three times"):
        batched._unique_mask(thrice)
    monkeypatch.setattr(native, "library", lambda: None)
    assert np.array_equal(single, batched._unique_mask(keys))
    with pytest.raises(InternalError, match="three times"):
        batched._unique_mask(thrice)
