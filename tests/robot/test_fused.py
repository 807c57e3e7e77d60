"""The fused rig step (`handover_sim.robot.fused`) against what it replaces, bit for bit:
MuJoCo's mj_jacSite and numpy's matmul, CPython's math.hypot, the reach limits' numpy
arithmetic, the gripper's Python arithmetic, and the components' own per-step methods."""

import dataclasses
import math

import mujoco
import numpy as np
import pytest

from handover_sim.robot import fused
from handover_sim.robot.checks import payload_rig
from handover_sim.robot.command import RobotCommand
from handover_sim.robot.model import FINGER_OPEN_M
from handover_sim.sensing.config import FTConfig, SensingConfig
from tests.robot.blas_probe import skip_unless_openblas_order


@pytest.fixture(scope="module")
def rig():
    return payload_rig(0.5, seed=1)


def test_arm_kinematics_is_mj_jacsite_and_numpys_matmul(rig):
    skip_unless_openblas_order()
    model, data, state = rig.model, rig.data, rig.state
    saved = mujoco.MjData(model)
    mujoco.mj_copyData(saved, model, data)
    rng = np.random.default_rng(0)
    jacp, jacr, twist = np.zeros((3, model.nv)), np.zeros((3, model.nv)), np.zeros(6)
    try:
        for _ in range(500):
            data.qpos[state.index.qpos] += rng.normal(0.0, 0.1, 7)
            data.qvel[state.index.dof] = rng.normal(0.0, 1.0, 7) * 10.0 ** rng.uniform(-4, 1)
            mujoco.mj_forward(model, data)
            state.update()
            mujoco.mj_jacSite(model, data, jacp, jacr, state.index.tcp_site)
            assert np.array_equal(state._jac_full, np.vstack([jacp, jacr]))
            np.matmul(np.vstack([jacp, jacr])[:, state._dofs], data.qvel[state._dofs], out=twist)
            assert np.array_equal(state.twist, twist)
    finally:
        mujoco.mj_copyData(data, model, saved)
        mujoco.mj_forward(model, data)
        state.refresh()


def test_twist_sums_as_numpy_on_random_matrices():
    skip_unless_openblas_order()
    rng = np.random.default_rng(1)
    cdof, com, point = np.zeros((7, 6)), np.zeros(3), np.zeros(3)
    jac, twist = np.zeros((6, 11)), np.zeros(6)
    for _ in range(20000):
        cdof[:] = rng.normal(size=(7, 6)) * 10.0 ** rng.uniform(-3, 2)
        com[:], point[:] = rng.normal(size=(2, 3))
        qvel = rng.normal(size=7) * 10.0 ** rng.uniform(-6, 2, 7)
        fused.arm_kinematics(cdof, com, point, qvel, jac, 2, twist)
        assert np.array_equal(twist, jac[:, 2:9] @ qvel)


def test_python_hypot_is_math_hypot():
    rng = np.random.default_rng(2)
    values = rng.normal(size=(200000, 2)) * 10.0 ** rng.uniform(-300, 300, (200000, 2))
    for x, y in values.tolist():
        assert fused.python_hypot(x, y) == math.hypot(x, y)
    special = [0.0, -0.0, math.inf, -math.inf, 3.0, 1e-300, 2.2250738585072014e-308, 1.7976931348623157e308]
    for x in special:
        for y in special:
            assert fused.python_hypot(x, y) == math.hypot(x, y)
    assert math.isnan(fused.python_hypot(math.nan, 1.0)) and fused.python_hypot(math.nan, math.inf) == math.inf
    assert fused.python_hypot(1e-310, 3e-311) == -1.0  # subnormal: left to Python


def _watch_peaks(forces):
    """OutcomeWatch.force's arithmetic (the reference)."""
    peak = up = down = side = 0.0
    for fx, fy, fz in forces:
        lateral = math.hypot(fx, fy)
        peak = max(peak, math.sqrt(fz * fz + lateral * lateral))
        up, down = max(up, fz), max(down, -fz)
        side = max(side, lateral)
    return peak, up, down, side


