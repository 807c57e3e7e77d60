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
    sim_error          the simulation diverged (or the trial raised)

The trial ends (`OutcomeWatch.ended`) once the object has settled after the let-go,
at the participant's give-up before a release, at the cap, when the object is knocked
out before a release (`knocked_out`) or the simulation diverges (`diverged`); every
outcome and reason is written here.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from handover_sim.errors import HandoverSimError, TrialTimeout
from handover_sim.trial.spec import TrialSettings
from handover_sim.human.hand import HumanHand
from handover_sim.human.labels import DropDetector, FirmGraspLabeler
from handover_sim.numba_ext import kernel
from handover_sim.rig.robot_rig import RobotRig
from handover_sim.robot.gripper import opens_within
from handover_sim.trial.result import TrialResult

__all__ = ["CONTACT_FORCE_N", "LabelWindow", "OBJECT_LOST_M", "OutcomeWatch", "crash_reason", "crashed",
           "window_needed"]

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
        self._max_s = settings.max_duration_s  # read every step (`ended`)
        self.labeler = FirmGraspLabeler(model, object_id, hand)
        self.drop = DropDetector(model, object_id, hand, settle_s=settings.settle_after_release_s)
        self.first_contact_time_s: float | None = None
        self.release_time_s: float | None = None
        #: When the fingers left the object after the release command (s).
        self.open_time_s: float | None = None
        self.peak_n = self.peak_up_n = self.peak_down_n = self.peak_lateral_n = 0.0
        self._grasp_point = np.zeros(3)
        self._views: tuple | None = None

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
        from this step's contacts (the trial's compiled step tests the same, `first_touch`)."""
        if self.first_contact_time_s is None and hand.felt_n(object_geoms) > CONTACT_FORCE_N:
            self.first_touch(t)
            return True
        return False

    def first_touch(self, t: float) -> None:
        """The first contact is at ``t``."""
        self.first_contact_time_s = t

    def object_lost(self, data: mujoco.MjData, tcp_m: np.ndarray) -> bool:
        """The grasp point has left the fingers (> OBJECT_LOST_M from the TCP) without a release."""
        views = self._views  # the object's pose in place (made once per MjData: its buffers never move)
        if views is None or views[0] is not data:
            views = self._views = (data, data.xpos[self.object_id], data.xmat[self.object_id].reshape(3, 3))
        _, position, xmat = views
        away = position + xmat @ self._grasp_point - tcp_m
        return math.sqrt(away.dot(away)) > OBJECT_LOST_M  # np.linalg.norm's own sum, without its checks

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

    def knocked_out(self, data: mujoco.MjData, tcp_m: np.ndarray) -> bool:
        """Before any release: the object has left the fingers (`object_lost`); ends the trial."""
        if self.object_lost(data, tcp_m):
            self.result.reason = "object knocked out of the gripper before any release"
            return True
        return False

    def ended(self, t: float, *, released: bool, gave_up: bool) -> bool:
        """Whether the trial ends after this step: settled after the let-go, the
        participant's give-up before a release (intervention), or the cap (a release the
        cap cut short is judged as it stands, `decide`). The loop asks every step; the
        first test is the cheap one (none of the three can hold before it)."""
        if self.open_time_s is None and t < self._max_s and (released or not gave_up):
            return False
        if self.settled(t):
            return True
        result = self.result
        if not released and gave_up:
            result.intervention = True
            result.reason = "participant requested intervention (patience exceeded)"
            return True
        if t >= self.settings.max_duration_s:
            if not released:
                result.reason = f"no release within the {self.settings.max_duration_s:g} s cap"
            return True
        return False

    def diverged(self, err: Exception) -> None:
        """The simulation diverged (`SimulationError`): the trial ends as it stands."""
        self.result.outcome, self.result.reason = "sim_error", str(err)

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


def crash_reason(err: BaseException) -> str:
    """Why a trial that raised gave no result: the error's own text for the package's
    errors (a user policy's, a wall-clock limit's), the exception otherwise."""
    if isinstance(err, (HandoverSimError, TrialTimeout)):
        return str(err)
    if isinstance(err, SystemExit):
        return f"the trial's code tried to end its process (SystemExit: {err.code})"
    return f"{type(err).__name__}: {err}"


def crashed(err: BaseException) -> TrialResult:
    """The result of a trial that raised (one broken trial must not end a batch)."""
    return TrialResult(outcome="sim_error", reason=crash_reason(err))


class LabelWindow:
    """Which steps can fall in the firm-grasp label's window (the last `labeler.n` steps
    before the let-go, or before the cap when the fingers are still to open): from the
    first contact if the gripper opens sooner than that after a release, else once the
    fingers open within the window (or the cap is that near). Updating the labeler at
    more steps changes nothing (it keeps the last n), so the label is the one of an
    update every step."""

    def __init__(self, watch: OutcomeWatch, rig: RobotRig, settings: TrialSettings, dt: float, *, always: bool = False) -> None:
        self.rig = rig
        self.margin = watch.labeler.n + 2
        self.always = always or rig.gripper.release_latency_steps <= self.margin
        self.cap_s = settings.max_duration_s - self.margin * dt

    def needed(self, t: float, released: bool) -> bool:
        return window_needed(self.always, t, self.cap_s, released, self.rig.gripper.state, self.margin)


@kernel
def window_needed(always: bool, t: float, cap_s: float, released: bool, gripper: np.ndarray, margin: int) -> bool:
    """`LabelWindow.needed` (the trial's compiled step asks it too), with the gripper's
    state vector (`robot.gripper`)."""
    return always or t >= cap_s or (released and opens_within(gripper, margin))
