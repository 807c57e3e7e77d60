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

Dropped (after release): within the settle window (``settle_after_release_s``, passed in by the
trial) the object's origin moves > 5 cm in the hand's grasp frame from release, or it touches the floor.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from handover_sim.human.hand import HumanHand
from handover_sim.human import kernels
from handover_sim.numba_ext import SUM_NUMPY, kernel, sum3, sum3_modes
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
_ROW_START = _ROW.start
#: Columns of the labeler's window (`FirmGraspLabeler.ring`).
ROW_SIZE = _ROW.stop - _ROW.start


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


@kernel
def push_row(ring: np.ndarray, cursor: np.ndarray, touch: np.ndarray) -> None:
    """`FirmGraspLabeler.update`: this step's [P_T, P_F, µ, counts] (the tail of a touch
    vector, `HumanHand.touch`) into the window's ring at the cursor [next row, filled]."""
    row = cursor[0]
    for j in range(ring.shape[1]):
        ring[row, j] = touch[_ROW_START + j]
    cursor[0] = (row + 1) % ring.shape[0]
    cursor[1] = min(cursor[1] + 1, ring.shape[0])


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
        # oldest first from the next row once full; the cursor is [next row, rows filled]
        # (`push_row`, which the trial's compiled step calls too).
        self._ring = np.zeros((self.n, ROW_SIZE))
        self._cursor = np.zeros(2, np.int64)

    @property
    def ring(self) -> np.ndarray:
        """The window's rows (read-only: the array is fixed, its contents not)."""
        return self._ring

    @property
    def cursor(self) -> np.ndarray:
        """[next row, rows filled] (int64; read-only as ``ring``)."""
        return self._cursor

    def update(self, data: mujoco.MjData) -> None:
        push_row(self._ring, self._cursor, self.hand.touch(self.geoms))

    @property
    def filled(self) -> bool:
        """Whether ``update`` has been called at least once (``label`` is defined)."""
        return self._cursor[1] > 0

    def label(self) -> tuple[bool, FirmGraspDetails]:
        next_row, filled = (int(v) for v in self._cursor)
        if not filled:
            raise ValueError("FirmGraspLabeler.label() before any update()")
        order = np.arange(next_row - filled, next_row) % self.n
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


#: Layout of `DropDetector.state`: release time (NaN before it), the last check's time,
#: the largest displacement so far (m), dropped (0/1), the object's origin in the hand's
#: grasp frame at the release (3).
D_RELEASE, D_LAST, D_MAX, D_DROPPED, D_REF, D_SIZE = 0, 1, 2, 3, 4, 7
#: `drop_step`'s answers: not watching, fell from the hand, still in it (the floor decides).
DROP_IDLE, DROP_FELL, DROP_HELD = 0, 1, 2


@kernel
def in_hand_frame(rot: np.ndarray, position: np.ndarray, grasp: np.ndarray, gemv: int, out: np.ndarray) -> None:
    """``rot.T @ (position − grasp)`` into ``out``: a point in the hand's grasp frame
    (``rot`` the hand's xmat, 3×3), numpy's arithmetic, the product summed as numpy's
    BLAS sums it here (``gemv``: `numba_ext.sum3_modes`; tests/human/test_labels.py)."""
    d0, d1, d2 = position[0] - grasp[0], position[1] - grasp[1], position[2] - grasp[2]
    for r in range(3):
        out[r] = sum3(rot[0, r], d0, rot[1, r], d1, rot[2, r], d2, gemv)


@kernel
def drop_step(state: np.ndarray, rot: np.ndarray, position: np.ndarray, grasp: np.ndarray, settle_s: float,
              distance_m: float, t: float, dot: int, gemv: int) -> int:
    """`DropDetector.update`'s arithmetic: the check's time, then, while watching, the
    object's displacement in the hand since the release (np.linalg.norm's sum, ``dot``)
    and its peak. DROP_IDLE, DROP_FELL (beyond ``distance_m``) or DROP_HELD."""
    state[D_LAST] = t
    release = state[D_RELEASE]
    if release != release or state[D_DROPPED] != 0.0 or t - release > settle_s:
        return DROP_IDLE
    here = np.empty(3)
    in_hand_frame(rot, position, grasp, gemv, here)
    m0, m1, m2 = here[0] - state[D_REF], here[1] - state[D_REF + 1], here[2] - state[D_REF + 2]
    displacement = math.sqrt(sum3(m0, m0, m1, m1, m2, m2, dot))
    if displacement > state[D_MAX]:  # Python's max(peak, displacement)
        state[D_MAX] = displacement
    return DROP_FELL if displacement > distance_m else DROP_HELD


