"""What a trial tells the outside while it runs: one frozen frame per step.

Recorders (`handover_sim.viz.recorder`, figure snapshots, test probes) implement
`Recorder` and see a trial only through these records:

- `TrialInfo` once, when the trial is built: its identity, the object, the compiled
  model (for shapes) and the settings;
- a `StepFrame` at the start (step 0, after the grasp and the load measurement) and
  after every physics step: time, the policy's observation and action, the robot's
  state, the ground truth (the human's sensed contacts, behaviour and phase, object
  pose, labels) and the policy's typed diagnostics;
- the `TrialResult` at the end.

Frames are built only while a recorder is attached (the loop without one builds none).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple, Protocol

import mujoco
import numpy as np

from handover_sim.trial.spec import TrialSettings, TrialSpec
from handover_sim.human.hand import HumanSense
from handover_sim.objects.catalog import ObjectSpec
from handover_sim.policy.interface import PolicyDiagnostics
from handover_sim.sensing.observation import Action, Observation
from handover_sim.trial.result import TrialResult

__all__ = ["GroundTruth", "Recorder", "RobotFrame", "StepFrame", "TrialInfo", "step_frame"]


@dataclass(frozen=True, eq=False)
class TrialInfo:
    """A built trial: who, what, with which method, on which compiled scene."""

    spec: TrialSpec
    object: ObjectSpec
    #: The compiled scene (read-only for recorders: shapes, body tree, timestep).
    model: mujoco.MjModel
    #: Body id of the handed object.
    object_body: int
    #: The policy's class name (for titles).
    policy_name: str

    @property
    def settings(self) -> TrialSettings:
        return self.spec.settings

    @property
    def dt(self) -> float:
        return float(self.model.opt.timestep)


# The per-step records are named tuples: immutable like frozen dataclasses, but about a
# third of their construction cost, and three are built every 1 kHz step while a recorder
# listens (`protocol --record failed`, the default, attaches one to every trial).


class RobotFrame(NamedTuple):
    """The robot at the end of a step (world frame, m, N)."""

    #: TCP position q.
    tcp_m: np.ndarray
    #: The controller's target r_d (after the reach limits) and filtered reference r.
    target_m: np.ndarray
    reference_m: np.ndarray
    #: The wrist F/T wrench as last read (sensor frame, N and N·m).
    ft_wrench: np.ndarray
    #: Distance between the finger pads.
    gripper_opening_m: float
    #: The load L measured at the start (N).
    load_n: float


class GroundTruth(NamedTuple):
    """What the simulator knows and the policy does not."""

    #: The human's sensed contacts with the object at the end of the step.
    sense: HumanSense | None
    #: The human's behaviour primitive and ``<primitive>.<phase>``.
    behaviour: str
    phase: str
    #: The object's pose (world): position (m) and quaternion (w, x, y, z).
    object_position_m: np.ndarray
    object_quat_wxyz: np.ndarray
    #: Labels so far (times in s, None until they happen).
    first_contact_time_s: float | None
    release_time_s: float | None
    fingers_open_time_s: float | None
    dropped: bool
    drop_reason: str
    #: The firm-grasp label at this step (the trial's rule over its 20 ms window), for a
    #: recorder with ``wants_labels = True`` (or a trial with a ground-truth policy);
    #: None where the trial does not track it every step.
    firm_now: bool | None = None

    @property
    def human_contact_n(self) -> float:
        """Summed normal force of the object on palm, thumb and fingers (N)."""
        s = self.sense
        return 0.0 if s is None else s.palm_n + s.thumb_n + s.finger_n


class StepFrame(NamedTuple):
    """One physics step of a trial, as it ended. Arrays are copies owned by the frame
    (views into them for the object pose); readers must not write to them."""

    #: Step count (0 at the start) and simulated time (s).
    step: int
    time_s: float
    #: What the robot observed this step (what the policy was given, at its steps), and
    #: what the policy answered (None at a step where it was not asked: between its
    #: components' ticks, and once it has released).
    observation: Observation
    action: Action | None
    #: The policy's diagnostics after this step (None once released).
    diagnostics: PolicyDiagnostics | None
    robot: RobotFrame
    truth: GroundTruth
    #: Poses of every body (world): positions (nbody × 3) and quaternions (nbody × 4, wxyz).
    body_xpos: np.ndarray
    body_xquat: np.ndarray
    #: What happened this step, in order: "behaviour:<name>", "release", "first_contact",
    #: "fingers_open".
    events: tuple[str, ...] = ()

    @property
    def released(self) -> bool:
        return self.truth.release_time_s is not None


class Recorder(Protocol):
    """Receives a trial's records as it runs (see the module docstring).

    A recorder may also define ``wants(step) -> bool`` (asked after ``start``): the trial
    then builds a frame only at the steps it wants, at every step with events, and at
    the last step; without it, every step."""

    def start(self, info: TrialInfo, frame: StepFrame) -> None: ...

    def step(self, frame: StepFrame) -> None: ...

    def finish(self, info: TrialInfo, result: TrialResult) -> None: ...


def step_frame(step: int, time_s: float, observation: Observation | None, action: Action | None, diagnostics,
               events: tuple[str, ...], rig, data: mujoco.MjData, object_body: int, sense: HumanSense | None, agent,
               watch, firm: bool | None) -> StepFrame:
    """A trial's step as a frozen frame (copies of everything that changes): its rig,
    data, human agent and outcome watch (`Trial._frame`)."""
    drop = watch.drop
    xpos, xquat = data.xpos.copy(), data.xquat.copy()
    robot = RobotFrame(rig.state.position.copy(), rig.target.copy(), rig.reference.copy(), rig.wrench.copy(),
                       rig.gripper_opening_m, rig.load_n)
    truth = GroundTruth(sense, agent.behaviour, agent.phase_name, xpos[object_body], xquat[object_body],
                        watch.first_contact_time_s, watch.release_time_s, watch.open_time_s, drop.dropped,
                        drop.reason, firm)
    return StepFrame(step, time_s, observation, action, diagnostics, robot, truth, xpos, xquat, events)
