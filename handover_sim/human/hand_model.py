"""The human hand's MuJoCo model: ``assets/human_hand.xml`` with a participant's
placement and arm impedance, attached to a scene (`add_human_hand`), and the facts of
that model the agent plans with.

``add_human_hand`` attaches ``assets/human_hand.xml`` to a scene ``MjSpec`` with the
participant's arm impedance set on the actuators and the arm base at the participant's
shoulder. Run-time access to the compiled hand is `handover_sim.human.hand.HumanHand`.

Frames: world axes throughout. The target pose is the grasp centre (site ``grasp``)
position and the wrist angles yaw, pitch, roll (rad; the hinge chain is yaw about z,
then roll about x, then pitch about the hand's y: R = Rz(yaw) Rx(roll) Ry(pitch)); at
zero angles the palm faces −x and the pads close along y.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import mujoco
import numpy as np

from handover_sim import paths

#: Name prefix of the hand's elements in a composed scene.
PREFIX = "human_"
#: Arm actuators in ctrl order: slides x, y, z then hinges yaw, pitch, roll.
ARM_ACTUATORS: tuple[str, ...] = ("x", "y", "z", "yaw", "pitch", "roll")
#: Pad actuators: ctrl = closing force in N.
PAD_ACTUATORS: tuple[str, ...] = ("thumb", "index", "middle")
#: Which hand part each collision geom belongs to.
GEOM_PARTS: dict[str, str] = {"palm": "palm", "thumb_pad": "thumb", "index_pad": "finger", "middle_pad": "finger"}

Part = Literal["palm", "thumb", "finger"]

# Geometry and pad dynamics of assets/human_hand.xml that the agent plans with
# (tests/human/test_hand.py checks them against the compiled model).
#: Distance from the grasp centre to the palm face, along the palm normal (m).
PALM_FACE_OFFSET_M = 0.035
#: Half extent of the palm face along the hand's z axis (m).
PALM_HALF_HEIGHT_M = 0.045
#: Damping of the pad joints (N·s/m): free closing speed = force / damping.
FINGER_DAMPING_N_S_PER_M = 10.0
#: Pad travel from open to the grasp centre; inner faces at ±(travel − q) (m).
PAD_TRAVEL_M = 0.085


def hand_mjcf():
    """The standalone hand + arm model."""
    return paths.ASSETS / "human_hand.xml"


@dataclass(frozen=True, kw_only=True)
class HandParams:
    """Participant-specific physical parameters of the hand in a scene."""

    #: Translational stiffness K_h = kp of the slide actuators (N/m).
    stiffness_n_per_m: float
    #: Damping over critical; kv = ζ · 2√(K m_eff) per joint (dimensionless).
    damping_ratio: float
    #: Wrist stiffness = kp of the hinge actuators (N·m/rad).
    rot_stiffness_nm_per_rad: float
    #: Arm base (shoulder) in world (m).
    shoulder_pos_m: tuple[float, float, float]
    #: Hand rest position (grasp centre at q = 0) minus the shoulder (m).
    rest_offset_m: tuple[float, float, float]

    def __post_init__(self) -> None:
        for name in ("stiffness_n_per_m", "damping_ratio", "rot_stiffness_nm_per_rad"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"HandParams.{name} must be > 0, got {v}")

    @classmethod
    def from_profile(cls, profile, handover_point_m) -> "HandParams":
        """From a ``ParticipantProfile``; the shoulder is placed relative to the
        handover point (the announced object location, world, m)."""
        shoulder = np.asarray(handover_point_m, float) + np.asarray(profile.placement.shoulder_offset_m)
        return cls(
            stiffness_n_per_m=profile.arm.stiffness_n_per_m,
            damping_ratio=profile.arm.damping_ratio,
            rot_stiffness_nm_per_rad=profile.arm.rot_stiffness_nm_per_rad,
            shoulder_pos_m=tuple(float(c) for c in shoulder),
            rest_offset_m=profile.placement.rest_offset_m,
        )


def load_hand_spec(params: HandParams | None = None) -> mujoco.MjSpec:
    """The hand's own spec, with ``params`` (if given) applied to placement and gains.

    Damping derivation: each arm joint is a mass–spring–damper with the joint-space
    inertia M_ii at the rest pose (1.01 / 1.00 / 0.99 kg for x / y / z; 2.4e-3–3.7e-3
    kg·m² for the wrist), so kv = ζ · 2√(kp · M_ii) gives the participant's damping
    ratio ζ exactly at rest.
    """
    spec = mujoco.MjSpec.from_file(str(hand_mjcf()))
    if params is None:
        return spec
    spec.body("base").pos = list(params.shoulder_pos_m)
    spec.body("arm_x").pos = list(params.rest_offset_m)
    inertia = joint_inertia(spec.compile())
    for name in ARM_ACTUATORS:
        kp = params.stiffness_n_per_m if name in ("x", "y", "z") else params.rot_stiffness_nm_per_rad
        kv = params.damping_ratio * 2.0 * math.sqrt(kp * inertia[name])
        spec.actuator(name).set_to_position(kp=kp, kv=kv)
    return spec


def joint_inertia(model: mujoco.MjModel, prefix: str = "") -> dict[str, float]:
    """Diagonal of the joint-space inertia at qpos0 for the arm joints (kg or kg·m²)."""
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    return {
        name: float(full[model.jnt_dofadr[model.joint(prefix + name).id], model.jnt_dofadr[model.joint(prefix + name).id]])
        for name in ARM_ACTUATORS
    }


def add_human_hand(
    parent: mujoco.MjSpec | mujoco.MjsBody,
    params: HandParams,
    *,
    prefix: str = PREFIX,
    scene: mujoco.MjSpec | None = None,
) -> mujoco.MjsBody:
    """Attach the hand to ``parent`` (a scene spec → its world body, or a body of
    ``scene``) and return the attached base body.

    All names get ``prefix`` (``human_palm``, ``human_x`` …, default classes too). The
    hand's ``<option>`` is replaced by the scene's, so attaching raises no conflict
    warning; when ``parent`` is a body, pass its spec as ``scene`` for that (MuJoCo does
    not expose a body's spec).
    """
    spec = load_hand_spec(params)
    if isinstance(parent, mujoco.MjSpec):
        scene, body = parent, parent.worldbody
    else:
        body = parent
    if scene is not None:
        spec.option.timestep = scene.option.timestep
        spec.option.integrator = scene.option.integrator
    frame = body.add_frame()
    return frame.attach_body(spec.body("base"), prefix, "")
