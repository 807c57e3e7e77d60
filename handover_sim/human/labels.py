"""Ground truth of a handover from MuJoCo contact forces (docs/human.md §5, "Ground truth").

Firm grasp (what the paper's video raters judged), evaluated at the release instant:

    T, F   the contacts of the thumb pad (T) and of the two finger pads (F) with the
           object; n_c the unit normal from the hand into the object, N_c ≥ 0 its
           normal force, µ_c its sliding friction (after MuJoCo's combination rule).
    P_T = Σ_T N_c n_c,  P_F = Σ_F N_c n_c      net push of each side on the object
    a   = (P_T − P_F) / ‖P_T − P_F‖            the squeeze axis
    S   = min(P_T · a, −P_F · a)                squeeze both sides sustain along a (N)
    θ   = angle between P_T and −P_F            (0° for perfectly opposed pushes)
    µ   = min µ_c over T ∪ F
    W   = m g                                   the object's weight (subtree mass)

    firm ⇔ S > 0  ∧  θ ≤ 60°  ∧  2 µ S ≥ W

``FirmGraspLabeler`` evaluates it on P_T, P_F averaged over the last 20 ms before the
release (the trial's label); ``is_firm_grasp_ground_truth`` on one instant.

i.e. the two sides press from opposing sides (within 60°) and the friction of the
balanced part of the squeeze on both sides can carry the weight. The palm alone (a
touch from below, a lateral push) is never firm, whatever it carries at that instant.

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

#: Largest angle between the thumb's push and the reversed fingers' push (deg).
MAX_OPPOSITION_ANGLE_DEG = 60.0
#: Relative motion of the object in the hand that counts as a drop (m).
DROP_DISTANCE_M = 0.05
#: The part of `HumanHand.touch` the firm-grasp label keeps: P_T, P_F, µ, counts.
_ROW = slice(kernels.TOUCH_PUSH_THUMB.start, kernels.TOUCH_COUNTS.stop)


@dataclass(frozen=True, kw_only=True)
class FirmGraspDetails:
    """The numbers behind a firm-grasp label (world frame, N)."""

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


def _object_id(model: mujoco.MjModel, obj: int | str) -> int:
    return model.body(obj).id if isinstance(obj, str) else int(obj)


def _pushes(hand: HumanHand, geoms: set[int]):
    """P_T, P_F, µ and the contact counts of this step (`HumanHand.touch`)."""
    touch = hand.touch(geoms)
    counts = tuple(int(c) for c in touch[kernels.TOUCH_COUNTS])
    return (touch[kernels.TOUCH_PUSH_THUMB].copy(), touch[kernels.TOUCH_PUSH_FINGER].copy(),
            float(touch[kernels.TOUCH_MU]), counts)


def _decide(p_t: np.ndarray, p_f: np.ndarray, mu: float, weight: float, counts) -> FirmGraspDetails:
    diff = p_t - p_f
    norm = float(np.linalg.norm(diff))
    axis = diff / norm if norm > 0 else np.zeros(3)
    nt, nf = float(np.linalg.norm(p_t)), float(np.linalg.norm(p_f))
    squeeze = max(0.0, min(float(p_t @ axis), float(-p_f @ axis))) if nt > 0 and nf > 0 else 0.0
    angle = math.degrees(math.acos(float(np.clip(p_t @ (-p_f) / (nt * nf), -1.0, 1.0)))) if nt > 0 and nf > 0 else 180.0
    mu = 0.0 if not math.isfinite(mu) else mu
    capacity = 2.0 * mu * squeeze
    firm = squeeze > 0.0 and angle <= MAX_OPPOSITION_ANGLE_DEG and capacity >= weight
    return FirmGraspDetails(
        firm=firm, thumb_push_n=p_t, finger_push_n=p_f, axis=axis, squeeze_n=squeeze,
        opposition_angle_deg=angle, friction=mu, capacity_n=capacity, weight_n=weight,
        n_thumb_contacts=counts[0], n_finger_contacts=counts[1], n_palm_contacts=counts[2],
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
