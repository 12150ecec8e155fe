"""Exact integer linear algebra (tropdeg.lattice)."""

from __future__ import annotations

import random

from tropdeg import lattice


def test_integer_kernel_is_saturated_and_exact():
    rows = [(2, 4, 6, 0), (0, 0, 3, 3)]
    kernel = lattice.integer_kernel(rows, 4)
    assert len(kernel) == 2
    for v in kernel:
        assert lattice.mat_vec(rows, v) == (0, 0)
    # saturated: the kernel lattice has index 1 in its rational span
    assert lattice.lattice_index(kernel, 4) == 1


def test_saturation_of_a_non_saturated_lattice():
    basis = lattice.saturation([(2, 0, 2), (0, 3, 3)], 3)
    assert lattice.lattice_index([(2, 0, 2), (0, 3, 3)], 3) == 6
    assert lattice.lattice_index(basis, 3) == 1
    assert lattice.rank(basis, 3) == 2


def test_determinant_and_smith_invariants_agree_on_random_matrices():
    rng = random.Random(7)
    for _ in range(20):
        m = [tuple(rng.randint(-5, 5) for _ in range(4)) for _ in range(4)]
        det = lattice.determinant(m)
        inv = lattice.smith_invariants(m, 4)
        if det == 0:
            assert len(inv) < 4
        else:
            prod = 1
            for d in inv:
                prod *= d
            assert prod == abs(det)


def test_primitive():
    assert lattice.primitive((4, -6, 0)) == (2, -3, 0)
