"""The robot as a trial drives it: arm state, controller, gripper and sensing on one
compiled scene, stepped at the physics rate (1 kHz).

One step, split so the human and the policy act on the state at the step's start:
    begin_step()  mj_step1: kinematics, M factorisation → ArmState
    observe()     the camera sees the hand; the policy's Observation
    command()     one RobotCommand: r_d within the reach limits, or the release
    end_step()    controller + gripper torques, mj_step2 (forces, F/T sensor,
                  integration), then the observer with the F/T reading

The per-step arithmetic of the components runs in three compiled calls on one table of
addresses (`handover_sim.rig.step`): the components' own kernels, called in order; two
on a step where nothing acts between `begin_step` and `end_step` (``through``). The
trial's loop calls `physics` and then the F/T reading and the observer through its own
compiled step (`handover_sim.trial.step`), with the ground truth in the same call.

The rig owns what a command means: the operational box and the wrist reach limit
(`handover_sim.robot.limits`), the release (the arm holds where it is while the gripper
opens after its latency), the camera, and the handover offset of the vision reach.
"""

from __future__ import annotations

import mujoco
import numpy as np

from handover_sim.physics import GRAVITY_M_PER_S2
from handover_sim.rig import step
from handover_sim.rig.peaks import fold_with_math_hypot
from handover_sim.rig.step import StepTable
from handover_sim.robot.command import RobotCommand
from handover_sim.robot.controller import CartesianController
from handover_sim.robot.controller_config import ControllerConfig
from handover_sim.robot.gripper import Gripper
from handover_sim.robot.limits import ReachLimits
from handover_sim.robot.model import FINGER_OPEN_M, ArmState, RobotIndex
from handover_sim.robot.scene import place_in_hand
from handover_sim.robot.settings import RobotSettings
from handover_sim.sensing.camera import HandCamera
from handover_sim.sensing.config import SensingConfig
from handover_sim.sensing.ft import ForceTorqueSensor, LoadMeter
from handover_sim.sensing.observation import Observation, observation_of
from handover_sim.sensing.observer import MomentumObserver, gripper_com_offset

__all__ = ["RobotRig"]


