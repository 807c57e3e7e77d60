"""Rerun recordings of trials (handover_sim/viz/recorder.py and its parts, fed with the
trial's frames), read back with rerun's own reader."""

from __future__ import annotations

import copy
from collections import Counter
from dataclasses import dataclass, fields, replace
from pathlib import Path

import mujoco
import numpy as np
import pytest
import rerun as rr

from handover_sim.experiment.plan import resolve_job
from handover_sim.trial.spec import TrialSettings, TrialSpec
from handover_sim.policy.baselines.force_thr import ForceThr
from handover_sim.policy.baselines.threshold import ThresholdDiagnostics
from handover_sim.viz.recording import (
    POSE_RATE_HZ,
    SIGNAL_RATE_HZ,
    TIMELINE,
    TrialRecorder,
    recording_filename,
    recording_path,
)
from handover_sim.trial.loop import Trial


def _trial(method: str, behaviour: str | None, max_duration_s: float, seed: int = 3) -> Trial:
    return Trial(resolve_job(_spec(method, behaviour, max_duration_s, seed)))


def _spec(method: str, behaviour: str | None, max_duration_s: float, seed: int = 3) -> TrialSpec:
    return TrialSpec(trial_id=f"X01/toothbrush/{method}", experiment="test", participant="X01", population="pilot",
                     object="toothbrush", method=method, session_order=0, plan_index=0, seed=seed,
                     behaviour=behaviour, settings=replace(TrialSettings(), max_duration_s=max_duration_s))


class Rrd:
    """An .rrd file read back with `rerun.chunk.RrdReader`: rows per entity, static entities."""

    def __init__(self, path: Path) -> None:
        self.rows: Counter[str] = Counter()
        self.static: set[str] = set()
        self.batches: dict[str, list] = {}
        for chunk in rr.chunk.RrdReader(path).stream().collect().stream():
            path_ = chunk.entity_path
            if chunk.is_static:
                self.static.add(path_)
            else:
                self.rows[path_] += chunk.num_rows
            self.batches.setdefault(path_, []).append(chunk.to_record_batch())

    def column(self, entity: str, component: str) -> tuple[np.ndarray, list]:
        """(times in s, values) of a component over time, sorted by time."""
        times, values = [], []
        for batch in self.batches[entity]:
            names = batch.schema.names
            if TIMELINE not in names or component not in names:
                continue
            times += [t.value / 1e9 for t in batch.column(TIMELINE)]
            values += batch.column(component).to_pylist()
        order = np.argsort(times, kind="stable")
        return np.asarray(times)[order], [values[i] for i in order]

    def static_value(self, entity: str, component: str):
        for batch in self.batches[entity]:
            if component in batch.schema.names and TIMELINE not in batch.schema.names:
                return batch.column(component).to_pylist()[0]
        raise KeyError(f"{entity}:{component}")


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """ActiveSensing hands the toothbrush to a firm grasp: contact, probing, release, settle."""
    path = tmp_path_factory.mktemp("rec") / "trial.rrd"
    trial = _trial("active_sensing", "firm_grasp", 4.0)
    recorder = TrialRecorder.to_file(path)
    result = trial.run(recorder)
    assert result.released, f"the scenario must release within the cap: {result.outcome} {result.reason}"
    return trial, result, recorder, Rrd(path)


def _steps(seconds: float) -> int:
    return round(seconds * 1000)


def test_entities_for_robot_object_hand_forces_model_and_events(recorded):
    trial, result, recorder, rrd = recorded
    assert recorder.written is not None and recorder.written.exists()
    timed = set(rrd.rows)
    for path in ([f"/world/robot/fr3_link{i}" for i in range(1, 8)]
                 + ["/world/gripper/left_finger", "/world/gripper/right_finger", "/world/object",
                    "/world/human/hand", "/forces/ft/force", "/forces/ft/torque", "/forces/observer",
                    "/command/u", "/command/r_d", "/model/w_up", "/model/w_down", "/firmness/margin_n",
                    "/firmness/feasible", "/events/first_contact", "/events/behaviour", "/events/release"]):
        assert path in timed, path
    # Shapes are static: primitives for the robot and hand, the visual mesh for the object.
    for path in ("/world/robot/fr3_link4/fr3_link4_visual", "/world/object/object_visual",
                 "/world/human/hand/human_palm_visual", "/world/gripper/left_finger/left_finger_visual",
                 "/world/robot/fr3_link7/ft_mount/ft_plate/hand/hand_visual", "/trial/spec", "/trial/outcome"):
        assert path in rrd.static, path
    mesh = rrd.static_value("/world/object/object_visual", "Mesh3D:vertex_positions")
    assert len(mesh) == trial.model.mesh_vertnum[0]


