"""The momentum-residual observer of the paper's appendix: the interaction force f a
policy sees, from the F/T reading and the robot model."""

from __future__ import annotations

import mujoco
import numpy as np

from handover_sim.errors import ConfigError
from handover_sim.robot import fused
from handover_sim.robot.dynamics import momentum_map
from handover_sim.robot.model import GRAVITY, ArmState, RobotIndex

__all__ = ["MomentumObserver", "gripper_com_offset"]


class MomentumObserver:
    """Paper appendix (momentum observer), translational part, on the rigid body
    gripper + held object:

        r(t) = K [ p(t) − p(0) − ∫₀ᵗ (F_FT + m g + r) ds ],   p = m v,

    so ṙ = K (F_ext − r): r converges to the external force with time constant 1/K.
    For a rigid body the linear-momentum equation m v̇_c = F_FT + F_ext + m g does not
    involve the rotation, so it is the translational rows of the paper's 6-D observer.
    The gripper's com velocity comes from the robot model, v_c = v + ω × R c; the held
    object's mass is L/g with its com taken at the TCP (the robot cannot know where it
    is). p is linear in q̇, p = P q̇ with P = m J_p − m_g [R c]× J_r, and P is refreshed
    with the arm's dynamics.
    """

    def __init__(self, gain_per_s: float, dt: float) -> None:
        if not gain_per_s > 0:
            raise ConfigError(f"observer gain must be > 0 1/s, got {gain_per_s!r}", field="observer.gain_per_s")
        self.gain = float(gain_per_s)
        self.dt = float(dt)
        #: dt and K as the fused rig step reads them.
        self._gains = np.array([self.dt, self.gain])
        self.force = np.zeros(3)
        self.mass = 0.0
        self._gripper_mass = 0.0
        self._com_offset = np.zeros(3)
        self._momentum_map = np.zeros((3, 7))
        self._skew = np.zeros((3, 3))  # [R c]×, refreshed with the map
        self._version = -1
        # Σ (F_FT + m g + r) dt + p(0): the residual is K (p − this).
        self._reference = np.zeros(3)
        self._weight_dt = np.zeros(3)

    def reset(self, gripper_mass_kg: float, load_n: float, com_offset_body: np.ndarray, state: ArmState) -> None:
        """Start integrating from the current state. `com_offset_body` is the gripper
        com relative to the TCP in the TCP frame (m)."""
        self._gripper_mass = gripper_mass_kg
        self.mass = gripper_mass_kg + max(load_n, 0.0) / GRAVITY
        self._com_offset[:] = com_offset_body
        self._weight_dt[:] = (0.0, 0.0, -GRAVITY * self.mass * self.dt)
        self.force[:] = 0.0
        self._refresh_map(state)
        np.matmul(self._momentum_map, state.qvel, out=self._reference)

    def _refresh_map(self, state: ArmState) -> None:
        momentum_map(state.rotation, self._com_offset, state.jacobian, self.mass, self._gripper_mass, self._skew,
                     self._momentum_map)  # m J_p − m_g [R c]× J_r, numpy's numbers (`robot.dynamics`)
        self._version = state.dynamics_version

    def update(self, state: ArmState, force_world: np.ndarray) -> np.ndarray:
        """One step with the F/T force on the gripper (world, N); returns f (N)."""
        if self._version != state.dynamics_version:
            self._refresh_map(state)
        fused.observer_step(force_world, self.force, self._reference, self._weight_dt, self._momentum_map,
                              state.qvel, self.dt, self.gain)
        return self.force


def gripper_com_offset(model: mujoco.MjModel, data: mujoco.MjData, index: RobotIndex) -> np.ndarray:
    """The gripper's (F/T subtree) com relative to the TCP, TCP frame (m)."""
    rotation = data.site_xmat[index.tcp_site].reshape(3, 3)
    return rotation.T @ (data.subtree_com[index.ft_body] - data.site_xpos[index.tcp_site])
