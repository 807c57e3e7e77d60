"""The synthetic human receiver (docs/human.md): hand model (``hand_model``, ``hand``),
behaviour primitives (``primitives/``, one file each, one registry), the agent that
sequences them (``agent`` with ``plan``, ``aim``, ``motion``, ``forces``; its typed
state in ``state``), the behaviour library (``behaviours``), participants
(``profile``) and the population model they are drawn from (``population``),
ground-truth labels (``labels``).

Run-time loop (driven by the trial runner)::

    add_human_hand(scene_spec, HandParams.from_profile(profile, handover_point_m))
    model = scene_spec.compile(); data = mujoco.MjData(model)
    hand = HumanHand(model, data)
    agent = HumanAgent(profile, load_behaviours(), object_spec, rng)
    agent.reset(t_s=data.time, hand_pos_m=hand.grasp_position(), object_pos_m=…, object_xmat=…)
    every agent.constants.update_period_steps physics steps (the person's update rate; the
    command holds in between):
                hand.apply(agent.step(data.time, hand.sense("object", data.time)))
"""

from handover_sim.human.agent import HumanAgent
from handover_sim.human.behaviours import BehaviourLibrary, load_behaviours
from handover_sim.human.hand import HandCommand, HandContact, HumanHand, HumanSense
from handover_sim.human.hand_model import HandParams, add_human_hand
from handover_sim.human.labels import DropDetector, FirmGraspDetails, FirmGraspLabeler, is_firm_grasp_ground_truth
from handover_sim.human.plan import ObjectFacts, TrialDraw
from handover_sim.human.population import draw_participants, load_population
import handover_sim.human.primitives as primitives
from handover_sim.human.primitives import Primitive, register, unregister
from handover_sim.human.profile import ParticipantProfile, get_participant, load_participants
from handover_sim.human.range import Range


def __getattr__(name: str):
    # The behaviour names follow the primitive registry (a primitive may be registered later).
    if name in ("BEHAVIOURS", "OVERRIDES"):
        return getattr(primitives, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "BEHAVIOURS",
    "OVERRIDES",
    "BehaviourLibrary",
    "DropDetector",
    "FirmGraspDetails",
    "FirmGraspLabeler",
    "HandCommand",
    "HandContact",
    "HandParams",
    "HumanAgent",
    "HumanHand",
    "HumanSense",
    "ObjectFacts",
    "ParticipantProfile",
    "Primitive",
    "Range",
    "TrialDraw",
    "add_human_hand",
    "draw_participants",
    "get_participant",
    "is_firm_grasp_ground_truth",
    "load_behaviours",
    "load_participants",
    "load_population",
    "register",
    "unregister",
]
