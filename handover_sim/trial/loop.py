"""One handover trial: a job (object + participant + method + seed) → physics → result.

    build scene (robot + object + human) ─► sample the robot start pose, grasp,
    measure the load L ─► loop at the physics rate (1 kHz):
        mj_step1 → [agent → hand targets, at the human's update rate] → the camera; the
        rig's observation → policy → one RobotCommand (r_d, release) [at the policy's
        rates] → controller + gripper torques → mj_step2 → F/T → observer → [what the
        human feels, for its next update]; the outcome watch (`trial.outcome`)
    until the let-go + settle time, the participant's give-up (intervention) or the cap.

The trial is a steppable core, the one loop every driver runs: `start` (setup; given a
`SetupShare`, the physical set-up is restored from a paired trial's, `trial.setup_share`), then
`advance` steps the physics to the next decision point (a `DecisionPoint`: the step's
observation, before the robot's command) and `act` answers it and ends that step, until
`advance` returns None; `finish` gives the result. One step reads as its named parts:
`_begin_step` (clock, rig, human) → `_observe` + `_command` at a decision point →
`_end_step` (physics, what the human feels, `_watch_truth`, `_record`, the checks, the
end conditions of `OutcomeWatch.ended`) → `_close` at the end. Two drivers:
`Trial.run` (the protocol's path: the trial's policy stepped at its own step period,
`step_period`) and `handover_sim.env.ReleaseEnv` (the policy's motion between an
agent's decisions, `SeparablePolicy`).

Rates: the human senses and re-plans every `[agent] update_rate_hz` (200 Hz; 5 ms holds
against its ≥ 50 ms time constants, see scenarios/behaviours.toml) and its command holds in
`data.ctrl` in between; the policy is stepped only where one of its components is due
(`Policy.rates_hz`, exact: between ticks a policy changes nothing); the ground truth
(first contact, the firm-grasp label's window, drops) is taken every step.

Ground truth comes from MuJoCo contacts (`handover_sim.human.labels`); the policy sees
only the observer, proprioception, L and the camera. A diverging simulation (non-finite
state, MuJoCo warning) ends the trial as `sim_error` with its reason. The trial is built
from its `TrialJob` alone (no content file is read here). Recorders see it only through
the frames of `handover_sim.trial.frame`.
"""

from __future__ import annotations

import math
import time

from typing import Callable, NamedTuple

import mujoco
import numpy as np

from handover_sim.errors import SimulationError
from handover_sim.human.agent import HumanAgent
from handover_sim.human.hand import HumanHand, HumanSense
from handover_sim.human.hand_model import HandParams, add_human_hand
from handover_sim.human.labels import DropDetector, FirmGraspLabeler
from handover_sim.objects import add_object_body
from handover_sim.objects.geometry import human_grasp_box
from handover_sim.policy.interface import GroundTruthNow, step_period
from handover_sim.robot.command import RobotCommand
from handover_sim.rig.robot_rig import RobotRig
from handover_sim.robot.scene import compile_spec, grasp_rotations, scene_spec
from handover_sim.robot.start_pose import solve_posture
from handover_sim.sensing.observation import Action, Observation
from handover_sim.trial.frame import GroundTruth, Recorder, RobotFrame, StepFrame, TrialInfo
from handover_sim.trial.job import TrialJob
from handover_sim.trial.outcome import LabelWindow, OutcomeWatch
from handover_sim.trial.result import TrialResult
from handover_sim.trial.setup_share import SetupShare

__all__ = ["CHECK_EVERY", "OBJECT_BODY", "DecisionPoint", "Trial"]

OBJECT_BODY = "object"
#: How often the state is checked for divergence and MuJoCo warnings (steps).
CHECK_EVERY = 50


class DecisionPoint(NamedTuple):
    """A step where the trial waits for the robot's command (`Trial.advance`)."""

    #: Step count (1 at the first step) and simulated time (s).
    step: int
    time_s: float
    #: What the robot observes this step (the policy's input).
    observation: Observation


