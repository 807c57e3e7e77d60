"""The momentum observer on its own (its convergence is checked on the robot in
tests/robot)."""

import numpy as np
import pytest

from handover_sim.errors import ConfigError
from handover_sim.sensing.observer import MomentumObserver


def test_observer_rejects_non_positive_gain():
    with pytest.raises(ConfigError, match="observer gain"):
        MomentumObserver(0.0, 0.001)


def test_observer_step_is_the_numpy_expression():
    from handover_sim.sensing.observer import observer_step

    rng = np.random.default_rng(2)
    world, force, reference, weight_dt = rng.normal(size=(4, 3))
    mmap, qvel = rng.normal(size=(3, 7)), rng.normal(size=7)
    expected_ref = reference + 0.001 * (world + force) + weight_dt
    expected_force = 50.0 * (mmap @ qvel - expected_ref)
    observer_step(world, force, reference, weight_dt, mmap, qvel, 0.001, 50.0)
    np.testing.assert_allclose(reference, expected_ref, rtol=0, atol=1e-15)
    np.testing.assert_allclose(force, expected_force, rtol=1e-13)
