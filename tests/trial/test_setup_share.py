"""One set-up per paired cell (handover_sim/trial/setup_share.py, the runner's cells):
rows with shared set-ups are bit-identical to rows simulating each set-up, the share is
used (set-ups counted), resume, error rows and lost cells keep their per-trial rows."""

from __future__ import annotations

import contextlib

import numpy as np
import pandas as pd
import pytest

from handover_sim.experiment import runner
from handover_sim.experiment.plan import resolve_job
from handover_sim.experiment.runner import run_protocol
from handover_sim.rig import step as rig_step
from handover_sim.rig.robot_rig import RobotRig
from handover_sim.trial.loop import Trial
from handover_sim.trial.result import NONDETERMINISTIC_COLUMNS
from handover_sim.trial.setup_share import _OBJECT, _SEQUENCE, SetupShare, SetupSnapshot, _address_slots
from handover_sim.trial.spec import TrialSettings, TrialSpec

#: smoke's 2 participants × 2 objects × 3 methods, paired on one draw per cell.
COMMON = {"pairing": "common", "trial.max_duration_s": 12.0}


def _table(table: pd.DataFrame) -> pd.DataFrame:
    return table.drop(columns=[c for c in NONDETERMINISTIC_COLUMNS if c in table]).reset_index(drop=True)


@contextlib.contextmanager
def _counting():
    """How many set-ups this process simulates (load measurements) inside the block."""
    count = [0]
    original = RobotRig.hold_and_measure_load

    def counted(self, *args, **kwargs):
        count[0] += 1
        return original(self, *args, **kwargs)

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(RobotRig, "hold_and_measure_load", counted)
        yield count


def _run(out, *, share=True, **kwargs):
    return run_protocol("smoke", out, workers=1, progress=False, record="none", overrides=COMMON,
                        share_setups=share, **kwargs)


@pytest.fixture(scope="module")
def separate(tmp_path_factory):
    """The experiment with every set-up simulated (and how many were)."""
    with _counting() as count:
        table = _run(tmp_path_factory.mktemp("separate") / "run", share=False)
    return table, count[0]


def test_shared_setups_give_the_rows_of_separate_setups_bit_for_bit(tmp_path, separate):
    with _counting() as count:
        shared = _run(tmp_path / "shared")
    assert count[0] == 4  # one per participant × object (the three methods share a controller)
    assert separate[1] == 12
    assert len(shared) == 12 and (shared["outcome"] != "sim_error").all()
    pd.testing.assert_frame_equal(_table(shared), _table(separate[0]), check_exact=True)


def test_resume_runs_only_the_missing_methods_of_a_cell(tmp_path, separate):
    with _counting() as count:
        part = _run(tmp_path / "part", limit=5)  # plan order: method blocks, so cells are cut part-way
        resumed = _run(tmp_path / "part", resume=True)
    assert len(part) == 5 and 4 < count[0] < 12  # set-ups shared within each part, not across
    pd.testing.assert_frame_equal(_table(resumed), _table(separate[0]), check_exact=True)


def test_a_failing_method_ends_only_its_own_trial(tmp_path, monkeypatch, separate):
    from handover_sim.policy.baselines.weight_thr import WeightThr

    def broken(self, load_n, obs):
        raise RuntimeError("broken on purpose")

    monkeypatch.setattr(WeightThr, "reset", broken)
    shared = _run(tmp_path / "shared")
    failed = shared["method"] == "weight_thr"
    assert failed.sum() == 4 and (shared.loc[failed, "outcome"] == "sim_error").all()
    assert shared.loc[failed, "reason"].str.contains("broken on purpose").all()
    table = separate[0]
    pd.testing.assert_frame_equal(_table(shared[~failed]), _table(table[table["method"] != "weight_thr"]),
                                  check_exact=True)


def test_a_lost_cell_runs_again_trial_by_trial(monkeypatch):
    """A cell whose worker died alone: each of its trials runs again as its own cell."""
    monkeypatch.setattr(runner, "run_trial_row", lambda job, **kwargs: {"trial_id": job, "outcome": "ran"})
    monkeypatch.setattr(runner, "error_row", lambda job, reason: {"trial_id": job, "outcome": reason})

    class Dying:
        def map_unordered(self, fn, items, *, lost=None):
            for item in items:
                yield lost(item, "died") if len(item[0]) > 1 or item[0][0] == "b" else fn(item)

    rows = list(runner.run_cells(Dying(), [(("a", "b", "c"), None, "none"), (("d",), None, "none")]))
    assert sorted((r["trial_id"], r["outcome"]) for r in rows) == [("a", "ran"), ("b", "died"), ("c", "ran"),
                                                                    ("d", "ran")]


def _spec(method: str, controller: dict | None = None) -> TrialSpec:
    return TrialSpec(trial_id=f"X01/toothbrush/{method}", experiment="tests", participant="X01", population="pilot",
                     object="toothbrush", method=method, session_order=0, plan_index=0, seed=5,
                     settings=TrialSettings(max_duration_s=6.0), policy=controller or {})


