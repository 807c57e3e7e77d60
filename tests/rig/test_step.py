"""The rig's compiled step (`handover_sim.rig.step`) and the kernels it calls against
independent references, bit for bit: MuJoCo's mj_jacSite and numpy's matmul, CPython's
math.hypot, numpy's clip for the reach box, the gripper's Python arithmetic, and the
components' kernels called one by one; the arrays it reads cannot be rebound."""

import dataclasses
import math

import mujoco
import numpy as np
import pytest

from handover_sim.rig.checks import payload_rig
from handover_sim.rig.peaks import fold_with_math_hypot, force_peaks, python_hypot
from handover_sim.robot.command import RobotCommand
from handover_sim.robot.controller import control_step
from handover_sim.robot.gripper import GRIP_OPEN_IN, GRIP_SIZE, gripper_step, opens_within, release_pending
from handover_sim.robot.model import FINGER_OPEN_M, arm_kinematics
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
            assert np.array_equal(state.arrays.jacobian_full, np.vstack([jacp, jacr]))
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
        arm_kinematics(cdof, com, point, qvel, jac, 2, twist)
        assert np.array_equal(twist, jac[:, 2:9] @ qvel)


def test_python_hypot_is_math_hypot():
    rng = np.random.default_rng(2)
    values = rng.normal(size=(200000, 2)) * 10.0 ** rng.uniform(-300, 300, (200000, 2))
    for x, y in values.tolist():
        assert python_hypot(x, y) == math.hypot(x, y)
    special = [0.0, -0.0, math.inf, -math.inf, 3.0, 1e-300, 2.2250738585072014e-308, 1.7976931348623157e308]
    for x in special:
        for y in special:
            assert python_hypot(x, y) == math.hypot(x, y)
    assert math.isnan(python_hypot(math.nan, 1.0)) and python_hypot(math.nan, math.inf) == math.inf
    assert python_hypot(1e-310, 3e-311) == -1.0  # subnormal: left to Python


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
        assert force_peaks(f, peaks)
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
    assert rig.force_peaks() == _watch_peaks(seen) and max(rig.force_peaks()) > 0.0
    rig._peaks[:] = 0.0
    subnormal = np.array([1e-310, -3e-311, 0.0])
    assert not force_peaks(subnormal, rig._peaks)
    fold_with_math_hypot(subnormal, rig._peaks)
    assert rig.force_peaks() == _watch_peaks([subnormal.tolist()])


def _numpy_reach(limits, reference):
    """The reach limits' numpy arithmetic (before it was compiled): clip, then pull in."""
    out = np.clip(reference, limits.box_lo_m, limits.box_hi_m)
    arm = out + limits.wrist_from_tcp_m - limits.shoulder_m
    length = float(np.linalg.norm(arm))
    if length > limits.reach_m:
        out = limits.shoulder_m + arm * (limits.reach_m / length) - limits.wrist_from_tcp_m
    return out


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
            expected = _numpy_reach(limits, reference)
            rig.command(RobotCommand(reference))
            assert np.array_equal(target, expected)
            assert np.array_equal(limits.apply(reference, np.zeros(3)), expected)
            bound += limits.wrist_distance_m(expected) >= limits.reach_m * (1 - 1e-9)
        assert bound > 100  # the reach limit was exercised
        nan = np.array([np.nan, 0.0, 0.0])
        rig.command(RobotCommand(nan))
        assert np.array_equal(target, _numpy_reach(limits, nan), equal_nan=True)
        rig.command(RobotCommand(np.array([1e3])))  # broadcast, as numpy does
        assert np.array_equal(target, _numpy_reach(limits, np.full(3, 1e3)))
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
    state, ctrl = np.zeros(GRIP_SIZE), np.zeros(1)
    for _ in range(20000):
        command, goal, step = rng.uniform(0, 0.04), rng.choice([0.0, FINGER_OPEN_M, rng.uniform(0, 0.04)]), 5e-5
        open_in = None if rng.random() < 0.5 else int(rng.integers(1, 4))
        left, right = rng.uniform(0, 0.04, 2)
        state[:] = (command, goal, -1.0 if open_in is None else open_in, step, FINGER_OPEN_M)
        gripper_step(state, np.array([left]), np.array([right]), ctrl)
        command, goal, open_in = _gripper_reference(command, goal, open_in, left, right, step)
        assert (state[0], state[1], ctrl[0]) == (command, goal, command)
        assert state[2] == (-1.0 if open_in is None else open_in)


def test_the_gripper_release_tests_are_the_python_ones():
    """`release_pending` and `opens_within` (the trial's compiled step asks them) as the
    Python properties were: a count ≥ 0 pending, None (−1) opening or open."""
    state = np.zeros(GRIP_SIZE)
    for count in (-1.0, 0.0, 1.0, 21.0, 22.0, 23.0, 750.0):
        state[GRIP_OPEN_IN] = count
        open_in = None if count < 0 else int(count)
        assert release_pending(state) == (count >= 0.0)
        for steps in (0, 22, 1000):
            assert opens_within(state, steps) == (open_in is None or open_in <= steps)


