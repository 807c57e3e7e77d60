"""Where a trial's outcome is decided: first contact, the release, the let-go, the drop.

    first contact   the human's contact force on the object exceeds CONTACT_FORCE_N
    release         the policy decided to let go (the gripper opens after its latency)
    let-go          the fingers have left the object: the moment the paper's raters
                    judged; the firm-grasp label is taken now (contacts over the last
                    20 ms, `handover_sim.human.labels.FirmGraspLabeler`) and the drop
                    watch starts for the experiment's settle time
    drop            within the settle time the object falls from the hand or lands
    object lost     before any release, the grasp point left the fingers (> 3 cm)

    success            released, firm at the let-go, not dropped
    premature_release  released otherwise
    no_release         the cap, the participant's give-up, or the object lost
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from handover_sim.trial.spec import TrialSettings
from handover_sim.human.hand import HumanHand
from handover_sim.human.labels import DropDetector, FirmGraspLabeler
from handover_sim.trial.result import TrialResult

__all__ = ["CONTACT_FORCE_N", "OBJECT_LOST_M", "OutcomeWatch"]

#: Human contact force on the object that counts as touching it (N).
CONTACT_FORCE_N = 0.1
#: Distance of the object's grasp point from the TCP that means it left the fingers (m).
OBJECT_LOST_M = 0.03


class OutcomeWatch:
    """The trial's labels and times, written into ``result`` as they happen (so a trial
    that ends in a simulation error keeps them), then its outcome (`decide`)."""

    def __init__(self, result: TrialResult, model: mujoco.MjModel, object_id: int, hand: HumanHand,
                 settings: TrialSettings) -> None:
        self.result = result
        self.object_id = object_id
        self.settings = settings
        self.labeler = FirmGraspLabeler(model, object_id, hand)
        self.drop = DropDetector(model, object_id, hand, settle_s=settings.settle_after_release_s)
        self.first_contact_time_s: float | None = None
        self.release_time_s: float | None = None
        #: When the fingers left the object after the release command (s).
        self.open_time_s: float | None = None
        self.peak_n = self.peak_up_n = self.peak_down_n = self.peak_lateral_n = 0.0
        self._grasp_point = np.zeros(3)

    # ------------------------------------------------------------------ setup
    def grasped(self, data: mujoco.MjData, tcp_m: np.ndarray) -> None:
        """Note where the TCP sits in the object frame once grasped, measured: the cracker
        box (13 mm of opening to spare) settles 3.7 cm off the catalogue's nominal point,
        which made every trial with it "knocked out of the gripper" at 0.05 s."""
        xmat = data.xmat[self.object_id].reshape(3, 3)
        self._grasp_point = xmat.T @ (tcp_m - data.xpos[self.object_id])

    # --------------------------------------------------------------- each step
    def released(self, t: float) -> None:
        """The policy decided to let go."""
        self.release_time_s = t
        result = self.result
        result.released = True
        result.release_time_s = t
        if self.first_contact_time_s is not None:
            result.handover_time_s = t - self.first_contact_time_s

    def touched(self, t: float, hand: HumanHand, object_geoms: set[int]) -> bool:
        """True at the first contact (the human's force on the object > CONTACT_FORCE_N),
        from this step's contacts."""
        if self.first_contact_time_s is None and hand.felt_n(object_geoms) > CONTACT_FORCE_N:
            self.first_contact_time_s = t
            return True
        return False

    def object_lost(self, data: mujoco.MjData, tcp_m: np.ndarray) -> bool:
        """The grasp point has left the fingers (> OBJECT_LOST_M from the TCP) without a release."""
        grasp_point = data.xpos[self.object_id] + data.xmat[self.object_id].reshape(3, 3) @ self._grasp_point
        return float(np.linalg.norm(grasp_point - tcp_m)) > OBJECT_LOST_M

    def let_go(self, data: mujoco.MjData, t: float) -> None:
        """The fingers have left the object: the firm label now, the drop watch from now."""
        self.open_time_s = t
        result = self.result
        result.gripper_open_time_s = t
        if self.first_contact_time_s is not None:
            firm, details = self.labeler.label()
            result.squeeze_at_release_n = float(details.squeeze_n)
            result.capacity_at_release_n = float(details.capacity_n)
        else:
            firm = False
        result.firm = bool(firm)
        self.drop.start(data, t)

    def settled(self, t: float) -> bool:
        """After the let-go: the object dropped, or the settle time has passed."""
        return self.open_time_s is not None and (
            self.drop.dropped or t - self.open_time_s >= self.settings.settle_after_release_s)

    # ---------------------------------------------------------------- the end
    def decide(self, data: mujoco.MjData, t: float) -> None:
        """At the trial's end: the peaks and the first contact into the result, and its outcome."""
        result = self.result
        result.peak_force_n, result.peak_force_up_n = self.peak_n, self.peak_up_n
        result.peak_force_down_n, result.peak_lateral_force_n = self.peak_down_n, self.peak_lateral_n
        result.first_contact_time_s = math.nan if self.first_contact_time_s is None else self.first_contact_time_s
        if self.release_time_s is None:
            result.outcome = "no_release"
            return
        if self.open_time_s is None:  # the cap came while the fingers were still opening
            self.let_go(data, t)
        result.dropped = bool(self.drop.dropped)
        if result.dropped:
            result.reason = self.drop.reason
        result.outcome = "success" if (result.firm and not result.dropped) else "premature_release"
        if result.outcome == "premature_release" and not result.reason:
            result.reason = "released without a firm grasp"
