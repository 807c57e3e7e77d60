"""Rerun recordings of trials: one `.rrd` per trial, on the simulated-time timeline.

While the trial runs, `TrialRecorder` only copies numbers into preallocated numpy
arrays (no rerun call inside the 1 kHz loop); `finish` decides whether to keep the
trial and then builds rerun chunks column-wise (the `send_columns` layout) and writes
them to a temporary file that is renamed into place. Without a recorder the trial loop
does nothing extra.

What is recorded, at which rate (timeline ``sim_time``, a duration from the start):

- poses of every jointed body with a visual geom (robot links, gripper fingers,
  object, human hand and fingers) at 100 Hz: above the 60 Hz a viewer draws and ten
  samples per 10 Hz planner period, so probing strokes and a falling object look
  smooth; rigidly attached bodies (F/T mount, Franka Hand) are static children;
- wrist F/T wrench (sensor frame), and f and u as the policy saw them, at 500 Hz:
  every second 1 kHz step, 2.5 samples per 200 Hz contact-model sample and ~60 per
  time constant of the 50 1/s observer; 1 kHz would double the file (a 20 s trial
  is ~3.7 MB at 500 Hz) for noise, not for detail;
- r_d, r, TCP, the camera's hand estimate p, the gripper opening and the human's
  ground-truth contact force at the pose rate (positions move at planner speed);
- the contact model's weight means with their c-confidence intervals at 200 Hz
  (its update rate), each firmness check (50 Hz) with every target's feasibility
  and margin, or a baseline's release signal and threshold at 200 Hz;
- events at the step they happen: first contact, behaviour changes, release, drop,
  and the outcome at the end; the trial spec and outcome as text documents.

Entity tree: ``/world/{robot,gripper,object,human,scene}/<body>/<geom>``,
``/world/markers/*``, ``/forces/*``, ``/command/*``, ``/model/*``, ``/firmness/*``,
``/policy/*``, ``/truth/*``, ``/events/<kind>``, ``/trial/{spec,outcome}``. The viewer
layout (`blueprint`) is not stored in the files; ``handover-sim view`` supplies it.
"""
from __future__ import annotations

import logging
import math
import os
import re
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import mujoco
import numpy as np

from handover_sim.robot.model import FINGER_JOINTS

if TYPE_CHECKING:
    from handover_sim.trial.loop import Trial, TrialResult

__all__ = [
    "APPLICATION_ID",
    "POSITION_ENTITIES",
    "SIGNAL_ENTITIES",
    "POSE_RATE_HZ",
    "SIGNAL_RATE_HZ",
    "DIAGNOSTICS_RATE_HZ",
    "TIMELINE",
    "TrialRecorder",
    "blueprint",
    "recording_filename",
    "recording_path",
]

log = logging.getLogger(__name__)

APPLICATION_ID = "handover_sim"
TIMELINE = "sim_time"
#: Body poses (Hz); see the module docstring for why each rate.
POSE_RATE_HZ = 100.0
#: Forces and commands (Hz).
SIGNAL_RATE_HZ = 500.0
#: Policy diagnostics: contact model band, baseline signals; firmness checks on change (Hz).
DIAGNOSTICS_RATE_HZ = 200.0
#: Length of the observer-force arrow drawn at the TCP (m per N).
ARROW_M_PER_N = 0.02
#: MuJoCo geom group of visual geoms (menagerie convention).
VISUAL_GROUP = 2

Keep = Literal["all", "failed"]

# Column layouts of the two sample buffers.
_WRENCH, _F, _U = slice(0, 6), slice(6, 9), slice(9, 12)
_FAST_WIDTH = 12
_RD, _R, _TCP, _CAMERA, _OPENING, _HUMAN = slice(0, 3), slice(3, 6), slice(6, 9), slice(9, 12), 12, 13
_SLOW_WIDTH = 14

