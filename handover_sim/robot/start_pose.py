"""Robot start poses: sample the gripper position in a box and solve the arm posture
by inverse kinematics (dm_control's `qpos_from_site_pose` on the robot model).
"""

from __future__ import annotations

import functools
import logging
import warnings
from dataclasses import dataclass

import mujoco
import numpy as np

from handover_sim import paths
from handover_sim.errors import ConfigError, SimulationError
from handover_sim.robot.model import ARM_JOINTS, TCP_SITE
from handover_sim.robot.scene import HANDOVER_TCP_ROTATION

#: Keyframes of assets/fr3.xml that seed the IK: gripper forward (side grasps) and
#: gripper down (top grasps); the solution with the most joint-limit margin wins.
SEED_KEYFRAMES = ("handover", "home")


@dataclass(frozen=True, kw_only=True)
class StartPoseRange:
    """Box of TCP start positions (m, robot base frame) around a nominal point."""

    #: Nominal TCP position (m).
    center_m: tuple[float, float, float] = (0.65, 0.0, 0.42)
    #: Half extents of the sampling box (m).
    half_extent_m: tuple[float, float, float] = (0.03, 0.05, 0.03)

    def __post_init__(self) -> None:
        if len(self.center_m) != 3 or len(self.half_extent_m) != 3:
            raise ConfigError("center_m and half_extent_m need 3 values each", field="start_pose")
        if any(h < 0 for h in self.half_extent_m):
            raise ConfigError("half extents must be ≥ 0", field="half_extent_m")

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        return np.asarray(self.center_m) + rng.uniform(-1.0, 1.0, 3) * np.asarray(self.half_extent_m)


@functools.lru_cache(maxsize=1)
def _ik_physics():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # glfw complains about a missing display on import
        from dm_control import mujoco as dm_mujoco
        from dm_control.utils import inverse_kinematics  # noqa: F401  (imported here, warnings off)
    model = mujoco.MjModel.from_xml_path(str(paths.robot_mjcf()))
    return dm_mujoco.Physics.from_model(dm_mujoco.wrapper.MjModel(model)), model


def solve_posture(tcp_position: np.ndarray, rotation: np.ndarray = HANDOVER_TCP_ROTATION) -> np.ndarray:
    """Arm joint positions (7,) placing the TCP at `tcp_position` with `rotation`,
    seeded from each seed keyframe; raises if no solution is within joint limits."""
    physics, model = _ik_physics()  # imports dm_control with its display warning silenced
    from dm_control.utils import inverse_kinematics
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(rotation, dtype=float).ravel())
    lo, hi = model.jnt_range[:7, 0], model.jnt_range[:7, 1]
    best, best_margin = None, 0.0
    for name in SEED_KEYFRAMES:
        key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, name)
        with physics.reset_context():
            physics.data.qpos[:] = model.key_qpos[key]
        result = inverse_kinematics.qpos_from_site_pose(
            physics, TCP_SITE, target_pos=np.asarray(tcp_position, dtype=float), target_quat=quat,
            joint_names=list(ARM_JOINTS), tol=1e-12, max_steps=200, inplace=False,
        )
        qpos = np.array(result.qpos[:7])
        margin = float(np.min(np.minimum(qpos - lo, hi - qpos)))
        if result.success and margin > best_margin:
            best, best_margin = qpos, margin
    if best is None:
        raise SimulationError(f"no arm posture within joint limits reaches TCP {np.round(tcp_position, 3)}")
    return best


def unreachable_points(box: StartPoseRange, rotation: np.ndarray = HANDOVER_TCP_ROTATION) -> list[np.ndarray]:
    """The centre and corners of the start-pose box that no arm posture within joint
    limits reaches with the TCP at `rotation` (empty: every start pose is reachable;
    the box is small against the arm, so its corners and centre stand for its inside)."""
    centre, half = np.asarray(box.center_m, dtype=float), np.asarray(box.half_extent_m, dtype=float)
    points = [centre] + [centre + half * (2 * np.array(s) - 1) for s in np.ndindex(2, 2, 2)]
    missed = []
    absl = logging.getLogger("absl")
    level = absl.level
    absl.setLevel(logging.ERROR)  # "failed to converge" is the answer here, not a warning
    try:
        for point in points:
            try:
                solve_posture(point, rotation)
            except SimulationError:
                missed.append(point)
    finally:
        absl.setLevel(level)
    return missed