class RobotRig:
    """FR3 + F/T + hand on a compiled scene: control, sensing, observation."""

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        *,
        controller: ControllerConfig | None = None,
        sensing: SensingConfig | None = None,
        robot: RobotSettings | None = None,
        rng: np.random.Generator,
    ) -> None:
        self.model = model
        self.data = data
        self.index = RobotIndex.from_model(model)
        self.sensing = sensing or SensingConfig()
        #: Gripper latency, wrist reach and operational box (`[robot]`).
        self.settings = robot or RobotSettings()
        self.dt = float(model.opt.timestep)
        self.state = ArmState(model, data, self.index)
        self.controller = CartesianController(model, data, self.index, controller or ControllerConfig())
        self.gripper = Gripper(model, self.index, release_latency_s=self.settings.gripper_latency_s)
        # Each sensor draws from its own child of the sensing generator, so a setting
        # of one sensor (a camera fault) never shifts another's noise draw.
        ft_rng, camera_rng = rng.spawn(2)
        self.ft = ForceTorqueSensor(data, self.index, self.sensing.ft, ft_rng, self.dt)
        self.observer = MomentumObserver(self.sensing.observer.gain_per_s, self.dt)
        self.camera = HandCamera(self.sensing.camera, camera_rng)
        self.load_n = 0.0
        #: TCP minus the centre of the part the person takes (world, m; see Observation).
        self.handover_offset_m = np.zeros(3)
        # Peaks of the observer force at each step's start since the handover started
        # (what that step's observation shows), in the table's memory (`rig.peaks`).
        self._step = StepTable(model, data, self.index, self.state, self.controller, self.gripper, self.ft,
                               self.observer)
        self._table = self._step.table
        self._peaks = self._step.peaks
        # The step's calls, bound once (module attribute lookups cost at 1 kHz).
        self._step1, self._step2 = mujoco.mj_step1, mujoco.mj_step2
        self._begin, self._begin_through = step.begin_step, step.begin_through
        self._before, self._after, self._clip = step.before_physics, step.after_physics, step.clip_target
        # The components' arrays each step's observation copies: fixed (never rebound),
        # so held here once instead of looked up through the components every step.
        self._reference, self._desired = self.controller.reference, self.controller.desired_velocity
        self._force = self.observer.force
        self._observing = False
        # Λ_t as the observations show it: one read-only copy per dynamics refresh.
        self._mass_version, self._mass = -1, None
        self._finger_mask = np.zeros(model.ngeom, bool)
        self._finger_mask[list(self.index.gripper_geoms)] = True
        self._finger_qpos = tuple(int(i) for i in self.index.finger_qpos)
        self._touch_key: int | None = None
        self._touch_mask = self._finger_mask
        self.limits = None  # the reach limits: none until `start_handover`
        #: True once a command released the object (latched).
        self.released = False

    # --- setup -----------------------------------------------------------------------
    def set_posture(self, arm_qpos: np.ndarray) -> None:
        """Put the arm at a posture at rest and hold it there."""
        self.data.qpos[self.index.qpos] = arm_qpos
        self.data.qvel[self.index.dof] = 0.0
        mujoco.mj_forward(self.model, self.data)
        self.state.refresh()
        self.controller.reset(self.state, load_n=self.load_n)

    def grasp(
        self, body: str, *, tcp_in_object_m: np.ndarray, width_m: float, rotation: np.ndarray | None = None,
        settle_s: float = 0.5,
    ) -> None:
        """Spawn a free body in the open hand at its grasp point (object orientation
        `rotation` in world, default: side grasp), close the fingers on it and let the
        grasp settle, the arm holding still (trial start)."""
        kwargs = {} if rotation is None else {"rotation": rotation}
        place_in_hand(self.model, self.data, body=body, tcp_in_object_m=tcp_in_object_m,
                      tcp_position=self.state.position, **kwargs)
        self.gripper.set_opening(self.data, min(width_m, 2 * FINGER_OPEN_M))
        self.gripper.grasp(width_m)
        mujoco.mj_forward(self.model, self.data)
        for _ in range(round(settle_s / self.dt)):
            self.step()

    def hold_and_measure_load(self, duration_s: float | None = None, settle_s: float = 0.6) -> float:
        """Hold still and measure the load L with the F/T sensor (paper: the robot
        measures the object's weight at the start), add it to the gravity
        compensation, let the arm settle back (time constant 1/k), then start the
        observer."""
        duration_s = self.sensing.load_window_s if duration_s is None else duration_s
        meter = LoadMeter(self.index.gripper_mass_kg)
        for _ in range(max(1, round(duration_s / self.dt))):
            self.step()
            meter.add(self.ft_force_world)
        self.load_n = meter.load_n
        self.controller.set_load(self.load_n)
        self.state.payload_mass_kg = max(self.load_n, 0.0) / GRAVITY_M_PER_S2
        self.state.refresh()
        for _ in range(round(settle_s / self.dt)):
            self.step()
        self.start_observer()
        return self.load_n

    def start_observer(self) -> None:
        """(Re)start the momentum observer from the current state."""
        self.begin_step()
        offset = gripper_com_offset(self.model, self.data, self.index)
        self.observer.reset(self.index.gripper_mass_kg, self.load_n, offset, self.state)
        self._observing = True
        self.end_step()

    @property
    def limits(self) -> ReachLimits | None:
        """The reach limits of the handover (set by `start_handover`); None: r_d unlimited."""
        return self._limits

    @limits.setter
    def limits(self, limits: ReachLimits | None) -> None:
        self._limits = limits
        self._step.set_limits(limits)  # what the compiled clip reads

    @property
    def step_table(self) -> np.ndarray:
        """The compiled step's address table (`rig.step.StepTable`; the trial's step reads it)."""
        return self._table

    @property
    def finger_mask(self) -> np.ndarray:
        """Per geom: whether it is a finger's (pad or finger body)."""
        return self._finger_mask

    @property
    def ft_force_world(self) -> np.ndarray:
        """Latest F/T force on the gripper, world frame (N; the sensor's own vector)."""
        return self.ft.world

    @property
    def _observing(self) -> bool:
        return bool(self._table[step.OBSERVING])

    @_observing.setter
    def _observing(self, on: bool) -> None:
        self._step.set_flag(step.OBSERVING, on)

    def start_handover(self, *, part_centre_m: np.ndarray, hand_position_m: np.ndarray, box_centre_m: np.ndarray,
                       box_half_extent_m: np.ndarray | None = None, time_s: float = 0.0) -> Observation:
        """After the grasp and the load measurement: fix the handover offset and the
        reach limits for this grasp (the operational box around ``box_centre_m``, half
        extents from the robot settings unless given), point the camera at the hand; the
        first observation.

        The giver knows where on its object people take it: the vision reach brings that
        part (centre ``part_centre_m``, world) to the hand, so the offset is the TCP minus
        it (constant: the orientation is held).
        """
        self.handover_offset_m = self.state.position - np.asarray(part_centre_m, dtype=float)
        half = self.settings.workspace_half_extent_m if box_half_extent_m is None else box_half_extent_m
        self.limits = ReachLimits.measure(self.model, self.data, self.state.position, centre_m=box_centre_m,
                                          half_extent_m=half, reach_m=self.settings.wrist_reach_m)
        self._peaks[:] = 0.0
        self._step.set_flag(step.PEAKS_ON, True)
        self.released = False
        self.ft.start_trial()
        self.camera.reset(time_s, hand_position_m)
        return self.observation(time_s, self.camera.estimate)

    # --- the loop --------------------------------------------------------------------
    def begin_step(self, through: bool = False) -> bool:
        """mj_step1 and the arm's step; ``through``: nothing acts on the rig before
        `end_step` this step (no command, no human update), so the controller's torques
        and the gripper's servo are computed now too, in the same compiled call, when
        nothing is due in Python first. Returns whether they were (pass it to `end_step`)."""
        self._step1(self.model, self.data)
        if through and self.controller.folded_version == self.state.dynamics_version:
            left = self._begin_through(self._table)
            if left == step.BEFORE_DONE:
                return True
        else:
            left = self._begin(self._table)  # ArmState.update (but a due refresh); the force peaks
        if left:
            if left & step.PEAKS_TO_PYTHON:
                fold_with_math_hypot(self.observer.force, self._peaks)
            if left & step.DYNAMICS_DUE:
                self.state.refresh_dynamics()
        return False

    def end_step(self, before_done: bool = False) -> None:
        """The rest of the step: `physics`, then the F/T reading and the observer."""
        if self.physics(before_done):
            while not self._after(self._table):  # ft.force_world(), observer.update(…)
                self.ft.refill_noise()

    def physics(self, before_done: bool = False) -> bool:
        """`end_step` up to the sensors: the controller's torques and the gripper's servo
        (unless `begin_step` did them: ``before_done``), mj_step2; a faulty F/T sensor is
        read here, in Python. Returns whether the compiled F/T reading and observer step
        (`step.after_physics`, which answers False when the noise block needs a refill)
        are still to do."""
        state, observer = self.state, self.observer
        if not before_done:
            controller = self.controller
            if controller.folded_version != state.dynamics_version:
                controller.fold_gains(state)
            self._before(self._table)  # the controller's torques, the gripper's servo
        self._step2(self.model, self.data)
        if observer.map_version != state.dynamics_version and self._observing:
            observer.refresh_map(state)  # what observer.update does first
        ft = self.ft
        if ft.fault_free:
            return True
        ft.force_world()
        if self._observing:
            observer.update(state, ft.world)
        return False

    def observe(self, time_s: float, hand_position_m: np.ndarray) -> Observation:
        """The camera's update with the hand where it is now, then what the policy sees."""
        # The camera's estimate is a new array per frame, never written: shared read-only.
        camera = self.camera
        if time_s + 1e-9 < camera.next_event_s:  # `update` would change nothing
            return self._observation(time_s, camera.estimate)
        return self._observation(time_s, camera.update(time_s, hand_position_m))

    def _share_mass(self) -> None:
        self._mass = self.state.lambda_t.copy()
        self._mass.flags.writeable = False
        self._mass_version = self.state.dynamics_version

    def command(self, command: RobotCommand) -> None:
        """This step's command. Before the release, r_d is kept within the reach limits;
        the release stops the arm where it is and commands the gripper (it opens after its
        latency); after it, the arm holds and later commands change nothing."""
        if self.released:
            return
        clipped = self._clip(self._table, command.reference_m)  # into controller.target
        if clipped:
            if clipped < 0:  # not a 3-vector: numpy's own broadcasting (and its errors), then again
                reference = np.broadcast_to(np.asarray(command.reference_m, dtype=float), (3,))
                clipped = self._clip(self._table, reference)
            if clipped:  # the reach limit in numpy (`ReachLimits.within_reach`)
                self.limits.within_reach(self.controller.target)
        if command.release:
            self.released = True
            self.controller.set_target(self.state.position.copy())
            self.gripper.open(self.data)

    def force_peaks(self) -> tuple[float, float, float, float]:
        """Peaks of the observer force f over the steps since `start_handover`, as each
        step's observation shows it (taken at `begin_step`): (magnitude, up (+z), down (−z),
        lateral) in N, each ≥ 0 (the trial's peak_force columns)."""
        peak, up, down, lateral = self._peaks.tolist()
        return peak, up, down, lateral

    def let_go(self, geoms: set[int]) -> bool:
        """After a release: the fingers have started to open and touch none of ``geoms``."""
        return self.released and not self.gripper.release_pending and not self.touches(geoms)

    @property
    def target(self) -> np.ndarray:
        """The controller's reference target r_d (world, m)."""
        return self.controller.target

    @property
    def reference(self) -> np.ndarray:
        """The controller's filtered reference r (world, m)."""
        return self.controller.reference

    @property
    def wrench(self) -> np.ndarray:
        """The wrist F/T wrench as last read (sensor frame, N and N·m)."""
        return self.ft.wrench

    @property
    def gripper_opening_m(self) -> float:
        """Distance between the finger pads (m)."""
        qpos, (left, right) = self.data.qpos, self._finger_qpos
        return float(qpos[left] + qpos[right])

    def step(self) -> None:
        """One step with no human or policy in between."""
        self.end_step(self.begin_step(True))

    def touches(self, geoms: set[int]) -> bool:
        """Whether a finger (pad or finger body) is in contact with any of `geoms`."""
        ncon = self.data.ncon
        if not ncon:
            return False
        if self._touch_key != id(geoms):
            mask = np.zeros(self.model.ngeom, bool)
            mask[list(geoms)] = True
            self._touch_key, self._touch_mask = id(geoms), mask
        pairs = self.data.contact.geom[:ncon]
        mask = self._touch_mask
        return bool(np.any((self._finger_mask[pairs[:, 0]] & mask[pairs[:, 1]])
                           | (self._finger_mask[pairs[:, 1]] & mask[pairs[:, 0]])))

    # --- what the policy sees --------------------------------------------------------
    @property
    def interaction_force(self) -> np.ndarray:
        """Observer estimate f of the external force on gripper + object (N, world)."""
        return self.observer.force

    def observation(self, time_s: float, hand_position_m: np.ndarray) -> Observation:
        """What the policy sees now, with the hand seen at ``hand_position_m`` (copied)."""
        return self._observation(time_s, np.array(hand_position_m, dtype=float))

    def _observation(self, time_s: float, hand_position_m: np.ndarray) -> Observation:
        # Fresh copies of what changes every step; Λ_t (refreshed every few steps) is
        # shared read-only.
        state = self.state
        if self._mass_version != state.dynamics_version:
            self._share_mass()
        return observation_of(time_s, state.position.copy(), state.velocity.copy(), self._reference.copy(),
                              self._desired.copy(), self._force.copy(), self.load_n, hand_position_m, self._mass,
                              self.handover_offset_m)
