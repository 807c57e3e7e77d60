"""The human hand's compiled kernels against numpy references on random inputs."""

import numpy as np

from handover_sim.human import kernels


def test_pairwise_sum_is_numpys_sum_bit_for_bit():
    rng = np.random.default_rng(4)
    for n in [*range(0, 300), 1000, 5000]:
        a = rng.normal(size=n) * 10.0 ** rng.uniform(-3, 3, n)
        assert kernels._pairwise_sum(a, n) == a.sum(), n


def test_any_pair_finds_a_contact_between_two_masks_in_either_order():
    from handover_sim.human.kernels import any_pair

    a = np.zeros(6, np.bool_)
    b = np.zeros(6, np.bool_)
    a[1], b[4] = True, True
    assert any_pair(np.array([[1, 4]], np.int32), a, b)
    assert any_pair(np.array([[0, 2], [4, 1]], np.int32), a, b)
    assert not any_pair(np.array([[1, 2], [3, 4], [1, 1]], np.int32), a, b)
    assert not any_pair(np.zeros((0, 2), np.int32), a, b)
