"""One handover trial (handover_sim/trial/loop.py) through the real robot and the human:
the ``handover-sim trial`` command's JSON, determinism, and every object × behaviour
running without MuJoCo warnings or non-finite values; the reach limits the rig applies."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import mujoco
import numpy as np
import pytest

from handover_sim.cli import main
from handover_sim.human.behaviours import OVERRIDES
from handover_sim.objects import load_catalog
from handover_sim.experiment.plan import resolve_job
from handover_sim.trial.spec import TrialSettings, TrialSpec
from handover_sim.robot.limits import WRIST_REACH_M
from handover_sim.trial.loop import Trial
from handover_sim.trial.result import NONDETERMINISTIC_COLUMNS

REQUIRED = ("outcome", "firm", "dropped", "first_contact_time_s", "release_time_s", "handover_time_s", "behaviours")


def _cli_json(capsys, *args: str) -> dict:
    main(["trial", *args, "--json"])
    return json.loads(capsys.readouterr().out)


def test_trial_command_prints_the_required_keys(capsys):
    out = _cli_json(capsys, "--object", "toothbrush", "--participant", "X01", "--population", "pilot",
                    "--method", "force_thr", "--seed", "3")
    assert set(REQUIRED) <= set(out)
    assert out["outcome"] in ("success", "premature_release", "no_release", "sim_error")
    assert out["outcome"] != "sim_error", out.get("reason")
    assert out["behaviours"][0] == "reach"
    assert math.isfinite(out["first_contact_time_s"]) and out["first_contact_time_s"] > 0


def _spec(obj: str, seed: int, *, behaviour: str | None = None, method: str = "force_thr",
          participant: str = "X02", max_s: float = 30.0) -> TrialSpec:
    return TrialSpec(trial_id=f"{participant}/{obj}/{method}", experiment="tests", participant=participant,
                     population="pilot", object=obj, method=method, session_order=0, plan_index=0, seed=seed,
                     behaviour=behaviour, settings=TrialSettings(max_duration_s=max_s))


def _trial(spec: TrialSpec) -> Trial:
    return Trial(resolve_job(spec))


def _row(spec: TrialSpec) -> dict:
    row = _trial(spec).run().to_row()
    for key in NONDETERMINISTIC_COLUMNS:
        row.pop(key, None)
    return row


def test_same_seed_identical_result_different_seeds_different_timings():
    a = _row(_spec("mustard_bottle", 11, method="weight_thr", max_s=8.0))
    b = _row(_spec("mustard_bottle", 11, method="weight_thr", max_s=8.0))
    assert a == b
    timings = {(r["first_contact_time_s"], r["behaviour_events"])
               for r in (_row(_spec("mustard_bottle", s, method="weight_thr", max_s=8.0)) for s in (12, 13))}
    timings.add((a["first_contact_time_s"], a["behaviour_events"]))
    assert len(timings) == 3


class _Checks:
    """Recorder: no applied forces ever (read from the trial's data: a test probe)."""

    def __init__(self, trial: Trial) -> None:
        self.trial = trial
        self.applied = False
        self.frames = 0

    def start(self, info, frame) -> None: ...

    def finish(self, info, result) -> None: ...

    def step(self, frame) -> None:
        self.frames += 1
        data = self.trial.data
        self.applied |= bool(data.xfrc_applied.any() or data.qfrc_applied.any())


@pytest.mark.parametrize("behaviour", list(OVERRIDES))
def test_every_object_and_behaviour_runs_clean(behaviour):
    """Each object with each forced behaviour for 1.5 s (build, reach, first contact);
    a MuJoCo warning or a non-finite state would end the trial as sim_error."""
    for i, name in enumerate(sorted(load_catalog())):
        trial = _trial(_spec(name, 100 + i, behaviour=behaviour, max_s=1.5))
        checks = _Checks(trial)
        result = trial.run(checks)
        assert result.outcome != "sim_error", f"{name} × {behaviour}: {result.reason}"
        assert not checks.applied, f"{name} × {behaviour}: applied forces"
        assert math.isfinite(result.peak_force_n) and result.peak_force_n < 100.0, f"{name} × {behaviour}"


def test_vision_offset_brings_the_receivers_part_to_the_palm():
    """The handover offset is the TCP minus the centre of the receiver's part: a TCP at
    p + offset puts that part (not the robot's fingers) at p."""
    from handover_sim.objects.geometry import human_grasp_box

    trial = _trial(_spec("toothbrush", 1))
    trial.setup()
    centre, _ = human_grasp_box(trial.object)
    xmat = trial.data.xmat[trial.object_id].reshape(3, 3)
    part = trial.data.xpos[trial.object_id] + xmat @ centre
    np.testing.assert_allclose(trial.rig.state.position - trial.rig.handover_offset_m, part, atol=1e-9)
    # The toothbrush is held at its head and taken by its handle, 8 cm lower.
    assert trial.rig.handover_offset_m[2] > 0.05


@pytest.mark.parametrize("obj", ["mug", "toothbrush"])
def test_targets_keep_the_wrist_within_reach(obj):
    trial = _trial(_spec(obj, 1))
    trial.setup()
    limits = trial.rig.limits
    for target in ([0.80, 0.0, 0.57], [0.80, 0.2, 0.27], [0.55, 0.0, 0.40]):
        t = np.array(target, float)
        before = t.copy()
        limits.within_reach(t)
        assert limits.wrist_distance_m(t) <= WRIST_REACH_M + 1e-9
        if obj == "toothbrush":  # side grasp: the wrist is never near the limit
            np.testing.assert_allclose(t, before)
    # From above, the far high corner of the box is out of reach: it is pulled in.
    if obj == "mug":
        t = np.array([0.80, 0.0, 0.57])
        limits.within_reach(t)
        assert t[0] < 0.80


def test_rig_clips_commands_to_the_box_and_holds_after_the_release():
    """One command per step: r_d outside the operational box is clipped into it; the
    release stops the arm where it is, and later commands move nothing."""
    from handover_sim.robot.command import RobotCommand

    trial = _trial(_spec("toothbrush", 1))
    trial.setup()
    rig, limits = trial.rig, trial.rig.limits
    rig.begin_step()
    rig.command(RobotCommand(limits.box_hi_m + 1.0))
    np.testing.assert_allclose(rig.target, limits.box_hi_m)
    rig.end_step()
    rig.begin_step()
    here = rig.state.position.copy()
    rig.command(RobotCommand(limits.box_lo_m, release=True))
    assert rig.released
    np.testing.assert_allclose(rig.target, here)
    rig.end_step()
    rig.begin_step()
    rig.command(RobotCommand(limits.box_lo_m))
    np.testing.assert_allclose(rig.target, here)
    rig.end_step()
    assert not rig.let_go(trial.object_geoms)  # the gripper's latency: not open yet


def test_drop_watch_lasts_the_experiments_settle_time():
    """The settle time of the experiment is the drop watch's window: with 2 s, an object
    that leaves the hand 1.5 s after the let-go is a drop (the watch used to stop at a
    fixed 1 s)."""
    trial = _trial(replace(_spec("toothbrush", 1), settings=TrialSettings(settle_after_release_s=2.0)))
    trial.setup()
    model, data, drop = trial.model, trial.data, trial.watch.drop
    drop.start(data, 0.0)
    assert not drop.update(data, 1.0)
    # Move the object 10 cm away from the hand, as if it slipped out 1.5 s after the let-go.
    joint = model.body_jntadr[trial.object_id]
    data.qpos[model.jnt_qposadr[joint] + 2] -= 0.10
    mujoco.mj_forward(model, data)
    assert drop.update(data, 1.5)
    assert drop.reason == "fell_from_hand"


def test_a_release_cut_short_by_the_cap_is_not_called_no_release():
    spec = _spec("mustard_bottle", 0, method="force_thr", max_s=30.0)
    released = _trial(spec).run()
    assert released.released, released.reason
    cut = _trial(replace(spec, settings=replace(spec.settings, max_duration_s=released.release_time_s + 0.2))).run()
    assert cut.released and cut.outcome in ("success", "premature_release")
    assert "no release" not in cut.reason
    capped = _trial(replace(spec, settings=replace(spec.settings, max_duration_s=released.release_time_s - 0.2))).run()
    assert capped.outcome == "no_release" and "no release within" in capped.reason
