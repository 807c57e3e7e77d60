"""Running one trial job: the result, or the results-table row (never raising)."""

from __future__ import annotations

import functools
import json
import logging
from pathlib import Path
from typing import Any

from handover_sim.experiment.store import package_versions
from handover_sim.trial.fingerprint import job_fingerprints, settings_of
from handover_sim.trial.frame import Recorder
from handover_sim.trial.job import TrialJob
from handover_sim.trial.loop import Trial
from handover_sim.trial.outcome import crashed
from handover_sim.trial.result import TrialResult
from handover_sim.viz.recorder import TrialRecorder

__all__ = ["run_trial", "run_trial_row", "trial_row"]

log = logging.getLogger(__name__)


@functools.lru_cache(maxsize=1)
def _versions_json() -> str:
    """The package versions of this process as the row stores them (read once: 5.6 ms
    of package metadata per call)."""
    return json.dumps(package_versions(), sort_keys=True)


def run_trial(job: TrialJob, *, recorder: Recorder | None = None) -> TrialResult:
    """Build and run one trial."""
    return Trial(job).run(recorder)


def run_trial_row(job: TrialJob, *, recordings_dir: Path | None = None, record: str = "none") -> dict[str, Any]:
    """Run one trial and return its results-table row; never raises for one bad trial."""
    recorder = None
    if recordings_dir is not None and record != "none":
        recorder = TrialRecorder(recordings_dir, keep="all" if record == "all" else "failed")
    try:
        result = run_trial(job, recorder=recorder)
    except Exception as err:  # one broken trial must not end a batch; the row says why
        log.exception("trial %s failed", job.trial_id)
        result = crashed(err)
    return trial_row(job, result)


def trial_row(job: TrialJob, result: TrialResult) -> dict[str, Any]:
    """The results-table row of a job's result (the protocol's and the environment's)."""
    row = job.spec.to_row() | result.to_row()
    row |= {"weight_class": job.object.weight_class, "object_mass_kg": job.object.mass_kg,
            "versions": _versions_json()}
    fingerprint, parts = job_fingerprints(job)
    row |= {"settings": json.dumps(settings_of(job), sort_keys=True), "fingerprint": fingerprint,
            "fingerprints": json.dumps(parts, sort_keys=True)}
    return row
