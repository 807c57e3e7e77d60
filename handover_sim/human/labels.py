"""Ground truth of a handover from MuJoCo contact forces (docs/human.md §5, "Ground truth").

Firm grasp (what the paper's video raters judged: the person can both support the
object's weight and apply opposing forces), evaluated at the release instant:

    T, F   the contacts of the thumb pad (T) and of the two finger pads (F) with the
           object; n_c the unit normal from the hand into the object, N_c ≥ 0 its
           normal force, µ_c its sliding friction (after MuJoCo's combination rule).
    P_T = Σ_T N_c n_c,  P_F = Σ_F N_c n_c      net push of each side on the object
    a   = (P_T − P_F) / ‖P_T − P_F‖            the squeeze axis
    S   = min(P_T · a, −P_F · a)                squeeze both sides sustain along a (N)
    θ   = angle between P_T and −P_F            (0° for perfectly opposed pushes)
    µ   = min µ_c over T ∪ F
    W   = m g                                   the object's weight (subtree mass)

    squeeze ⇔ S > 0  ∧  θ ≤ 60°  ∧  2 µ S ≥ W

and, for a hand that cradles the object from below-sides (the pushes press up and in):

    z   the world's up (gravity is −z);  h_T, h_F  the horizontal parts of P_T, P_F
    S_h, θ_h                                    S and θ of h_T, h_F (the opposition)
    e_T, e_F = elevation of P_T, P_F above the horizontal
    U   = (P_T + P_F) · z                       the pads' normal support from below (N)

    cradle ⇔ S_h > 0  ∧  θ_h ≤ 60°  ∧  |e_T|, |e_F| ≤ 60°  ∧  2 µ S_h + U ≥ W

    firm ⇔ squeeze ∨ cradle

``FirmGraspLabeler`` evaluates it on P_T, P_F averaged over the last 20 ms before the
release (the trial's label); ``is_firm_grasp_ground_truth`` on one instant.

i.e. the two sides press from opposing sides (within 60°) and what they exert can
carry the weight: the friction of the balanced part of the squeeze (the paper's pinch),
or, when the pads press up and in, that friction on the horizontal squeeze plus the
pads' upward push (a cradle, as a person takes a ball or a bun: the raters saw a hand
that supports the weight and presses from both sides). The palm alone, a touch from
below (pads under the object, pushing more than 60° from the horizontal: no side
presses) and a lateral push (one side) are never firm, whatever they carry at that
instant.

Dropped (after release): within the settle window (the experiment's
``settle_after_release_s``, which the trial passes in) the object moves more than
5 cm relative to the hand (its origin, expressed in the hand's grasp frame, from its
value at release), or touches the floor.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from handover_sim.human.hand import HumanHand
from handover_sim.human import kernels
from handover_sim.physics import GRAVITY_M_PER_S2

#: Largest angle between the thumb's push and the reversed fingers' push (deg); for a
#: cradle, between their horizontal parts.
MAX_OPPOSITION_ANGLE_DEG = 60.0
#: Steepest push of a pad above (or below) the horizontal that still presses from the
#: side in a cradle (deg). Not in the paper: a pad pushing steeper than this has less
#: than half its push (cos 60° = ½) pressing inward; it is under the object (a touch from
#: below, a flat hand), not beside it, and a hand of such pads applies no opposing force
#: worth the name. 60° is the opposition bound's own value: a symmetric pinch within it
#: tilts each push up to 30°, an asymmetric one (one side level) the other up to 60°.
#: Read on the shape families (experiments/shapes.toml, receiver check): a cradling
#: finger side pushes at 44–59°, the thumb side at 6–36°.
MAX_SUPPORT_ELEVATION_DEG = 60.0
#: The world's up (the scenes' gravity is −z, `handover_sim.physics`).
UP = np.array([0.0, 0.0, 1.0])
#: Relative motion of the object in the hand that counts as a drop (m).
DROP_DISTANCE_M = 0.05
#: The part of `HumanHand.touch` the firm-grasp label keeps: P_T, P_F, µ, counts.
_ROW = slice(kernels.TOUCH_PUSH_THUMB.start, kernels.TOUCH_COUNTS.stop)


@dataclass(frozen=True, kw_only=True)
class FirmGraspDetails:
    """The numbers behind a firm-grasp label (world frame, N).

    ``squeeze_n``, ``opposition_angle_deg`` and ``capacity_n`` (= 2µS) are the squeeze
    rule's; the ``horizontal_*``, ``support_n``, ``elevation_*`` and
    ``cradle_capacity_n`` (= 2µS_h + U) the cradle's; ``firm_by`` which held."""

    firm: bool
    thumb_push_n: np.ndarray
    finger_push_n: np.ndarray
    axis: np.ndarray
    squeeze_n: float
    opposition_angle_deg: float
    friction: float
    capacity_n: float
    weight_n: float
    n_thumb_contacts: int
    n_finger_contacts: int
    n_palm_contacts: int
    horizontal_squeeze_n: float = 0.0
    horizontal_angle_deg: float = 180.0
    support_n: float = 0.0
    elevation_thumb_deg: float = float("nan")
    elevation_finger_deg: float = float("nan")
    cradle_capacity_n: float = 0.0
    #: "squeeze", "cradle" or "" (not firm); "squeeze" when both hold.
    firm_by: str = ""


