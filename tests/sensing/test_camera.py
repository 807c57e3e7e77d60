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


@pytest.mark.parametrize("rate_hz, latency_s", [(10.0, 0.2), (60.0, 0.0)])
def test_camera_rate_and_latency_as_set(rate_hz, latency_s):
    camera = HandCamera(CameraConfig(noise_m=0.0, rate_hz=rate_hz, latency_s=latency_s), np.random.default_rng(0))
    camera.reset(0.0, np.zeros(3))
    changes = new_frames(run_camera(camera, 2.0, lambda t: np.array([t, 0.0, 0.0])))
    expected = round((2.0 - latency_s) * rate_hz)
    assert abs(len(changes) - expected) <= 1
    for t, p in changes:
        assert t - p[0] == pytest.approx(latency_s, abs=1.5e-3)
    captures = np.array([p[0] for _, p in changes])
    assert np.diff(captures) == pytest.approx(np.full(len(captures) - 1, 1.0 / rate_hz), abs=1.5e-3)


def test_camera_dropout_loses_frames_and_keeps_the_last_one():
    moving = lambda t: np.array([t, 0.0, 0.0])  # noqa: E731
    camera = HandCamera(CameraConfig(noise_m=0.0, dropout_prob=0.3), np.random.default_rng(2))
    camera.reset(0.0, np.zeros(3))
    seen = run_camera(camera, 100.0, moving)
    captured = round(100.0 * 30.0)
    assert camera.lost_frames / captured == pytest.approx(0.3, abs=0.03)
    changes = new_frames(seen)
    assert len(changes) + camera.lost_frames == pytest.approx(captured, abs=2)
    # Every estimate is a frame that arrived (capture time = latency before it was
    # delivered, never later), and between arrivals it holds the last one.
    captures = np.array([p[0] for _, p in changes])
    gaps = np.round(np.diff(captures) * 30.0)
    assert set(gaps) >= {1.0, 2.0, 3.0}
    for t, p in seen:
        assert 0.0 <= t - p[0] <= 0.05 + (gaps.max() + 1) / 30.0


def test_camera_dropout_does_not_shift_the_noise_of_arriving_frames():
    frames = {}
    for prob in (0.0, 0.5):
        camera = HandCamera(CameraConfig(noise_m=0.01, dropout_prob=prob), np.random.default_rng(4))
        camera.reset(0.0, np.zeros(3))
        # The hand steps 1 m per frame along x, so a frame's x tells its capture.
        arrived = new_frames(run_camera(camera, 5.0, lambda t: np.array([np.floor(t * 30.0 + 1e-6), 0, 0])))
        frames[prob] = {round(p[0]): p for _, p in arrived}
    assert 0 < len(frames[0.5]) < len(frames[0.0])
    for capture, p in frames[0.5].items():
        np.testing.assert_array_equal(p, frames[0.0][capture])


def test_camera_dropout_one_keeps_the_view_before_the_trial():
    camera = HandCamera(CameraConfig(noise_m=0.0, dropout_prob=1.0), np.random.default_rng(0))
    camera.reset(0.0, np.array([0.5, 0.0, 1.0]))
    seen = run_camera(camera, 1.0, lambda t: np.array([t, 0.0, 0.0]))
    assert all(np.array_equal(p, [0.5, 0.0, 1.0]) for _, p in seen)


def test_update_changes_nothing_before_the_next_event():
    """Between captures and deliveries `update` changes nothing (the trial skips it until
    `next_event_s`): skipping it gives the same estimates and the same noise stream."""
    config = CameraConfig(dropout_prob=0.2)
    every, due = (HandCamera(config, np.random.default_rng(3)) for _ in range(2))
    for camera in (every, due):
        camera.reset(0.0, np.zeros(3))
    skipped = 0
    for i in range(1, 3001):
        t, p = i * 0.001, np.array([i * 0.001, 0.0, 0.0])
        before = every.next_event_s
        seen = every.update(t, p)
        if t + 1e-9 < before:
            assert seen is every.estimate and every.next_event_s == before
        got = due.update(t, p) if t + 1e-9 >= due.next_event_s else due.estimate
        skipped += t + 1e-9 < due.next_event_s
        assert np.array_equal(got, seen)
    assert skipped > 2000 and every.lost_frames == due.lost_frames > 0
    assert every.rng.random() == due.rng.random()
