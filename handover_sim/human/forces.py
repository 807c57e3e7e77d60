"""The forces the human means to exert: presses regulated to an intended force, and the
grip that follows the felt load (grip–load coupling) with pre-shaped pads before it.

The agent never applies a force: a press is a target offset ``force / K_h`` into the
object (plus a slow bounded correction), a grip is the pads' actuator force. `Forces`
is mixed into `HumanAgent`. Its press methods (``pressing``, ``regulated``,
``slid_to_goal``, ``closing_force_n``) read the agent's state and *return* the next
`Press` and target (a primitive puts them into its `Command`); the grip methods
(``update_grip``, ``preshape_forces``) are the agent's own per-update steps and write its
``grip`` (`GripState`) and ``hand.pads`` only.
"""

from __future__ import annotations

import numpy as np

from handover_sim.human.hand import HumanSense
from handover_sim.human.hand_model import FINGER_DAMPING_N_S_PER_M, PAD_TRAVEL_M
from handover_sim.human.phase import Phase
from handover_sim.human.state import Press


class Forces:
    """Press regulation, grip–load coupling and pad pre-shaping."""

    def pressing(self, sense: HumanSense, direction: np.ndarray, force_n: float) -> tuple[Press, np.ndarray]:
        """(press, target) of a press along ``direction`` from where the hand touched with ``force_n``."""
        base = sense.grasp_pos_m.copy()
        force_n = float(force_n)
        return Press(base, direction, force_n, 0.0), base + direction * (force_n / self.stiffness_n_per_m)

    def regulated(self, press: Press, felt_n: float, dt: float) -> tuple[Press, np.ndarray]:
        """(press, target) after ``dt``: the force's spring offset plus a slow, bounded
        correction toward the intended force while the part touches (held when contact
        is lost)."""
        c, k = self.constants, self.stiffness_n_per_m
        base, direction, force_n, correction = press
        if felt_n > c.contact_threshold_n:
            # Along a horizontal press (palm on a face, lateral push) the person yields
            # quickly to an object the robot brings on; a vertical press is corrected
            # slowly, so the robot's vertical probes meet the arm's impedance.
            tau = c.force_regulation_time_s if abs(direction[2]) > 0.5 else c.face_regulation_time_s
            correction += (force_n - felt_n) / k * dt / max(tau, 1e-6)
            correction = float(np.clip(correction, -c.force_regulation_range_m, c.force_regulation_range_m))
            press = Press(base, direction, force_n, correction)
        return press, base + direction * (force_n / k + correction)

    def slid_to_goal(self, press: Press, dt: float) -> tuple[Press, bool]:
        """(press, there): the press base moved over the face (not into it) toward the
        grasp goal (``motion.goal``) at the approach speed for ``dt``."""
        base = press.base
        delta = self.motion.goal - base
        delta[0] = 0.0
        dist, step = float(np.linalg.norm(delta)), self.draw.approach_speed_m_per_s * dt
        base = base + (delta if dist <= step else delta * (step / dist))
        return Press(base, press.direction, press.force_n, press.correction), dist <= step

    def closing_force_n(self) -> float:
        """The pads' force when they start to close: equal free closing speed of all
        pads, v = F / damping."""
        return self.draw.grip_speed_m_per_s * FINGER_DAMPING_N_S_PER_M

    def update_grip(self, sense: HumanSense, dt: float) -> None:
        """Grip follows the felt load with the person's margin (grip-load coupling)."""
        grip = self.grip
        if not grip.closed:
            return
        d, c = self.draw, self.constants
        load = max(d.weight_estimate_n, abs(float(sense.force_on_hand_n[2])))
        wanted = min(max(d.grip_load_ratio * load / (2.0 * self.obj.friction), c.grip_min_n), c.grip_max_n)
        if self.phase == Phase.SQUEEZE:
            ramp = min(1.0, (sense.t_s - self.t_phase) / max(d.squeeze_time_s, 1e-6))
            wanted = grip.closing_force_n + (wanted - grip.closing_force_n) * ramp
        alpha = min(1.0, dt / max(c.grip_time_constant_s, 1e-6))
        grip.force_n += (wanted - grip.force_n) * alpha
        pads = self.hand.pads
        pads[0], pads[1], pads[2] = self.pad_forces(grip.force_n, sense)

    def pad_forces(self, grip_n: float, sense: HumanSense) -> tuple[float, float, float]:
        """Thumb pushes ``grip_n``; the finger pads that touch share it (a finger that
        misses the object keeps closing gently), so the sides balance (thumb, index,
        middle, N)."""
        thr = self.constants.contact_threshold_n
        index, middle = sense.index_n > thr, sense.middle_n > thr
        if index == middle:
            return grip_n, 0.5 * grip_n, 0.5 * grip_n
        light = min(self.grip.closing_force_n, 0.5 * grip_n)
        return grip_n, grip_n if index else light, grip_n if middle else light

    def preshape_forces(self, sense: HumanSense) -> np.ndarray:
        """Pad forces that hold each pad ``aperture_margin_m`` outside the object's side
        along the hand's y axis with a bounded position loop. The side is the wider of
        the receiver's region and the whole object: the 7 cm pads reach past a handle to
        the body behind it."""
        c = self.constants
        # The wanted closure changes only with the aim pose (replaced, never written in
        # place): computed once per aim, the per-step loop in plain floats (the same
        # elementwise IEEE operations as numpy's, so the same numbers).
        aim = self.aim.xmat
        cached = self.grip.preshape_cache
        if cached is None or cached[0] is not aim or cached[1] is not self.obj or cached[2] is not self.draw:
            whole = float((np.abs(aim) @ np.asarray(self.obj.half_size_m))[1])
            half_width = max(float(self.half_extents()[1]), whole)
            wanted = float(np.clip(PAD_TRAVEL_M - half_width - self.draw.aperture_margin_m, 0.0, PAD_TRAVEL_M))
            self.grip.preshape_cache = cached = (aim, self.obj, self.draw, wanted)
        wanted = cached[3]
        gain, hi = c.preshape_gain_n_per_m, c.preshape_force_n
        lo = -hi
        return np.array([min(max(gain * (wanted - q), lo), hi) for q in np.asarray(sense.pad_closure_m, float).tolist()])
