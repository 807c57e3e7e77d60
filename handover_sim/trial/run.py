"""Running one trial job: the result, or the results-table row (never raising).

A trial runs under its wall-clock limit (`[trial] wall_limit_s`): a SIGALRM timer in the
thread that runs it (the main thread of a worker process, or of a serial run) raises
`TrialTimeout` into whatever the trial is doing, e.g. a user policy's `step` that
sleeps. Where no such timer can be set (not the main thread, no `setitimer`) the trial
runs without the limit. A trial that ends in any exception (a user policy's
`sys.exit` included) becomes its row's `sim_error` with the reason.
"""

from __future__ import annotations

import contextlib
import functools
import json
import logging
import signal
import threading
from typing import Any, Iterator

from handover_sim.errors import TrialTimeout
from handover_sim.trial.fingerprint import job_fingerprints, settings_of
from handover_sim.trial.frame import Recorder
from handover_sim.trial.job import TrialJob
from handover_sim.trial.loop import Trial
from handover_sim.trial.outcome import crash_reason, crashed
from handover_sim.trial.result import TrialResult
from handover_sim.trial.setup_share import SetupShare
from handover_sim.versions import package_versions

__all__ = ["error_row", "run_trial", "run_trial_row", "trial_row", "wall_limit"]

log = logging.getLogger(__name__)


@functools.lru_cache(maxsize=1)
def _versions_json() -> str:
    """The package versions of this process as the row stores them (read once: 5.6 ms
    of package metadata per call)."""
    return json.dumps(package_versions(), sort_keys=True)


@contextlib.contextmanager
def wall_limit(seconds: float, what: str) -> Iterator[None]:
    """Raise `TrialTimeout` in this thread once `seconds` of wall-clock time have passed
    (a no-op outside the main thread or without `signal.setitimer`)."""
    if threading.current_thread() is not threading.main_thread() or not hasattr(signal, "setitimer"):
        yield
        return

    def expire(signum, frame) -> None:
        raise TrialTimeout(f"{what} ran past its wall-clock limit ([trial] wall_limit_s = {seconds:g} s)")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def run_trial(job: TrialJob, *, recorder: Recorder | None = None, share: SetupShare | None = None) -> TrialResult:
    """Build and run one trial (under its wall-clock limit; raises what the trial raised);
    ``share``: the set-ups of its paired cell (`handover_sim.trial.setup_share`)."""
    with wall_limit(job.settings.wall_limit_s, f"trial {job.trial_id}"):
        return Trial(job).run(recorder, share=share)


def run_trial_row(job: TrialJob, *, recorder: Recorder | None = None,
                  share: SetupShare | None = None) -> dict[str, Any]:
    """Run one trial (fed to ``recorder`` if given: a rerun recording, the dataset's) and
    return its results-table row; never raises for one bad trial (only for an
    interruption, KeyboardInterrupt). ``share``: see `run_trial`."""
    try:
        result = run_trial(job, recorder=recorder, share=share)
    except (Exception, SystemExit, TrialTimeout) as err:  # one broken trial must not end a batch
        log.error("trial %s failed: %s", job.trial_id, crash_reason(err), exc_info=not isinstance(err, TrialTimeout))
        result = crashed(err)
    return trial_row(job, result)


def error_row(job: TrialJob, reason: str) -> dict[str, Any]:
    """The row of a trial that gave no result (e.g. its process died): `sim_error`, `reason`."""
    return trial_row(job, TrialResult(outcome="sim_error", reason=reason))


def trial_row(job: TrialJob, result: TrialResult) -> dict[str, Any]:
    """The results-table row of a job's result (the protocol's and the environment's)."""
    row = job.spec.to_row() | result.to_row()
    row |= {"weight_class": job.object.weight_class, "object_mass_kg": job.object.mass_kg,
            "versions": _versions_json()}
    fingerprint, parts = job_fingerprints(job)
    row |= {"settings": json.dumps(settings_of(job), sort_keys=True), "fingerprint": fingerprint,
            "fingerprints": json.dumps(parts, sort_keys=True)}
    return row
