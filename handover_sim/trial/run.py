"""Running one trial job: the result, or the results-table row (never raising)."""

from __future__ import annotations

import functools
import json
import logging
from typing import Any

from handover_sim.trial.fingerprint import job_fingerprints, settings_of
from handover_sim.trial.frame import Recorder
from handover_sim.trial.job import TrialJob
from handover_sim.trial.loop import Trial
from handover_sim.trial.result import TrialResult
from handover_sim.versions import package_versions

__all__ = ["run_trial", "run_trial_row"]

log = logging.getLogger(__name__)


@functools.lru_cache(maxsize=1)
def _versions_json() -> str:
    """The package versions of this process as the row stores them (read once: 5.6 ms
    of package metadata per call)."""
    return json.dumps(package_versions(), sort_keys=True)


def run_trial(job: TrialJob, *, recorder: Recorder | None = None) -> TrialResult:
    """Build and run one trial."""
    return Trial(job).run(recorder)


def run_trial_row(job: TrialJob, *, recorder: Recorder | None = None) -> dict[str, Any]:
    """Run one trial (fed to ``recorder`` if given) and return its results-table row;
    never raises for one bad trial."""
    try:
        result = run_trial(job, recorder=recorder)
    except Exception as err:  # one broken trial must not end a batch; the row says why
        log.exception("trial %s failed", job.trial_id)
        result = TrialResult(outcome="sim_error", reason=f"{type(err).__name__}: {err}")
    row = job.spec.to_row() | result.to_row()
    row |= {"weight_class": job.object.weight_class, "object_mass_kg": job.object.mass_kg,
            "versions": _versions_json()}
    fingerprint, parts = job_fingerprints(job)
    row |= {"settings": json.dumps(settings_of(job), sort_keys=True), "fingerprint": fingerprint,
            "fingerprints": json.dumps(parts, sort_keys=True)}
    return row
