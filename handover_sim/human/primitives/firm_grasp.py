"""``firm_grasp``: palm to the object's front face, a light touch, then thumb against
fingers closing with a grip that follows the load (the grip itself is
`handover_sim.human.forces`)."""

from __future__ import annotations

from dataclasses import dataclass

from handover_sim.human.aim import INTO_FACE
from handover_sim.human.phase import Phase
from handover_sim.human.primitives.base import Command, Primitive, Then, press, pull_or_hold
from handover_sim.human.range import Range


@dataclass(frozen=True, kw_only=True)
class FirmGraspParams:
    """Close thumb against fingers with a grip that follows the load, then hold still."""

    #: Grip force per side over the slip limit W / (2 µ) (dimensionless).
    grip_load_ratio: Range
    #: Free closing speed of the pads before they touch (m/s).
    grip_speed_m_per_s: Range
    #: Ramp from touch to the full grip (s).
    squeeze_time_s: Range
    #: Still time after the grip is formed, before the next behaviour (s).
    dwell_s: Range
    #: Pre-shaped gap between each pad and the object's side while reaching (m).
    aperture_margin_m: Range
    #: Delay from the first touch of the object to the fingers starting to close (s).
    reaction_s: Range
    #: Damping ratio of the arm while it holds the object in a grip (co-contraction),
    #: replacing the relaxed ``arm.damping_ratio`` (dimensionless).
    hold_damping_ratio: Range


class FirmGrasp(Primitive):
    name = "firm_grasp"
    released_during = "a grasp not yet closed"
    Params = FirmGraspParams
    override_plan = ("firm_grasp",)
    trial_values = (
        ("grip_load_ratio", "grip_load_ratio"),
        ("grip_speed_m_per_s", "grip_speed_m_per_s"),
        ("squeeze_time_s", "squeeze_time_s"),
        ("grasp_dwell_s", "dwell_s"),
        ("aperture_margin_m", "aperture_margin_m"),
        ("reaction_s", "reaction_s"),
        ("hold_damping_ratio", "hold_damping_ratio"),
    )
    draw_rank = 1
    opens_pads = transports = faces_front = preshapes = True

    def on_palm_face(self, t, sense) -> Command:
        """Light touch, then grasp where touched."""
        v = self.view
        return press(v, sense, INTO_FACE, v.constants.palm_touch_force_n, Phase.REACT, goal=v.adjusted_grasp(sense))

    def on_palm_up_touch(self, t, sense, from_above) -> Command | None:
        # Leaving a touch from below to grasp: the object the robot lowers onto the
        # upturned palm is where the person just felt it, so the hand goes on around.
        return Command() if self.view.phase == Phase.TRANSPORT else None

    def next(self) -> str:
        return pull_or_hold(self.view)

    def step(self, t, dt, sense) -> Command | None:
        """transport/approach (pads pre-shaped) → touch → react (light palm touch for the
        reaction time) → [centre: slide into the band if the touch was far outside it] →
        close (pads at grip speed, centring) → squeeze (grip ramps to the load-coupled
        force; the arm co-contracts to its hold damping) → dwell → hold / upward pull."""
        v = self.view
        c = v.constants
        thr = c.contact_threshold_n
        phase = v.phase
        if phase in (Phase.TRANSPORT, Phase.APPROACH, Phase.PAUSED):
            return self.approach(t, dt, sense)
        if phase == Phase.REACT:
            # The object is in the hand: after the reaction time the fingers close, the
            # hand centring sideways on the object while they do; a grasp height farther
            # than ``close_in_place_m`` from the touch is reached first by sliding.
            state, target = v.regulated(v.press_state, sense.palm_n, dt)
            if t - v.t_phase >= v.draw.reaction_s:
                if abs(float(v.motion.goal[2] - v.press_state.base[2])) <= c.close_in_place_m:
                    return self._close(state, target)
                return Command(press=state, target=target, phase=Phase.CENTRE)
            return Command(press=state, target=target)
        if phase == Phase.CENTRE:
            # Still for a moment, then slide lightly over the face to the grasp point
            # chosen at the touch (the person does not chase a yielding object), then close.
            state, there = v.press_state, False
            if t - v.t_phase >= c.touch_pause_s:
                state, there = v.slid_to_goal(state, dt)
            state, target = v.regulated(state, sense.palm_n, dt)
            return self._close(state, target) if there else Command(press=state, target=target)
        if phase == Phase.CLOSE:
            state, _ = v.slid_to_goal(v.press_state, dt)
            state, target = v.regulated(state, sense.palm_n, dt)
            if sense.touching_other and not (sense.thumb_n > thr and sense.finger_n > thr):
                # The pads closed on something that is not the object (the robot's
                # fingers above the receiver's part): open and grasp a step lower, not below
                # the band's lowest grasp centre on the object where the hand feels it now
                # (the robot's reach may have moved it since the touch; docs/human.md §3):
                # the band's lower end or, on a band too short for the pads, its top one
                # (lowering never raises the grasp into the robot's fingers).
                felt = v.aim.pos if v.aim.felt_pos is None else v.aim.felt_pos
                goal = state.base.copy()
                goal[2] = max(goal[2] - 0.5 * c.grope_step_m, felt[2] + min(v.band()))
                return Command(press=state, target=target, pads=-c.open_force_n, wide_open=True, goal=goal,
                               phase=Phase.CENTRE)
            if sense.thumb_n > thr and sense.finger_n > thr:
                # Gripped: stop pressing, hold the hand where it is.
                return Command(press=state, target=sense.grasp_pos_m.copy(), gripped=True, phase=Phase.SQUEEZE)
            if t - v.t_phase > c.close_timeout_s:
                return Command(press=state, target=target, then=Then.REGROPE)
            return Command(press=state, target=target)
        if phase == Phase.SQUEEZE:
            if t - v.t_phase >= v.draw.squeeze_time_s:
                return Command(phase=Phase.DWELL)
        elif phase == Phase.DWELL and t - v.t_phase >= v.draw.grasp_dwell_s:
            return Command(then=Then.NEXT)
        return None

    def _close(self, state, target) -> Command:
        """The fingers start to close (all pads at the grip speed)."""
        closing = self.view.closing_force_n()
        return Command(press=state, target=target, closing_force_n=closing, pads=closing, phase=Phase.CLOSE)
