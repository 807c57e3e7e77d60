"""Sensing pieces on their own: camera rate/latency/noise, F/T noise statistics,
config validation."""

import numpy as np
import pytest

from handover_sim.errors import ConfigError
from handover_sim.sensing.sensors import HandCamera, MomentumObserver, SensingConfig


def test_camera_delivers_30hz_frames_50ms_late():
    camera = HandCamera(SensingConfig().noise_free(), np.random.default_rng(0))
    camera.reset(0.0, np.zeros(3))
    dt = 0.001
    seen = []
    for i in range(1, 1001):
        t = i * dt
        # The true hand moves 1 m/s along x: each frame shows where it was at capture.
        estimate = camera.update(t, np.array([t, 0.0, 0.0]))
        seen.append((t, estimate[0]))
    changes = [(t, x) for (t, x), (_, prev) in zip(seen[1:], seen) if x != prev]
    # About 30 new frames in 1 s (the first arrives after the latency).
    assert 27 <= len(changes) <= 30
    for t, x in changes:
        assert t - x == pytest.approx(0.05, abs=1.5e-3)


def test_camera_noise_has_configured_sigma():
    config = SensingConfig(camera_noise_m=0.01)
    camera = HandCamera(config, np.random.default_rng(1))
    camera.reset(0.0, np.zeros(3))
    frames = []
    last = None
    for i in range(1, 200001):
        estimate = camera.update(i * 0.001, np.zeros(3))
        if estimate is not last:
            frames.append(estimate)
            last = estimate
    frames = np.array(frames)
    assert len(frames) > 5000
    assert frames.std(axis=0) == pytest.approx([0.01] * 3, rel=0.05)


@pytest.mark.parametrize("field", ["observer_gain_per_s", "camera_rate_hz", "load_window_s"])
def test_non_positive_gains_and_rates_are_rejected(field):
    with pytest.raises(ConfigError, match=field):
        SensingConfig(**{field: 0.0})


def test_negative_noise_is_rejected():
    with pytest.raises(ConfigError, match="force_noise_z_n"):
        SensingConfig(force_noise_z_n=-0.1)


def test_observer_rejects_non_positive_gain():
    with pytest.raises(ConfigError, match="observer gain"):
        MomentumObserver(0.0, 0.001)
