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
`_end_step` (physics, then one compiled call for the sensors and the ground truth,
`trial.step`; `_watch_truth` with what it found, `_record`, the checks, the end conditions
of `OutcomeWatch.ended`) → `_close` at the end. Two drivers: `Trial.run` (the protocol's
path: the policy stepped at its own step period, `step_period`) and
`handover_sim.env.ReleaseEnv` (the policy's motion between an agent's decisions).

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
from handover_sim.human.labels import DropDetector, FirmGraspLabeler
from handover_sim.objects.geometry import human_grasp_box
from handover_sim.policy.interface import GroundTruthNow, step_period
from handover_sim.robot.command import RobotCommand
from handover_sim.rig.robot_rig import RobotRig
from handover_sim.robot.scene import grasp_rotations
from handover_sim.robot.start_pose import solve_posture
from handover_sim.sensing.observation import Action, Observation
from handover_sim.trial.frame import Recorder, StepFrame, TrialInfo, step_frame
from handover_sim.trial.job import TrialJob
from handover_sim.trial.outcome import LabelWindow, OutcomeWatch
from handover_sim.trial.result import TrialResult
from handover_sim.trial.scene import trial_model
from handover_sim.trial.setup_share import SetupShare
from handover_sim.trial.step import (DROP_WATCH, FELL, FIRST_CONTACT, LET_GO, ON_FLOOR, OTHER, SENSE, TrialStep,
                                     check_state, end_step)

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


