"""What a trial ran with: the `settings` it changed from the defaults and the
`fingerprint` of its resolved job, both stored in its results row.

The fingerprint is a sha256 over the job's content, kept per component so a mismatch
can be named: the object spec, the participant profile, the behaviour library, the
policy (class and config, overrides included), the trial settings, the robot and
sensing settings and the package version. `--resume` compares the stored rows'
fingerprints with the planned jobs' (`handover_sim.experiment.store`), so a run never
mixes trials of different content (e.g. a policy file edited between two sessions).
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import math
from importlib import metadata
from typing import Any, Mapping

import numpy as np

from handover_sim.trial.spec import WALL_LIMIT_S, TrialSettings
from handover_sim.policy.loading import policy_source
from handover_sim.robot.settings import RobotSettings
from handover_sim.sensing.config import SensingConfig
from handover_sim.trial.job import TrialJob

__all__ = ["COMPONENTS", "canonical", "describe_mismatch", "job_fingerprints", "non_default", "settings_of"]

#: The components of a fingerprint, in the order they are hashed.
COMPONENTS = ("object", "participant", "behaviours", "policy", "trial", "robot", "sensing", "version")
#: Fields that say where content was read from, not what it is (a moved checkout is
#: the same content).
_LOCATION_FIELDS = {"BehaviourLibrary": ("source",), "ObjectSpec": ("file",), "ParticipantProfile": ("source",)}


def canonical(value: Any) -> Any:
    """JSON-ready content of a value: dataclasses by field, mappings sorted, arrays as
    lists, floats exactly (repr), classes by module and qualified name."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        skip = _LOCATION_FIELDS.get(type(value).__name__, ())
        return {"__type__": type(value).__qualname__,
                **{f.name: canonical(getattr(value, f.name)) for f in dataclasses.fields(value) if f.name not in skip}}
    if isinstance(value, Mapping):
        return {str(k): canonical(v) for k, v in sorted(value.items(), key=lambda kv: str(kv[0]))}
    if isinstance(value, np.ndarray):
        return canonical(value.tolist())
    if isinstance(value, (list, tuple)):
        return [canonical(v) for v in value]
    if isinstance(value, type):
        return f"{value.__module__}:{value.__qualname__}"
    if isinstance(value, (bool, int, str)) or value is None:
        return value
    if isinstance(value, (float, np.floating)):
        return repr(float(value)) if not math.isfinite(value) else float(value)
    if isinstance(value, np.integer):
        return int(value)
    return repr(value)


def _digest(value: Any) -> str:
    return hashlib.sha256(json.dumps(canonical(value), sort_keys=True).encode()).hexdigest()


@functools.lru_cache(maxsize=1)
def _version() -> str:
    try:
        return metadata.version("handover-sim")
    except metadata.PackageNotFoundError:
        return "not installed"


def _trial_content(settings: TrialSettings) -> dict[str, Any]:
    """The trial settings as hashed: the wall-clock limit only when it is not the default
    (it was added later; runs before it stay resumable)."""
    content = canonical(settings)
    if settings.wall_limit_s == WALL_LIMIT_S:
        content.pop("wall_limit_s")
    return content


def job_fingerprints(job: TrialJob) -> tuple[str, dict[str, str]]:
    """(the job's fingerprint, the fingerprint of each component)."""
    spec = job.spec
    parts = {
        "object": _digest(job.object),
        "participant": _digest(job.participant),
        "behaviours": _digest(job.behaviours),
        "policy": _digest({"class": job.policy_class, "config": job.policy_config}),
        "trial": _digest(_trial_content(spec.settings)),
        "robot": _digest(spec.robot),
        "sensing": _digest(spec.sensing),
        "version": _digest(_version()),
    }
    whole = hashlib.sha256(json.dumps([parts[k] for k in COMPONENTS]).encode()).hexdigest()
    return whole, parts


def component_sources(job: TrialJob) -> dict[str, str]:
    """Where each component of a job comes from, in words (for a mismatch message)."""
    from handover_sim.human.profile import participants_file

    spec = job.spec
    return {
        "object": f"the object {spec.object!r} (its catalogue entry or file)",
        "participant": f"participant {spec.participant} in {participants_file(spec.population)}",
        "behaviours": f"the behaviour library {job.behaviours.source or '(default)'}",
        "policy": f"the policy file {policy_source(spec.method)}"
                  + (f" with overrides {json.dumps(dict(spec.policy), sort_keys=True)}" if spec.policy else ""),
        "trial": "the experiment's [trial] settings",
        "robot": "the experiment's [robot] settings",
        "sensing": "the experiment's [sensing] settings",
        "version": f"the handover-sim package version (now {_version()})",
    }


def describe_mismatch(job: TrialJob, stored: Mapping[str, str] | None) -> str:
    """What differs between a job and a stored row's component fingerprints."""
    _, parts = job_fingerprints(job)
    if not stored:
        return "content (the stored row has no per-component fingerprints)"
    sources = component_sources(job)
    changed = [k for k in COMPONENTS if stored.get(k) != parts[k]]
    return "; ".join(sources[k] for k in changed) or "content"


def non_default(value: Any, default: Any) -> Any:
    """The fields of a dataclass that differ from `default`, nested; None if none."""
    if dataclasses.is_dataclass(value) and type(value) is type(default):
        out = {}
        for f in dataclasses.fields(value):
            diff = non_default(getattr(value, f.name), getattr(default, f.name))
            if diff is not None:
                out[f.name] = diff
        return out or None
    return None if canonical(value) == canonical(default) else canonical(value)


def settings_of(job: TrialJob) -> dict[str, Any]:
    """The resolved settings a trial ran with that differ from the defaults: robot,
    sensing, policy overrides and trial settings (an empty table: all defaults)."""
    spec = job.spec
    out: dict[str, Any] = {}
    for name, value, default in (("robot", spec.robot, RobotSettings()), ("sensing", spec.sensing, SensingConfig()),
                                 ("trial", spec.settings, TrialSettings())):
        diff = non_default(value, default)
        if diff is not None:
            out[name] = diff
    if spec.policy:
        out["policy"] = {spec.method: canonical(dict(spec.policy))}
    return out