#: Time series at `SIGNAL_RATE_HZ`: entity → (buffer columns, series names).
SIGNAL_ENTITIES: dict[str, tuple[slice | int, list[str]]] = {
    "/forces/ft/force": (slice(0, 3), ["Fx", "Fy", "Fz"]),
    "/forces/ft/torque": (slice(3, 6), ["Tx", "Ty", "Tz"]),
    "/forces/observer": (_F, ["fx", "fy", "fz"]),
    "/command/u": (_U, ["ux", "uy", "uz"]),
}
#: Time series at `POSE_RATE_HZ` (positions change slowly under the 10 Hz planner).
POSITION_ENTITIES: dict[str, tuple[slice | int, list[str]]] = {
    "/command/r_d": (_RD, ["x", "y", "z"]),
    "/command/r": (_R, ["x", "y", "z"]),
    "/command/tcp": (_TCP, ["x", "y", "z"]),
    "/command/camera_p": (_CAMERA, ["x", "y", "z"]),
    "/truth/gripper_opening_m": (_OPENING, ["opening"]),
    "/truth/human_contact_n": (_HUMAN, ["palm + thumb + fingers"]),
}


def recording_filename(trial_id: str) -> str:
    """A filesystem-safe file name for a trial id: ``P01/mug/force_thr`` → ``P01__mug__force_thr.rrd``."""
    safe = re.sub(r"[^A-Za-z0-9._-]", "_", trial_id.replace("/", "__")).strip(".")
    return f"{safe or 'trial'}.rrd"


def recording_path(directory: str | Path, trial_id: str) -> Path:
    """Where a trial's recording lives in a recordings folder."""
    return Path(directory) / recording_filename(trial_id)


@dataclass(frozen=True)
class _Geom:
    """One shape to draw, in its body's frame."""

    name: str
    kind: int
    size: np.ndarray
    pos: np.ndarray
    quat_wxyz: np.ndarray
    rgba: np.ndarray
    mesh: tuple[np.ndarray, np.ndarray] | None


@dataclass(frozen=True)
class _Body:
    """A drawn body: entity path, shapes, and how it is placed.

    ``mode``: "world" (welded to the world: one static world pose), "attached" (no joint
    to its drawn parent: a static pose below the parent's entity) or "moving" (a world
    pose per sample).
    """

    id: int
    path: str
    geoms: tuple[_Geom, ...]
    mode: Literal["world", "attached", "moving"]


class _Buffer:
    """Rows of a fixed width, preallocated, doubled if a trial outlives the estimate."""

    __slots__ = ("data", "n")

    def __init__(self, rows: int, shape: tuple[int, ...]) -> None:
        self.data = np.empty((max(rows, 1), *shape))
        self.n = 0

    def next_row(self) -> np.ndarray:
        if self.n == len(self.data):
            self.data = np.concatenate([self.data, np.empty_like(self.data)])
        row = self.data[self.n]
        self.n += 1
        return row

    @property
    def rows(self) -> np.ndarray:
        return self.data[: self.n]


