"""The trial plan an experiment expands to, and the jobs that carry it to the workers.

The paper's design: each participant meets `objects_per_participant` objects, each
object meets exactly `participants_per_object` participants; every participant runs
every method on their objects, in method blocks; object and method order randomised.
One master seed determines the design; each trial's seed comes from
`np.random.SeedSequence(master_seed, spawn_key=…)` keyed by the trial's identity, so a
result never depends on worker count or execution order. With `pairing = "common"`
the key is participant × object only: every method meets the same human draw, robot
start pose and sensor noise (the trial spawns its robot, sensing and human streams from
that seed); with "independent" the method is part of the key.

Diagnostics (the experiment's `diagnostics`, e.g. the oracle release) come after every
method trial and draw nothing from the design's stream, so adding one changes no method
trial (not its seed, order or plan index). Each meets the draw of the method trials it
is paired with: with "common" one trial per participant × object under the shared seed
(`P01/mug/oracle`); with "independent" one per method trial under that trial's seed
(`P01/mug/oracle@force_thr`), the headroom of that very trial.

    experiment ─ plan() ─► [TrialSpec …] ─ ContentResolver ─► [TrialJob …] ─► executor

`plan_jobs` resolves each distinct object, participant and method once (one read of
the catalogue, the participants file, the behaviour library and each policy file) and
puts the frozen content into every job; workers read no content file.
"""

from __future__ import annotations

import json
import zlib
from dataclasses import replace
from typing import Any, Mapping

import numpy as np

from handover_sim.errors import ConfigError
from handover_sim.experiment.protocol import ExperimentConfig, ResolvedNames, resolve_names
from handover_sim.trial.spec import TrialSpec
from handover_sim.human.behaviours import BehaviourLibrary, load_behaviours
from handover_sim.human.profile import ParticipantProfile, load_participants, participants_file
from handover_sim.objects.spec import ObjectSpec
from handover_sim.objects.ycb import get_object  # the YCB scan where a root is in force
from handover_sim.policy.interface import Policy
from handover_sim.policy.loading import load_policy_config
from handover_sim.trial.job import TrialJob

__all__ = ["ContentResolver", "assign_objects", "diagnostic_specs", "plan", "plan_jobs", "resolve_job", "stable_id", "trial_seed"]

#: Spawn-key tags separating the design draw from per-trial draws.
_DESIGN_TAG = 0
_TRIAL_TAG = 1
_MAX_DESIGN_ATTEMPTS = 1000


def stable_id(text: str) -> int:
    """A process-independent integer for a name (Python's hash() is salted)."""
    return zlib.crc32(text.encode("utf-8"))


def assign_objects(
    participants: tuple[str, ...], objects: tuple[str, ...], *, per_participant: int, per_object: int,
    rng: np.random.Generator, file: str | None = None,
) -> dict[str, tuple[str, ...]]:
    """Objects for each participant so every object meets exactly `per_object`
    participants and no participant meets an object twice.

    `per_object` random permutations of the objects are laid end to end and cut into
    chunks of `per_participant`; a draw where a chunk repeats an object is redrawn.
    """
    n_p, n_o = len(participants), len(objects)
    if per_participant > n_o:
        raise ConfigError(f"{per_participant} objects per participant but only {n_o} objects",
                          file=file, field="objects_per_participant")
    if per_object > n_p:
        raise ConfigError(f"{per_object} participants per object but only {n_p} participants",
                          file=file, field="participants_per_object")
    if n_p * per_participant != n_o * per_object:
        raise ConfigError(
            f"impossible assignment: {n_p} participants × {per_participant} objects = "
            f"{n_p * per_participant} ≠ {n_o} objects × {per_object} participants = {n_o * per_object}",
            file=file, field="objects_per_participant")
    for _ in range(_MAX_DESIGN_ATTEMPTS):
        sequence = np.concatenate([rng.permutation(n_o) for _ in range(per_object)])
        chunks = sequence.reshape(n_p, per_participant)
        if all(len(set(chunk)) == per_participant for chunk in chunks):
            order = rng.permutation(n_p)
            return {participants[i]: tuple(objects[j] for j in chunks[k]) for k, i in enumerate(order)}
    raise ConfigError("no assignment without repeated objects found", file=file, field="objects_per_participant")


def trial_seed(master_seed: int, participant: str, object_name: str, method: str | None) -> int:
    """The trial's seed, from its identity alone; `method` None: the seed every method
    shares for this participant × object (paired trials)."""
    key = (_TRIAL_TAG, stable_id(participant), stable_id(object_name))
    if method is not None:
        key += (stable_id(method),)
    sequence = np.random.SeedSequence(master_seed, spawn_key=key)
    return int(sequence.generate_state(1, dtype=np.uint64)[0] >> np.uint64(1))


