"""``firm_grasp``: palm to the object's front face, a light touch, then thumb against
fingers closing with a grip that follows the load (the grip itself is
`handover_sim.human.forces`)."""

from __future__ import annotations

from dataclasses import dataclass

from handover_sim.human.aim import INTO_FACE
from handover_sim.human.phase import Phase
from handover_sim.human.primitives.base import Primitive, pull_or_hold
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

    def on_palm_face(self, t, sense) -> None:
        """Light touch, then grasp where touched."""
        a = self.agent
        a.goal = a.adjusted_grasp(sense)
        a.press(t, sense, INTO_FACE, a.c.palm_touch_force_n, Phase.REACT)

    def on_palm_up_touch(self, t, sense, from_above) -> bool:
        # Leaving a touch from below to grasp: the object the robot lowers onto the
        # upturned palm is where the person just felt it, so the hand goes on around.
        return self.agent.phase == Phase.TRANSPORT

    def next(self) -> str:
        return pull_or_hold(self.agent)

    def step(self, t, dt, sense) -> None:
        """transport/approach (pads pre-shaped) → touch → react (light palm touch for the
        reaction time) → [centre: slide into the band if the touch was far outside it] →
        close (pads at grip speed, centring) → squeeze (grip ramps to the load-coupled
        force; the arm co-contracts to its hold damping) → dwell → hold / upward pull."""
        a = self.agent
        c = a.c
        thr = c.contact_threshold_n
        if a.phase in (Phase.TRANSPORT, Phase.APPROACH, Phase.PAUSED):
            a.approach(t, dt, sense)
            return
        if a.phase == Phase.REACT:
            # The object is in the hand: after the reaction time the fingers close, the
            # hand centring sideways on the object while they do; a grasp height farther
            # than ``close_in_place_m`` from the touch is reached first by sliding.
            if t - a.t_phase >= a.draw.reaction_s:
                if abs(float(a.goal[2] - a.press_base[2])) <= c.close_in_place_m:
                    a.begin_close(t)
                else:
                    a.enter(Phase.CENTRE, t)
            a.regulate_press(sense.palm_n, dt)
            return
        if a.phase == Phase.CENTRE:
            # Still for a moment, then slide lightly over the face to the grasp point
            # chosen at the touch (the person does not chase a yielding object), then close.
            if t - a.t_phase >= c.touch_pause_s and a.slide_to_goal(dt):
                a.begin_close(t)
            a.regulate_press(sense.palm_n, dt)
            return
        if a.phase == Phase.CLOSE:
            a.slide_to_goal(dt)
            a.regulate_press(sense.palm_n, dt)
            if sense.touching_other and not (sense.thumb_n > thr and sense.finger_n > thr):
                # The pads closed on something that is not the object (the robot's
                # fingers above the receiver's part): open and grasp a step lower.
                a.pads[:] = -c.open_force_n
                a.wide_open = True
                a.goal = a.press_base.copy()
                a.goal[2] = max(a.goal[2] - 0.5 * c.grope_step_m, a.aim_pos[2] + a.band()[0])
                a.enter(Phase.CENTRE, t)
            elif sense.thumb_n > thr and sense.finger_n > thr:
                # Gripped: stop pressing, hold the hand where it is.
                a.gripping = True
                a.grip_n = a.close_n
                a.target = sense.grasp_pos_m.copy()
                a.enter(Phase.SQUEEZE, t)
            elif t - a.t_phase > c.close_timeout_s:
                a.regrope(t)
        elif a.phase == Phase.SQUEEZE:
            if t - a.t_phase >= a.draw.squeeze_time_s:
                a.enter(Phase.DWELL, t)
        elif a.phase == Phase.DWELL and t - a.t_phase >= a.draw.grasp_dwell_s:
            a.next_primitive(t)
