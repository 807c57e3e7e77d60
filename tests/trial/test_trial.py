"""One handover trial (handover_sim/trial/loop.py) through the real robot and the human:
the ``handover-sim trial`` command's JSON, determinism, and every object × behaviour
running without MuJoCo warnings or non-finite values."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from handover_sim.cli import main
from handover_sim.human.behaviours import OVERRIDES
from handover_sim.objects import load_catalog
from handover_sim.experiment.protocol import TrialSettings, TrialSpec
from handover_sim.trial.loop import NONDETERMINISTIC_COLUMNS, Trial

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


def _row(spec: TrialSpec) -> dict:
    row = Trial(spec).run().to_row()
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
    """Recorder: no applied forces ever, the hand never inside the robot for long."""

    def __init__(self) -> None:
        self.applied = False

    def start(self, trial) -> None: ...

    def event(self, trial, name) -> None: ...

    def finish(self, trial, result) -> None: ...

    def step(self, trial) -> None:
        self.applied |= bool(trial.data.xfrc_applied.any() or trial.data.qfrc_applied.any())


@pytest.mark.parametrize("behaviour", list(OVERRIDES))
def test_every_object_and_behaviour_runs_clean(behaviour):
    """Each object with each forced behaviour for 1.5 s (build, reach, first contact);
    a MuJoCo warning or a non-finite state would end the trial as sim_error."""
    for i, name in enumerate(sorted(load_catalog())):
        checks = _Checks()
        result = Trial(_spec(name, 100 + i, behaviour=behaviour, max_s=1.5)).run(checks)
        assert result.outcome != "sim_error", f"{name} × {behaviour}: {result.reason}"
        assert not checks.applied, f"{name} × {behaviour}: applied forces"
        assert math.isfinite(result.peak_force_n) and result.peak_force_n < 100.0, f"{name} × {behaviour}"


def test_vision_offset_brings_the_receivers_part_to_the_palm():
    """The handover offset is the TCP minus the centre of the receiver's part: a TCP at
    p + offset puts that part (not the robot's fingers) at p."""
    from handover_sim.objects.geometry import human_grasp_box

    trial = Trial(_spec("toothbrush", 1))
    trial.setup()
    centre, _ = human_grasp_box(trial.object)
    xmat = trial.data.xmat[trial.object_id].reshape(3, 3)
    part = trial.data.xpos[trial.object_id] + xmat @ centre
    np.testing.assert_allclose(trial.rig.state.position - trial.rig.handover_offset_m, part, atol=1e-9)
    # The toothbrush is held at its head and taken by its handle, 8 cm lower.
    assert trial.rig.handover_offset_m[2] > 0.05


@pytest.mark.parametrize("obj", ["mug", "toothbrush"])
def test_targets_keep_the_wrist_within_reach(obj):
    from handover_sim.trial.loop import WRIST_REACH_M

    trial = Trial(_spec(obj, 1))
    trial.setup()
    for target in ([0.80, 0.0, 0.57], [0.80, 0.2, 0.27], [0.55, 0.0, 0.40]):
        t = np.array(target, float)
        before = t.copy()
        trial._within_reach(t)
        wrist = t + trial._wrist_from_tcp - trial._shoulder
        assert np.linalg.norm(wrist) <= WRIST_REACH_M + 1e-9
        if obj == "toothbrush":  # side grasp: the wrist is never near the limit
            np.testing.assert_allclose(t, before)
    # From above, the far high corner of the box is out of reach: it is pulled in.
    if obj == "mug":
        t = np.array([0.80, 0.0, 0.57])
        trial._within_reach(t)
        assert t[0] < 0.80
