"""Robot hold check of catalogue objects: the agreed hook for the robot model.

For each object the FR3 + Franka Hand grasps it at ``obj.grasp`` with its real grasp
force, holds it still, then moves ±2 cm vertically at the controller's v_max, and the
check reports how far the object moved relative to the hand and what the wrist F/T
sensor read against the object's weight.

The object pose is measured relative to the TCP frame from the moment the grasp has
settled and the load is measured; the load is read with the trial's sensor noise.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import ClassVar

import mujoco
import numpy as np

from handover_sim import paths
from handover_sim.errors import ConfigError, SimulationError
from handover_sim.objects.catalog import is_catalogue_object
from handover_sim.objects.spec import ObjectSpec
from handover_sim.objects.ycb import get_object, load_catalog  # with YCB scans where a root is in force
from handover_sim.objects.mjcf import add_object_body
from handover_sim.rig.robot_rig import RobotRig
from handover_sim.robot.model import GRAVITY
from handover_sim.robot.scene import compile_spec, grasp_rotations, scene_spec
from handover_sim.robot.start_pose import StartPoseRange, solve_posture


@dataclass(frozen=True, kw_only=True)
class HoldCheckResult:
    """How well the robot holds one object (object pose relative to the hand)."""

    #: Object name (catalogue name or the name inside a user's file).
    name: str
    #: Largest object position error relative to the grasp pose while held at rest (mm).
    rest_position_error_mm: float
    #: Largest object rotation relative to the grasp pose while held at rest (deg).
    rest_angle_error_deg: float
    #: Largest position error while moving ±2 cm vertically at v_max (mm).
    moving_position_error_mm: float
    #: Largest rotation while moving ±2 cm vertically at v_max (deg).
    moving_angle_error_deg: float
    #: Vertical load measured by the wrist F/T sensor at rest, as % of the object's weight.
    load_vs_weight_pct: float
    #: How far the load may be from the weight (%): 2 %, or 3 standard errors of the
    #: load window's mean under the sensor's noise where that is more (a 16 g marker
    #: weighs 0.155 N; 0.1 N of noise averaged over 200 readings leaves ±0.007 N, 4.6 %).
    load_limit_pct: float = 2.0

    #: Thresholds of the issue: 2 mm, 2°, load within 2 % of the weight.
    POSITION_LIMIT_MM: ClassVar[float] = 2.0
    ANGLE_LIMIT_DEG: ClassVar[float] = 2.0
    LOAD_LIMIT_PCT: ClassVar[float] = 2.0

    @property
    def passed(self) -> bool:
        return (
            max(self.rest_position_error_mm, self.moving_position_error_mm) <= self.POSITION_LIMIT_MM
            and max(self.rest_angle_error_deg, self.moving_angle_error_deg) <= self.ANGLE_LIMIT_DEG
            and abs(self.load_vs_weight_pct - 100.0) <= self.load_limit_pct
        )


def _relative_pose(rig, body: int, grasp_point: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The object's grasp point (TCP frame, m) and rotation relative to the TCP."""
    data = rig.data
    tcp_rot = rig.state.rotation
    obj_rot = data.xmat[body].reshape(3, 3)
    point = data.xpos[body] + obj_rot @ grasp_point
    return tcp_rot.T @ (point - rig.state.position), tcp_rot.T @ obj_rot


def _angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    cos = (np.trace(a.T @ b) - 1.0) / 2.0
    return float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))


