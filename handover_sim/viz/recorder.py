"""Rerun recordings of trials: one `.rrd` per trial, on the simulated-time timeline.

`TrialRecorder` consumes the trial's frames (`handover_sim.trial.frame`) and only copies
numbers into preallocated numpy arrays while the trial runs (no rerun call inside the
1 kHz loop); `finish` decides whether to keep the trial and then builds rerun chunks
column-wise (the `send_columns` layout) and writes them atomically (`viz.rrd`).

What is recorded, at which rate (timeline ``sim_time``, a duration from the start):

- poses of every jointed body with a visual geom (robot links, gripper fingers,
  object, human hand and fingers) at 100 Hz: above the 60 Hz a viewer draws and ten
  samples per 10 Hz planner period, so probing strokes and a falling object look
  smooth; rigidly attached bodies (F/T mount, Franka Hand) are static children
  (`viz.shapes`);
- wrist F/T wrench (sensor frame), and f and u as the policy saw them, at 500 Hz:
  every second 1 kHz step, 2.5 samples per 200 Hz contact-model sample and ~60 per
  time constant of the 50 1/s observer; 1 kHz would double the file (a 20 s trial
  is ~3.7 MB at 500 Hz) for noise, not for detail;
- r_d, r, TCP, the camera's hand estimate p, the gripper opening and the human's
  ground-truth contact force at the pose rate (positions move at planner speed);
- the policy's diagnostics (`viz.diagnostics`): its numeric fields at 200 Hz, for
  ActiveSensing also the contact model's band and every firmness check;
- events at the step they happen: first contact, behaviour changes, release, drop,
  and the outcome at the end; the trial spec and outcome as text documents.

Entity tree: ``/world/{robot,gripper,object,human,scene}/<body>/<geom>``,
``/world/markers/*``, ``/forces/*``, ``/command/*``, ``/model/*``, ``/firmness/*``,
``/policy/*``, ``/truth/*``, ``/events/<kind>``, ``/trial/{spec,outcome}``. The viewer
layout (`viz.blueprint`) is not stored in the files; ``handover-sim view`` supplies it.
"""
from __future__ import annotations

import logging
import math
import time
from pathlib import Path
from typing import Literal

import numpy as np

from handover_sim.policy.active_sensing.policy import ActiveSensingDiagnostics
from handover_sim.trial.frame import StepFrame, TrialInfo
from handover_sim.trial.result import TrialResult
from handover_sim.viz.diagnostics import DIAGNOSTICS_RATE_HZ, DiagnosticsTrack, Rows, margins_text
from handover_sim.viz.rrd import Chunks, recording_path, write_rrd
from handover_sim.viz.shapes import Body, drawn_bodies, log_geom, xyzw

__all__ = ["POSE_RATE_HZ", "POSITION_ENTITIES", "SIGNAL_ENTITIES", "SIGNAL_RATE_HZ", "TrialRecorder"]

log = logging.getLogger(__name__)

#: Body poses (Hz); see the module docstring for why each rate.
POSE_RATE_HZ = 100.0
#: Forces and commands (Hz).
SIGNAL_RATE_HZ = 500.0
#: Length of the observer-force arrow drawn at the TCP (m per N).
ARROW_M_PER_N = 0.02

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


