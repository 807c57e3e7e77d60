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

# The two grasps of the hand (docs/human.md §1). A whole-hand grasp closes the thumb
# against the index and middle finger pads stacked above and below the grasp centre; a
# person takes a short object (a tuna can, a puck, a walnut held above its equator by
# the robot) with a fingertip pinch instead, thumb tip against index fingertip, the
# other fingers curled out of the way. Which one is chosen from the receiver's band
# (`grasp_kind`), once per trial: the hand is compiled in that shape (`load_hand_spec`).
GraspKind = Literal["whole", "pinch"]
GRASP_KINDS: tuple[str, ...] = ("whole", "pinch")
#: Half height of the whole hand's pad stack about the grasp centre (m): the finger pads
#: reach 1.5–19.5 mm above and below it, the thumb ±11 mm.
WHOLE_HALF_HEIGHT_M = 0.0195
#: Half height of the pinch's fingertips (m): thumb and index pads 18 mm tall, level with
#: each other about the grasp centre. Not in the paper: 18 mm is the index pad's own
#: height (an adult index finger's width, 16–20 mm), the thumb's 22 mm pad narrowed to it
#: so the two tips oppose each other over their whole height.
PINCH_HALF_HEIGHT_M = 0.009
#: How far below the receiver band's top the pinch keeps its fingertips (m). Not in the
#: paper: a band's top is where the robot's fingers begin (a generated shape's is the
#: Franka finger link's lower edge, 2 mm below its pad), and the robot's reach moves the
#: object by millimetres as it follows the hand; fingertips placed flush against it
#: closed on the robot's fingers (receiver check, can 3 of 4 and puck 2 of 4 taken flush;
#: 4 and 3 of 4 with 3 mm; 6 mm took no more). The whole hand keeps none: it is unchanged.
PINCH_CLEARANCE_M = 0.003


def grasp_kind(z_lo_m: float, z_hi_m: float) -> GraspKind:
    """The grasp a person uses on a receiver band [z_lo, z_hi] (object frame, m): the
    whole hand when the band holds the grasp centre with the stack's top at the band's
    top (the band at least a half stack, 19.5 mm, tall: the thumb then has at least half
    its pad on the object, and at worst the lower finger pad hangs below it, as on the
    Rubik's cube's 28.5 mm), else the fingertip pinch. The shortest catalogue band is
    28.5 mm, so only shapes shorter than the catalogue's meet the pinch."""
    return "whole" if z_hi_m - z_lo_m >= WHOLE_HALF_HEIGHT_M else "pinch"


def top_clearance_m(kind: GraspKind) -> float:
    """Gap the grasp of ``kind`` keeps between its pads' top and the band's top (m)."""
    return PINCH_CLEARANCE_M if kind == "pinch" else 0.0


def stack_half_height_m(kind: GraspKind) -> float:
    """Half height of the pads that close on the object in a grasp of ``kind`` (m)."""
    return PINCH_HALF_HEIGHT_M if kind == "pinch" else WHOLE_HALF_HEIGHT_M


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
    #: The hand's shape for this trial's object (`grasp_kind`).
    grasp: GraspKind = "whole"

    def __post_init__(self) -> None:
        for name in ("stiffness_n_per_m", "damping_ratio", "rot_stiffness_nm_per_rad"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"HandParams.{name} must be > 0, got {v}")
        if self.grasp not in GRASP_KINDS:
            raise ValueError(f"HandParams.grasp must be one of {', '.join(GRASP_KINDS)}, got {self.grasp!r}")

    @classmethod
    def from_profile(cls, profile, handover_point_m, *, grasp: GraspKind = "whole") -> "HandParams":
        """From a ``ParticipantProfile``; the shoulder is placed relative to the
        handover point (the announced object location, world, m); ``grasp``: the
        hand's shape for the object (`grasp_kind`)."""
        shoulder = np.asarray(handover_point_m, float) + np.asarray(profile.placement.shoulder_offset_m)
        return cls(
            stiffness_n_per_m=profile.arm.stiffness_n_per_m,
            damping_ratio=profile.arm.damping_ratio,
            rot_stiffness_nm_per_rad=profile.arm.rot_stiffness_nm_per_rad,
            shoulder_pos_m=tuple(float(c) for c in shoulder),
            rest_offset_m=profile.placement.rest_offset_m,
            grasp=grasp,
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
    if params.grasp == "pinch":
        shape_for_pinch(spec)
    spec.body("base").pos = list(params.shoulder_pos_m)
    spec.body("arm_x").pos = list(params.rest_offset_m)
    inertia = joint_inertia(spec.compile())
    for name in ARM_ACTUATORS:
        kp = params.stiffness_n_per_m if name in ("x", "y", "z") else params.rot_stiffness_nm_per_rad
        kv = params.damping_ratio * 2.0 * math.sqrt(kp * inertia[name])
        spec.actuator(name).set_to_position(kp=kp, kv=kv)
    return spec


def shape_for_pinch(spec: mujoco.MjSpec, prefix: str = "") -> None:
    """Shape the hand for a fingertip pinch (`grasp_kind`): the thumb pad narrowed to
    `PINCH_HALF_HEIGHT_M` about the grasp centre, the index pad moved level with it (its
    own height is already the fingertip's), and the middle finger curled out of the
    way: its pad touches nothing, is not drawn, and can only open (its motor's range
    ≤ 0 N, so it stays at its open stop; the agent's grip then goes to the index pad
    alone, `HumanAgent.pad_forces`). Masses and joints are unchanged."""
    for name in ("thumb_pad", "thumb_visual"):
        geom = spec.geom(prefix + name)
        geom.size = [geom.size[0], geom.size[1], PINCH_HALF_HEIGHT_M]
    index = spec.body(prefix + "index")
    index.pos = [index.pos[0], index.pos[1], 0.0]
    middle = spec.geom(prefix + "middle_pad")
    middle.contype = middle.conaffinity = 0
    visual = spec.geom(prefix + "middle_visual")
    visual.rgba = [visual.rgba[0], visual.rgba[1], visual.rgba[2], 0.0]
    motor = spec.actuator(prefix + "middle")
    motor.ctrlrange = [motor.ctrlrange[0], 0.0]
    motor.forcerange = [motor.forcerange[0], 0.0]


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