_new_point = _new_command = tuple.__new__  # a step's named tuples, as their __new__ builds them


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

        self.model = trial_model(self.object, self.profile, self.settings.start_pose.center_m,
                                 label=f"trial {job.trial_id}")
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
        self._step: TrialStep | None = None  # the compiled step after physics (at the first `advance`)
        self._decide = self._before_done = False
        self._dt, self._camera, self._tcp = self.rig.dt, self.rig.camera, self.rig.state.position  # TCP: a view

    @property
    def labeler(self) -> FirmGraspLabeler:
        return self.watch.labeler

    @property
    def drop(self) -> DropDetector:
        return self.watch.drop

    # --------------------------------------------------------------------- setup
    def setup(self, share: SetupShare | None = None) -> None:
        """Start pose, grasp, load measurement; the human waits at rest meanwhile. ``share``: its paired
        cell's set-ups (`trial.setup_share`): the physical part restored from one kept there, else kept."""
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
        check_state(self.data, where, self.time_s, None if self._step is None else self._step.contacts)

    # ------------------------------------------------------------------ the core
    def run(self, recorder: Recorder | None = None, *, tick: Callable[[], None] | None = None,
            share: SetupShare | None = None) -> TrialResult:
        """Set up and run the trial with its own policy, stepped at its step period: the plain driver of
        the core (`start`, `act` on each `advance`, `finish`). `tick`, if given, is called after every
        step with nothing (a clock for `handover-sim bench loop`; no frame); ``share``: see `setup`."""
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
        """Set up (start pose, grasp, load) and ready the loop. The core stops at every `period`-th
        step (default: the policy's step period, `step_period`) and at the first; ``track_labels``
        updates the firm-grasp labeler every step from the first contact (as for a ground-truth policy
        or a recorder with ``wants_labels``): `firm_now` exact every step, no result changed; ``share``: `setup`."""
        self._wall = time.perf_counter()
        self._track_labels = track_labels or self.policy.uses_ground_truth or self._wants_labels(recorder)
        self._recorder, self._tick = recorder, tick
        try:
            self.setup(share)
            if recorder:
                recorder.start(self.info, self._frame(0, None, None, ()))
        except SimulationError as err:
            return self._fail(err)
        # The human senses and re-plans every `_every` steps (`[agent] update_rate_hz`), its command held in
        # `data.ctrl` in between; it acts at a step's start on what it felt at the end of the step before.
        self._every = self.agent.c.update_period_steps
        self._labels = LabelWindow(self.watch, self.rig, self.settings, self.rig.dt, always=self._track_labels)
        # The policy is asked at the first step and every `period`-th (`Policy.rates_hz`), observing only then.
        self._period = step_period(self.policy, self.rig.dt) if period is None else period
        self._wants = getattr(recorder, "wants", None) if recorder else None
        self._felt = self.sense  # what the human felt last: its input at its next update

    def advance(self) -> DecisionPoint | None:
        """Step the physics to the next decision point (a step where the policy is due:
        this step's observation, before the robot's command; answer with `act`), or to
        the trial's end (None; then `finish`)."""
        if self._pending:
            raise RuntimeError("Trial.advance: answer the pending decision point with act() first")
        if self._step is None and not self._done:  # the compiled step after physics (`trial.step`)
            step = self._step = TrialStep(self.data, self.rig, self.hand, self.object_geoms, self.watch.labeler,
                                          self.watch.drop, self._labels, self._every)
            self._step_table, self._prepare = step.table, step.prepare
        try:
            while not self._done:
                t = self._begin_step()
                if self._decide:
                    self._pending = True
                    return _new_point(DecisionPoint, (self._steps, t, self._observe(t)))
                # The policy holds its last Action (the controller keeps r_d; once released
                # the rig holds the arm); the camera still sees every step (it changes
                # nothing before its next event, `HandCamera.next_event_s`).
                camera = self._camera
                if t + 1e-9 >= camera.next_event_s:
                    camera.update(t, self.hand.palm_view)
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
        """The clock, the rig's step start, the human's update (at its rate); whether the
        policy is due (``_decide``). Where neither acts, the rig's step start runs through
        the controller's torques (`RobotRig.begin_step`)."""
        steps = self._steps = self._steps + 1
        t = self.time_s = steps * self._dt
        human = (steps - 1) % self._every == 0
        decide = self._decide = self._hold is None and (steps % self._period == 0 or steps == 1)
        self._before_done = self.rig.begin_step(not (human or decide))
        if human:
            agent = self.agent
            self.hand.apply(agent.step(t, self._felt))
            if self._recorder and agent.behaviour != self._last_behaviour:
                self._last_behaviour = agent.behaviour
                self._event(f"behaviour:{agent.behaviour}")
        return t

    def _observe(self, t: float) -> Observation:
        """What the policy sees now (the camera copies what it sees)."""
        self._observed = True
        obs = self.observation = self.rig.observe(t, self.hand.palm_view)
        return obs

    def _command(self, action: Action) -> None:
        """The policy's Action to the rig; a release is latched (the rig holds the arm)."""
        self._action = action
        release = action.release
        command = _new_command(RobotCommand, (action.reference_m, release))
        self.rig.command(command)
        if release:
            self._hold = command
            self._step.released()
            self.watch.released(self.time_s)
            self._event("release")

    def _end_step(self, t: float) -> None:
        """Physics, what the human feels, the ground truth, the frame, the checks, the end."""
        steps = self._steps
        self.rig.physics(self._before_done)
        if self._prepare is not None:
            self._prepare()
        answer = end_step(self._step_table)  # the F/T reading, the observer, the ground truth
        if answer < 0:
            answer = self._step.again(answer)  # nothing done: the noise block or the buffers first
        if answer:
            self._watch_truth(t, answer)
        if steps % CHECK_EVERY == 0 and self._hold is None and self.watch.knocked_out(self.data, self._tcp):
            return self._close()  # the object knocked out of the gripper before any release
        if self._recorder:
            self._record(steps, force=False)
        if self._tick is not None:
            self._tick()
        if steps % CHECK_EVERY == 0:
            self._check("the trial")
        if self.watch.ended(t, released=self._hold is not None, gave_up=self.agent.intervention):
            self._close()

    def _watch_truth(self, t: float, answer: int) -> None:
        """This step's ground truth as the compiled step found it (`trial.step`'s answer)."""
        watch = self.watch
        if answer & SENSE:  # what the human feels now: the agent's input at its next update
            self._felt = self.sense = self.hand.sense_of(self._step.touch, answer & OTHER, self.object_id, t)
        if answer & FIRST_CONTACT:
            watch.first_touch(t)
            self._event("first_contact")
        if answer & LET_GO:
            watch.let_go(self.data, t)
            self._event("fingers_open")
        elif answer & FELL:
            watch.drop.fell(t)
        elif answer & ON_FLOOR:
            watch.drop.landed(t)
        elif answer & DROP_WATCH:  # in numpy (`DropDetector.compiled`)
            watch.drop.update(self.data, t)

    def _event(self, name: str) -> None:  # what the next delivered frame lists
        if self._recorder:
            self._events.append(name)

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
        """This step as a frozen frame (`trial.frame.step_frame`)."""
        return step_frame(step, self.time_s, self.observation, action, diagnostics, events, self.rig, self.data,
                          self.object_id, self.sense, self.agent, self.watch,
                          self.firm_now() if self._track_labels else None)
