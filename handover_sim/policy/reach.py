"""Reaching with vision and holding on contact, shared by all three methods.

Paper (section "Deciding Informative Motion" and "Baselines"): with no contact
(‖f‖ < 0.5 N) the gripper is guided to the camera's hand estimate, r_d = p; the
baselines, once contact is detected, set the current position q as r_d. We add the
observation's handover offset to p, so the part of the object the person takes (not
the robot's fingers) meets the hand: the paper does not say where on the gripper p is
aimed, and a TCP aimed at the palm puts the robot's fingers into the hand.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from handover_sim.sensing.observation import Observation
from handover_sim.policy.interface import contact_detected

__all__ = ["ContactHold", "vision_target"]

HoldMode = Literal["latch", "follow"]


def vision_target(obs: Observation, current: np.ndarray) -> np.ndarray:
    """r_d = p + handover offset, or the current target while the camera has no
    (finite) estimate."""
    p = obs.hand_position_m
    return np.asarray(p, dtype=float) + obs.handover_offset_m if np.all(np.isfinite(p)) else current


class ContactHold:
    """The baselines' reference: r_d = p without contact; on contact r_d = q.

    ``hold_mode="latch"`` keeps the q of the first contact step for the whole contact episode
    (the robot holds its pose against the human, as a giver does); ``"follow"`` re-reads
    q at every decision step, so the reference yields to the human's push.
    """

    def __init__(self, contact_threshold_n: float, hold_mode: HoldMode) -> None:
        self.contact_threshold_n = contact_threshold_n
        #: How the reference holds on contact ("latch" or "follow").
        self.hold_mode = hold_mode
        self.target = np.zeros(3)
        self.in_contact = False

    def reset(self, obs: Observation) -> None:
        self.target = np.array(obs.position_m, dtype=float)
        self.in_contact = False

    def update(self, obs: Observation) -> np.ndarray:
        contact = contact_detected(obs.force_n, self.contact_threshold_n)
        if not contact:
            self.target = vision_target(obs, self.target)
        elif self.hold_mode == "follow" or not self.in_contact:
            self.target = np.array(obs.position_m, dtype=float)
        self.in_contact = contact
        return self.target