class Trial:
    """A built trial scene: a core that steps to the next decision point (`advance`) and
    resumes with an action (`act`); `run` drives it with the trial's policy."""

    def __init__(self, job: TrialJob) -> None:
        if not isinstance(job, TrialJob):
            raise TypeError(f"Trial needs a TrialJob (see handover_sim.experiment.plan.resolve_job), "
                            f"got {type(job).__name__}")
        self.job = job
        self.spec = job.spec
        self.settings = job.settings
        seeds = np.random.SeedSequence(job.seed).spawn(3)
        self.rng_robot, self.rng_sensing, self.rng_human = (np.random.default_rng(s) for s in seeds)
        self.object = job.object
        self.profile = job.participant
        self.policy = job.make_policy()

        scene = scene_spec()
        add_object_body(scene.worldbody, self.object)
        handover_point = np.asarray(self.settings.start_pose.center_m)
        add_human_hand(scene, HandParams.from_profile(self.profile, handover_point))
        self.model = compile_spec(scene, label=f"trial {job.trial_id}")
        self.data = mujoco.MjData(self.model)
        # The rig takes the job's robot settings (gripper latency, reach, operational
        # box) and sensing (noise, faults, gains).
        self.rig = RobotRig(self.model, self.data, controller=self.policy.controller_config,
                            sensing=job.sensing, robot=job.robot, rng=self.rng_sensing)
        self.hand = HumanHand(self.model, self.data)
        self.object_id = self.model.body(OBJECT_BODY).id
        self.object_geoms = self.hand.object_geoms(self.object_id)
        self.agent = HumanAgent(self.profile, job.behaviours, self.object, self.rng_human, behaviour=job.behaviour)
        self.result = TrialResult(outcome="no_release")
        self.watch = OutcomeWatch(self.result, self.model, self.object_id, self.hand, self.settings)
        self.info = TrialInfo(spec=self.spec, object=self.object, model=self.model, object_body=self.object_id,
                              policy_name=type(self.policy).__name__)
        self.time_s = 0.0
        self.observation: Observation | None = None
        self.sense: HumanSense | None = None
        self.load_n = math.nan
        self.start_tcp = np.full(3, math.nan)
        self._track_labels = False
        # The core's state between `start` and `finish` (see `advance`).
        self._recorder: Recorder | None = None
        self._tick: Callable[[], None] | None = None
        self._wants: Callable[[int], bool] | None = None
        self._labels: LabelWindow | None = None
        self._every = self._period = 1
        self._wall = 0.0
        self._steps = self._delivered = 0
        self._last_behaviour: str | None = None
        self._events: list[str] = []
        self._hold: RobotCommand | None = None  # the command once released (the rig holds the arm)
        self._action: Action | None = None
        self._observed = self._pending = self._done = False
        self._felt: HumanSense | None = None

    @property
    def labeler(self) -> FirmGraspLabeler:
        return self.watch.labeler

    @property
    def drop(self) -> DropDetector:
        return self.watch.drop

    # --------------------------------------------------------------------- setup
    def setup(self, share: SetupShare | None = None) -> None:
        """Start pose, grasp, load measurement; the human waits at rest meanwhile.
        ``share``: the set-ups of this trial's paired cell (`trial.setup_share`): the
        physical part is restored from one kept there if any, else simulated and kept."""
        tcp_rotation, object_rotation = grasp_rotations(self.object.grasp.approach, self.object.grasp.yaw_deg)
        self.start_tcp = self.settings.start_pose.sample(self.rng_robot)
        self.hand.reset()
        if share is None or not share.restore(self):
            self.rig.set_posture(solve_posture(self.start_tcp, tcp_rotation))
            self.rig.grasp(OBJECT_BODY, tcp_in_object_m=np.asarray(self.object.grasp.tcp_in_object_m),
                           width_m=self.object.grasp.width_m, rotation=object_rotation)
            self.load_n = self.rig.hold_and_measure_load()
            if share is not None:
                share.keep(self)
        self.watch.grasped(self.data, self.rig.state.position)
        self._check("setup")
        # The giver knows where on its object people take it: the vision reach brings
        # that part to the hand (the rig keeps the offset; the orientation is held).
        part_centre, _ = human_grasp_box(self.object)
        object_xmat = self.data.xmat[self.object_id].reshape(3, 3)
        # The participant is told the object and where it is held (the announced pose).
        self.agent.reset(t_s=0.0, hand_pos_m=self.hand.grasp_position(),
                         object_pos_m=self.data.xpos[self.object_id].copy(), object_xmat=object_xmat.copy())
        self.observation = self.rig.start_handover(
            part_centre_m=self.data.xpos[self.object_id] + object_xmat @ part_centre,
            hand_position_m=self.hand.palm_position(), box_centre_m=self.settings.start_pose.center_m, time_s=0.0)
        self.policy.reset(self.load_n, self.observation)
        self.sense = self.hand.sense(self.object_id, 0.0, object_geoms=self.object_geoms)

    def _check(self, where: str) -> None:
        data = self.data
        # The counts as one array (iterating `data.warning` builds a struct per kind: 130 µs).
        numbers = data.warning.number
        if numbers.any():
            warnings = [mujoco.mjtWarning(i).name for i, n in enumerate(numbers) if n]
            raise SimulationError(f"MuJoCo warning {', '.join(warnings)} during {where} at t = {self.time_s:.3f} s")
        if not (np.isfinite(data.qpos).all() and np.isfinite(data.qvel).all()):
            raise SimulationError(f"non-finite state during {where} at t = {self.time_s:.3f} s")

    # ------------------------------------------------------------------ the core
    def run(self, recorder: Recorder | None = None, *, tick: Callable[[], None] | None = None,
            share: SetupShare | None = None) -> TrialResult:
        """Set up and run the trial with its own policy, stepped at its step period: the
        plain driver of the core (`start`, then `act` on each `advance`, then `finish`).
        `tick`, if given, is called after every step with nothing (a clock for
        `handover-sim bench loop`; it builds no frame); ``share``: see `setup`."""
        self.start(recorder, tick=tick, share=share)
        policy = self.policy
        truth = policy.uses_ground_truth
        while (point := self.advance()) is not None:
            if truth:
                policy.see_truth(self.truth_now())
            self.act(policy.step(point.observation))
        return self.finish()

    def start(self, recorder: Recorder | None = None, *, tick: Callable[[], None] | None = None,
              period: int | None = None, track_labels: bool = False, share: SetupShare | None = None) -> None:
        """Set up (start pose, grasp, load) and ready the loop. The core stops at every
        `period`-th step (default: the policy's step period, `step_period`) and at the
        first; ``track_labels`` updates the firm-grasp labeler every step from the first
        contact (as for a ground-truth policy or a recorder with ``wants_labels``), so
        `firm_now` is exact at every step (it changes no result); ``share``: see `setup`."""
        self._wall = time.perf_counter()
        self._track_labels = track_labels or self.policy.uses_ground_truth or self._wants_labels(recorder)
        self._recorder, self._tick = recorder, tick
        try:
            self.setup(share)
            if recorder:
                recorder.start(self.info, self._frame(0, None, None, ()))
        except SimulationError as err:
            self.watch.diverged(err)
            self._done = True
            return
        # The human senses and re-plans every `_every` steps (its update rate, `[agent]
        # update_rate_hz`); its command is held in `data.ctrl` in between. It acts at a
        # step's start on what it felt at the end of the step before.
        self._every = self.agent.c.update_period_steps
        self._labels = LabelWindow(self.watch, self.rig, self.settings, self.rig.dt, always=self._track_labels)
        # The policy is asked at the first step and every `period`-th (the periods of its
        # components, `Policy.rates_hz`), an Observation built only then.
        self._period = step_period(self.policy, self.rig.dt) if period is None else period
        self._wants = getattr(recorder, "wants", None) if recorder else None
        self._felt = self.sense  # what the human felt last: its input at its next update

    def advance(self) -> DecisionPoint | None:
        """Step the physics to the next decision point (a step where the policy is due:
        this step's observation, before the robot's command; answer with `act`), or to
        the trial's end (None; then `finish`)."""
        if self._pending:
            raise RuntimeError("Trial.advance: answer the pending decision point with act() first")
        try:
            while not self._done:
                t = self._begin_step()
                if self._hold is None and (self._steps % self._period == 0 or self._steps == 1):
                    self._pending = True
                    return DecisionPoint(self._steps, t, self._observe(t))
                # The policy holds its last Action (the controller keeps r_d; once released
                # the rig holds the arm); the camera still sees every step.
                self.rig.camera.update(t, self.hand.palm_view)
                self._action, self._observed = None, False
                self._end_step(t)
        except SimulationError as err:
            self._fail(err)
        return None

    def act(self, action: Action) -> None:
        """The policy's answer at the pending decision point: command it, end the step."""
        if not self._pending:
            raise RuntimeError("Trial.act: no pending decision point (call advance() first)")
        self._pending = False
        try:
            self._command(action)
            self._end_step(self.time_s)
        except SimulationError as err:
            self._fail(err)

    def finish(self) -> TrialResult:
        """The ended trial's result (and the recorder's last call)."""
        if not self._done:
            raise RuntimeError("Trial.finish: the trial has not ended (advance() until it returns None)")
        result = self.result
        result.behaviours = list(self.agent.sequence)
        result.behaviour_events = list(self.agent.events)
        result.load_n = self.load_n
        result.start_tcp_m = tuple(float(v) for v in self.start_tcp)
        result.sim_time_s = self.time_s
        result.end_time_s = self.time_s
        result.wall_time_s = time.perf_counter() - self._wall
        if self._recorder:
            self._recorder.finish(self.info, result)
        return result

    @property
    def ended(self) -> bool:
        return self._done

    # ------------------------------------------------------- one step, in order
    def _begin_step(self) -> float:
        """The clock, the rig's step start, the human's update (at its rate)."""
        steps = self._steps = self._steps + 1
        t = self.time_s = steps * self.rig.dt
        self.rig.begin_step()
        if (steps - 1) % self._every == 0:
            agent = self.agent
            self.hand.apply(agent.step(t, self._felt))
            if self._recorder and agent.behaviour != self._last_behaviour:
                self._last_behaviour = agent.behaviour
                self._events.append(f"behaviour:{agent.behaviour}")
        return t

    def _observe(self, t: float) -> Observation:
        """What the policy sees now (the camera copies what it sees)."""
        self._observed = True
        obs = self.observation = self.rig.observe(t, self.hand.palm_view)
        return obs

    def _command(self, action: Action) -> None:
        """The policy's Action to the rig; a release is latched (the rig holds the arm)."""
        self._action = action
        command = RobotCommand(action.reference_m, action.release)
        self.rig.command(command)
        if action.release:
            self._hold = command
            self.watch.released(self.time_s)
            if self._recorder:
                self._events.append("release")

    def _end_step(self, t: float) -> None:
        """Physics, what the human feels, the ground truth, the frame, the checks, the end."""
        steps = self._steps
        self.rig.end_step()
        if steps % self._every == 0:
            # What the human feels now: the agent's input at its next update.
            self._felt = self.sense = self.hand.sense(self.object_id, t, object_geoms=self.object_geoms)
        if self._watch_truth(t, steps):
            self._record(steps, force=False)
            if self._tick is not None:
                self._tick()
            if steps % CHECK_EVERY == 0:
                self._check("the trial")
            if not self.watch.ended(t, released=self._hold is not None, gave_up=self.agent.intervention):
                return
        self._close()

    def _watch_truth(self, t: float, steps: int) -> bool:
        """The ground truth of this step, from the contacts; False: the trial ended here
        (the object knocked out of the gripper before any release)."""
        watch, released = self.watch, self._hold is not None
        if watch.touched(t, self.hand, self.object_geoms) and self._recorder:
            self._events.append("first_contact")
        if watch.open_time_s is None:
            if watch.first_contact_time_s is not None and self._labels.needed(t, released):
                # The label at the fingers' opening averages the last 20 ms of contacts,
                # touching or not: kept over the steps that can be in it.
                watch.labeler.update(self.data)
            if not released and steps % CHECK_EVERY == 0 and watch.knocked_out(self.data, self.rig.state.position):
                return False
            if released and self.rig.let_go(self.object_geoms):
                watch.let_go(self.data, t)
                if self._recorder:
                    self._events.append("fingers_open")
        else:
            watch.drop.update(self.data, t)
        return True

    def _record(self, steps: int, *, force: bool) -> None:
        """This step's frame, only while a recorder listens, at the steps it reads
        (without one the loop copies nothing); ``force``: the last step."""
        recorder = self._recorder
        if recorder and (force or self._events or self._wants is None or self._wants(steps)):
            self._deliver(recorder, steps, self._action, self._observed, self._events)
            self._delivered = steps

    def _close(self) -> None:
        """The trial's end: the last frame, the last check, the peaks, the outcome."""
        self._done = True
        if self._delivered != self._steps:
            self._record(self._steps, force=True)  # the last step, e.g. where the object rests
        self._check("the trial")
        # The peaks of f as each step's observation showed it (kept by the rig).
        watch = self.watch
        watch.peak_n, watch.peak_up_n, watch.peak_down_n, watch.peak_lateral_n = self.rig.force_peaks()
        watch.decide(self.data, self.time_s)

    def _fail(self, err: SimulationError) -> None:
        self.watch.diverged(err)
        self._done, self._pending = True, False

    def truth_now(self) -> GroundTruthNow:
        """The ground truth a diagnostic policy sees before its step (`Policy.see_truth`)."""
        return GroundTruthNow(self.time_s, self.watch.first_contact_time_s, self.firm_now())

    def firm_now(self) -> bool:
        """The firm-grasp label over the labeler's window as it stands (False before the
        first contact); exact only where the labeler is updated every step (a policy
        with ``uses_ground_truth`` or a recorder with ``wants_labels``)."""
        labeler = self.watch.labeler
        return bool(self.watch.first_contact_time_s is not None and labeler.filled and labeler.label()[0])

    @staticmethod
    def _wants_labels(recorder: Recorder | None) -> bool:
        return bool(getattr(recorder, "wants_labels", False)) if recorder else False

    def _deliver(self, recorder: Recorder, steps: int, action: Action | None, observed: bool,
                 events: list[str]) -> None:
        """This step's frame to the recorder: what the human feels and what the robot
        knows now (the same numbers the agent and the policy get at their steps)."""
        t = self.time_s
        self.sense = self.hand.sense(self.object_id, t, object_geoms=self.object_geoms)
        if not observed:
            self.observation = self.rig.observation(t, self.rig.camera.estimate)
        diagnostics = self.policy.diagnostics() if action is not None else None
        recorder.step(self._frame(steps, action, diagnostics, tuple(events)))
        events.clear()

    def _frame(self, step: int, action: Action | None, diagnostics, events: tuple[str, ...]) -> StepFrame:
        """This step as a frozen frame (copies of everything that changes)."""
        rig, data, watch, drop = self.rig, self.data, self.watch, self.watch.drop
        xpos, xquat = data.xpos.copy(), data.xquat.copy()
        robot = RobotFrame(rig.state.position.copy(), rig.target.copy(), rig.reference.copy(), rig.wrench.copy(),
                           rig.gripper_opening_m, rig.load_n)
        agent = self.agent
        truth = GroundTruth(self.sense, agent.behaviour, agent.phase_name, xpos[self.object_id], xquat[self.object_id],
                            watch.first_contact_time_s, watch.release_time_s, watch.open_time_s, drop.dropped,
                            drop.reason, self.firm_now() if self._track_labels else None)
        return StepFrame(step, self.time_s, self.observation, action, diagnostics, robot, truth, xpos, xquat, events)
