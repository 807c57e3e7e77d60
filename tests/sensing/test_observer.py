"""The momentum observer on its own (its convergence is checked on the robot in
tests/robot)."""

import pytest

from handover_sim.errors import ConfigError
from handover_sim.sensing.observer import MomentumObserver


def test_observer_rejects_non_positive_gain():
    with pytest.raises(ConfigError, match="observer gain"):
        MomentumObserver(0.0, 0.001)
