"""One handover trial: object + participant + method + seed → physics → result row.

    build scene (robot + object + human) ─► sample the robot start pose, grasp,
    measure the load L ─► loop at 1 kHz:
        mj_step1 → human touch → agent → hand targets; camera; observation → policy
        → r_d, release; controller + gripper torques → mj_step2 → F/T → observer
    until release + settle (1 s), the participant's give-up (intervention) or the cap.

Ground truth comes from MuJoCo contacts (`handover_sim.human.labels`); the policy sees
only the observer, proprioception, L and the camera. A diverging simulation (non-finite
state, MuJoCo warning) ends the trial as `sim_error` with its reason.
"""

from __future__ import annotations

import json
import logging
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, Protocol

import mujoco
import numpy as np

from handover_sim.errors import SimulationError
from handover_sim.human.agent import HumanAgent
from handover_sim.human.behaviours import load_behaviours
from handover_sim.human.hand import HumanHand
from handover_sim.human.hand_model import HandParams, add_human_hand
from handover_sim.human.labels import DropDetector, FirmGraspLabeler
from handover_sim.human.profile import get_participant
from handover_sim.objects import add_object_body, get_object
from handover_sim.objects.geometry import human_grasp_box
from handover_sim.policy import load_policy
from handover_sim.experiment.protocol import TrialSettings, TrialSpec
from handover_sim.robot.rig import RobotRig
from handover_sim.robot.scene import compile_spec, grasp_rotations, scene_spec
from handover_sim.sensing.sensors import SensingConfig
from handover_sim.robot.start_pose import solve_posture

log = logging.getLogger(__name__)

Outcome = Literal["success", "premature_release", "no_release", "sim_error"]
OBJECT_BODY = "object"
#: Human contact force on the object that counts as touching it (N).
CONTACT_FORCE_N = 0.1
#: Distance of the object's grasp point from the TCP that means it left the fingers (m).
OBJECT_LOST_M = 0.03
#: How often the state is checked for divergence and MuJoCo warnings (steps).
CHECK_EVERY = 50
#: Farthest the wrist (joint 7, fr3_link7) may be taken from the shoulder (joint 2,
#: fr3_link2) (m). Holding an object from above, the wrist sits 0.24 m over the TCP;
#: beyond ≈ 0.78 m the elbow is straight (joint 4 at its limit), the IK finds no posture
#: and the operational-space controller saturates and drops the arm (6 of the 8 pilot
#: active_sensing trials with the mug and the drill before this limit). Side grasps
#: keep the wrist within 0.56 m of the shoulder in the whole workspace box, so the
#: limit never binds for them.
WRIST_REACH_M = 0.75
#: Columns that depend on the machine, not on the simulation.
NONDETERMINISTIC_COLUMNS = ("wall_time_s", "real_time_factor")


class Recorder(Protocol):
    """Receives the trial as it runs (see `handover_sim.viz.recording`)."""

    def start(self, trial: "Trial") -> None: ...

    def step(self, trial: "Trial") -> None: ...

    def event(self, trial: "Trial", name: str) -> None: ...

    def finish(self, trial: "Trial", result: "TrialResult") -> None: ...


@dataclass(kw_only=True)
class TrialResult:
    """What one trial gives: outcome, labels, times, forces."""

    outcome: Outcome
    reason: str = ""
    released: bool = False
    firm: bool | None = None
    dropped: bool | None = None
    intervention: bool = False
    first_contact_time_s: float = math.nan
    #: When the policy decided to release (s).
    release_time_s: float = math.nan
    #: When the fingers left the object, after the gripper's command latency (s).
    gripper_open_time_s: float = math.nan
    #: First contact → release decision (s).
    handover_time_s: float = math.nan
    end_time_s: float = math.nan
    behaviours: list[str] = field(default_factory=list)
    behaviour_events: list[tuple[float, str]] = field(default_factory=list)
    load_n: float = math.nan
    #: Peaks of the observer's force estimate f during the trial (N).
    peak_force_n: float = 0.0
    peak_force_up_n: float = 0.0
    peak_force_down_n: float = 0.0
    peak_lateral_force_n: float = 0.0
    #: The ground-truth squeeze and friction capacity at release (N), for reports.
    squeeze_at_release_n: float = math.nan
    capacity_at_release_n: float = math.nan
    start_tcp_m: tuple[float, float, float] = (math.nan, math.nan, math.nan)
    sim_time_s: float = 0.0
    wall_time_s: float = 0.0

    def to_row(self) -> dict[str, Any]:
        row = {k: v for k, v in self.__dict__.items() if k not in ("behaviours", "behaviour_events", "start_tcp_m")}
        row["behaviours"] = ">".join(self.behaviours)
        row["first_behaviour"] = next((b for b in self.behaviours if b != "reach"), "")
        row["behaviour_events"] = json.dumps([[round(t, 4), n] for t, n in self.behaviour_events])
        row["start_tcp_x_m"], row["start_tcp_y_m"], row["start_tcp_z_m"] = self.start_tcp_m
        row["real_time_factor"] = self.sim_time_s / self.wall_time_s if self.wall_time_s > 0 else math.nan
        return row


