"""Each distinct sweep trial once: the base point of a `combine = "each"` sweep (and a
policy axis's other methods) runs once and every point that contains it reads it; the
report and `compare` see the same table as when every point runs its own trials, and a
folder started without sharing resumes as it began.

The trials are answered by an executor whose rows follow from the job's whole content
(its fingerprint and seed), so merging two trials of different content would change
the figures these tests compare."""

import hashlib
import json
import textwrap

import pytest

from handover_sim.experiment.compare import compare_runs
from handover_sim.experiment.store import RunFolder
from handover_sim.experiment.sweep_report import markdown, summarise_sweep
from handover_sim.experiment.sweep_run import run_sweep
from handover_sim.trial.fingerprint import job_fingerprints
from handover_sim.trial.result import TrialResult

TINY = """
name = "tiny"
population = "pilot"
participants = ["X01", "X02"]
objects = ["toothbrush", "drink_can"]
objects_per_participant = 1
participants_per_object = 1
methods = ["active_sensing", "force_thr"]
master_seed = 11

[trial]
max_duration_s = 4.0
"""

#: Two axes whose curves both pass through the base setting (4.0 s is the experiment's
#: cap, 0.75 s the default gripper latency): p000 and p002 are the same point.
EACH = """
combine = "each"
[[axis]]
key = "trial.max_duration_s"
values = [4.0, 3.0]
[[axis]]
key = "robot.gripper_latency_s"
values = [0.75, 0.5]
"""


class ContentExecutor:
    """Rows from content: outcome and handover time follow from the job's fingerprint
    and seed; counts the jobs it ran."""

    def __init__(self):
        self.ran = []

    def map_unordered(self, fn, items, **kwargs):
        for job, _, _ in items:
            self.ran.append(job.trial_id)
            fingerprint, _ = job_fingerprints(job)
            digest = hashlib.sha256(f"{fingerprint}/{job.spec.seed}".encode()).digest()
            result = TrialResult(outcome="success" if digest[0] % 3 else "premature_release",
                                 handover_time_s=0.5 + digest[1] / 255, sim_time_s=1.0, wall_time_s=0.01)
            yield job.spec.to_row() | result.to_row() | {"fingerprint": fingerprint}


def _sweep(tmp_path, text):
    (tmp_path / "tiny.toml").write_text(textwrap.dedent(TINY))
    path = tmp_path / "s.toml"
    path.write_text('name = "s"\nexperiment = "tiny.toml"\n' + textwrap.dedent(text))
    return path


def _both_ways(tmp_path, text):
    path = _sweep(tmp_path, text)
    shared, separate = ContentExecutor(), ContentExecutor()
    new = run_sweep(path, tmp_path / "sharing", executor=shared, progress=False)
    old = run_sweep(path, tmp_path / "separate", executor=separate, progress=False, share_trials=False)
    return new, old, shared.ran, separate.ran


def test_the_base_point_runs_once_and_the_report_is_unchanged(tmp_path):
    new, old, ran, ran_before = _both_ways(tmp_path, EACH)
    assert len(ran_before) == 16 and len(set(ran_before)) == 16  # 4 points × 4 trials
    assert len(ran) == 12 and not any(t.startswith("p002/") for t in ran)  # p002 repeats p000
    assert len(RunFolder(tmp_path / "sharing").load()) == 12 and len(new) == len(old) == 16
    meta = json.loads((tmp_path / "sharing" / "sweep.json").read_text())
    assert meta["shares_trials"] and meta["runs"] == 12 and meta["trials"] == 16
    p002 = meta["points"][2]
    assert p002["runs"] == 0 and sorted(source for _, source, _ in p002["reads"]) == sorted(
        f"p000/{local}" for local, _, _ in p002["reads"])
    assert all("reads" not in p for i, p in enumerate(meta["points"]) if i != 2)
    # every point's rows as if run by that point, and the report the same to the figure
    assert compare_runs(str(tmp_path / "separate"), str(tmp_path / "sharing")).identical
    assert list(new["trial_id"]) == list(old["trial_id"]) and list(new["point"]) == list(old["point"])
    summary, before = summarise_sweep(tmp_path / "sharing"), summarise_sweep(tmp_path / "separate")
    assert summary == before and markdown(summary) == markdown(before)
    rates = {e["value"]: e["methods"]["force_thr"]["success_rate"] for e in summary["by_axis"]["trial.max_duration_s"]}
    assert set(rates) == {4.0, 3.0}


def test_a_policy_axis_shares_the_other_methods_trials(tmp_path):
    new, old, ran, ran_before = _both_ways(tmp_path, """
        [[axis]]
        key = "policy.force_thr.release_force_n"
        values = [1.0, 2.0]
    """)
    assert len(ran_before) == 8
    # active_sensing does not read force_thr's threshold: its two trials run at p000 only
    assert sorted(ran) == sorted([t for t in ran_before if t.startswith("p000/")]
                                 + [t for t in ran_before if t.startswith("p001/") and t.endswith("/force_thr")])
    assert compare_runs(str(tmp_path / "separate"), str(tmp_path / "sharing")).identical
    assert summarise_sweep(tmp_path / "sharing") == summarise_sweep(tmp_path / "separate")


class Interrupting(ContentExecutor):
    def __init__(self, n):
        super().__init__()
        self.n = n

    def map_unordered(self, fn, items, **kwargs):
        for i, row in enumerate(super().map_unordered(fn, items)):
            if i == self.n:
                raise KeyboardInterrupt
            yield row


@pytest.mark.parametrize("share", [True, False])
def test_a_folder_resumes_in_the_mode_it_was_started_with(tmp_path, share):
    path = _sweep(tmp_path, EACH)
    out = tmp_path / "out"
    with pytest.raises(KeyboardInterrupt):
        run_sweep(path, out, executor=Interrupting(5), progress=False, share_trials=share)
    resumed = ContentExecutor()
    table = run_sweep(path, out, executor=resumed, resume=True, progress=False)  # share_trials defaults to True
    assert len(resumed.ran) == (12 if share else 16) - 5 and len(table) == 16
    assert len(RunFolder(out).load()) == (12 if share else 16)
    assert bool(json.loads((out / "sweep.json").read_text()).get("shares_trials")) is share