def test_force_peaks_are_the_watchs():
    rng = np.random.default_rng(3)
    forces = rng.normal(size=(5000, 3)) * rng.uniform(0.01, 30.0, (5000, 1))
    forces[100] = (0.0, -0.0, -0.0)
    peaks = np.zeros(4)
    for f in forces:
        assert fused.force_peaks(f, peaks)
    assert tuple(peaks.tolist()) == _watch_peaks(forces.tolist())


def test_rig_peaks_follow_the_observed_force_and_subnormals_go_to_python(rig):
    tcp = rig.state.position.copy()
    rig.start_handover(part_centre_m=tcp, hand_position_m=tcp, box_centre_m=tcp)  # zeroes and arms the peaks
    assert rig.force_peaks() == (0.0, 0.0, 0.0, 0.0)
    seen = []
    for _ in range(50):
        rig.begin_step()
        seen.append(rig.observer.force.tolist())
        rig.end_step()
    assert rig.force_peaks() == _watch_peaks(seen)
    rig._peaks[:] = 0.0
    rig._fold_peaks(np.array([1e-310, 0.0, 0.0]))
    assert rig.force_peaks() == _watch_peaks([[1e-310, 0.0, 0.0]])


def test_clip_target_is_the_reach_limits_numpy(rig):
    tcp = rig.state.position.copy()
    rig.start_handover(part_centre_m=tcp, hand_position_m=tcp + [0.3, 0.0, 0.0], box_centre_m=tcp)
    # A reach just beyond the start posture's, so that it binds about half the time.
    rig.limits = limits = dataclasses.replace(rig.limits, reach_m=rig.limits.wrist_distance_m(tcp) + 0.02)
    target = rig.controller.target
    rng = np.random.default_rng(4)
    expected = np.zeros(3)
    bound = 0
    try:
        for _ in range(5000):
            reference = tcp + rng.normal(size=3) * rng.choice([0.05, 0.3, 1.0])
            limits.apply(reference, expected)
            rig.command(RobotCommand(reference))
            assert np.array_equal(target, expected)
            bound += limits.wrist_distance_m(expected) >= limits.reach_m * (1 - 1e-9)
        assert bound > 100  # the reach limit was exercised
        nan = np.array([np.nan, 0.0, 0.0])
        rig.command(RobotCommand(nan))
        assert np.array_equal(target, limits.apply(nan, expected), equal_nan=True)
        with pytest.raises(ValueError):
            rig.command(RobotCommand(np.zeros(2)))  # numpy's broadcasting error, as before
    finally:
        rig.controller.set_target(rig.state.position.copy())


def _gripper_reference(command, goal, open_in, left, right, step):
    """Gripper.apply's Python arithmetic before it was compiled."""
    if open_in is not None:
        open_in -= 1
        if open_in <= 0:
            open_in, command, goal = None, float(np.mean([left, right])), FINGER_OPEN_M
    command += min(max(goal - command, -step), step)
    return command, goal, open_in


def test_gripper_step_is_the_python_arithmetic():
    rng = np.random.default_rng(5)
    state, ctrl = np.zeros(fused.GRIP_SIZE), np.zeros(1)
    for _ in range(20000):
        command, goal, step = rng.uniform(0, 0.04), rng.choice([0.0, FINGER_OPEN_M, rng.uniform(0, 0.04)]), 5e-5
        open_in = None if rng.random() < 0.5 else int(rng.integers(1, 4))
        left, right = rng.uniform(0, 0.04, 2)
        state[:] = (command, goal, -1.0 if open_in is None else open_in, step, FINGER_OPEN_M)
        fused.gripper_step(state, np.array([left]), np.array([right]), ctrl)
        command, goal, open_in = _gripper_reference(command, goal, open_in, left, right, step)
        assert (state[0], state[1], ctrl[0]) == (command, goal, command)
        assert state[2] == (-1.0 if open_in is None else open_in)


