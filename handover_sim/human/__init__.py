"""The synthetic human receiver (DESIGN.md §5): hand model, behaviours, participants,
ground-truth labels.

Run-time loop (driven by the trial runner)::

    add_human_hand(scene_spec, HandParams.from_profile(profile, handover_point_m))
    model = scene_spec.compile(); data = mujoco.MjData(model)
    hand = HumanHand(model, data)
    agent = HumanAgent(profile, load_behaviours(), object_spec, rng)
    agent.reset(t_s=data.time, hand_pos_m=hand.grasp_position(), object_pos_m=…, object_xmat=…)
    each step:  hand.apply(agent.step(data.time, hand.sense("object", data.time)))
"""

from handover_sim.human.agent import HumanAgent, ObjectFacts, TrialDraw
from handover_sim.human.behaviours import BEHAVIOURS, OVERRIDES, BehaviourLibrary, Range, load_behaviours
from handover_sim.human.hand import HandCommand, HandContact, HandParams, HumanHand, HumanSense, add_human_hand
from handover_sim.human.labels import DropDetector, FirmGraspDetails, FirmGraspLabeler, is_firm_grasp_ground_truth
from handover_sim.human.population import (
    ParticipantProfile,
    draw_participants,
    get_participant,
    load_participants,
    load_population,
)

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
    "Range",
    "TrialDraw",
    "add_human_hand",
    "draw_participants",
    "get_participant",
    "is_firm_grasp_ground_truth",
    "load_behaviours",
    "load_participants",
    "load_population",
]
