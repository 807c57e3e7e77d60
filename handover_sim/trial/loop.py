"""One handover trial: a job (object + participant + method + seed) → physics → result.

    build scene (robot + object + human) ─► sample the robot start pose, grasp,
    measure the load L ─► loop at the physics rate (1 kHz):
        mj_step1 → [agent → hand targets, at the human's update rate] → the camera; the
        rig's observation → policy → one RobotCommand (r_d, release) [at the policy's
        rates] → controller + gripper torques → mj_step2 → F/T → observer → [what the
        human feels, for its next update]; the outcome watch (`trial.outcome`)
    until the let-go + settle time, the participant's give-up (intervention) or the cap.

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

from typing import Callable

import mujoco
import numpy as np

from handover_sim.errors import SimulationError
from handover_sim.human.agent import HumanAgent
from handover_sim.human.hand import HumanHand, HumanSense
from handover_sim.human.hand_model import HandParams, add_human_hand
from handover_sim.human.labels import DropDetector, FirmGraspLabeler
from handover_sim.objects import add_object_body
from handover_sim.objects.geometry import human_grasp_box
from handover_sim.policy.interface import step_period
from handover_sim.robot.command import RobotCommand
from handover_sim.rig.robot_rig import RobotRig
from handover_sim.robot.scene import compile_spec, grasp_rotations, scene_spec
from handover_sim.robot.start_pose import solve_posture
from handover_sim.sensing.observation import Action, Observation
from handover_sim.trial.frame import GroundTruth, Recorder, RobotFrame, StepFrame, TrialInfo
from handover_sim.trial.job import TrialJob
from handover_sim.trial.outcome import OutcomeWatch
from handover_sim.trial.result import TrialResult

__all__ = ["CHECK_EVERY", "OBJECT_BODY", "Trial"]

OBJECT_BODY = "object"
#: How often the state is checked for divergence and MuJoCo warnings (steps).
CHECK_EVERY = 50


class Trial:
    """A built trial scene, run by `run`."""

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

    @property
    def labeler(self) -> FirmGraspLabeler:
        return self.watch.labeler

    @property
    def drop(self) -> DropDetector:
        return self.watch.drop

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

    # ---------------------------------------------------------------------- loop
    def run(self, recorder: Recorder | None = None, *, tick: Callable[[], None] | None = None) -> TrialResult:
        """Set up and run the trial. `tick`, if given, is called after every step with
        nothing (a clock for `handover-sim bench loop`; it builds no frame)."""
        wall = time.perf_counter()
        result = self.result
        try:
            self.setup()
            if recorder:
                recorder.start(self.info, self._frame(0, None, None, ()))
            self._loop(recorder, tick)
        except SimulationError as err:
            result.outcome, result.reason = "sim_error", str(err)
        result.behaviours = list(self.agent.sequence)
        result.behaviour_events = list(self.agent.events)
        result.load_n = self.load_n
        result.start_tcp_m = tuple(float(v) for v in self.start_tcp)
        result.sim_time_s = self.time_s
        result.end_time_s = self.time_s
        result.wall_time_s = time.perf_counter() - wall
        if recorder:
            recorder.finish(self.info, result)
        return result

    def _loop(self, recorder: Recorder | None, tick: Callable[[], None] | None = None) -> None:
        rig, hand, agent, data, watch, result = self.rig, self.hand, self.agent, self.data, self.watch, self.result
        dt = rig.dt
        settings = self.settings
        geoms = self.object_geoms
        # The human senses and re-plans every `every` steps (its update rate, `[agent]
        # update_rate_hz`); its command is held in `data.ctrl` in between. It acts at a
        # step's start on what it felt at the end of the step before.
        every = agent.c.update_period_steps
        labels = _LabelWindow(watch, rig, settings, dt)
        # The policy is stepped at the first step and every `period`-th (the periods of
        # its components, `Policy.rates_hz`), building an Observation only then.
        period = step_period(self.policy, dt)
        steps = 0
        last_behaviour = None
        events: list[str] = []
        hold: RobotCommand | None = None  # the command once released (the rig holds the arm)
        sense = self.sense
        wants = getattr(recorder, "wants", None) if recorder else None
        delivered = 0
        action: Action | None = None
        observed = False
        while True:
            steps += 1
            t = self.time_s = steps * dt
            rig.begin_step()
            if (steps - 1) % every == 0:
                hand.apply(agent.step(t, sense))
                if recorder and agent.behaviour != last_behaviour:
                    last_behaviour = agent.behaviour
                    events.append(f"behaviour:{last_behaviour}")
            action = None
            observed = hold is None and (steps % period == 0 or steps == 1)
            if observed:
                obs = self.observation = rig.observe(t, hand.palm_view)  # the camera copies what it sees
                action = self.policy.step(obs)
                command = RobotCommand(action.reference_m, action.release)
                rig.command(command)
                if action.release:
                    hold = command
                    watch.released(t)
                    if recorder:
                        events.append("release")
            else:
                # The policy holds its last Action (the controller keeps r_d; once
                # released the rig holds the arm); the camera still sees every step.
                rig.camera.update(t, hand.palm_view)
            rig.end_step()
            if steps % every == 0:
                # What the human feels now: the agent's input at its next update.
                sense = self.sense = hand.sense(self.object_id, t, object_geoms=geoms)
            # Ground truth every step, from the contacts.
            if watch.touched(t, hand, geoms) and recorder:
                events.append("first_contact")
            if watch.open_time_s is None:
                if watch.first_contact_time_s is not None and labels.needed(t, hold is not None):
                    # The label at the fingers' opening averages the last 20 ms of
                    # contacts, touching or not: kept over the steps that can be in it.
                    watch.labeler.update(data)
                if hold is None and steps % CHECK_EVERY == 0 and watch.object_lost(data, rig.state.position):
                    result.reason = "object knocked out of the gripper before any release"
                    break
                if hold is not None and rig.let_go(geoms):
                    watch.let_go(data, t)
                    if recorder:
                        events.append("fingers_open")
            else:
                watch.drop.update(data, t)
            if recorder and (events or wants is None or wants(steps)):
                # Frames only while a recorder listens, at the steps it reads: without one
                # the loop copies nothing.
                self._deliver(recorder, steps, action, observed, events)
                delivered = steps
            if tick is not None:
                tick()
            if steps % CHECK_EVERY == 0:
                self._check("the trial")
            if watch.settled(t):
                break
            if hold is None and agent.intervention:
                result.intervention = True
                result.reason = "participant requested intervention (patience exceeded)"
                break
            if t >= settings.max_duration_s:
                if hold is None:  # a release the cap cut short is judged as it stands (`decide`)
                    result.reason = f"no release within the {settings.max_duration_s:g} s cap"
                break
        if recorder and delivered != steps:
            self._deliver(recorder, steps, action, observed, events)  # the last step, e.g. where the object rests
        self._check("the trial")
        # The peaks of f as each step's observation showed it (kept by the rig).
        watch.peak_n, watch.peak_up_n, watch.peak_down_n, watch.peak_lateral_n = rig.force_peaks()
        watch.decide(data, t)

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
                            drop.reason)
        return StepFrame(step, self.time_s, self.observation, action, diagnostics, robot, truth, xpos, xquat, events)


class _LabelWindow:
    """Which steps can fall in the firm-grasp label's window (the last `labeler.n` steps
    before the let-go, or before the cap when the fingers are still to open): from the
    first contact if the gripper opens sooner than that after a release, else once the
    fingers open within the window (or the cap is that near). Updating the labeler at
    more steps changes nothing (it keeps the last n), so the label is the one of an
    update every step."""

    def __init__(self, watch: OutcomeWatch, rig: RobotRig, settings, dt: float) -> None:
        self.rig = rig
        self.margin = watch.labeler.n + 2
        self.always = rig.gripper.release_latency_steps <= self.margin
        self.cap_s = settings.max_duration_s - self.margin * dt

    def needed(self, t: float, released: bool) -> bool:
        return self.always or t >= self.cap_s or (released and self.rig.gripper.opens_within(self.margin))
