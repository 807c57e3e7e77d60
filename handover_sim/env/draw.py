"""Which trial a reset names: an experiment's world, a seed's draw, or a planned trial.

The environment's world is an experiment (`experiments/<name>.toml`, default "pilot":
the pilot population, 12 objects, the paper's trial settings), optionally with another
population (a name or a participants file) and another object list. Its trials are
made exactly as a protocol's (`handover_sim.experiment.plan`):

- ``reset(seed=s)`` draws participant i and object j with
  ``np.random.default_rng(SeedSequence(s, spawn_key=(2,)))`` (uniform; tag 2 keeps the
  draw apart from a plan's design draw, tag 0, and its trial seeds, tag 1), and the
  trial's seed is ``trial_seed(s, participant, object, None)``: the seed a paired
  ("common") experiment with master seed s gives that participant × object. The trial
  spawns its robot, sensing and human streams from it as every protocol trial does.
  Its id is ``<participant>/<object>/<method>/seed=<s>``.
- ``reset(options={"trial": "<participant>/<object>/<method>"})`` replays that trial of
  the experiment file's own plan (population and objects as the file has them): its `TrialSpec`, seed and `TrialJob`, so the environment
  meets exactly the human, start pose and noise the protocol's trial met.

Either way the job is made by the plan's `ContentResolver` (each object, participants
file and policy file read once per environment).
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any, Mapping

import numpy as np

from handover_sim.errors import ConfigError
from handover_sim.experiment.plan import ContentResolver, plan, trial_seed
from handover_sim.experiment.protocol import ExperimentConfig, ResolvedNames, TrialSpec, load_experiment, resolve_names
from handover_sim.trial.job import TrialJob

__all__ = ["DRAW_TAG", "TrialSource"]

#: Spawn-key tag of the environment's participant × object draw (see the module docstring).
DRAW_TAG = 2


class TrialSource:
    """The experiment's world and the jobs of its trials, by seed or by planned trial id."""

    def __init__(self, experiment: str = "pilot", *, population: str | None = None,
                 objects: list[str] | tuple[str, ...] | str | None = None) -> None:
        config = self.experiment = load_experiment(experiment)
        if population is not None:
            config = replace(config, population=population, participants=())
        if objects is not None:
            if objects == "all":
                objects = ()
            elif isinstance(objects, str) or not all(isinstance(o, str) for o in objects):
                raise ConfigError(f'must be "all" or a list of object names, got {objects!r}', field="objects")
            config = replace(config, objects=tuple(objects))
        self.config: ExperimentConfig = config
        # Every participant, object and method checked (and "all" expanded) as for a protocol.
        self.names: ResolvedNames = resolve_names(config)
        self.resolver = ContentResolver()
        self._planned: dict[str, TrialSpec] | None = None

    def drawn(self, seed: int, method: str, policy: Mapping[str, Any] | None = None) -> TrialJob:
        """The trial seed `seed` names, run with `method` (its policy file, `policy` merged)."""
        if not (isinstance(seed, (int, np.integer)) and 0 <= int(seed) < 2**63):
            raise ConfigError(f"must be an integer in [0, 2**63), got {seed!r}", field="seed")
        seed = int(seed)
        names, config = self.names, self.config
        rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(DRAW_TAG,)))
        participant = names.participants[int(rng.integers(len(names.participants)))]
        obj = names.objects[int(rng.integers(len(names.objects)))]
        merged = dict(config.policy.get(method, {})) | dict(policy or {})
        spec = TrialSpec(
            trial_id=f"{participant}/{obj}/{method}/seed={seed}", experiment=config.name, participant=participant,
            population=names.at(config.population), object=names.at(obj), method=names.at(method),
            session_order=0, plan_index=0, seed=trial_seed(seed, participant, obj, None),
            behaviour=config.behaviour, settings=config.trial, robot=config.robot, sensing=config.sensing,
            policy=merged)
        return self.resolver.job(spec)

    def planned(self, trial_id: str) -> TrialJob:
        """The experiment's own trial `trial_id` (`<participant>/<object>/<method>`)."""
        if self._planned is None:  # the experiment file's own plan (without the world's changes)
            self._planned = {spec.trial_id: spec for spec in plan(self.experiment)}
        if trial_id not in self._planned:
            some = ", ".join(list(self._planned)[:3])
            raise ConfigError(f"no trial {trial_id!r} in the plan of experiment {self.experiment.name!r} "
                              f"({len(self._planned)} trials, e.g. {some})", field="options.trial")
        return self.resolver.job(self._planned[trial_id])