def _component_step(rig):
    """One step through the components' kernels, called one by one from Python on their
    own arrays (the reference for the table's wiring)."""
    model, data, state, controller, gripper = rig.model, rig.data, rig.state, rig.controller, rig.gripper
    mujoco.mj_step1(model, data)
    state.update()
    if controller.folded_version != state.dynamics_version:
        controller.fold_gains(state)
    c = controller.arrays
    dofs, act = state.index.dof, state.index.actuators
    control_step(c.target, c.reference, c.desired_velocity, state.position, c.orientation, state.rotation,
                 state.qpos, state.qvel, c.w, c.c, data.qfrc_bias[dofs[0]:dofs[0] + 7], c.z, data.ctrl[act[0]:act[0] + 7],
                 *c.gains)
    left, right = (int(i) for i in state.index.finger_qpos)
    grip = state.index.gripper_actuator
    gripper_step(gripper.state, data.qpos[left:left + 1], data.qpos[right:right + 1], data.ctrl[grip:grip + 1])
    mujoco.mj_step2(model, data)
    rig.ft.force_world()
    if rig._observing:
        rig.observer.update(state, rig.ft_force_world)


@pytest.mark.parametrize("ft", [FTConfig(), FTConfig(latency_s=0.004, drift_n_per_s=(0.01, 0.0, 0.02))],
                         ids=["plain", "faulty"])
def test_compiled_step_is_the_components_kernels_one_by_one(ft):
    """`RobotRig.step` (the controller's torques in `begin_step`'s call, ``through``) and
    `begin_step` then `end_step` (three calls) against the components stepped one by one."""
    sensing = SensingConfig(ft=ft)
    fast, plain, slow = (payload_rig(0.5, sensing=sensing, seed=7) for _ in range(3))
    start = fast.state.position.copy()
    for k in range(1500):  # more readings than one noise block
        target = start + 0.02 * np.array([math.sin(k / 200), math.cos(k / 300) - 1, math.sin(k / 250)])
        for rig, step in ((fast, fast.step), (plain, lambda: plain.end_step(plain.begin_step())),
                          (slow, lambda: _component_step(slow))):
            rig.controller.set_target(target)
            if k == 600:  # the fingers start to open 0.75 s later
                rig.gripper.open(rig.data)
            step()
        for rig in (fast, plain):
            for a, b in ((rig.data.qpos, slow.data.qpos), (rig.data.qvel, slow.data.qvel),
                         (rig.data.ctrl, slow.data.ctrl), (rig.observer.force, slow.observer.force),
                         (rig.ft.wrench, slow.ft.wrench), (rig.controller.reference, slow.controller.reference),
                         (rig.state.twist, slow.state.twist)):
                assert np.array_equal(a, b), k
    assert fast.ft.readings == plain.ft.readings == slow.ft.readings and fast.gripper.is_open


def test_observation_copies_what_changes_and_shares_read_only_what_does_not(rig):
    tcp = rig.state.position.copy()
    rig.start_handover(part_centre_m=tcp, hand_position_m=tcp + 0.3, box_centre_m=tcp)  # the camera sees the hand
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


@pytest.mark.parametrize("owner, name", [
    ("state", "twist"), ("state", "arrays"), ("controller", "target"), ("controller", "reference"),
    ("controller", "desired_velocity"), ("controller", "orientation"), ("controller", "arrays"), ("gripper", "state"),
    ("ft", "wrench"), ("ft", "bias"), ("ft", "world"), ("ft", "arrays"), ("observer", "force"), ("observer", "arrays"),
])
def test_rebinding_an_array_the_compiled_step_reads_is_an_error(rig, owner, name):
    component = getattr(rig, owner)
    before = getattr(component, name)
    with pytest.raises(AttributeError):
        setattr(component, name, np.zeros(3))
    assert getattr(component, name) is before


def test_the_array_structs_are_frozen_and_the_table_points_into_them(rig):
    structs = [rig.state.arrays, rig.controller.arrays, rig.ft.arrays, rig.observer.arrays]
    addresses = set(rig._table.tolist())
    for struct in structs:
        for f in dataclasses.fields(struct):
            array = getattr(struct, f.name)
            with pytest.raises(dataclasses.FrozenInstanceError):
                setattr(struct, f.name, array.copy())
            assert array.ctypes.data in addresses, f.name  # the table reads this very array
    assert rig.gripper.state.ctypes.data in addresses


def _compiled_package(root, files):
    for name, text in files.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
        cache = path.parent / "__pycache__"
        cache.mkdir(exist_ok=True)
        (cache / f"{path.stem}.f-1.py311.nbi").write_text("index")
        (cache / f"{path.stem}.f-1.py311.1.nbc").write_text("code")
    return root


def test_an_edit_of_any_kernel_drops_every_compiled_cache(tmp_path):
    from handover_sim.numba_ext import drop_stale_caches, kernel_sources

    marker = "from handover_sim.numba_ext import kernel\n"
    package = _compiled_package(tmp_path, {"a.py": marker, "sub/b.py": marker + "# b", "plain/c.py": "x = 1\n"})
    assert [p.name for p in kernel_sources(package)] == ["a.py", "b.py"]  # found by content, no list kept
    assert drop_stale_caches(package) == 4  # no digest recorded yet: the caches are of unknown sources
    assert not list((package / "__pycache__").glob("*.nb[ic]")) and len(list((package / "plain/__pycache__").iterdir())) == 2
    _compiled_package(package, {"a.py": marker, "sub/b.py": marker + "# b"})  # recompiled, same sources
    assert drop_stale_caches(package) == 0
    (package / "sub/b.py").write_text(marker + "# b, edited")  # a callee changes: its callers' caches go too
    assert drop_stale_caches(package) == 4
    assert not list((package / "__pycache__").glob("*.nb[ic]"))
