"""The forces the human means to exert: presses regulated to an intended force, and the
grip that follows the felt load (grip–load coupling) with pre-shaped pads before it.

The agent never applies a force: a press is a target offset ``force / K_h`` into the
object (plus a slow bounded correction), a grip is the pads' actuator force. `Forces`
is mixed into `HumanAgent`, which owns the state (``target``, ``pads``, ``grip_n``,
``close_n``, ``gripping``, ``press_*``, ``goal``, ``phase``, ``t_phase``, ``k``, ``c``,
``draw``, ``obj``, ``aim_xmat``).
"""

from __future__ import annotations

import numpy as np

from handover_sim.human.hand import HumanSense
from handover_sim.human.hand_model import FINGER_DAMPING_N_S_PER_M, PAD_TRAVEL_M
from handover_sim.human.phase import Phase, PhaseName


class Forces:
    """Press regulation, grip–load coupling and pad pre-shaping."""

    def press(self, t: float, sense: HumanSense, direction: np.ndarray, force_n: float, phase: PhaseName) -> None:
        """Press along ``direction`` from where the hand touched with ``force_n``."""
        self.press_base = sense.grasp_pos_m.copy()
        self.press_dir, self.press_n, self.press_correction = direction, float(force_n), 0.0
        self.target = self.press_base + direction * (self.press_n / self.k)
        self.enter(phase, t)

    def regulate_press(self, felt_n: float, dt: float) -> None:
        """Target of a press: the force's spring offset plus a slow, bounded correction
        toward the intended force while the part touches (held when contact is lost)."""
        c = self.c
        if felt_n > c.contact_threshold_n:
            # Along a horizontal press (palm on a face, lateral push) the person yields
            # quickly to an object the robot brings on; a vertical press is corrected
            # slowly, so the robot's vertical probes meet the arm's impedance.
            tau = c.force_regulation_time_s if abs(self.press_dir[2]) > 0.5 else c.face_regulation_time_s
            self.press_correction += (self.press_n - felt_n) / self.k * dt / max(tau, 1e-6)
            self.press_correction = float(np.clip(self.press_correction, -c.force_regulation_range_m,
                                                  c.force_regulation_range_m))
        self.target = self.press_base + self.press_dir * (self.press_n / self.k + self.press_correction)

    def slide_to_goal(self, dt: float) -> bool:
        """Move the press base over the face (not into it) toward the grasp goal at the
        approach speed; True once there."""
        delta = self.goal - self.press_base
        delta[0] = 0.0
        dist, step = float(np.linalg.norm(delta)), self.draw.approach_speed_m_per_s * dt
        self.press_base = self.press_base + (delta if dist <= step else delta * (step / dist))
        return dist <= step

    def begin_close(self, t: float) -> None:
        self.close_n = self.draw.grip_speed_m_per_s * FINGER_DAMPING_N_S_PER_M
        # Equal free closing speed of all pads: v = F / damping.
        self.pads[:] = self.close_n
        self.enter(Phase.CLOSE, t)

    def update_grip(self, sense: HumanSense, dt: float) -> None:
        """Grip follows the felt load with the person's margin (grip-load coupling)."""
        if not self.gripping:
            return
        d, c = self.draw, self.c
        load = max(d.weight_estimate_n, abs(float(sense.force_on_hand_n[2])))
        wanted = min(max(d.grip_load_ratio * load / (2.0 * self.obj.friction), c.grip_min_n), c.grip_max_n)
        if self.phase == Phase.SQUEEZE:
            ramp = min(1.0, (sense.t_s - self.t_phase) / max(d.squeeze_time_s, 1e-6))
            wanted = self.close_n + (wanted - self.close_n) * ramp
        alpha = min(1.0, dt / max(c.grip_time_constant_s, 1e-6))
        self.grip_n += (wanted - self.grip_n) * alpha
        self.pads[0], self.pads[1], self.pads[2] = self.pad_forces(self.grip_n, sense)

    def pad_forces(self, grip_n: float, sense: HumanSense) -> tuple[float, float, float]:
        """Thumb pushes ``grip_n``; the finger pads that touch share it (a finger that
        misses the object keeps closing gently), so the sides balance (thumb, index,
        middle, N)."""
        thr = self.c.contact_threshold_n
        index, middle = sense.index_n > thr, sense.middle_n > thr
        if index == middle:
            return grip_n, 0.5 * grip_n, 0.5 * grip_n
        light = min(self.close_n, 0.5 * grip_n)
        return grip_n, grip_n if index else light, grip_n if middle else light

    def preshape_forces(self, sense: HumanSense) -> np.ndarray:
        """Pad forces that hold each pad ``aperture_margin_m`` outside the object's side
        along the hand's y axis with a bounded position loop. The side is the wider of
        the receiver's region and the whole object: the 7 cm pads reach past a handle to
        the body behind it."""
        c = self.c
        # The wanted closure changes only with the aim pose (replaced, never written in
        # place): computed once per aim, the per-step loop in plain floats (the same
        # elementwise IEEE operations as numpy's, so the same numbers).
        aim = self.aim_xmat
        cached = getattr(self, "_preshape_aim", None)
        if cached is None or cached[0] is not aim or cached[1] is not self.obj or cached[2] is not self.draw:
            whole = float((np.abs(aim) @ np.asarray(self.obj.half_size_m))[1])
            half_width = max(float(self.half_extents()[1]), whole)
            wanted = float(np.clip(PAD_TRAVEL_M - half_width - self.draw.aperture_margin_m, 0.0, PAD_TRAVEL_M))
            self._preshape_aim = cached = (aim, self.obj, self.draw, wanted)
        wanted = cached[3]
        gain, hi = c.preshape_gain_n_per_m, c.preshape_force_n
        lo = -hi
        return np.array([min(max(gain * (wanted - q), lo), hi) for q in np.asarray(sense.pad_closure_m, float).tolist()])