def test_sample_counts_follow_the_rates(recorded):
    trial, result, _, rrd = recorded
    end = _steps(result.end_time_s)
    pose_every, signal_every = round(1000 / POSE_RATE_HZ), round(1000 / SIGNAL_RATE_HZ)
    # Poses: t = 0, every 10th step, and the final state.
    expected_poses = 1 + end // pose_every + (1 if end % pose_every else 0)
    for path in ("/world/robot/fr3_link7", "/world/object", "/world/human/hand", "/command/r_d"):
        assert rrd.rows[path] == expected_poses, path
    for path in ("/forces/ft/force", "/forces/observer", "/command/u"):
        assert rrd.rows[path] == end // signal_every, path
    # The contact model band at 200 Hz (and the first step) until the release.
    release = _steps(result.release_time_s)
    assert rrd.rows["/model/w_up"] == 1 + (release - 1) // 5
    # Every 50 Hz firmness check up to and including the one that released.
    assert rrd.rows["/firmness/margin_n"] == 1 + release // 20
    assert rrd.rows["/events/release"] == 1
    assert rrd.rows["/events/first_contact"] == 1
    assert rrd.rows["/events/behaviour"] == len(result.behaviours)


def test_values_match_the_trial(recorded):
    trial, result, _, rrd = recorded
    t_release, ((release_text,),) = rrd.column("/events/release", "TextLog:text")
    assert t_release[0] == pytest.approx(result.release_time_s, abs=1e-9)
    assert "releases" in release_text
    t_contact, _ = rrd.column("/events/first_contact", "TextLog:text")
    assert t_contact[0] == pytest.approx(result.first_contact_time_s, abs=1e-9)
    # The observer force recorded at 500 Hz peaks just under the 1 kHz peak of the trial.
    _, f = rrd.column("/forces/observer", "Scalars:scalars")
    peak = np.linalg.norm(np.asarray(f), axis=1).max()
    assert 0.9 * result.peak_force_n <= peak <= result.peak_force_n + 1e-9
    # The decisive firmness check: every target feasible, at the release instant.
    t_firm, feasible = rrd.column("/firmness/feasible", "Scalars:scalars")
    assert t_firm[-1] == pytest.approx(result.release_time_s, abs=1e-9)
    assert feasible[-1] == [1.0, 1.0, 1.0]
    assert min(min(row) for row in feasible[:-1]) == 0.0
    # The band brackets the mean and has narrowed from the prior by the release.
    _, band = rrd.column("/model/w_up", "Scalars:scalars")
    band = np.asarray(band)
    assert np.all(band[:, 0] <= band[:, 1]) and np.all(band[:, 1] <= band[:, 2])
    assert band[-1, 2] - band[-1, 0] < 0.5 * (band[0, 2] - band[0, 0])


def _compose(pos_a, quat_a, pos_b, quat_b):
    """Pose a ∘ b with rerun's (x, y, z, w) quaternions."""
    rot = np.zeros(9)
    wxyz = np.roll(np.asarray(quat_a, dtype=float), 1)
    mujoco.mju_quat2Mat(rot, wxyz)
    out = np.zeros(4)
    mujoco.mju_mulQuat(out, wxyz, np.roll(np.asarray(quat_b, dtype=float), 1))
    return np.asarray(pos_a) + rot.reshape(3, 3) @ np.asarray(pos_b), np.roll(out, -1)


def test_shapes_land_where_mujoco_has_them(recorded):
    """Body poses over time ∘ static parent-relative and geom transforms = MuJoCo's geom pose at the end."""
    trial, _, _, rrd = recorded
    model, data = trial.model, trial.data

    def last_pose(entity):
        _, t = rrd.column(entity, "Transform3D:translation")
        _, q = rrd.column(entity, "Transform3D:quaternion")
        return t[-1][0], q[-1][0]

    def static_pose(entity):
        return (rrd.static_value(entity, "Transform3D:translation")[0],
                rrd.static_value(entity, "Transform3D:quaternion")[0])

    cases = {
        "object_visual": ["/world/object", "/world/object/object_visual"],
        "hand_visual": ["/world/robot/fr3_link7", "/world/robot/fr3_link7/ft_mount",
                        "/world/robot/fr3_link7/ft_mount/ft_plate", "/world/robot/fr3_link7/ft_mount/ft_plate/hand",
                        "/world/robot/fr3_link7/ft_mount/ft_plate/hand/hand_visual"],
        "human_palm_visual": ["/world/human/hand", "/world/human/hand/human_palm_visual"],
    }
    for geom, chain in cases.items():
        pos, quat = last_pose(chain[0])
        for entity in chain[1:]:
            pos, quat = _compose(pos, quat, *static_pose(entity))
        g = model.geom(geom).id
        np.testing.assert_allclose(pos, data.geom_xpos[g], atol=1e-5, err_msg=geom)
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, np.roll(quat, 1))
        np.testing.assert_allclose(rot, data.geom_xmat[g], atol=1e-5, err_msg=geom)


