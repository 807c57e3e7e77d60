"""A trial's MuJoCo model: the robot scene, the object in the gripper's frame and the
participant's hand, shaped for the grasp the person uses on that object (the whole hand,
or a fingertip pinch on a band too short for it: `handover_sim.human.hand_model.grasp_kind`)."""

from __future__ import annotations

import mujoco
import numpy as np

from handover_sim.human.hand_model import HandParams, add_human_hand
from handover_sim.human.plan import ObjectFacts
from handover_sim.objects import add_object_body
from handover_sim.robot.scene import compile_spec, scene_spec

__all__ = ["trial_model"]


def trial_model(obj, profile, handover_point_m, *, label: str) -> mujoco.MjModel:
    """Compile the scene of one trial: ``obj`` (an ``ObjectSpec``), ``profile`` (a
    ``ParticipantProfile``) placed relative to the handover point (world, m)."""
    scene = scene_spec()
    add_object_body(scene.worldbody, obj)
    params = HandParams.from_profile(profile, np.asarray(handover_point_m, float), grasp=ObjectFacts.from_spec(obj).grasp)
    add_human_hand(scene, params)
    return compile_spec(scene, label=label)