class Trial:
    """A built trial scene, stepped by `run`. Attributes are public for recorders."""

    def __init__(self, spec: TrialSpec, *, sensing: SensingConfig | None = None) -> None:
        self.spec = spec
        self.settings: TrialSettings = spec.settings
        seeds = np.random.SeedSequence(spec.seed).spawn(3)
        self.rng_robot, self.rng_sensing, self.rng_human = (np.random.default_rng(s) for s in seeds)
        self.object = get_object(spec.object)
        self.policy = load_policy(spec.method)
        self.profile = get_participant(spec.participant, population=spec.population)
        library = load_behaviours()

        scene = scene_spec()
        add_object_body(scene.worldbody, self.object)
        handover_point = np.asarray(self.settings.start_pose.center_m)
        add_human_hand(scene, HandParams.from_profile(self.profile, handover_point))
        self.model = compile_spec(scene, label=f"trial {spec.trial_id}")
        self.data = mujoco.MjData(self.model)
        self.rig = RobotRig(self.model, self.data, controller=self.policy.controller_config,
                            sensing=sensing or SensingConfig(), rng=self.rng_sensing)
        self.hand = HumanHand(self.model, self.data)
        self.object_id = self.model.body(OBJECT_BODY).id
        self.object_geoms = self.hand.object_geoms(self.object_id)
        self.agent = HumanAgent(self.profile, library, self.object, self.rng_human, behaviour=spec.behaviour)
        self.labeler = FirmGraspLabeler(self.model, self.object_id, self.hand)
        self.drop = DropDetector(self.model, self.object_id, self.hand)
        self.time_s = 0.0
        self.observation = None
        self.action = None
        self.sense = None
        self.release_time_s: float | None = None
        #: When the fingers left the object after the release command (s).
        self.open_time_s: float | None = None
        self.first_contact_time_s: float | None = None
        centre = np.asarray(self.settings.start_pose.center_m)
        half = np.asarray(self.settings.workspace_half_extent_m)
        self._workspace_lo, self._workspace_hi = centre - half, centre + half
        self._target = np.zeros(3)

    # --------------------------------------------------------------------- setup
    def setup(self) -> None:
        """Start pose, grasp, load measurement; the human waits at rest meanwhile."""
        tcp_rotation, object_rotation = grasp_rotations(self.object.grasp.approach, self.object.grasp.yaw_deg)
        self.start_tcp = self.settings.start_pose.sample(self.rng_robot)
        self.hand.reset()
        self.rig.set_posture(solve_posture(self.start_tcp, tcp_rotation))
        self.rig.grasp(OBJECT_BODY, tcp_in_object_m=np.asarray(self.object.grasp.tcp_in_object_m),
                       width_m=self.object.grasp.width_m, rotation=object_rotation)
        self.load_n = self.rig.hold_and_measure_load()
        # The giver knows where on its object people take it: the vision reach brings
        # that part to the hand (the orientation is held, so the offset is constant).
        part_centre, _ = human_grasp_box(self.object)
        object_xmat = self.data.xmat[self.object_id].reshape(3, 3)
        self.rig.handover_offset_m = self.rig.state.position - (
            self.data.xpos[self.object_id] + object_xmat @ part_centre)
        # The arm's reach (see WRIST_REACH_M): the orientation is held, so the wrist's
        # offset from the TCP is constant.
        self._shoulder = self.data.xpos[self.model.body("fr3_link2").id].copy()
        self._wrist_from_tcp = self.data.xpos[self.model.body("fr3_link7").id] - self.rig.state.position
        # Where the TCP sits in the object frame once grasped, measured: the cracker box
        # (13 mm of opening to spare) settles 3.7 cm off the catalogue's nominal point,
        # which made every trial with it "knocked out of the gripper" at 0.05 s.
        self._grasp_point = object_xmat.T @ (self.rig.state.position - self.data.xpos[self.object_id])
        self._check("setup")
        # The participant is told the object and where it is held (the announced pose).
        self.agent.reset(t_s=0.0, hand_pos_m=self.hand.grasp_position(),
                         object_pos_m=self.data.xpos[self.object_id].copy(),
                         object_xmat=self.data.xmat[self.object_id].reshape(3, 3).copy())
        self.rig.camera.reset(0.0, self.hand.palm_position())
        self.observation = self.rig.observation(0.0, self.rig.camera.estimate)
        self.policy.reset(self.load_n, self.observation)

    def _within_reach(self, target: np.ndarray) -> None:
        """Pull a TCP target in (in place) so the wrist stays within WRIST_REACH_M of the
        shoulder."""
        arm = target + self._wrist_from_tcp - self._shoulder
        length = float(np.linalg.norm(arm))
        if length > WRIST_REACH_M:
            target[:] = self._shoulder + arm * (WRIST_REACH_M / length) - self._wrist_from_tcp

    def _object_lost(self) -> bool:
        """The grasp point has left the fingers (> 3 cm from the TCP) without a release."""
        grasp_point = self.data.xpos[self.object_id] + self.data.xmat[self.object_id].reshape(3, 3) @ self._grasp_point
        return float(np.linalg.norm(grasp_point - self.rig.state.position)) > OBJECT_LOST_M

    def _check(self, where: str) -> None:
        data = self.data
        warnings = [mujoco.mjtWarning(i).name for i, w in enumerate(data.warning) if w.number]
        if warnings:
            raise SimulationError(f"MuJoCo warning {', '.join(warnings)} during {where} at t = {self.time_s:.3f} s")
        if not (np.isfinite(data.qpos).all() and np.isfinite(data.qvel).all()):
            raise SimulationError(f"non-finite state during {where} at t = {self.time_s:.3f} s")

    # ---------------------------------------------------------------------- loop
    def run(self, recorder: Recorder | None = None) -> TrialResult:
        wall = time.perf_counter()
        result = TrialResult(outcome="no_release")
        try:
            self.setup()
            if recorder:
                recorder.start(self)
            self._loop(result, recorder)
        except SimulationError as err:
            result.outcome, result.reason = "sim_error", str(err)
        result.behaviours = list(self.agent.sequence)
        result.behaviour_events = list(self.agent.events)
        result.load_n = getattr(self, "load_n", math.nan)
        result.start_tcp_m = tuple(float(v) for v in getattr(self, "start_tcp", (math.nan,) * 3))
        result.sim_time_s = self.time_s
        result.end_time_s = self.time_s
        result.wall_time_s = time.perf_counter() - wall
        if recorder:
            recorder.finish(self, result)
        return result

    def _loop(self, result: TrialResult, recorder: Recorder | None) -> None:
        rig, hand, agent, data = self.rig, self.hand, self.agent, self.data
        dt = rig.dt
        settings = self.settings
        steps = 0
        peak = peak_up = peak_down = peak_lateral = 0.0
        last_behaviour = None
        sense = self.sense = hand.sense(self.object_id, 0.0, object_geoms=self.object_geoms)
        while True:
            steps += 1
            t = self.time_s = steps * dt
            rig.begin_step()
            # The human acts on what it felt at the end of the last step (contact
            # forces are only consistent after mj_step2).
            hand.apply(agent.step(t, sense))
            if recorder and agent.behaviour != last_behaviour:
                last_behaviour = agent.behaviour
                recorder.event(self, f"behaviour:{last_behaviour}")
            estimate = rig.camera.update(t, hand.palm_position())
            obs = self.observation = rig.observation(t, estimate)
            force = obs.force_n
            fz, lateral = float(force[2]), math.hypot(force[0], force[1])
            peak = max(peak, math.sqrt(fz * fz + lateral * lateral))
            peak_up, peak_down = max(peak_up, fz), max(peak_down, -fz)
            peak_lateral = max(peak_lateral, lateral)
            if self.release_time_s is None:
                action = self.action = self.policy.step(obs)
                np.clip(action.reference_m, self._workspace_lo, self._workspace_hi, out=self._target)
                self._within_reach(self._target)
                rig.controller.set_target(self._target)
                if action.release:
                    self._release(result, t, recorder)
            rig.end_step()
            sense = self.sense = hand.sense(self.object_id, t, object_geoms=self.object_geoms)
            touching = sense.palm_n + sense.thumb_n + sense.finger_n > CONTACT_FORCE_N
            if touching and self.first_contact_time_s is None:
                self.first_contact_time_s = t
                if recorder:
                    recorder.event(self, "first_contact")
            if self.open_time_s is None:
                if self.first_contact_time_s is not None:
                    # Every step from the first touch, so the label at the fingers'
                    # opening averages the last 20 ms, touching or not.
                    self.labeler.update(data)
                if self.release_time_s is None and steps % CHECK_EVERY == 0 and self._object_lost():
                    result.reason = "object knocked out of the gripper before any release"
                    break
                if self.release_time_s is not None and not rig.gripper.release_pending \
                        and not rig.touches(self.object_geoms):
                    self._let_go(result, t, recorder)
            else:
                self.drop.update(data, t)
            if recorder:
                recorder.step(self)
            if steps % CHECK_EVERY == 0:
                self._check("the trial")
            if self.open_time_s is not None and (self.drop.dropped
                                                or t - self.open_time_s >= settings.settle_after_release_s):
                break
            if self.release_time_s is None and agent.intervention:
                result.intervention = True
                result.reason = "participant requested intervention (patience exceeded)"
                break
            if t >= settings.max_duration_s:
                result.reason = f"no release within the {settings.max_duration_s:g} s cap"
                break
        self._check("the trial")
        result.peak_force_n, result.peak_force_up_n = peak, peak_up
        result.peak_force_down_n, result.peak_lateral_force_n = peak_down, peak_lateral
        result.first_contact_time_s = math.nan if self.first_contact_time_s is None else self.first_contact_time_s
        if self.release_time_s is None:
            result.outcome = "no_release"
            return
        if self.open_time_s is None:  # the cap came while the fingers were still opening
            self._let_go(result, t, None)
        result.dropped = bool(self.drop.dropped)
        if result.dropped:
            result.reason = self.drop.reason
        result.outcome = "success" if (result.firm and not result.dropped) else "premature_release"
        if result.outcome == "premature_release" and not result.reason:
            result.reason = "released without a firm grasp"

    def _release(self, result: TrialResult, t: float, recorder: Recorder | None) -> None:
        """The policy decided to let go: the arm stops where it is and the gripper is
        commanded (it opens after its latency)."""
        self.release_time_s = t
        self.rig.controller.set_target(self.rig.state.position.copy())
        result.released = True
        result.release_time_s = t
        if self.first_contact_time_s is not None:
            result.handover_time_s = t - self.first_contact_time_s
        self.rig.gripper.open(self.data)
        if recorder:
            recorder.event(self, "release")

    def _let_go(self, result: TrialResult, t: float, recorder: Recorder | None) -> None:
        """The fingers have left the object: the moment of release the paper's raters
        judged. The firm label is taken now (contacts over the last 20 ms) and the
        drop watch starts."""
        self.open_time_s = t
        result.gripper_open_time_s = t
        if self.first_contact_time_s is not None:
            firm, details = self.labeler.label()
            result.squeeze_at_release_n = float(details.squeeze_n)
            result.capacity_at_release_n = float(details.capacity_n)
        else:
            firm = False
        result.firm = bool(firm)
        self.drop.start(self.data, t)
        if recorder:
            recorder.event(self, "fingers_open")


def run_trial(spec: TrialSpec, *, recorder: Recorder | None = None) -> TrialResult:
    """Build and run one trial."""
    return Trial(spec).run(recorder)


def run_trial_row(spec: TrialSpec, *, recordings_dir: Path | None = None, record: str = "none") -> dict[str, Any]:
    """Run one trial and return its results-table row; never raises for one bad trial."""
    from handover_sim.experiment.store import package_versions

    recorder = None
    if recordings_dir is not None and record != "none":
        from handover_sim.viz.recording import TrialRecorder

        recorder = TrialRecorder(recordings_dir, keep="all" if record == "all" else "failed")
    try:
        result = run_trial(spec, recorder=recorder)
    except Exception as err:  # one broken trial must not end a batch; the row says why
        log.exception("trial %s failed", spec.trial_id)
        result = TrialResult(outcome="sim_error", reason=f"{type(err).__name__}: {err}")
    obj = get_object(spec.object)
    row = spec.to_row() | result.to_row()
    row |= {"weight_class": obj.weight_class, "object_mass_kg": obj.mass_kg,
            "versions": json.dumps(package_versions(), sort_keys=True)}
    return row