class TrialRecorder:
    """Buffers a trial's frames while it runs and writes it as one `.rrd` at `finish`.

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
        self._bodies: tuple[Body, ...] = ()
        self._events: list[tuple[float, str, str]] = []
        self._last: StepFrame | None = None

    @classmethod
    def to_file(cls, path: str | Path) -> "TrialRecorder":
        """Record one trial, whatever its outcome, to ``path`` (`.rrd`)."""
        return cls(path=path, keep="all")

    # ------------------------------------------------------------ trial hooks
    def start(self, info: TrialInfo, frame: StepFrame) -> None:
        model, dt = info.model, info.dt
        self._pose_every = max(1, round(1.0 / (POSE_RATE_HZ * dt)))
        self._signal_every = max(1, round(1.0 / (SIGNAL_RATE_HZ * dt)))
        self._diag_every = max(1, round(1.0 / (DIAGNOSTICS_RATE_HZ * dt)))
        settings = info.settings
        steps = math.ceil((settings.max_duration_s + settings.settle_after_release_s) / dt) + 2
        self._bodies = drawn_bodies(model, info.object_body)
        self._fixed_poses = {b.id: (frame.body_xpos[b.id].copy(), frame.body_xquat[b.id].copy())
                             if b.mode == "world" else (model.body_pos[b.id].copy(), model.body_quat[b.id].copy())
                             for b in self._bodies if b.mode != "moving"}
        moving = [b.id for b in self._bodies if b.mode == "moving"]
        self._moving = np.array(moving, dtype=int)
        poses = steps // self._pose_every + 2
        self._pose_t = Rows(poses, (1,))
        self._positions = Rows(poses, (len(moving), 3))
        self._quats = Rows(poses, (len(moving), 4))
        self._slow = Rows(poses, (_SLOW_WIDTH,))
        self._signal_t = Rows(steps // self._signal_every + 2, (1,))
        self._signals = Rows(steps // self._signal_every + 2, (_FAST_WIDTH,))
        self._diagnostics = DiagnosticsTrack(steps // self._diag_every + 2)
        self._events = []
        self._dropped = False
        self._started = True
        self._last = frame
        self._record_pose(frame)

    def wants(self, step: int) -> bool:
        """The steps whose frames this recorder reads (the trial builds no other frame,
        but those with events and the last)."""
        return step % self._signal_every == 0 or step % self._pose_every == 0 or step % self._diag_every == 0

    def step(self, frame: StepFrame) -> None:
        k, t = frame.step, frame.time_s
        self._last = frame
        if k % self._signal_every == 0:
            self._record_signals(frame)
        if k % self._pose_every == 0:
            self._record_pose(frame)
        if frame.diagnostics is not None:
            # The series until the release; every firmness check, the releasing one included.
            self._diagnostics.sample(t, frame.diagnostics,
                                     series=(k % self._diag_every == 0 or k == 1) and not frame.released)
        for name in frame.events:
            self._event(frame, name)
        if not self._dropped and frame.released and frame.truth.dropped:
            self._dropped = True
            self._events.append((t, "drop", f"object dropped: {frame.truth.drop_reason}"))

    def _event(self, frame: StepFrame, name: str) -> None:
        t = frame.time_s
        if name.startswith("behaviour:"):
            behaviour = name.split(":", 1)[1]
            self._events.append((t, "behaviour", f"behaviour → {behaviour} ({frame.truth.phase})"))
        elif name == "release":
            diag = frame.diagnostics
            firmness = diag.firmness if isinstance(diag, ActiveSensingDiagnostics) else None
            detail = f" (firmness margins {margins_text(firmness)})" if firmness is not None else ""
            self._events.append((t, "release", f"robot releases the object{detail}"))
        else:
            self._events.append((t, name, name.replace("_", " ")))

    def finish(self, info: TrialInfo, result: TrialResult) -> None:
        if self.keep == "failed" and result.outcome == "success":
            return
        last = self._last
        if self._started and last is not None and last.step % self._pose_every:
            self._record_pose(last)  # the final state, e.g. where the object came to rest
        spec = info.spec
        target = self.path or recording_path(self.directory, spec.trial_id)
        wall = time.perf_counter()
        write_rrd(target, lambda out: self._write(out, info, result), dt_s=info.dt, name=spec.trial_id,
                  recording_id=f"{spec.experiment}:{spec.trial_id}:{spec.seed}")
        self.write_time_s = time.perf_counter() - wall
        self.written = target
        log.debug("recorded %s to %s (%.0f kB)", spec.trial_id, target, target.stat().st_size / 1e3)

    # -------------------------------------------------------------- buffering
    def _record_pose(self, frame: StepFrame) -> None:
        robot = frame.robot
        self._pose_t.next_row()[0] = frame.time_s
        np.take(frame.body_xpos, self._moving, axis=0, out=self._positions.next_row())
        np.take(frame.body_xquat, self._moving, axis=0, out=self._quats.next_row())
        row = self._slow.next_row()
        row[_RD] = robot.target_m
        row[_R] = robot.reference_m
        row[_TCP] = robot.tcp_m
        row[_CAMERA] = frame.observation.hand_position_m
        row[_OPENING] = robot.gripper_opening_m
        row[_HUMAN] = frame.truth.human_contact_n

    def _record_signals(self, frame: StepFrame) -> None:
        # f and u as the policy saw them this step (its Observation), the F/T as just read.
        obs = frame.observation
        self._signal_t.next_row()[0] = frame.time_s
        row = self._signals.next_row()
        row[_WRENCH] = frame.robot.ft_wrench
        row[_F] = obs.force_n
        row[_U] = obs.desired_velocity_mps

    # ---------------------------------------------------------------- writing
    def _write(self, out: Chunks, info: TrialInfo, result: TrialResult) -> None:
        import rerun as rr

        out.static("/trial/spec", rr.TextDocument(_spec_markdown(info, result), media_type="text/markdown"))
        out.static("/trial/outcome", rr.TextDocument(_outcome_markdown(result), media_type="text/markdown"))
        if not self._started:
            # The trial failed in its setup (e.g. the grasp diverged): only text was recorded.
            self._write_events(out, result)
            return
        out.static("/world", rr.ViewCoordinates.RIGHT_HAND_Z_UP)
        for body in self._bodies:
            for geom in body.geoms:
                log_geom(out, f"{body.path}/{geom.name}", geom)
            if body.mode != "moving":
                pos, quat = self._fixed_poses[body.id]
                out.static(body.path, rr.Transform3D(translation=pos, quaternion=xyzw(quat)))
        self._write_poses(out)
        self._write_signals(out)
        self._diagnostics.write(out)
        self._write_events(out, result)

    def _write_poses(self, out: Chunks) -> None:
        import rerun as rr

        index = out.time(self._pose_t.rows[:, 0])
        positions, quats = self._positions.rows, self._quats.rows
        moving = [b for b in self._bodies if b.mode == "moving"]
        for i, body in enumerate(moving):
            out.columns(body.path, index, rr.Transform3D.columns(
                translation=positions[:, i], quaternion=xyzw(quats[:, i])))

    def _write_signals(self, out: Chunks) -> None:
        import rerun as rr

        for buffer, times, entities in ((self._signals, self._signal_t, SIGNAL_ENTITIES),
                                        (self._slow, self._pose_t, POSITION_ENTITIES)):
            index = out.time(times.rows[:, 0])
            for path, (columns, names) in entities.items():
                out.static(path, rr.SeriesLines(names=names))
                out.columns(path, index, rr.Scalars.columns(scalars=buffer.rows[:, columns]))
        # 3-D markers at the pose rate: r_d, the camera's hand estimate p, and the observer
        # force f as an arrow at the TCP (f from the nearest earlier signal sample).
        index = out.time(self._pose_t.rows[:, 0])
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

    def _write_events(self, out: Chunks, result: TrialResult) -> None:
        import rerun as rr

        levels = {"release": rr.TextLogLevel.WARN, "drop": rr.TextLogLevel.ERROR}
        for t, kind, text in self._events:
            out.at(f"/events/{kind}", t, rr.TextLog(text, level=levels.get(kind, rr.TextLogLevel.INFO)))
        level = rr.TextLogLevel.INFO if result.outcome == "success" else rr.TextLogLevel.ERROR
        out.at("/events/outcome", result.end_time_s,
               rr.TextLog(f"{result.outcome}: {result.reason}".rstrip(": "), level=level))


def _spec_markdown(info: TrialInfo, result: TrialResult) -> str:
    spec = info.spec
    rows = [(k, v) for k, v in spec.to_row().items()]
    rows += [("object mass (kg)", info.object.mass_kg), ("max duration (s)", info.settings.max_duration_s),
             ("load L (N)", result.load_n)]
    table = "\n".join(f"| {k} | {v} |" for k, v in rows)
    return f"# Trial {spec.trial_id}\n\n| field | value |\n|---|---|\n{table}\n"


def _outcome_markdown(result: TrialResult) -> str:
    keys = ("outcome", "reason", "released", "firm", "dropped", "intervention", "first_contact_time_s",
            "release_time_s", "handover_time_s", "end_time_s", "peak_force_n", "peak_lateral_force_n",
            "squeeze_at_release_n", "capacity_at_release_n")
    row = result.to_row()
    table = "\n".join(f"| {k} | {row[k]} |" for k in keys)
    behaviours = " → ".join(result.behaviours)
    return (f"# {result.outcome}\n\n{result.reason}\n\n| field | value |\n|---|---|\n{table}\n\n"
            f"Behaviours: {behaviours}\n")