class TrialRecorder:
    """Buffers a trial while it runs and writes it as one `.rrd` at `finish`.

    ``directory``: recordings folder (the file is named by `recording_filename`), or
    ``path`` for an explicit file. ``keep="failed"`` writes only trials whose outcome is
    not ``success``. After `finish`, `written` is the file (or None) and `write_time_s`
    the time spent writing it.
    """

    def __init__(self, directory: str | Path | None = None, *, keep: Keep = "all",
                 path: str | Path | None = None) -> None:
        if (directory is None) == (path is None):
            raise ValueError("give exactly one of a recordings directory or a file path")
        if keep not in ("all", "failed"):
            raise ValueError(f"keep must be 'all' or 'failed', got {keep!r}")
        self.directory = None if directory is None else Path(directory)
        self.path = None if path is None else Path(path)
        self.keep: Keep = keep
        self.written: Path | None = None
        self.write_time_s = 0.0
        self._started = False
        self._bodies: tuple[_Body, ...] = ()
        self._events: list[tuple[float, str, str]] = []

    @classmethod
    def to_file(cls, path: str | Path) -> "TrialRecorder":
        """Record one trial, whatever its outcome, to ``path`` (`.rrd`)."""
        return cls(path=path, keep="all")

    # ------------------------------------------------------------ trial hooks
    def start(self, trial: "Trial") -> None:
        model, data = trial.model, trial.data
        dt = float(model.opt.timestep)
        self._dt_ns = round(dt * 1e9)
        self._pose_every = max(1, round(1.0 / (POSE_RATE_HZ * dt)))
        self._signal_every = max(1, round(1.0 / (SIGNAL_RATE_HZ * dt)))
        self._diag_every = max(1, round(1.0 / (DIAGNOSTICS_RATE_HZ * dt)))
        settings = trial.settings
        steps = math.ceil((settings.max_duration_s + settings.settle_after_release_s) / dt) + 2
        self._bodies = _drawn_bodies(model, trial.object_id)
        self._fixed_poses = {b.id: (data.xpos[b.id].copy(), data.xquat[b.id].copy()) if b.mode == "world"
                             else (model.body_pos[b.id].copy(), model.body_quat[b.id].copy())
                             for b in self._bodies if b.mode != "moving"}
        moving = [b.id for b in self._bodies if b.mode == "moving"]
        self._moving = np.array(moving, dtype=int)
        self._pose_t = _Buffer(steps // self._pose_every + 2, (1,))
        self._positions = _Buffer(steps // self._pose_every + 2, (len(moving), 3))
        self._quats = _Buffer(steps // self._pose_every + 2, (len(moving), 4))
        self._slow = _Buffer(steps // self._pose_every + 2, (_SLOW_WIDTH,))
        self._signal_t = _Buffer(steps // self._signal_every + 2, (1,))
        self._signals = _Buffer(steps // self._signal_every + 2, (_FAST_WIDTH,))
        self._diag_t = _Buffer(steps // self._diag_every + 2, (1,))
        self._diag = _Buffer(steps // self._diag_every + 2, (5,))
        self._diag_kind: str | None = None
        self._firmness: list[tuple[float, Any]] = []
        self._last_firmness: Any = None
        self._events: list[tuple[float, str, str]] = []
        self._dropped = False
        self._finger_qpos = np.array([model.jnt_qposadr[model.joint(j).id] for j in FINGER_JOINTS])
        config = getattr(trial.policy, "config", None)
        self._confidence = getattr(config, "confidence", None)
        self._step = 0
        self._started = True
        self._record_pose(trial, 0.0)

    def step(self, trial: "Trial") -> None:
        self._step = k = self._step + 1
        t = trial.time_s
        if k % self._signal_every == 0:
            self._record_signals(trial, t)
        if k % self._pose_every == 0:
            self._record_pose(trial, t)
        if (k % self._diag_every == 0 or k == 1) and trial.release_time_s is None:
            self._record_diagnostics(trial, t)
        if not self._dropped and trial.release_time_s is not None and trial.drop.dropped:
            self._dropped = True
            self._events.append((t, "drop", f"object dropped: {trial.drop.reason}"))

    def event(self, trial: "Trial", name: str) -> None:
        t = trial.time_s
        if name.startswith("behaviour:"):
            behaviour = name.split(":", 1)[1]
            self._events.append((t, "behaviour", f"behaviour → {behaviour} ({trial.agent.phase_name})"))
        elif name == "release":
            firmness = trial.policy.diagnostics().get("firmness")
            if firmness is not None and firmness is not self._last_firmness:
                # The check that decided the release ran in this step, before `step` sees it.
                self._last_firmness = firmness
                self._firmness.append((t, firmness))
            detail = f" (firmness margins {_margins_text(firmness)})" if firmness is not None else ""
            self._events.append((t, "release", f"robot releases the object{detail}"))
        else:
            self._events.append((t, name, name.replace("_", " ")))

    def finish(self, trial: "Trial", result: "TrialResult") -> None:
        if self.keep == "failed" and result.outcome == "success":
            return
        if self._started and self._step % self._pose_every:
            self._record_pose(trial, trial.time_s)  # the final state, e.g. where the object came to rest
        target = self.path or recording_path(self.directory, trial.spec.trial_id)
        wall = time.perf_counter()
        _atomic_rrd(target, lambda out: self._write(out, trial, result), trial)
        self.write_time_s = time.perf_counter() - wall
        self.written = target
        log.debug("recorded %s to %s (%.0f kB)", trial.spec.trial_id, target, target.stat().st_size / 1e3)

    # -------------------------------------------------------------- buffering
    def _record_pose(self, trial: "Trial", t: float) -> None:
        data, controller = trial.data, trial.rig.controller
        self._pose_t.next_row()[0] = t
        np.take(data.xpos, self._moving, axis=0, out=self._positions.next_row())
        np.take(data.xquat, self._moving, axis=0, out=self._quats.next_row())
        row = self._slow.next_row()
        row[_RD] = controller.target
        row[_R] = controller.reference
        row[_TCP] = trial.rig.state.position
        obs = trial.observation
        row[_CAMERA] = obs.hand_position_m if obs is not None else math.nan
        row[_OPENING] = data.qpos[self._finger_qpos].sum()
        sense = trial.sense
        row[_HUMAN] = sense.palm_n + sense.thumb_n + sense.finger_n if sense is not None else 0.0

    def _record_signals(self, trial: "Trial", t: float) -> None:
        # f and u as the policy saw them this step (its Observation), the F/T as just read.
        obs = trial.observation
        self._signal_t.next_row()[0] = t
        row = self._signals.next_row()
        row[_WRENCH] = trial.rig.ft.wrench
        row[_F] = obs.force_n
        row[_U] = obs.desired_velocity_mps

    def _record_diagnostics(self, trial: "Trial", t: float) -> None:
        diag = trial.policy.diagnostics()
        if "model_mean" in diag:
            self._diag_kind = "model"
            mean, cov = diag["model_mean"], diag["model_cov"]
            values = (mean[0], mean[1], cov[0, 0], cov[0, 1], cov[1, 1])
        elif "release_signal_n" in diag:
            self._diag_kind = "threshold"
            values = (diag["release_signal_n"], diag.get("release_threshold_n", math.nan), 0.0, 0.0, 0.0)
        else:
            values = None
        if values is not None:
            self._diag_t.next_row()[0] = t
            self._diag.next_row()[:] = values
        firmness = diag.get("firmness")
        if firmness is not None and firmness is not self._last_firmness:
            self._last_firmness = firmness
            self._firmness.append((t, firmness))

    # ---------------------------------------------------------------- writing
    def _write(self, out: "_Chunks", trial: "Trial", result: "TrialResult") -> None:
        import rerun as rr

        out.static("/trial/spec", rr.TextDocument(_spec_markdown(trial), media_type="text/markdown"))
        out.static("/trial/outcome", rr.TextDocument(_outcome_markdown(trial, result), media_type="text/markdown"))
        if not self._started:
            # The trial failed in its setup (e.g. the grasp diverged): only text was recorded.
            self._write_events(out, result)
            return
        out.static("/world", rr.ViewCoordinates.RIGHT_HAND_Z_UP)
        for body in self._bodies:
            for geom in body.geoms:
                _log_geom(out, f"{body.path}/{geom.name}", geom)
            if body.mode != "moving":
                pos, quat = self._fixed_poses[body.id]
                out.static(body.path, rr.Transform3D(translation=pos, quaternion=_xyzw(quat)))
        self._write_poses(out)
        self._write_signals(out)
        self._write_diagnostics(out)
        self._write_events(out, result)

    def _time(self, seconds: np.ndarray) -> list[Any]:
        """A ``sim_time`` index column, snapped to whole steps (no float truncation of ns)."""
        import rerun as rr

        steps = np.round(np.asarray(seconds) * 1e9 / self._dt_ns).astype(np.int64)
        return [rr.TimeColumn(TIMELINE, duration=(steps * self._dt_ns).astype("timedelta64[ns]"))]

    def _write_poses(self, out: "_Chunks") -> None:
        import rerun as rr

        index = self._time(self._pose_t.rows[:, 0])
        positions, quats = self._positions.rows, self._quats.rows
        moving = [b for b in self._bodies if b.mode == "moving"]
        for i, body in enumerate(moving):
            out.columns(body.path, index, rr.Transform3D.columns(
                translation=positions[:, i], quaternion=_xyzw(quats[:, i])))

    def _write_signals(self, out: "_Chunks") -> None:
        import rerun as rr

        for buffer, times, entities in ((self._signals, self._signal_t, SIGNAL_ENTITIES),
                                        (self._slow, self._pose_t, POSITION_ENTITIES)):
            index = self._time(times.rows[:, 0])
            for path, (columns, names) in entities.items():
                out.static(path, rr.SeriesLines(names=names))
                out.columns(path, index, rr.Scalars.columns(scalars=buffer.rows[:, columns]))
        # 3-D markers at the pose rate: r_d, the camera's hand estimate p, and the observer
        # force f as an arrow at the TCP (f from the nearest earlier signal sample).
        index = self._time(self._pose_t.rows[:, 0])
        slow = self._slow.rows
        ones = np.ones(len(slow), dtype=int)
        f = np.vstack([np.zeros((1, 3)), self._signals.rows[:, _F]])
        f_at_pose = f[np.searchsorted(self._signal_t.rows[:, 0], self._pose_t.rows[:, 0], side="right")]
        out.static("/world/markers/r_d", rr.Points3D.from_fields(radii=0.006, colors=[255, 140, 0]))
        out.columns("/world/markers/r_d", index, rr.Points3D.columns(positions=slow[:, _RD]).partition(ones))
        out.static("/world/markers/camera_p", rr.Points3D.from_fields(radii=0.008, colors=[40, 160, 40]))
        out.columns("/world/markers/camera_p", index,
                    rr.Points3D.columns(positions=np.nan_to_num(slow[:, _CAMERA])).partition(ones))
        out.static("/world/markers/observer_force", rr.Arrows3D.from_fields(colors=[220, 30, 30]))
        out.columns("/world/markers/observer_force", index, rr.Arrows3D.columns(
            origins=slow[:, _TCP], vectors=f_at_pose * ARROW_M_PER_N).partition(ones))

    def _write_diagnostics(self, out: "_Chunks") -> None:
        import rerun as rr

        if self._diag.n and self._diag_kind == "model":
            from handover_sim.policy.active_sensing.firmness import chi2_quantile

            index = self._time(self._diag_t.rows[:, 0])
            d = self._diag.rows
            chi2 = chi2_quantile(self._confidence) if self._confidence else math.nan
            pct = f"{100 * self._confidence:g} %" if self._confidence else "c"
            for path, mean, var in (("/model/w_up", d[:, 0], d[:, 2]), ("/model/w_down", d[:, 1], d[:, 4])):
                half = np.sqrt(chi2 * np.maximum(var, 0.0))
                out.static(path, rr.SeriesLines(names=[f"lower ({pct})", "mean", f"upper ({pct})"],
                                                widths=[1.0, 2.0, 1.0]))
                out.columns(path, index, rr.Scalars.columns(
                    scalars=np.column_stack([mean - half, mean, mean + half])))
        elif self._diag.n and self._diag_kind == "threshold":
            index = self._time(self._diag_t.rows[:, 0])
            d = self._diag.rows
            out.static("/policy/release", rr.SeriesLines(names=["signal", "threshold"]))
            out.columns("/policy/release", index, rr.Scalars.columns(scalars=d[:, :2]))
        if self._firmness:
            times = np.array([t for t, _ in self._firmness])
            index = self._time(times)
            results = [f for _, f in self._firmness]
            names = _target_names(results[0])
            margins = np.array([[t.margin_n for t in f.targets] for f in results])
            feasible = np.array([[float(t.feasible) for t in f.targets] for f in results])
            out.static("/firmness/margin_n", rr.SeriesLines(names=names))
            out.columns("/firmness/margin_n", index, rr.Scalars.columns(scalars=margins))
            out.static("/firmness/feasible", rr.SeriesPoints(names=names, marker_sizes=3.0))
            out.columns("/firmness/feasible", index, rr.Scalars.columns(scalars=feasible))
            out.columns("/firmness/firm", index, rr.Scalars.columns(
                scalars=np.array([float(f.firm) for f in results])))

    def _write_events(self, out: "_Chunks", result: "TrialResult") -> None:
        import rerun as rr

        levels = {"release": rr.TextLogLevel.WARN, "drop": rr.TextLogLevel.ERROR}
        for t, kind, text in self._events:
            out.at(f"/events/{kind}", t, rr.TextLog(text, level=levels.get(kind, rr.TextLogLevel.INFO)))
        level = rr.TextLogLevel.INFO if result.outcome == "success" else rr.TextLogLevel.ERROR
        out.at("/events/outcome", result.end_time_s,
               rr.TextLog(f"{result.outcome}: {result.reason}".rstrip(": "), level=level))


# ------------------------------------------------------------------ helpers
def _drawn_bodies(model: mujoco.MjModel, object_id: int) -> tuple[_Body, ...]:
    """Bodies with visual geoms (collision geoms where a body has none), with entity paths.

    A body without joints below a drawn moving body (F/T mount, plate, Franka Hand on
    link 7) becomes a child entity with a static pose, so only jointed bodies carry
    poses over time.
    """
    finger_bodies = {int(model.jnt_bodyid[model.joint(j).id]) for j in FINGER_JOINTS}
    by_body: dict[int, list[int]] = {}
    for g in range(model.ngeom):
        if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE:
            continue
        by_body.setdefault(int(model.geom_bodyid[g]), []).append(g)
    drawn: dict[int, _Body] = {}
    for body, geoms in sorted(by_body.items()):  # parents have lower ids than children
        visual = [g for g in geoms if model.geom_group[g] == VISUAL_GROUP] or geoms
        name = model.body(body).name or f"body{body}"
        parent = int(model.body_parentid[body])
        if body == 0:
            group, name = "scene", "world"
        elif body == object_id or _is_below(model, body, object_id):
            group = "object"
        elif name.startswith("human_"):
            group, name = "human", name.removeprefix("human_")
        elif body in finger_bodies:
            group = "gripper"
        else:
            group = "robot"
        if body == 0:
            path, mode = "/world/scene", "world"
        elif body == object_id:
            path, mode = "/world/object", "moving"
        elif model.body_weldid[body] == 0 and model.body_mocapid[body] < 0:
            path, mode = f"/world/{group}/{_safe_part(name)}", "world"
        elif model.body_jntnum[body] == 0 and model.body_mocapid[body] < 0 and parent in drawn:
            path, mode = f"{drawn[parent].path}/{_safe_part(name)}", "attached"
        else:
            path, mode = f"/world/{group}/{_safe_part(name)}", "moving"
        drawn[body] = _Body(body, path, tuple(_geom(model, g) for g in visual), mode)
    return tuple(drawn.values())


def _is_below(model: mujoco.MjModel, body: int, root: int) -> bool:
    while body > 0:
        if body == root:
            return True
        body = int(model.body_parentid[body])
    return False


def _geom(model: mujoco.MjModel, g: int) -> _Geom:
    rgba = model.geom_rgba[g].copy()
    if model.geom_matid[g] >= 0:
        rgba = model.mat_rgba[model.geom_matid[g]].copy()
    mesh = None
    if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH:
        m = model.geom_dataid[g]
        v0, nv = model.mesh_vertadr[m], model.mesh_vertnum[m]
        f0, nf = model.mesh_faceadr[m], model.mesh_facenum[m]
        mesh = (model.mesh_vert[v0:v0 + nv].copy(), model.mesh_face[f0:f0 + nf].copy())
    name = model.geom(g).name or f"geom{g}"
    return _Geom(_safe_part(name), int(model.geom_type[g]), model.geom_size[g].copy(), model.geom_pos[g].copy(),
                 model.geom_quat[g].copy(), rgba, mesh)


def _log_geom(out: "_Chunks", path: str, geom: _Geom) -> None:
    """A MuJoCo geom as the matching rerun primitive, placed by a static transform."""
    import rerun as rr

    color = np.clip(np.round(geom.rgba * 255), 0, 255).astype(np.uint8)
    s = geom.size
    kinds = mujoco.mjtGeom
    if geom.kind == kinds.mjGEOM_BOX:
        shape = rr.Boxes3D(half_sizes=[s], colors=[color], fill_mode="solid")
    elif geom.kind == kinds.mjGEOM_SPHERE:
        shape = rr.Ellipsoids3D(half_sizes=[[s[0]] * 3], colors=[color], fill_mode="solid")
    elif geom.kind == kinds.mjGEOM_ELLIPSOID:
        shape = rr.Ellipsoids3D(half_sizes=[s], colors=[color], fill_mode="solid")
    elif geom.kind == kinds.mjGEOM_CAPSULE:
        # rerun's capsule runs from the origin along +z; MuJoCo's is centred (half-length s[1]).
        shape = rr.Capsules3D(lengths=[2 * s[1]], radii=[s[0]], translations=[[0, 0, -s[1]]], colors=[color])
    elif geom.kind == kinds.mjGEOM_CYLINDER:
        shape = rr.Cylinders3D(lengths=[2 * s[1]], radii=[s[0]], colors=[color], fill_mode="solid")
    elif geom.kind == kinds.mjGEOM_MESH and geom.mesh is not None:
        vertices, faces = geom.mesh
        shape = rr.Mesh3D(vertex_positions=vertices, triangle_indices=faces,
                          vertex_normals=_vertex_normals(vertices, faces), albedo_factor=color)
    else:
        return
    out.static(path, shape)
    out.static(path, rr.Transform3D(translation=geom.pos, quaternion=_xyzw(geom.quat_wxyz)))


def _vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Area-weighted vertex normals (so rerun shades the mesh)."""
    v = vertices[faces]
    face_n = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
    normals = np.zeros_like(vertices)
    for i in range(3):
        np.add.at(normals, faces[:, i], face_n)
    return normals / np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)


def _xyzw(quat_wxyz: np.ndarray) -> np.ndarray:
    """MuJoCo quaternions are (w, x, y, z); rerun's are (x, y, z, w)."""
    return np.roll(np.asarray(quat_wxyz, dtype=float), -1, axis=-1)


def _safe_part(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_-]", "_", name)


def _target_names(firmness: Any) -> list[str]:
    """Series names of the firmness targets, in the check's order {share of L, +f, −f}."""
    return [f"{'load share ' if i == 0 else ''}{t.target_n:+.2f} N" for i, t in enumerate(firmness.targets)]


def _margins_text(firmness: Any) -> str:
    return ", ".join(f"{t.target_n:+.2f} N: {t.margin_n:+.3f}" for t in firmness.targets)


def _spec_markdown(trial: "Trial") -> str:
    spec = trial.spec
    rows = [(k, v) for k, v in spec.to_row().items()]
    rows += [("object mass (kg)", trial.object.mass_kg), ("max duration (s)", trial.settings.max_duration_s),
             ("load L (N)", getattr(trial, "load_n", math.nan))]
    table = "\n".join(f"| {k} | {v} |" for k, v in rows)
    return f"# Trial {spec.trial_id}\n\n| field | value |\n|---|---|\n{table}\n"


def _outcome_markdown(trial: "Trial", result: "TrialResult") -> str:
    keys = ("outcome", "reason", "released", "firm", "dropped", "intervention", "first_contact_time_s",
            "release_time_s", "handover_time_s", "end_time_s", "peak_force_n", "peak_lateral_force_n",
            "squeeze_at_release_n", "capacity_at_release_n")
    row = result.to_row()
    table = "\n".join(f"| {k} | {row[k]} |" for k in keys)
    behaviours = " → ".join(result.behaviours)
    return (f"# {result.outcome}\n\n{result.reason}\n\n| field | value |\n|---|---|\n{table}\n\n"
            f"Behaviours: {behaviours}\n")


def blueprint() -> Any:
    """The viewer layout for trial recordings: scene and events, the time series, the text.

    Kept out of the `.rrd` files (a rerun blueprint is logged through an SDK stream, whose
    threads live until the process ends); `handover-sim view` hands it to the viewer.
    """
    import rerun.blueprint as rrb

    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(rrb.Spatial3DView(name="scene", origin="/world"),
                         rrb.TextLogView(name="events", origin="/events"), row_shares=[3, 1]),
            rrb.Vertical(
                rrb.TimeSeriesView(name="F/T and observer force (N, N·m)", origin="/forces"),
                rrb.TimeSeriesView(name="contact-model weights, c-interval (N·s/m)", origin="/model"),
                rrb.TimeSeriesView(name="firmness margins (N)", origin="/firmness/margin_n"),
                rrb.TimeSeriesView(name="u (m/s)", origin="/command/u"),
                rrb.TimeSeriesView(name="policy signal / ground truth", contents=["/policy/**", "/truth/**"]),
            ),
            rrb.Vertical(rrb.TextDocumentView(name="outcome", origin="/trial/outcome"),
                         rrb.TextDocumentView(name="spec", origin="/trial/spec")),
            column_shares=[3, 3, 1],
        ),
        collapse_panels=False,
    )


class _Chunks:
    """Collects a recording as rerun chunks, written in one go by `_atomic_rrd`.

    The chunk API instead of a `RecordingStream`: a stream's batcher threads are never
    released in Python (rerun issue #2116), so hundreds of recorded trials per worker
    would pile up sleeping threads; chunks are written synchronously.
    """

    def __init__(self, dt_ns: int) -> None:
        self.chunks: list[Any] = []
        self.dt_ns = dt_ns

    def static(self, path: str, archetype: Any) -> None:
        from rerun.chunk import Chunk

        self.chunks.append(Chunk.from_columns(path, [], _one_row(archetype)))

    def columns(self, path: str, indexes: list[Any], columns: Any) -> None:
        from rerun.chunk import Chunk

        self.chunks.append(Chunk.from_columns(path, indexes, columns))

    def at(self, path: str, t_s: float, archetype: Any) -> None:
        import rerun as rr
        from rerun.chunk import Chunk

        ns = np.array([round(t_s * 1e9 / self.dt_ns) * self.dt_ns], dtype=np.int64).astype("timedelta64[ns]")
        self.chunks.append(Chunk.from_columns(path, [rr.TimeColumn(TIMELINE, duration=ns)], _one_row(archetype)))


def _one_row(archetype: Any) -> list[Any]:
    """An archetype's component batches as one row each (all instances in that row)."""
    return [batch.partition([len(batch.as_arrow_array())]) for batch in archetype.as_component_batches()]


def _atomic_rrd(target: Path, write, trial: "Trial") -> None:
    """Write a recording to a temporary file beside ``target``, then rename it into place."""
    import rerun as rr
    from rerun.chunk import LazyChunkStream

    out = _Chunks(round(trial.model.opt.timestep * 1e9))
    spec = trial.spec
    out.static(rr.RECORDING_PROPERTIES_PATH, rr.archetypes.RecordingInfo(name=spec.trial_id))
    write(out)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    os.close(fd)
    try:
        LazyChunkStream.from_iter(out.chunks).write_rrd(
            tmp, application_id=APPLICATION_ID, recording_id=f"{spec.experiment}:{spec.trial_id}:{spec.seed}")
        os.chmod(tmp, 0o644)  # mkstemp's 0600 would hide recordings from the rest of a team
        os.replace(tmp, target)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


# ---------------------------------------------------------------- benchmark
def bench(args: Any) -> int:
    """``handover-sim bench recording``: one trial run with recording off and on, interleaved.

    The trial is X01 / toothbrush / active_sensing with the lateral-push behaviour (no
    release, so every run lasts the full ``--seconds``). "on" buffers every step and
    writes the `.rrd` at the end (`keep="all"`); the write is also timed on its own.
    """
    import statistics
    from dataclasses import replace

    from handover_sim.experiment.protocol import TrialSettings, TrialSpec
    from handover_sim.trial.loop import Trial

    seconds = float(args.seconds or 20.0)
    rounds = 3
    spec = TrialSpec(trial_id="bench/toothbrush/active_sensing", experiment="bench", participant="X01",
                     population="pilot", object="toothbrush", method="active_sensing", session_order=0,
                     plan_index=0, seed=0, behaviour="lateral_push",
                     settings=replace(TrialSettings(), max_duration_s=seconds))
    wall = time.perf_counter()
    import rerun  # noqa: F401  (a one-off per process, reported apart from the per-trial cost)

    import_s = time.perf_counter() - wall
    off, on, writes, sizes, buffering = [], [], [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(rounds):
            for mode in ("off", "on"):
                trial = Trial(spec)
                recorder = None
                if mode == "on":
                    recorder = TrialRecorder.to_file(Path(tmp) / f"{i}.rrd")
                    recorder.step = _timed(recorder.step, spent_in_step := [0.0])
                start = time.perf_counter()
                result = trial.run(recorder)
                spent = time.perf_counter() - start
                if recorder is None:
                    off.append(spent)
                    continue
                on.append(spent)
                writes.append(recorder.write_time_s)
                sizes.append(recorder.written.stat().st_size)
                buffering.append(spent_in_step[0] / round(result.sim_time_s / trial.rig.dt))
    t_off, t_on = statistics.median(off), statistics.median(on)
    size_mb = statistics.median(sizes) / 1e6
    per_step = statistics.median(buffering)
    step_s = t_off / (seconds / trial.rig.dt)
    print(f"recording cost per trial: {spec.trial_id}, {seconds:g} s simulated ({spec.behaviour}), "
          f"median of {rounds} interleaved runs")
    print(f"  recording off          {t_off:8.2f} s   (real-time factor {seconds / t_off:5.2f})")
    print(f"  recording on           {t_on:8.2f} s   (real-time factor {seconds / t_on:5.2f}), "
          f"{100 * (t_on - t_off) / t_off:+.1f} % (machine noise included)")
    print(f"    buffering, timed     {1e6 * per_step:8.2f} µs per 1 kHz step = {100 * per_step / step_s:.1f} % of "
          f"a {1e6 * step_s:.0f} µs step ({per_step * seconds / trial.rig.dt:.3f} s per trial)")
    print(f"    writing the .rrd     {statistics.median(writes):8.3f} s")
    print(f"  file size              {size_mb:8.2f} MB  ({size_mb / seconds:.2f} MB per simulated s)")
    print(f"  one-off rerun import   {import_s:8.3f} s per process")
    return 0


def _timed(fn: Any, total: list[float]) -> Any:
    """``fn`` wrapped to add its wall time to ``total[0]``."""

    def timed(*args: Any) -> None:
        start = time.perf_counter()
        fn(*args)
        total[0] += time.perf_counter() - start

    return timed
