"""Receiver-feasibility check of an object: can the simulated people take it at all?

The robot hold check (`objects/hold_check.py`) says the gripper holds the object. This
check says whether a person of the population model can take it from the gripper when
the release is perfect: a few receivers drawn from ``scenarios/population.toml`` with a
fixed seed (used nowhere else), each made to grasp firmly (``behaviour = "firm_grasp"``
forced for the whole trial), meet the oracle release, which lets go at the first step
the ground-truth firm-grasp label holds. An object that almost no receiver can take is
refused: whatever a method does with it, its failures there would be the object's.

The figures are k of n receivers, and for each failure why (the label never held before
the person's patience ran out; the label held but the object slipped or dropped after
the release; a simulation error). Results are cached by content (the object, the
package's code and content files) under ``.cache/receiver_checks``.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass, field, replace
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from handover_sim import paths
from handover_sim.errors import HandoverSimError
from handover_sim.objects.spec import ObjectSpec

if TYPE_CHECKING:
    from handover_sim.trial.job import TrialJob

__all__ = ["ReceiverCheckResult", "receiver_check", "receiver_jobs", "cached_receiver_check"]

#: Seed of the receivers' draw and of their trials: fixed, and not a seed any experiment
#: or population file uses (study 1205, pilot draws, sensitivity cohorts 101–105).
RECEIVER_SEED = 27_2027
#: Receivers per object: 4 firm-grasping people take ~4 trials of ≤ 20 simulated s, a
#: minute or less on a quiet 2-core machine; enough to tell "almost nobody" from "most".
RECEIVERS = 4
#: Cap on one check trial (s): past the longest patience a firm-grasp trial needs (the
#: grasp closes within a few seconds of contact; patience is 10–30 s).
CHECK_DURATION_S = 20.0
#: Folder of cached results, one JSON file per content hash.
RECEIVER_CACHE = paths.CACHE / "receiver_checks"


@dataclass(frozen=True, kw_only=True)
class ReceiverTrial:
    """One receiver's oracle trial."""

    receiver: str
    outcome: str
    #: Why it failed, in words ("" on success).
    why: str = ""
    firm_at_release: bool | None = None
    release_time_s: float | None = None


@dataclass(frozen=True, kw_only=True)
class ReceiverCheckResult:
    """How many firm-grasping receivers took the object from the oracle release."""

    name: str
    trials: list[ReceiverTrial] = field(default_factory=list)

    #: Fewest receivers of `RECEIVERS` that must take it: below this the object is refused
    #: (one of four is "almost nobody"); between it and all, a warning.
    MIN_TAKEN: ClassVar[int] = 2

    @property
    def taken(self) -> int:
        return sum(t.outcome == "success" for t in self.trials)

    @property
    def passed(self) -> bool:
        return self.taken >= min(self.MIN_TAKEN, len(self.trials))

    def summary(self) -> str:
        """'k of n receivers took it' and each failure's cause."""
        text = f"{self.taken} of {len(self.trials)} firm-grasping receivers took it from the oracle release"
        failed = [f"{t.receiver}: {t.why}" for t in self.trials if t.outcome != "success"]
        return text + (f"; {'; '.join(failed)}" if failed else "")


def _why(result) -> str:
    if result.outcome == "sim_error":
        return f"simulation error ({result.reason})"
    if result.outcome == "no_release":
        return (f"the firm-grasp label never held (an opposed squeeze or cradle that carries the weight) before "
                f"the trial ended at {result.end_time_s:.1f} s")
    if result.outcome == "premature_release":
        return (f"released at {result.release_time_s:.2f} s with the label firm, then "
                f"{result.reason or 'not firm after the gripper opened'}")
    return ""


def receivers() -> dict:
    """The check's receivers: `RECEIVERS` people drawn from the population model."""
    from handover_sim.human.population import draw_participants, load_population

    return draw_participants(load_population(), count=RECEIVERS, prefix="R", seed=RECEIVER_SEED)


