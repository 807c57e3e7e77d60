"""The robot as a trial drives it: arm state, controller, gripper and sensing on one
compiled scene, stepped at the physics rate (1 kHz).

One step, split so the human and the policy act on the state at the step's start:
    begin_step()  mj_step1: kinematics, M factorisation → ArmState
    (policy sets r_d from the last observation; human sets its actuators)
    end_step()    controller + gripper torques, mj_step2 (forces, F/T sensor,
                  integration), then the observer with the F/T reading
"""

from __future__ import annotations

import mujoco
import numpy as np

from handover_sim.robot.controller import CartesianController, Gripper
from handover_sim.robot.controller_config import ControllerConfig
from handover_sim.sensing.observation import Observation
from handover_sim.robot.model import FINGER_OPEN_M, GRAVITY, ArmState, RobotIndex
from handover_sim.robot.scene import place_in_hand
from handover_sim.sensing.camera import HandCamera
from handover_sim.sensing.config import SensingConfig
from handover_sim.sensing.ft import ForceTorqueSensor, LoadMeter
from handover_sim.sensing.observer import MomentumObserver, gripper_com_offset


class RobotRig:
    """FR3 + F/T + hand on a compiled scene: control, sensing, observation."""

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        *,
        controller: ControllerConfig | None = None,
        sensing: SensingConfig | None = None,
        rng: np.random.Generator,
    ) -> None:
        self.model = model
        self.data = data
        self.index = RobotIndex.from_model(model)
        self.sensing = sensing or SensingConfig()
        self.dt = float(model.opt.timestep)
        self.state = ArmState(model, data, self.index)
        self.controller = CartesianController(model, data, self.index, controller or ControllerConfig())
        self.gripper = Gripper(model, self.index)
        # Each sensor draws from its own child of the sensing generator, so a setting
        # of one sensor (a camera fault) never shifts another's noise draw.
        ft_rng, camera_rng = rng.spawn(2)
        self.ft = ForceTorqueSensor(data, self.index, self.sensing.ft, ft_rng, self.dt)
        self.observer = MomentumObserver(self.sensing.observer.gain_per_s, self.dt)
        self.camera = HandCamera(self.sensing.camera, camera_rng)
        self.load_n = 0.0
        #: TCP minus the centre of the part the person takes (world, m; see Observation).
        self.handover_offset_m = np.zeros(3)
        self._observing = False
        #: Latest F/T force on the gripper, world frame (N).
        self.ft_force_world = np.zeros(3)
        self._finger_mask = np.zeros(model.ngeom, bool)
        self._finger_mask[list(self.index.gripper_geoms)] = True
        self._touch_key: int | None = None
        self._touch_mask = self._finger_mask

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
        self.state.payload_mass_kg = max(self.load_n, 0.0) / GRAVITY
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

    # --- the loop --------------------------------------------------------------------
    def begin_step(self) -> ArmState:
        mujoco.mj_step1(self.model, self.data)
        self.state.update()
        return self.state

    def end_step(self) -> None:
        self.controller.apply(self.state)
        self.gripper.apply(self.data)
        mujoco.mj_step2(self.model, self.data)
        self.ft_force_world = self.ft.force_world()
        if self._observing:
            self.observer.update(self.state, self.ft_force_world)

    def step(self) -> None:
        """One step with no human or policy in between."""
        self.begin_step()
        self.end_step()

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
        state = self.state
        return Observation(
            time_s=time_s,
            position_m=state.position.copy(),
            velocity_mps=state.velocity.copy(),
            reference_m=self.controller.reference.copy(),
            desired_velocity_mps=self.controller.desired_velocity.copy(),
            force_n=self.observer.force.copy(),
            load_n=self.load_n,
            hand_position_m=np.array(hand_position_m, dtype=float),
            operational_mass_kg=state.lambda_t.copy(),
            handover_offset_m=self.handover_offset_m,
        )