def test_keep_failed_writes_only_failures(recorded, tmp_path):
    trial, result, _, _ = recorded
    assert result.outcome == "success"
    recorder = TrialRecorder(tmp_path, keep="failed")
    recorder.finish(trial.info, result)
    assert recorder.written is None and list(tmp_path.iterdir()) == []
    failed = copy.copy(result)
    failed.outcome = "premature_release"
    recorder = TrialRecorder(tmp_path, keep="failed")
    recorder.finish(trial.info, failed)
    # Written atomically: the final file only, no temporary left beside it.
    assert [p.name for p in tmp_path.iterdir()] == ["X01__toothbrush__active_sensing.rrd"]
    assert recorder.written == recording_path(tmp_path, trial.spec.trial_id)


def test_drop_is_an_event(tmp_path):
    """ForceThr lets go at the first touch from below: the toothbrush falls, the drop is recorded."""
    trial = _trial("force_thr", "touch_from_below", 3.0, seed=0)
    recorder = TrialRecorder.to_file(tmp_path / "drop.rrd")
    result = trial.run(recorder)
    assert result.dropped, result
    rrd = Rrd(tmp_path / "drop.rrd")
    times, texts = rrd.column("/events/drop", "TextLog:text")
    assert len(times) == 1 and "dropped" in texts[0][0]
    assert times[0] == pytest.approx(trial.drop.t_dropped or result.end_time_s, abs=2e-3)
    # Baselines have no contact model: their diagnostics' fields are recorded instead, the
    # release signal and threshold in one plot.
    assert "/model/w_up" not in rrd.rows and rrd.rows["/policy/release"] > 0
    assert {"/policy/in_contact", "/policy/released", "/policy/reference_target_m"} <= set(rrd.rows)
    _, release = rrd.column("/policy/release", "Scalars:scalars")
    assert release[-1][1] == pytest.approx(1.0)  # ForceThr's 1 N threshold


@dataclass(frozen=True, kw_only=True, slots=True)
class _CountingDiagnostics(ThresholdDiagnostics):
    steps: int = 0
    label: str = "not a number: not recorded"


class CountingForceThr(ForceThr):
    """A new policy with its own diagnostics field, unknown to the recorder."""

    def reset(self, load_n, obs) -> None:
        super().reset(load_n, obs)
        self._steps = 0

    def step(self, obs):
        self._steps += 1
        return super().step(obs)

    def diagnostics(self) -> _CountingDiagnostics:
        base = super().diagnostics()
        values = {f.name: getattr(base, f.name) for f in fields(ThresholdDiagnostics)}
        return _CountingDiagnostics(**values, steps=self._steps)


def test_a_new_policys_diagnostics_are_recorded_from_its_fields(tmp_path):
    job = replace(resolve_job(_spec("force_thr", None, 0.3)), policy_class=CountingForceThr)
    recorder = TrialRecorder.to_file(tmp_path / "new.rrd")
    Trial(job).run(recorder)
    rrd = Rrd(tmp_path / "new.rrd")
    times, steps = rrd.column("/policy/steps", "Scalars:scalars")
    # At 200 Hz (and the first step) over the 0.3 s, the count the policy kept.
    assert len(times) == 1 + 300 // 5
    np.testing.assert_allclose([s[0] for s in steps], np.round(times * 1000))
    assert not any("label" in path for path in rrd.rows)


def test_recording_filename_is_filesystem_safe():
    assert recording_filename("P01/mug/force_thr") == "P01__mug__force_thr.rrd"
    assert recording_filename("P01/my cup:v2/x") == "P01__my_cup_v2__x.rrd"
    assert "/" not in recording_filename("../../etc/passwd")


def test_recorder_needs_one_destination(tmp_path):
    with pytest.raises(ValueError):
        TrialRecorder()
    with pytest.raises(ValueError):
        TrialRecorder(tmp_path, path=tmp_path / "x.rrd")
    with pytest.raises(ValueError):
        TrialRecorder(tmp_path, keep="some")


def test_trial_that_never_started_records_its_text(recorded, tmp_path):
    """A trial whose setup diverged still leaves its spec and outcome (no shapes, no series)."""
    trial, result, _, _ = recorded
    failed = copy.copy(result)
    failed.outcome, failed.reason = "sim_error", "MuJoCo warning during setup"
    recorder = TrialRecorder.to_file(tmp_path / "setup.rrd")
    recorder.finish(trial.info, failed)
    rrd = Rrd(tmp_path / "setup.rrd")
    assert {"/trial/spec", "/trial/outcome"} <= rrd.static
    assert set(rrd.rows) == {"/events/outcome"}
    _, ((text,),) = rrd.column("/events/outcome", "TextLog:text")
    assert text == "sim_error: MuJoCo warning during setup"


def test_trial_command_records_to_a_path(tmp_path, capsys):
    from handover_sim.cli import main

    path = tmp_path / "one.rrd"
    assert main(["trial", "--object", "toothbrush", "--participant", "X01", "--population", "pilot",
                 "--method", "force_thr", "--max-duration", "0.5", "--record", str(path)]) == 0
    rrd = Rrd(path)
    # 0.5 s: before the human reaches the object, so the cap ends it: t = 0 and every 10 ms.
    assert rrd.rows["/world/object"] == 1 + 500 // round(1000 / POSE_RATE_HZ)
    assert "X01/toothbrush/force_thr" in capsys.readouterr().out