def hold_check(obj: ObjectSpec, *, hold_s: float = 5.0, probe_m: float = 0.02, seed: int = 0) -> HoldCheckResult:
    """Grasp `obj` at its grasp frame with the robot, measure the load, hold still for
    `hold_s`, then move ±`probe_m` vertically (saturating at v_max) for `hold_s`."""
    spec = scene_spec()
    add_object_body(spec.worldbody, obj)
    model = compile_spec(spec, label=f"object {obj.name}")
    data = mujoco.MjData(model)
    rig = RobotRig(model, data, rng=np.random.default_rng(seed))
    tcp_rotation, object_rotation = grasp_rotations(obj.grasp.approach, obj.grasp.yaw_deg)
    rig.set_posture(solve_posture(np.asarray(StartPoseRange().center_m), tcp_rotation))
    grasp_point = np.asarray(obj.grasp.tcp_in_object_m)
    rig.grasp("object", tcp_in_object_m=grasp_point, width_m=obj.grasp.width_m, rotation=object_rotation)
    load = rig.hold_and_measure_load()
    body = model.body("object").id
    ref_point, ref_rot = _relative_pose(rig, body, grasp_point)

    def worst_over(steps: int, targets) -> tuple[float, float]:
        position = angle = 0.0
        for i in range(steps):
            target = targets(i)
            if target is not None:
                rig.controller.set_target(target)
            rig.step()
            point, rot = _relative_pose(rig, body, grasp_point)
            position = max(position, float(np.linalg.norm(point - ref_point)))
            angle = max(angle, _angle_deg(ref_rot, rot))
        return position * 1e3, angle

    steps = round(hold_s / rig.dt)
    rest = worst_over(steps, lambda i: None)
    centre = rig.controller.target.copy()
    up, down = centre + [0.0, 0.0, probe_m], centre - [0.0, 0.0, probe_m]
    # A square wave of period 1.2 s: each 4 cm leg runs at v_max (0.4 s) and settles.
    half_period = round(0.6 / rig.dt)
    moving = worst_over(steps, lambda i: (up if (i // half_period) % 2 == 0 else down) if i % half_period == 0 else None)
    if sum(w.number for w in data.warning):
        raise SimulationError(f"object {obj.name}: MuJoCo warnings during the hold check")
    return HoldCheckResult(
        name=obj.name,
        rest_position_error_mm=rest[0],
        rest_angle_error_deg=rest[1],
        moving_position_error_mm=moving[0],
        moving_angle_error_deg=moving[1],
        load_vs_weight_pct=100.0 * load / (obj.mass_kg * GRAVITY),
        load_limit_pct=max(HoldCheckResult.LOAD_LIMIT_PCT, 100.0 * 3.0 * _load_standard_error_n(rig) / (obj.mass_kg * GRAVITY)),
    )


def _load_standard_error_n(rig: RobotRig) -> float:
    """Standard error of the load L from the F/T noise: the largest axis σ over the
    number of readings averaged (a bound: L is the vertical component)."""
    sensing = rig.sensing
    readings = max(1, round(sensing.load_window_s / rig.dt))
    return max(sensing.ft.noise_force_n) / readings ** 0.5


def run_hold_checks(names: Sequence[str], *, catalog=None) -> Iterator[HoldCheckResult]:
    """Grasp, hold and move each object (names or paths, see ``get_object``, looked up
    in ``catalog`` if given; all its objects if `names` is empty) with the robot,
    yielding as each finishes."""
    objects = [get_object(n, catalog=catalog) for n in names] if names else list(load_catalog(catalog).values())
    for obj in objects:
        yield hold_check(obj)


#: Folder of cached hold-check results of user objects, one JSON file per content hash.
HOLD_CACHE = paths.CACHE / "hold_checks"


def content_hash(obj: ObjectSpec) -> str:
    """Hash of everything that defines the object (not the file it came from), the robot
    model and this check's code: a cached result is reused only for the same check."""
    digest = hashlib.sha256(repr(replace(obj, file=None)).encode("utf-8"))
    for path in (paths.robot_mjcf(), paths.scene_mjcf(), Path(__file__)):
        digest.update(path.read_bytes())
    return digest.hexdigest()[:32]


def require_hold(obj: ObjectSpec) -> HoldCheckResult | None:
    """Refuse (``ConfigError``) a user object the robot cannot hold; the shipped
    catalogue is checked by the test suite and skipped (returns None). Results are
    cached in ``.cache/hold_checks`` by the object's content hash."""
    if is_catalogue_object(obj):
        return None
    cached = HOLD_CACHE / f"{content_hash(obj)}.json"
    result = None
    if cached.is_file():
        try:
            result = HoldCheckResult(**json.loads(cached.read_text()))
        except (ValueError, TypeError, OSError):
            result = None  # a damaged cache entry: check again
    if result is None:
        try:
            result = hold_check(obj)
        except SimulationError as err:
            raise ConfigError(f"the robot hold check failed: {err}", file=obj.file, entry=obj.name) from None
        HOLD_CACHE.mkdir(parents=True, exist_ok=True)
        temporary = cached.with_suffix(".tmp")
        temporary.write_text(json.dumps(asdict(result)))
        temporary.replace(cached)
    if not result.passed:
        raise ConfigError(
            f"the robot cannot hold it: moves {max(result.rest_position_error_mm, result.moving_position_error_mm):.2f} mm "
            f"/ {max(result.rest_angle_error_deg, result.moving_angle_error_deg):.2f}° in the hand (limits "
            f"{HoldCheckResult.POSITION_LIMIT_MM:g} mm, {HoldCheckResult.ANGLE_LIMIT_DEG:g}°), wrist load "
            f"{result.load_vs_weight_pct:.1f} % of its weight (limit ±{result.load_limit_pct:.1f} %); "
            "see `handover-sim objects --check`", file=obj.file, entry=obj.name)
    return result


def check_user_objects(refs: Iterable[str]) -> None:
    """``require_hold`` for each object (names or paths, see ``get_object``)."""
    for ref in refs:
        require_hold(get_object(ref))
