"""Trial jobs (handover_sim/trial/job.py): content resolved once at planning, a job that
pickles and runs to the same row after the round trip, and a trial that reads no file."""

from __future__ import annotations

import pickle
import tomllib

import pytest

from handover_sim.experiment.plan import ContentResolver, plan_jobs, resolve_job
from handover_sim.experiment.protocol import load_experiment, resolve_names
from handover_sim.trial.spec import TrialSettings, TrialSpec
from handover_sim.trial.job import TrialJob
from handover_sim.trial.result import NONDETERMINISTIC_COLUMNS
from handover_sim.trial.run import run_trial_row


def _spec(method: str = "weight_thr", seed: int = 4) -> TrialSpec:
    return TrialSpec(trial_id=f"X01/toothbrush/{method}", experiment="tests", participant="X01", population="pilot",
                     object="toothbrush", method=method, session_order=0, plan_index=0, seed=seed,
                     settings=TrialSettings(max_duration_s=2.5))


def _deterministic(row: dict) -> dict:
    return {k: v for k, v in row.items() if k not in (*NONDETERMINISTIC_COLUMNS, "versions")}


def test_a_pickled_job_runs_to_the_same_row(monkeypatch):
    """What a cluster executor ships: the job's bytes alone, unpickled, give the same row —
    and running it opens no content file (only the package's robot and hand assets)."""
    job = resolve_job(_spec())
    blob = pickle.dumps(job)
    before = _deterministic(run_trial_row(job))
    shipped = pickle.loads(blob)
    assert isinstance(shipped, TrialJob) and shipped is not job
    assert shipped.policy_class is job.policy_class and shipped.policy_config == job.policy_config
    read: list[str] = []

    def no_content(*args, **kwargs):
        read.append(repr(args[0])[:80])
        raise AssertionError("a worker parsed a TOML content file")

    # Every content file (objects, participants, behaviours, policies, experiments) is TOML.
    monkeypatch.setattr(tomllib, "load", no_content)
    monkeypatch.setattr(tomllib, "loads", no_content)
    after = _deterministic(run_trial_row(shipped))
    assert read == []
    assert after == before
    assert after["outcome"] != "sim_error", after["reason"]


def test_planning_resolves_each_name_once(monkeypatch):
    import handover_sim.experiment.plan as plan_module

    calls: list[str] = []
    real = plan_module.get_object

    def counting(name):
        calls.append(name)
        return real(name)

    monkeypatch.setattr(plan_module, "get_object", counting)
    config = load_experiment("smoke")
    jobs = plan_jobs(config, resolve_names(config))
    objects = {j.spec.object for j in jobs}
    assert len(jobs) > len(objects) and sorted(calls) == sorted(objects)
    # Jobs of one object share one ObjectSpec; one behaviour library for all.
    by_object = {}
    for j in jobs:
        assert by_object.setdefault(j.spec.object, j.object) is j.object
    assert len({id(j.behaviours) for j in jobs}) == 1


def test_a_job_needs_an_importable_policy_class():
    from handover_sim.policy.baselines.force_thr import ForceThr, ForceThrConfig

    class Local(ForceThr):
        pass

    resolver = ContentResolver()
    job = resolver.job(_spec("force_thr"))
    with pytest.raises(TypeError, match="importable"):
        TrialJob(spec=job.spec, object=job.object, participant=job.participant, behaviours=job.behaviours,
                 policy_class=Local, policy_config=ForceThrConfig())
    with pytest.raises(TypeError, match="needs a"):
        TrialJob(spec=job.spec, object=job.object, participant=job.participant, behaviours=job.behaviours,
                 policy_class=ForceThr, policy_config=object())