def plan(config: ExperimentConfig, names: ResolvedNames | None = None) -> list[TrialSpec]:
    """Expand an experiment into its ordered trial list."""
    names = names or resolve_names(config)
    rng = np.random.default_rng(np.random.SeedSequence(config.master_seed, spawn_key=(_DESIGN_TAG,)))
    assignment = assign_objects(
        names.participants, names.objects, per_participant=config.objects_per_participant,
        per_object=config.participants_per_object, rng=rng, file=config.source)
    specs: list[TrialSpec] = []
    written: list[tuple[str, str]] = []
    for participant in names.participants:
        methods = [names.methods[i] for i in rng.permutation(len(names.methods))]
        order = 0
        for method in methods:
            objects = assignment[participant]
            for j in rng.permutation(len(objects)):
                obj = objects[j]
                specs.append(TrialSpec(
                    trial_id=f"{participant}/{obj}/{method}",
                    experiment=config.name,
                    participant=participant,
                    population=names.at(config.population),
                    object=names.at(obj),
                    method=names.at(method),
                    session_order=order,
                    plan_index=len(specs),
                    seed=trial_seed(config.master_seed, participant, obj,
                                    None if config.pairing == "common" else method),
                    behaviour=config.behaviour,
                    settings=config.trial,
                    robot=config.robot,
                    sensing=config.sensing,
                    policy=dict(config.policy.get(method, {})),
                ))
                written.append((obj, method))
                order += 1
    return specs + diagnostic_specs(config, names, specs, written)


def diagnostic_specs(config: ExperimentConfig, names: ResolvedNames, specs: list[TrialSpec],
                     written: list[tuple[str, str]]) -> list[TrialSpec]:
    """The diagnostic trials paired with the method trials `specs` (see the module doc);
    `written` holds each spec's object and method as the experiment file names them."""
    out: list[TrialSpec] = []
    order = {s.participant: s.session_order + 1 for s in specs}  # after each participant's method blocks
    for diagnostic in names.diagnostics:
        seen: set[tuple[str, str]] = set()
        for spec, (obj, method) in zip(specs, written):
            if config.pairing == "common":
                if (spec.participant, obj) in seen:
                    continue
                seen.add((spec.participant, obj))
                trial_id = f"{spec.participant}/{obj}/{diagnostic}"
            else:
                trial_id = f"{spec.participant}/{obj}/{diagnostic}@{method}"
            out.append(replace(spec, trial_id=trial_id, method=names.at(diagnostic), diagnostic=True,
                               session_order=order[spec.participant], plan_index=len(specs) + len(out),
                               policy=dict(config.policy.get(diagnostic, {}))))
            order[spec.participant] += 1
    return out


class ContentResolver:
    """Names → content, each distinct name resolved once (the behaviour library is read
    once and every participant is checked against it)."""

    def __init__(self, behaviours: BehaviourLibrary | None = None) -> None:
        self.behaviours = behaviours if behaviours is not None else load_behaviours()
        self._objects: dict[str, ObjectSpec] = {}
        self._populations: dict[str, dict[str, ParticipantProfile]] = {}
        self._policies: dict[tuple[str, str], tuple[type[Policy], Any]] = {}

    def object(self, name: str) -> ObjectSpec:
        if name not in self._objects:
            self._objects[name] = get_object(name)
        return self._objects[name]

    def participant(self, participant: str, population: str) -> ParticipantProfile:
        if population not in self._populations:
            self._populations[population] = load_participants(population, library=self.behaviours)
        people = self._populations[population]
        if participant not in people:
            raise ConfigError(f"unknown participant {participant!r} in population {population!r}; "
                              f"valid: {sorted(people)}", file=participants_file(population), field="participant")
        return people[participant]

    def policy(self, method: str, overrides: Mapping[str, Any] | None = None) -> tuple[type[Policy], Any]:
        """The method's class and config, its policy file's table with `overrides` merged."""
        key = (method, json.dumps(overrides or {}, sort_keys=True))
        if key not in self._policies:
            self._policies[key] = load_policy_config(method, overrides)
        return self._policies[key]

    def job(self, spec: TrialSpec) -> TrialJob:
        policy_class, policy_config = self.policy(spec.method, spec.policy)
        return TrialJob(spec=spec, object=self.object(spec.object),
                        participant=self.participant(spec.participant, spec.population),
                        behaviours=self.behaviours, policy_class=policy_class, policy_config=policy_config)


def plan_jobs(config: ExperimentConfig, names: ResolvedNames | None = None, *,
              resolver: ContentResolver | None = None) -> list[TrialJob]:
    """The experiment's ordered trials as jobs, content resolved once per distinct name."""
    resolver = resolver or ContentResolver()
    return [resolver.job(spec) for spec in plan(config, names)]


def resolve_job(spec: TrialSpec) -> TrialJob:
    """One trial's job (``handover-sim trial``, benches, figures, tests)."""
    return ContentResolver().job(spec)
