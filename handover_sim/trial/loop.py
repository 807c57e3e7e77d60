"""One handover trial: a job (object + participant + method + seed) → physics → result.

    build scene (robot + object + human) ─► sample the robot start pose, grasp,
    measure the load L ─► loop at the physics rate (1 kHz):
        mj_step1 → human touch → agent → hand targets; the rig observes (camera,
        observation) → policy → one RobotCommand (r_d, release) → controller + gripper
        torques → mj_step2 → F/T → observer; the outcome watch (`trial.outcome`)
    until the let-go + settle time, the participant's give-up (intervention) or the cap.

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
from handover_sim.robot.command import RobotCommand
from handover_sim.robot.rig import RobotRig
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
        steps = 0
        last_behaviour = None
        events: list[str] = []
        hold: RobotCommand | None = None  # the command once released (the rig holds the arm)
        sense = self.sense
        while True:
            steps += 1
            t = self.time_s = steps * dt
            rig.begin_step()
            # The human acts on what it felt at the end of the last step (contact
            # forces are only consistent after mj_step2).
            hand.apply(agent.step(t, sense))
            if recorder and agent.behaviour != last_behaviour:
                last_behaviour = agent.behaviour
                events.append(f"behaviour:{last_behaviour}")
            obs = self.observation = rig.observe(t, hand.palm_view)  # the camera copies what it sees
            action: Action | None = None
            if hold is None:
                action = self.policy.step(obs)
                command = RobotCommand(action.reference_m, action.release)
                rig.command(command)
                if action.release:
                    hold = command
                    watch.released(t)
                    if recorder:
                        events.append("release")
            else:
                rig.command(hold)
            rig.end_step()
            sense = self.sense = hand.sense(self.object_id, t, object_geoms=self.object_geoms)
            if watch.touched(t, sense) and recorder:
                events.append("first_contact")
            if watch.open_time_s is None:
                if watch.first_contact_time_s is not None:
                    # Every step from the first touch, so the label at the fingers'
                    # opening averages the last 20 ms, touching or not.
                    watch.labeler.update(data)
                if hold is None and steps % CHECK_EVERY == 0 and watch.object_lost(data, rig.state.position):
                    result.reason = "object knocked out of the gripper before any release"
                    break
                if hold is not None and rig.let_go(self.object_geoms):
                    watch.let_go(data, t)
                    if recorder:
                        events.append("fingers_open")
            else:
                watch.drop.update(data, t)
            if recorder:
                # Frames only while a recorder listens: without one the loop copies nothing.
                recorder.step(self._frame(steps, action, self.policy.diagnostics() if action is not None else None,
                                          tuple(events)))
                events.clear()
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
                result.reason = f"no release within the {settings.max_duration_s:g} s cap"
                break
        self._check("the trial")
        # The peaks of f as each step's observation showed it (kept by the rig).
        watch.peak_n, watch.peak_up_n, watch.peak_down_n, watch.peak_lateral_n = rig.force_peaks()
        watch.decide(data, t)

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
