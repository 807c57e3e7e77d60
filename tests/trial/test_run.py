"""Running one trial job: a trial past its wall-clock limit, or one that raises, becomes
its row's sim_error with the reason; the limit's default changes no fingerprint."""

import time

from handover_sim.experiment.plan import resolve_job
from handover_sim.trial.spec import WALL_LIMIT_S, TrialSettings, TrialSpec
from handover_sim.trial.fingerprint import job_fingerprints, settings_of
from handover_sim.trial.run import run_trial_row

SLEEPS = "tests.policy.misbehaving:Sleeps"


def _job(method: str, **settings):
    return resolve_job(TrialSpec(trial_id=f"X01/toothbrush/{method}", experiment="tests", participant="X01",
                                 population="pilot", object="toothbrush", method=method, session_order=0,
                                 plan_index=0, seed=3, settings=TrialSettings(max_duration_s=2.0, **settings)))


def test_a_stuck_policy_becomes_the_trials_error_row_at_the_wall_limit():
    """A step that sleeps 1 s (2,000 steps) stalled a batch for half an hour; the limit
    ends it after 2 s of wall-clock time."""
    start = time.monotonic()
    row = run_trial_row(_job(SLEEPS, wall_limit_s=2.0))
    took = time.monotonic() - start
    assert row["outcome"] == "sim_error"
    assert "ran past its wall-clock limit ([trial] wall_limit_s = 2 s)" in row["reason"]
    assert 2.0 <= took < 20.0
    assert '"wall_limit_s": 2.0' in row["settings"]


def test_the_default_wall_limit_is_not_in_the_fingerprint_or_the_settings():
    default, other = _job("force_thr"), _job("force_thr", wall_limit_s=30.0)
    assert default.settings.wall_limit_s == WALL_LIMIT_S == 600.0
    assert settings_of(default) == {"trial": {"max_duration_s": 2.0}}
    # The hash of the [trial] settings as they were before the limit existed:
    from handover_sim.trial.fingerprint import _digest, canonical

    before = {k: v for k, v in canonical(default.settings).items() if k != "wall_limit_s"}
    assert job_fingerprints(default)[1]["trial"] == _digest(before)
    assert job_fingerprints(other)[1]["trial"] != job_fingerprints(default)[1]["trial"]