class DropDetector:
    """Watches the object after the release: ``dropped`` once it falls away or lands
    within ``settle_s`` of the release. Its numbers live in ``state`` (`drop_step`, which
    the trial's compiled step calls too; numpy where its sums are not one `sum3` knows:
    ``compiled`` False)."""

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
        self._state = np.zeros(D_SIZE)
        self._state[D_RELEASE], self._state[D_LAST] = math.nan, -math.inf
        self.reason = ""
        self.t_dropped: float | None = None
        # Per-geom masks of the floor and the object for the per-step contact test.
        self._floor_mask = np.zeros(model.ngeom, np.bool_)
        self._floor_mask[list(self.floor)] = True
        self._object_mask = np.zeros(model.ngeom, np.bool_)
        self._object_mask[list(self.object_geoms)] = True
        self._views: tuple | None = None
        #: How numpy sums the displacement's norm and the frame's product here.
        self.sums = sum3_modes()
        self.compiled = SUM_NUMPY not in self.sums

    @property
    def state(self) -> np.ndarray:
        """The watch's numbers (layout ``D_*``; read-only: the array is fixed, its contents not)."""
        return self._state

    @property
    def t_release(self) -> float | None:
        release = float(self._state[D_RELEASE])
        return None if math.isnan(release) else release

    @property
    def dropped(self) -> bool:
        return bool(self._state[D_DROPPED])

    @property
    def max_displacement_m(self) -> float:
        return float(self._state[D_MAX])

    @property
    def ref(self) -> np.ndarray:
        """The object's origin in the hand's grasp frame at the release."""
        return self._state[D_REF:D_REF + 3]

    def frame_views(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """What `drop_step` reads, in place: the hand's xmat (3×3), the object's origin,
        the grasp centre (views into data, made once per MjData: its buffers never move)."""
        views = self._views
        if views is None or views[0] is not data:
            hand = self.hand
            views = self._views = (data, data.xmat[hand.hand_body].reshape(3, 3), data.xpos[self.body],
                                   data.site_xpos[hand.grasp_site])
        return views[1:]

    def _in_hand(self, data: mujoco.MjData) -> np.ndarray:
        rot, position, grasp = self.frame_views(data)
        if not self.compiled:
            return rot.T @ (position - grasp)
        out = np.empty(3)
        in_hand_frame(rot, position, grasp, self.sums[1], out)
        return out

    def start(self, data: mujoco.MjData, t_s: float) -> None:
        """Call at the release instant."""
        self._state[D_RELEASE] = float(t_s)
        self._state[D_REF:D_REF + 3] = self._in_hand(data)

    @property
    def done(self) -> bool:
        """True when the settle window has passed (or the object already dropped)."""
        return self.dropped or (self.t_release is not None and self._state[D_LAST] - self.t_release >= self.settle_s)

    def update(self, data: mujoco.MjData, t_s: float) -> bool:
        """Check now; returns ``dropped``."""
        if self.compiled:
            answer = drop_step(self._state, *self.frame_views(data), self.settle_s, self.distance_m, float(t_s),
                               *self.sums)
        else:
            answer = self._numpy_step(data, float(t_s))
        if answer == DROP_FELL:
            self.fell(t_s)
        elif answer == DROP_HELD and self.touches_floor(data):
            self.landed(t_s)
        return self.dropped

    def _numpy_step(self, data: mujoco.MjData, t_s: float) -> int:
        """`drop_step` in numpy (where its sums are not numpy's)."""
        state = self._state
        state[D_LAST] = t_s
        if self.t_release is None or self.dropped or t_s - self.t_release > self.settle_s:
            return DROP_IDLE
        displacement = float(np.linalg.norm(self._in_hand(data) - self.ref))
        state[D_MAX] = max(float(state[D_MAX]), displacement)
        return DROP_FELL if displacement > self.distance_m else DROP_HELD

    def fell(self, t_s: float) -> None:
        """The object fell from the hand at ``t_s`` (`drop_step`'s DROP_FELL)."""
        self._drop("fell_from_hand", t_s)

    def landed(self, t_s: float) -> None:
        """The object touched the floor at ``t_s`` while watched."""
        self._drop("floor", t_s)

    def _drop(self, reason: str, t_s: float) -> None:
        self._state[D_DROPPED] = 1.0
        self.reason, self.t_dropped = reason, float(t_s)

    def touches_floor(self, data: mujoco.MjData) -> bool:
        """Whether a contact joins the object and the floor now."""
        return bool(data.ncon and kernels.any_pair(data.contact.geom, self._floor_mask, self._object_mask))

    @property
    def masks(self) -> tuple[np.ndarray, np.ndarray]:
        """Per-geom masks of the floor and the object (read-only, as the contact test reads them)."""
        return self._floor_mask, self._object_mask
