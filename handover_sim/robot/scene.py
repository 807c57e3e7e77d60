"""Scene composition with `mujoco.MjSpec` (the one composition route of the project):
the robot scene from `assets/scene.xml`, plus whatever a trial adds (object, human).
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from handover_sim import paths
from handover_sim.errors import ModelError

#: Side grasp: TCP z (approach) along world +x (away from the robot), fingers closing
#: along world y, TCP x pointing down (columns = TCP axes in world).
SIDE_TCP_ROTATION = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
#: Top grasp: TCP z pointing down, fingers closing along world y.
TOP_TCP_ROTATION = np.array([[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]])
#: The default handover orientation (most objects are grasped from the side).
HANDOVER_TCP_ROTATION = SIDE_TCP_ROTATION

#: Object orientations (columns = object axes in world), object z always up and the
#: closing axis x along world y, for each side the gripper comes from (object frame):
#: the hand sits on that side, so that side faces the robot (world −x).
GRASP_OBJECT_ROTATIONS = {
    "-y": np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]),  # y_o = +x_w
    "+y": np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]),  # y_o = −x_w
    "+z": np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]),  # from above
}
GRASP_TCP_ROTATIONS = {"-y": SIDE_TCP_ROTATION, "+y": SIDE_TCP_ROTATION, "+z": TOP_TCP_ROTATION}


def grasp_rotations(approach: str, yaw_deg: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """(TCP rotation, object rotation) in world for a grasp from side `approach`, the
    whole grasp turned by `yaw_deg` about world z (the gripper keeps its hold)."""
    if approach not in GRASP_OBJECT_ROTATIONS:
        raise ModelError(f"no handover grasp from side '{approach}'; supported: {', '.join(GRASP_OBJECT_ROTATIONS)}")
    # The two-finger hand is symmetric under a half turn about its approach axis: the
    # gripper turns by the yaw brought into [-90°, 90°), which keeps the wrist in reach.
    gripper_yaw = (yaw_deg + 90.0) % 180.0 - 90.0
    return _turn_z(gripper_yaw) @ GRASP_TCP_ROTATIONS[approach], _turn_z(yaw_deg) @ GRASP_OBJECT_ROTATIONS[approach]


def _turn_z(deg: float) -> np.ndarray:
    c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def scene_spec(path: str | Path | None = None) -> mujoco.MjSpec:
    """Load an MJCF scene (default `assets/scene.xml`) as an editable spec."""
    path = Path(path) if path is not None else paths.scene_mjcf()
    if not path.is_file():
        raise ModelError(f"{path}: MJCF file not found")
    try:
        return mujoco.MjSpec.from_file(str(path))
    except ValueError as err:
        raise ModelError(f"{path}: cannot parse MJCF: {err}") from None


def compile_spec(spec: mujoco.MjSpec, *, label: str = "scene") -> mujoco.MjModel:
    """Compile a spec, naming it in the error if MuJoCo refuses."""
    try:
        return spec.compile()
    except ValueError as err:
        raise ModelError(f"{label}: cannot compile: {err}") from None


def add_test_payload(
    spec: mujoco.MjSpec, *, mass_kg: float, size_m: tuple[float, float, float] = (0.015, 0.025, 0.05),
    name: str = "object",
) -> mujoco.MjsBody:
    """A free box (half sizes `size_m`, x = closing axis) for robot self-checks.

    Its origin is its centre; `place_in_hand` puts that centre at the TCP.
    """
    body = spec.worldbody.add_body(name=name)
    body.add_freejoint(name=f"{name}_freejoint")
    body.add_geom(
        name=f"{name}_box", type=mujoco.mjtGeom.mjGEOM_BOX, size=list(size_m), mass=mass_kg,
        friction=[0.6, 0.01, 0.0001], condim=6, priority=1, rgba=[0.8, 0.4, 0.1, 1.0],
    )
    return body


def place_in_hand(
    model: mujoco.MjModel, data: mujoco.MjData, *, body: str, tcp_in_object_m: np.ndarray,
    tcp_position: np.ndarray, rotation: np.ndarray = GRASP_OBJECT_ROTATIONS["+y"],
) -> None:
    """Set a free body's pose so its point `tcp_in_object_m` (object frame) sits at the
    TCP with orientation `rotation` (world). Velocities are zeroed."""
    index = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body)
    if index < 0:
        raise ModelError(f"unknown body '{body}' in the scene")
    joint = model.body_jntadr[index]
    if joint < 0 or model.jnt_type[joint] != mujoco.mjtJoint.mjJNT_FREE:
        raise ModelError(f"body '{body}' has no free joint")
    qadr, dadr = model.jnt_qposadr[joint], model.jnt_dofadr[joint]
    position = np.asarray(tcp_position) - rotation @ np.asarray(tcp_in_object_m)
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(rotation, dtype=float).ravel())
    data.qpos[qadr:qadr + 3] = position
    data.qpos[qadr + 3:qadr + 7] = quat
    data.qvel[dadr:dadr + 6] = 0.0
