"""The camera's hand estimate: rate, latency, noise."""

import numpy as np
import pytest

from handover_sim.sensing.camera import HandCamera
from handover_sim.sensing.config import CameraConfig


def run_camera(camera: HandCamera, seconds: float, true_position=lambda t: np.zeros(3), dt: float = 0.001):
    """(time, estimate) at every step of `seconds`."""
    seen = []
    for i in range(1, round(seconds / dt) + 1):
        t = i * dt
        seen.append((t, camera.update(t, true_position(t)).copy()))
    return seen


def new_frames(seen):
    """(time, estimate) at each step where the estimate changed."""
    return [(t, p) for (t, p), (_, prev) in zip(seen[1:], seen) if not np.array_equal(p, prev)]


def test_camera_delivers_30hz_frames_50ms_late():
    camera = HandCamera(CameraConfig(noise_m=0.0), np.random.default_rng(0))
    camera.reset(0.0, np.zeros(3))
    # The true hand moves 1 m/s along x: each frame shows where it was at capture.
    changes = new_frames(run_camera(camera, 1.0, lambda t: np.array([t, 0.0, 0.0])))
    # About 30 new frames in 1 s (the first arrives after the latency).
    assert 27 <= len(changes) <= 30
    for t, p in changes:
        assert t - p[0] == pytest.approx(0.05, abs=1.5e-3)


def test_camera_noise_has_configured_sigma():
    camera = HandCamera(CameraConfig(noise_m=0.01), np.random.default_rng(1))
    camera.reset(0.0, np.zeros(3))
    frames = np.array([p for _, p in new_frames(run_camera(camera, 200.0))])
    assert len(frames) > 5000
    assert frames.std(axis=0) == pytest.approx([0.01] * 3, rel=0.05)