def receiver_jobs(obj: ObjectSpec) -> list[tuple[str, "TrialJob"]]:
    """The check's trials of ``obj``: (receiver id, its oracle `TrialJob`), one per receiver."""
    from handover_sim.experiment.protocol import TrialSettings, TrialSpec
    from handover_sim.human.behaviours import load_behaviours
    from handover_sim.policy.loading import load_policy_config
    from handover_sim.trial.job import TrialJob

    library = load_behaviours()
    policy_class, policy_config = load_policy_config("oracle")
    people = receivers()
    seeds = np.random.SeedSequence(RECEIVER_SEED).generate_state(len(people), dtype=np.uint32)
    jobs = []
    for (pid, profile), seed in zip(people.items(), seeds):
        spec = TrialSpec(trial_id=f"{pid}/{obj.name}/oracle", experiment="receiver_check", participant=pid,
                         population="population_model", object=obj.name, method="oracle",
                         session_order=0, plan_index=0, seed=int(seed), behaviour="firm_grasp",
                         settings=TrialSettings(max_duration_s=CHECK_DURATION_S), diagnostic=True)
        jobs.append((pid, TrialJob(spec=spec, object=obj, participant=profile, behaviours=library,
                                   policy_class=policy_class, policy_config=policy_config)))
    return jobs


def receiver_check(obj: ObjectSpec, *, progress: bool = False) -> ReceiverCheckResult:
    """Run the oracle with each receiver grasping firmly; see the module doc."""
    from handover_sim.trial.run import run_trial

    trials = []
    items = receiver_jobs(obj)
    if progress:
        from tqdm import tqdm

        items = tqdm(items, desc=f"receivers {obj.name}", unit="trial", leave=False)
    for pid, job in items:
        try:
            result = run_trial(job)
        except HandoverSimError as err:
            trials.append(ReceiverTrial(receiver=pid, outcome="sim_error", why=f"simulation error ({err})"))
            continue
        release = None if np.isnan(result.release_time_s) else round(float(result.release_time_s), 3)
        trials.append(ReceiverTrial(receiver=pid, outcome=result.outcome, why=_why(result),
                                    firm_at_release=result.firm, release_time_s=release))
    return ReceiverCheckResult(name=obj.name, trials=trials)


def content_hash(obj: ObjectSpec) -> str:
    """Hash of the object's content, the package's code and its content files (a code
    change invalidates the cache: the check runs whole trials)."""
    digest = hashlib.sha256(repr(replace(obj, file=None)).encode("utf-8"))
    package = paths.ROOT / "handover_sim"
    files = sorted(package.rglob("*.py")) + sorted(paths.ROOT.glob("assets/*.xml")) + \
        sorted(paths.ROOT.glob("scenarios/*.toml")) + [paths.policy_file("oracle")]
    for path in files:
        digest.update(str(path.relative_to(paths.ROOT)).encode("utf-8"))
        digest.update(path.read_bytes())
    return digest.hexdigest()[:32]


def cached_receiver_check(obj: ObjectSpec, *, progress: bool = False) -> ReceiverCheckResult:
    """`receiver_check`, reusing a result cached for the same content."""
    cached = RECEIVER_CACHE / f"{content_hash(obj)}.json"
    if cached.is_file():
        try:
            data = json.loads(cached.read_text())
            return ReceiverCheckResult(name=data["name"], trials=[ReceiverTrial(**t) for t in data["trials"]])
        except (ValueError, TypeError, KeyError, OSError):
            pass  # a damaged cache entry: check again
    result = receiver_check(obj, progress=progress)
    RECEIVER_CACHE.mkdir(parents=True, exist_ok=True)
    temporary = cached.with_suffix(".tmp")
    temporary.write_text(json.dumps(asdict(result)))
    temporary.replace(cached)
    return result