def _object_id(model: mujoco.MjModel, obj: int | str) -> int:
    return model.body(obj).id if isinstance(obj, str) else int(obj)


def _pushes(hand: HumanHand, geoms: set[int]):
    """P_T, P_F, µ and the contact counts of this step (`HumanHand.touch`)."""
    touch = hand.touch(geoms)
    counts = tuple(int(c) for c in touch[kernels.TOUCH_COUNTS])
    return (touch[kernels.TOUCH_PUSH_THUMB].copy(), touch[kernels.TOUCH_PUSH_FINGER].copy(),
            float(touch[kernels.TOUCH_MU]), counts)


def _opposition(p_t: np.ndarray, p_f: np.ndarray) -> tuple[np.ndarray, float, float]:
    """Axis a, balanced squeeze S and angle θ (deg) of two pushes (module docstring)."""
    diff = p_t - p_f
    norm = float(np.linalg.norm(diff))
    axis = diff / norm if norm > 0 else np.zeros(3)
    nt, nf = float(np.linalg.norm(p_t)), float(np.linalg.norm(p_f))
    if not (nt > 0 and nf > 0):
        return axis, 0.0, 180.0
    squeeze = max(0.0, min(float(p_t @ axis), float(-p_f @ axis)))
    angle = math.degrees(math.acos(float(np.clip(p_t @ (-p_f) / (nt * nf), -1.0, 1.0))))
    return axis, squeeze, angle


def _elevation_deg(p: np.ndarray) -> float:
    n = float(np.linalg.norm(p))
    return math.degrees(math.asin(float(np.clip(p @ UP / n, -1.0, 1.0)))) if n > 0 else float("nan")


def _decide(p_t: np.ndarray, p_f: np.ndarray, mu: float, weight: float, counts) -> FirmGraspDetails:
    axis, squeeze, angle = _opposition(p_t, p_f)
    mu = 0.0 if not math.isfinite(mu) else mu
    capacity = 2.0 * mu * squeeze
    by_squeeze = squeeze > 0.0 and angle <= MAX_OPPOSITION_ANGLE_DEG and capacity >= weight
    # The cradle: opposition on the horizontal parts, support = the pads' upward push.
    _, h_squeeze, h_angle = _opposition(p_t - (p_t @ UP) * UP, p_f - (p_f @ UP) * UP)
    support = float((p_t + p_f) @ UP)
    e_t, e_f = _elevation_deg(p_t), _elevation_deg(p_f)
    cradle_capacity = 2.0 * mu * h_squeeze + support
    by_cradle = (h_squeeze > 0.0 and h_angle <= MAX_OPPOSITION_ANGLE_DEG
                 and abs(e_t) <= MAX_SUPPORT_ELEVATION_DEG and abs(e_f) <= MAX_SUPPORT_ELEVATION_DEG
                 and cradle_capacity >= weight)
    return FirmGraspDetails(
        firm=by_squeeze or by_cradle, thumb_push_n=p_t, finger_push_n=p_f, axis=axis, squeeze_n=squeeze,
        opposition_angle_deg=angle, friction=mu, capacity_n=capacity, weight_n=weight,
        n_thumb_contacts=counts[0], n_finger_contacts=counts[1], n_palm_contacts=counts[2],
        horizontal_squeeze_n=h_squeeze, horizontal_angle_deg=h_angle, support_n=support,
        elevation_thumb_deg=e_t, elevation_finger_deg=e_f, cradle_capacity_n=cradle_capacity,
        firm_by="squeeze" if by_squeeze else ("cradle" if by_cradle else ""),
    )


def is_firm_grasp_ground_truth(
    model: mujoco.MjModel, data: mujoco.MjData, obj: int | str, hand: HumanHand
) -> tuple[bool, FirmGraspDetails]:
    """The firm-grasp label from this instant's contacts (see the module docstring).

    One solver step can redistribute a box–box contact over fewer points; for the label
    of a trial prefer ``FirmGraspLabeler``, which averages the pushes over 20 ms.
    """
    body = _object_id(model, obj)
    p_t, p_f, mu, counts = _pushes(hand, hand.object_geoms(body))
    details = _decide(p_t, p_f, mu, float(model.body_subtreemass[body]) * GRAVITY_M_PER_S2, counts)
    return details.firm, details


