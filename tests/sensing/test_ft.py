"""The F/T sensor's reading with each fault, on a scripted raw signal: bias (offset),
drift (slope), dropout (frozen reading), latency (delayed reading), saturation
(clipping); noise and dropouts on separate streams."""

import math
from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest

from handover_sim.errors import ConfigError
from handover_sim.experiment.plan import resolve_job
from handover_sim.trial.spec import TrialSettings, TrialSpec
from handover_sim.rig.checks import _apply_test_force, _force_trace, payload_rig
from handover_sim.sensing.config import CameraConfig, FTConfig, SensingConfig, sensing_from_table
from handover_sim.sensing.ft import ForceTorqueSensor
from handover_sim.trial.loop import Trial

DT = 0.001
#: A sensor mounted with its z axis horizontal, as in the side grasp.
ROTATION = np.array([[0.0, 0.0, 1.0], [0.7071067811865476, 0.7071067811865476, 0.0],
                     [-0.7071067811865476, 0.7071067811865476, 0.0]])
QUIET = dict(noise_force_n=(0.0, 0.0, 0.0), noise_torque_nm=0.0)


class Bench:
    """A sensor on a scripted signal: `raw` is what MuJoCo's ft_force/ft_torque read."""

    def __init__(self, rotation: np.ndarray = ROTATION, seed: int = 0, **config) -> None:
        self.data = SimpleNamespace(sensordata=np.zeros(6), site_xmat=np.array([rotation.ravel()]))
        index = SimpleNamespace(ft_force=slice(0, 3), ft_torque=slice(3, 6), ft_site=0)
        self.sensor = ForceTorqueSensor(self.data, index, FTConfig(**config), np.random.default_rng(seed), DT)

    def read(self, raw_rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The site-frame readings and world forces for a sequence of raw wrenches."""
        wrenches, worlds = [], []
        for raw in raw_rows:
            self.data.sensordata[:] = raw
            worlds.append(self.sensor.force_world().copy())
            wrenches.append(self.sensor.wrench.copy())
        return np.array(wrenches), np.array(worlds)


def ramp(steps: int) -> np.ndarray:
    """A raw wrench that changes every step (force x ramps 1 N/s, z −2 N/s)."""
    t = np.arange(steps) * DT
    raw = np.zeros((steps, 6))
    raw[:, 0], raw[:, 1], raw[:, 2], raw[:, 3] = 3.0 + t, -1.0, 9.0 - 2 * t, 0.01 * t
    return raw


def test_defaults_read_the_raw_signal_plus_noise_only():
    raw = ramp(2000)
    wrench, world = Bench(**QUIET).read(raw)
    np.testing.assert_array_equal(wrench, raw)
    np.testing.assert_allclose(world, raw[:, :3] @ ROTATION.T, atol=1e-12)
    noisy, _ = Bench().read(raw)
    assert (noisy - raw)[:, :3].std(axis=0) == pytest.approx([0.05, 0.05, 0.1], rel=0.1)


def test_bias_is_a_constant_offset_in_the_sensor_frame():
    bias = (0.1, -0.2, 0.5)
    raw = ramp(500)
    wrench, world = Bench(bias_n=bias, **QUIET).read(raw)
    np.testing.assert_allclose(wrench[:, :3] - raw[:, :3], np.tile(bias, (500, 1)), atol=1e-12)
    np.testing.assert_array_equal(wrench[:, 3:], raw[:, 3:])
    # Sensor z is horizontal here: the 0.5 N lands on world x.
    np.testing.assert_allclose(world - raw[:, :3] @ ROTATION.T, np.tile(ROTATION @ bias, (500, 1)), atol=1e-12)


def test_drift_grows_as_drift_times_t():
    drift = (0.0, 0.3, 2.0)
    raw = ramp(3000)
    wrench, _ = Bench(drift_n_per_s=drift, bias_n=(0.0, 0.0, 0.1), **QUIET).read(raw)
    t = np.arange(3000) * DT
    excess = wrench[:, :3] - raw[:, :3]
    for axis in range(3):
        slope, intercept = np.polyfit(t, excess[:, axis], 1)
        assert slope == pytest.approx(drift[axis], abs=1e-9)
    np.testing.assert_allclose(excess[:, 2], 0.1 + 2.0 * t, atol=1e-9)
    np.testing.assert_allclose(excess[:, 0], 0.0, atol=1e-12)


def test_dropout_freezes_the_reading_at_its_last_value():
    steps = 20000
    bench = Bench(dropout_rate_hz=5.0, dropout_s=0.05, **QUIET)
    raw = ramp(steps)
    dropped = []
    wrench = np.empty((steps, 6))
    for k in range(steps):
        bench.data.sensordata[:] = raw[k]
        bench.sensor.force_world()
        wrench[k] = bench.sensor.wrench
        dropped.append(bench.sensor.dropped)
    dropped = np.array(dropped)
    live = ~dropped
    np.testing.assert_array_equal(wrench[live], raw[live])
    starts = np.flatnonzero(dropped[1:] & ~dropped[:-1]) + 1
    ends = np.flatnonzero(~dropped[1:] & dropped[:-1]) + 1
    assert len(starts) > 40
    for start, end in zip(starts, ends):
        # Frozen at the reading just before the dropout, for dropout_s.
        assert np.all(wrench[start:end] == raw[start - 1])
        assert end - start == pytest.approx(50, abs=1)
    # Poisson starts at 5 /s outside dropouts: mean gap between one's end and the
    # next start 1/5 s (20 s of signal: ~75 dropouts, the mean within ±35 %).
    gaps = (starts[1:] - ends[: len(starts) - 1]) * DT
    assert gaps.mean() == pytest.approx(0.2, rel=0.35)
    assert dropped.mean() == pytest.approx(0.05 / 0.25, rel=0.35)


def test_dropout_world_force_follows_the_frozen_reading():
    bench = Bench(dropout_rate_hz=50.0, dropout_s=0.02, **QUIET)
    wrench, world = bench.read(ramp(2000))
    np.testing.assert_allclose(world, wrench[:, :3] @ ROTATION.T, atol=1e-12)


def test_dropouts_do_not_shift_the_noise_draw():
    raw = np.zeros((5000, 6))
    plain = Bench(seed=3)
    faulty = Bench(seed=3, dropout_rate_hz=10.0, dropout_s=0.01)
    clean, _ = plain.read(raw)
    dropped = []
    readings = []
    for row in raw:
        faulty.data.sensordata[:] = row
        faulty.sensor.force_world()
        readings.append(faulty.sensor.wrench.copy())
        dropped.append(faulty.sensor.dropped)
    dropped = np.array(dropped)
    assert dropped.any()
    np.testing.assert_array_equal(np.array(readings)[~dropped], clean[~dropped])


@pytest.mark.parametrize("latency_s", [0.001, 0.02, 0.1])
def test_latency_delays_the_reading(latency_s):
    steps = 1000
    delay = round(latency_s / DT)
    raw = ramp(steps)
    wrench, _ = Bench(latency_s=latency_s, **QUIET).read(raw)
    np.testing.assert_array_equal(wrench[delay:], raw[:-delay])
    # Before the first delayed reading arrives the sensor shows its first one.
    np.testing.assert_array_equal(wrench[:delay], np.tile(raw[0], (delay, 1)))


def test_saturation_clips_each_force_axis():
    raw = np.array([[10.0, -7.0, 3.0, 0.5, -0.5, 9.0]] * 3)
    wrench, world = Bench(saturation_n=5.0, **QUIET).read(raw)
    np.testing.assert_array_equal(wrench, np.array([[5.0, -5.0, 3.0, 0.5, -0.5, 9.0]] * 3))
    np.testing.assert_allclose(world, wrench[:, :3] @ ROTATION.T, atol=1e-12)
    unclipped, _ = Bench(saturation_n=0.0, **QUIET).read(raw)
    np.testing.assert_array_equal(unclipped, raw)


def test_saturation_clips_after_bias_and_drift():
    raw = np.array([[4.0, 0.0, 0.0, 0.0, 0.0, 0.0]] * 2000)
    wrench, _ = Bench(saturation_n=5.0, bias_n=(0.5, 0.0, 0.0), drift_n_per_s=(1.0, 0.0, 0.0), **QUIET).read(raw)
    t = np.arange(2000) * DT
    np.testing.assert_allclose(wrench[:, 0], np.minimum(4.5 + t, 5.0), atol=1e-12)


@pytest.mark.parametrize("table, field", [
    ({"ft": {"bias_n": [0.0, 0.5]}}, "sensing.ft.bias_n"),
    ({"ft": {"drift_n_per_s": [0.0, 0.0, "x"]}}, "sensing.ft.drift_n_per_s"),
    ({"ft": {"dropout_rate_hz": -1.0}}, "sensing.ft.dropout_rate_hz"),
    ({"ft": {"dropout_rate_hz": 2.0}}, "sensing.ft.dropout_s"),
    ({"ft": {"latency_s": -0.01}}, "sensing.ft.latency_s"),
    ({"ft": {"saturation_n": -5.0}}, "sensing.ft.saturation_n"),
])
def test_bad_fault_settings_raise_located_errors(table, field):
    with pytest.raises(ConfigError) as err:
        sensing_from_table(table, file="exp.toml")
    assert err.value.field == field


def test_fault_settings_from_a_table():
    ft = sensing_from_table({"ft": {"bias_n": [0, 0, 0.5], "drift_n_per_s": [0, 0, -2], "dropout_rate_hz": 1,
                                    "dropout_s": 0.1, "latency_s": 0.01, "saturation_n": 40}}).ft
    assert ft.bias_n == (0.0, 0.0, 0.5) and ft.drift_n_per_s == (0.0, 0.0, -2.0)
    assert (ft.dropout_rate_hz, ft.dropout_s, ft.latency_s, ft.saturation_n) == (1.0, 0.1, 0.01, 40.0)


# --- on the robot ------------------------------------------------------------------

def _hold_and_push(sensing, seed: int = 1):
    """A rig holding 0.5 kg: L, then the observer force while it holds still for
    0.5 s and while a 2 N lateral + 1 N upward test force acts for 1 s."""
    rig = payload_rig(0.5, sensing=sensing, seed=seed)
    hold = _force_trace(rig, 0.5)
    _apply_test_force(rig, np.array([0.0, 2.0, 1.0]))
    return rig, np.vstack([hold, _force_trace(rig, 1.0)])


def _site_rotation(rig) -> np.ndarray:
    return rig.data.site_xmat[rig.index.ft_site].reshape(3, 3).copy()


def test_load_measurement_absorbs_a_vertical_bias():
    """A constant offset along the world vertical enters L, and the observer (mass
    L/g, gravity compensation with L) cancels it: same f as without, within noise."""
    rig0, plain = _hold_and_push(SensingConfig())
    up_in_sensor = _site_rotation(rig0).T @ np.array([0.0, 0.0, 0.5])
    rig, biased = _hold_and_push(SensingConfig(ft=FTConfig(bias_n=tuple(up_in_sensor))))
    assert rig.load_n - rig0.load_n == pytest.approx(0.5, abs=0.01)
    # Same noise draw, so the difference is what the bias leaves: the 0.05 kg mass
    # error times the arm's acceleration, far below the observer's own noise σ
    # (~0.01 N; the test force moves the arm a few mm).
    difference = biased - plain
    assert np.abs(difference).max() < 0.03
    assert np.abs(difference.mean(axis=0)).max() < 0.003
    assert np.abs(plain[-200:].mean(axis=0) - [0.0, 2.0, 1.0]).max() < 0.05


def test_load_measurement_does_not_absorb_a_bias_on_sensor_z():
    """In the side grasp the sensor's z axis is horizontal: bias_n = [0, 0, 0.5]
    is not in L and shows in full in the observer force (f = F_ext − R b)."""
    rig0, plain = _hold_and_push(SensingConfig())
    rig, biased = _hold_and_push(SensingConfig(ft=FTConfig(bias_n=(0.0, 0.0, 0.5))))
    rotation = _site_rotation(rig0)
    assert abs(rotation[2, 2]) < 0.05  # sensor z is horizontal
    assert rig.load_n - rig0.load_n == pytest.approx(0.0, abs=0.02)
    shift = (biased - plain)[100:].mean(axis=0)
    np.testing.assert_allclose(shift, -rotation @ [0.0, 0.0, 0.5], atol=0.01)


def test_each_sensor_has_its_own_stream():
    """A camera setting (dropouts, its rate: twice the frames, twice the noise
    draws) does not change the F/T noise draw: the rig gives each sensor its own
    child of the sensing generator."""
    traces, estimates = [], []
    for camera in (CameraConfig(), CameraConfig(dropout_prob=0.5, rate_hz=60.0)):
        rig = payload_rig(0.5, sensing=SensingConfig(camera=camera), seed=5)
        rig.camera.reset(0.0, np.zeros(3))
        trace, seen = [], []
        for i in range(1, 2501):  # > 2 noise blocks drawn between camera frames
            rig.step()
            seen.append(rig.camera.update(i * rig.dt, np.zeros(3)).copy())
            trace.append(rig.ft.wrench.copy())
        traces.append(np.array(trace))
        estimates.append(np.array(seen))
    assert not np.array_equal(estimates[0], estimates[1])
    np.testing.assert_array_equal(traces[0], traces[1])
    assert traces[0][:, 2].std() > 0.05  # the F/T noise is on


def test_drift_on_sensor_z_makes_force_thr_release_before_any_touch():
    """Policy-visible: 2 N/s of drift along sensor z (horizontal) grows from the trial's
    start unseen by L and pushes ‖f‖ over force_thr's 1 N before the person touches."""
    spec = TrialSpec(trial_id="X02/mustard_bottle/force_thr", experiment="tests", participant="X02",
                     population="pilot", object="mustard_bottle", method="force_thr", session_order=0,
                     plan_index=0, seed=7, behaviour="firm_grasp", settings=TrialSettings(max_duration_s=10.0))
    job = resolve_job(spec)
    plain = Trial(job).run()
    assert plain.outcome == "success"
    assert plain.release_time_s >= plain.first_contact_time_s > 0.5
    drifting = Trial(resolve_job(replace(spec, sensing=SensingConfig(ft=FTConfig(drift_n_per_s=(0.0, 0.0, 2.0))))))
    drifting = drifting.run()
    assert drifting.outcome == "premature_release"
    assert math.isnan(drifting.first_contact_time_s)
    # 1 N of drift after 0.5 s of the trial (the drift grows from the trial's start)
    assert 0.4 < drifting.release_time_s < plain.first_contact_time_s


def test_read_ft_is_raw_plus_noise_plus_offset_rotated():
    """`read_ft` against numpy: the noise row at the cursor, the offset on the force, the
    force rotated into the world; the counts advance; a used-up block is left to refill."""
    from handover_sim.sensing.ft import CURSOR, NOISE_BLOCK, READINGS, read_ft

    rng = np.random.default_rng(2)
    raw, offset, block = rng.normal(size=6), rng.normal(size=3), rng.normal(size=(NOISE_BLOCK, 6))
    rotation = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    wrench, world = np.zeros(6), np.zeros(3)
    counts = np.array([5, NOISE_BLOCK - 1], np.int64)
    assert read_ft(raw, block, counts, True, offset, rotation, wrench, world, True)
    expected = raw + block[NOISE_BLOCK - 1] + np.r_[offset, 0.0, 0.0, 0.0]
    np.testing.assert_allclose(wrench, expected, rtol=0, atol=1e-15)
    np.testing.assert_allclose(world, rotation @ expected[:3], rtol=0, atol=1e-14)
    assert counts.tolist() == [6, NOISE_BLOCK]
    before = wrench.copy()
    assert not read_ft(raw, block, counts, True, offset, rotation, wrench, world, True)  # block used up
    assert counts.tolist() == [6, NOISE_BLOCK] and np.array_equal(wrench, before)
    counts[CURSOR] = 0
    assert read_ft(raw, block, counts, True, offset, rotation, wrench, world, False)  # dropped: row used, no reading
    assert counts.tolist() == [7, 1] and np.array_equal(wrench, before)
    assert read_ft(raw, block, counts, False, offset, rotation, wrench, world, True)  # noise-free: no row
    assert counts[READINGS] == 8 and counts[CURSOR] == 1
    np.testing.assert_array_equal(wrench, raw + np.r_[offset, 0.0, 0.0, 0.0])
