"""The momentum-residual observer of the paper's appendix: the interaction force f a
policy sees, from the F/T reading and the robot model."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from handover_sim.errors import ConfigError
from handover_sim.numba_ext import kernel
from handover_sim.physics import GRAVITY_M_PER_S2 as GRAVITY
from handover_sim.robot.dynamics import momentum_map
from handover_sim.robot.model import ArmState, RobotIndex

__all__ = ["MomentumObserver", "ObserverArrays", "gripper_com_offset", "observer_step"]


@kernel
def observer_step(force_world: np.ndarray, force: np.ndarray, reference: np.ndarray, weight_dt: np.ndarray,
                  momentum_map: np.ndarray, qvel: np.ndarray, dt: float, gain: float) -> None:
    """Momentum observer step: reference += dt (F_FT + r) + m g dt; r = K (P q̇ − reference)."""
    for i in range(3):
        reference[i] += dt * (force_world[i] + force[i]) + weight_dt[i]
    for i in range(3):
        momentum = 0.0
        for j in range(7):
            momentum += momentum_map[i, j] * qvel[j]
        force[i] = gain * (momentum - reference[i])


@dataclass(frozen=True, eq=False)
class ObserverArrays:
    """The observer's state as `observer_step` reads and writes it, allocated once by the
    observer and never rebound (the rig's compiled step holds their addresses)."""

    #: The estimate r = f of the external force (world, N).
    force: np.ndarray
    #: Σ (F_FT + m g + r) dt + p(0): the residual is K (p − this).
    reference: np.ndarray
    #: m g dt (world, N·s).
    weight_dt: np.ndarray
    #: P (3×7): p = P q̇, refreshed with the arm's dynamics.
    momentum_map: np.ndarray
    #: dt and K.
    gains: np.ndarray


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
        self._arrays = ObserverArrays(force=np.zeros(3), reference=np.zeros(3), weight_dt=np.zeros(3),
                                      momentum_map=np.zeros((3, 7)), gains=np.array([self.dt, self.gain]))
        self.mass = 0.0
        self._gripper_mass = 0.0
        self._com_offset = np.zeros(3)
        self._skew = np.zeros((3, 3))  # [R c]×, refreshed with the map
        #: The `ArmState.dynamics_version` the momentum map was refreshed for.
        self.map_version = -1

    @property
    def arrays(self) -> ObserverArrays:
        """What the compiled step reads (read-only: the arrays are fixed, their contents not)."""
        return self._arrays

    @property
    def force(self) -> np.ndarray:
        """The estimate f of the external force on gripper + object (world, N)."""
        return self._arrays.force

    def reset(self, gripper_mass_kg: float, load_n: float, com_offset_body: np.ndarray, state: ArmState) -> None:
        """Start integrating from the current state. `com_offset_body` is the gripper
        com relative to the TCP in the TCP frame (m)."""
        self._gripper_mass = gripper_mass_kg
        self.mass = gripper_mass_kg + max(load_n, 0.0) / GRAVITY
        self._com_offset[:] = com_offset_body
        a = self._arrays
        a.weight_dt[:] = (0.0, 0.0, -GRAVITY * self.mass * self.dt)
        a.force[:] = 0.0
        self.refresh_map(state)
        np.matmul(a.momentum_map, state.qvel, out=a.reference)

    def refresh_map(self, state: ArmState) -> None:
        """P for the arm's current dynamics: m J_p − m_g [R c]× J_r, numpy's numbers
        (`robot.dynamics.momentum_map`); due when `map_version` is not ``state.dynamics_version``."""
        momentum_map(state.rotation, self._com_offset, state.jacobian, self.mass, self._gripper_mass, self._skew,
                     self._arrays.momentum_map)
        self.map_version = state.dynamics_version

    def update(self, state: ArmState, force_world: np.ndarray) -> np.ndarray:
        """One step with the F/T force on the gripper (world, N); returns f (N)."""
        if self.map_version != state.dynamics_version:
            self.refresh_map(state)
        a = self._arrays
        observer_step(force_world, a.force, a.reference, a.weight_dt, a.momentum_map, state.qvel, self.dt, self.gain)
        return a.force


def gripper_com_offset(model: mujoco.MjModel, data: mujoco.MjData, index: RobotIndex) -> np.ndarray:
    """The gripper's (F/T subtree) com relative to the TCP, TCP frame (m)."""
    rotation = data.site_xmat[index.tcp_site].reshape(3, 3)
    return rotation.T @ (data.subtree_com[index.ft_body] - data.site_xpos[index.tcp_site])