def _component_step(rig):
    """One step through the components' own methods (the reference for the fused step)."""
    mujoco.mj_step1(rig.model, rig.data)
    rig.state.update()
    rig.controller.apply(rig.state)
    rig.gripper.apply(rig.data)
    mujoco.mj_step2(rig.model, rig.data)
    rig.ft.force_world()
    if rig._observing:
        rig.observer.update(rig.state, rig.ft_force_world)


@pytest.mark.parametrize("ft", [FTConfig(), FTConfig(latency_s=0.004, drift_n_per_s=(0.01, 0.0, 0.02))],
                         ids=["plain", "faulty"])
def test_fused_step_is_the_components_step(ft):
    sensing = SensingConfig(ft=ft)
    fast, slow = payload_rig(0.5, sensing=sensing, seed=7), payload_rig(0.5, sensing=sensing, seed=7)
    start = fast.state.position.copy()
    for k in range(1500):  # more readings than one noise block
        target = start + 0.02 * np.array([math.sin(k / 200), math.cos(k / 300) - 1, math.sin(k / 250)])
        for rig, step in ((fast, fast.step), (slow, lambda: _component_step(slow))):
            rig.controller.set_target(target)
            if k == 600:  # the fingers start to open 0.75 s later
                rig.gripper.open(rig.data)
            step()
        for a, b in ((fast.data.qpos, slow.data.qpos), (fast.data.qvel, slow.data.qvel),
                     (fast.data.ctrl, slow.data.ctrl), (fast.observer.force, slow.observer.force),
                     (fast.ft.wrench, slow.ft.wrench), (fast.controller.reference, slow.controller.reference),
                     (fast.state.twist, slow.state.twist)):
            assert np.array_equal(a, b), k
    assert fast.ft.readings == slow.ft.readings and fast.gripper.is_open


def test_observation_copies_what_changes_and_shares_read_only_what_does_not(rig):
    rig.begin_step()
    first = rig.observe(0.001, rig.state.position + 0.3)
    rig.end_step()
    rig.begin_step()
    second = rig.observe(0.002, rig.state.position + 0.3)
    rig.end_step()
    for name in ("position_m", "velocity_mps", "reference_m", "desired_velocity_mps", "force_n"):
        a, b = getattr(first, name), getattr(second, name)
        assert a is not b and not np.shares_memory(a, b) and a.flags.writeable
    np.testing.assert_array_equal(second.position_m, rig.state.position)
    np.testing.assert_array_equal(second.operational_mass_kg, rig.state.lambda_t)
    assert not second.operational_mass_kg.flags.writeable and not np.shares_memory(second.operational_mass_kg,
                                                                                      rig.state.lambda_t)
    assert not second.hand_position_m.flags.writeable



def test_an_edit_of_the_intrinsics_drops_their_callers_stale_caches(tmp_path):
    import os

    from handover_sim.robot.numba_ext import drop_stale_caches

    source = tmp_path / "numba_ext.py"
    source.write_text("# intrinsics")
    cache = tmp_path / "__pycache__"
    cache.mkdir()
    old = [cache / "fused.begin_step-10.py311.nbi", cache / "dynamics._mm-23.py311.1.nbc"]
    new, other = cache / "fused.begin_step-10.py311.1.nbc", cache / "kernels.hand_touch-5.py311.nbi"
    for path in (*old, new, other):
        path.write_text("x")
    stamp = source.stat().st_mtime
    for path in (*old, other):
        os.utime(path, (stamp - 60, stamp - 60))
    os.utime(new, (stamp + 60, stamp + 60))
    assert drop_stale_caches(cache, source=source) == 2
    assert not any(p.exists() for p in old) and new.exists() and other.exists()