def test_a_restore_copies_into_the_trials_own_arrays_and_keeps_the_step_tables_addresses():
    share = SetupShare()
    Trial(resolve_job(_spec("force_thr"))).setup(share)
    trial = Trial(resolve_job(_spec("weight_thr")))
    table = trial.rig._step.table
    addresses = {slot: int(table[slot]) for slot in _address_slots(trial.rig._step)}
    arrays = (trial.rig.controller.reference, trial.rig.observer.force, trial.rig.ft.arrays.block)
    trial.setup(share)
    assert share.restored == 1
    assert {slot: int(table[slot]) for slot in addresses} == addresses
    assert (trial.rig.controller.reference, trial.rig.observer.force, trial.rig.ft.arrays.block) == arrays
    assert table[rig_step.OBSERVING] == 1 and np.isfinite(trial.load_n)


def test_the_step_tables_slots_are_addresses_or_copied_values():
    """Every slot named A_* is an address a snapshot must not copy; the others are copied."""
    trial = Trial(resolve_job(_spec("force_thr")))
    named = {getattr(rig_step, n) for n in dir(rig_step) if n.startswith("A_")}
    assert _address_slots(trial.rig._step) == named


def test_a_different_controller_config_gets_its_own_setup():
    share = SetupShare()
    Trial(resolve_job(_spec("force_thr"))).setup(share)
    Trial(resolve_job(_spec("weight_thr", {"controller": {"position_gain_per_s": 5.0}}))).setup(share)
    assert (share.simulated, share.restored) == (2, 0)
    Trial(resolve_job(_spec("weight_thr"))).setup(share)
    Trial(resolve_job(_spec("active_sensing", {"controller": {"position_gain_per_s": 5.0}}))).setup(share)
    assert (share.simulated, share.restored) == (2, 2)


class _Frames:
    """A recorder keeping what a frame shows of the robot and the object, every 100th step."""

    def __init__(self) -> None:
        self.frames: list[tuple] = []

    def wants(self, step: int) -> bool:
        return step % 100 == 0

    def _keep(self, frame) -> None:
        robot = frame.robot
        self.frames.append((frame.step, robot.tcp_m.tobytes(), robot.ft_wrench.tobytes(), frame.body_xpos.tobytes(),
                            frame.events))

    def start(self, info, frame) -> None:
        self._keep(frame)

    def step(self, frame) -> None:
        self._keep(frame)

    def finish(self, info, result) -> None:
        self.frames.append(("end", result.outcome, result.load_n))


def test_a_restored_trial_records_the_frames_of_its_own_setup():
    separate, shared = _Frames(), _Frames()
    Trial(resolve_job(_spec("weight_thr"))).run(separate)
    share = SetupShare()
    Trial(resolve_job(_spec("force_thr"))).run(share=share)
    Trial(resolve_job(_spec("weight_thr"))).run(shared, share=share)
    assert share.restored == 1 and len(shared.frames) > 3
    assert shared.frames == separate.frames


def _same_nodes(a: tuple, b: tuple, path: str = "rig") -> list[str]:
    """Where two captured states differ (bit for bit; NaN equals NaN)."""
    if a[0] != b[0]:
        return [path]
    if len(a) == 1:  # a reference to state captured elsewhere
        return []
    if isinstance(a[1], np.ndarray):
        return [] if a[1].tobytes() == b[1].tobytes() else [path]
    if isinstance(a[1], dict) and isinstance(b[1], dict) and a[1].keys() == b[1].keys() and a[0] == _OBJECT:
        return [p for k in a[1] for p in _same_nodes(a[1][k], b[1][k], f"{path}.{k}")]
    if a[0] == _SEQUENCE:
        return [p for i, (x, y) in enumerate(zip(a[1], b[1])) for p in _same_nodes(x, y, f"{path}[{i}]")]
    return [] if repr(a[1:]) == repr(b[1:]) else [path]


def test_a_restored_setup_leaves_the_rig_and_the_physics_as_its_own_setup_would():
    """Every attribute of the rig, the step table's flags, the generators and MuJoCo's
    state after a restore equal those of the same trial's own set-up."""
    share = SetupShare()
    Trial(resolve_job(_spec("force_thr"))).setup(share)
    own, restored = Trial(resolve_job(_spec("active_sensing"))), Trial(resolve_job(_spec("active_sensing")))
    own.setup()
    restored.setup(share)
    assert share.restored == 1
    a, b = SetupSnapshot(own), SetupSnapshot(restored)
    assert _same_nodes(a.rig, b.rig) == []
    assert a.table == b.table and a.rngs == b.rngs and a.load_n == b.load_n
    for name in ("qpos", "qvel", "qacc", "qacc_warmstart", "act", "ctrl", "sensordata", "xpos", "cfrc_ext"):
        assert getattr(a.data, name).tobytes() == getattr(b.data, name).tobytes(), name
    assert a.data.time == b.data.time and (a.data.warning.number == b.data.warning.number).all()