class FirmGraspLabeler:
    """The firm-grasp label over a short window: call ``update`` every physics step and
    ``label`` at the release instant. P_T and P_F are averaged over the last
    ``window_s`` (the contact set of a resting grasp flickers between solver steps; a
    video rater sees the average), µ is the smallest seen in the window."""

    def __init__(self, model: mujoco.MjModel, obj: int | str, hand: HumanHand, *, window_s: float = 0.02) -> None:
        self.model, self.hand = model, hand
        self.body = _object_id(model, obj)
        self.geoms = hand.object_geoms(self.body)
        self.weight_n = float(model.body_subtreemass[self.body]) * GRAVITY_M_PER_S2
        self.n = max(1, int(round(window_s / model.opt.timestep)))
        # The window as a ring of rows [P_T, P_F, µ, counts] (the touch vector's tail),
        # oldest first from `_next` once full.
        self._ring = np.zeros((self.n, _ROW.stop - _ROW.start))
        self._next = 0
        self._filled = 0

    def update(self, data: mujoco.MjData) -> None:
        self._ring[self._next] = self.hand.touch(self.geoms)[_ROW]
        self._next = (self._next + 1) % self.n
        self._filled = min(self._filled + 1, self.n)

    @property
    def filled(self) -> bool:
        """Whether ``update`` has been called at least once (``label`` is defined)."""
        return self._filled > 0

    def label(self) -> tuple[bool, FirmGraspDetails]:
        if not self._filled:
            raise ValueError("FirmGraspLabeler.label() before any update()")
        order = np.arange(self._next - self._filled, self._next) % self.n
        rows = self._ring[order]
        p_t = np.mean(rows[:, 0:3], axis=0)
        p_f = np.mean(rows[:, 3:6], axis=0)
        mu = float(rows[:, 6].min())
        counts = tuple(int(c) for c in rows[-1, 7:10])
        details = _decide(p_t, p_f, mu, self.weight_n, counts)
        return details.firm, details


def floor_geoms(model: mujoco.MjModel, names: tuple[str, ...] = ("floor",)) -> set[int]:
    """Geoms named in ``names``; if none exists, every plane geom of the world body."""
    found = set()
    for name in names:
        try:
            found.add(model.geom(name).id)
        except KeyError:
            pass
    if found:
        return found
    return {
        g for g in range(model.ngeom)
        if model.geom_bodyid[g] == 0 and model.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE
    }


class DropDetector:
    """Watches the object after the release: ``dropped`` once it falls away or lands
    within ``settle_s`` of the release."""

    def __init__(
        self,
        model: mujoco.MjModel,
        obj: int | str,
        hand: HumanHand,
        *,
        settle_s: float,
        distance_m: float = DROP_DISTANCE_M,
        floor: set[int] | None = None,
    ) -> None:
        self.model, self.hand = model, hand
        self.body = _object_id(model, obj)
        self.object_geoms = hand.object_geoms(self.body)
        self.floor = floor if floor is not None else floor_geoms(model)
        self.distance_m, self.settle_s = distance_m, settle_s
        self.t_release: float | None = None
        self._t_last = -math.inf
        self.dropped = False
        self.reason = ""
        self.t_dropped: float | None = None
        self.max_displacement_m = 0.0
        # Per-geom masks of the floor and the object for the per-step contact test.
        self._floor_mask = np.zeros(model.ngeom, np.bool_)
        self._floor_mask[list(self.floor)] = True
        self._object_mask = np.zeros(model.ngeom, np.bool_)
        self._object_mask[list(self.object_geoms)] = True

    def _in_hand(self, data: mujoco.MjData) -> np.ndarray:
        # The hand's frame read in place (views into data; the same numbers as copies).
        hand = self.hand
        body = hand.hand_body
        rot = data.xmat[body].reshape(3, 3)
        return rot.T @ (data.xpos[self.body] - data.site_xpos[hand.grasp_site])

    def start(self, data: mujoco.MjData, t_s: float) -> None:
        """Call at the release instant."""
        self.t_release = float(t_s)
        self.ref = self._in_hand(data)

    @property
    def done(self) -> bool:
        """True when the settle window has passed (or the object already dropped)."""
        return self.dropped or (self.t_release is not None and self._t_last - self.t_release >= self.settle_s)

    def update(self, data: mujoco.MjData, t_s: float) -> bool:
        """Check now; returns ``dropped``."""
        self._t_last = float(t_s)
        if self.t_release is None or self.dropped or t_s - self.t_release > self.settle_s:
            return self.dropped
        displacement = float(np.linalg.norm(self._in_hand(data) - self.ref))
        self.max_displacement_m = max(self.max_displacement_m, displacement)
        if displacement > self.distance_m:
            self.dropped, self.reason, self.t_dropped = True, "fell_from_hand", float(t_s)
            return True
        if data.ncon and kernels.any_pair(data.contact.geom, self._floor_mask, self._object_mask):
            self.dropped, self.reason, self.t_dropped = True, "floor", float(t_s)
            return True
        return False
