"""``handover-sim dataset``: plan the trials of a dataset and record them into a folder.

    EXPERIMENT | POPULATION ─► participants × objects (the experiment's design, or every
    participant of the population with `objects_per_participant` objects each) × the
    data-collection policies (`handover_sim.dataset.collectors`) ─► trials, each with a
    `StepRecorder` ─► DIR/steps/part-NNNNN.parquet (one per trial) and
    DIR/trials/part-NNNNN.parquet, then DIR/trials.parquet (`handover_sim.dataset.folder`)

The study draw is the test set of every learned method: a dataset of it is refused
unless asked for explicitly (``allow_study``), with a warning.
"""

from __future__ import annotations

import logging
from dataclasses import replace
from pathlib import Path
from typing import Any, Sequence

from tqdm import tqdm

from handover_sim.config import read_toml
from handover_sim.dataset.collectors import collector
from handover_sim.dataset.folder import DatasetFolder
from handover_sim.dataset.recorder import DEFAULT_RATE_HZ, StepRecorder
from handover_sim.errors import ConfigError
from handover_sim.experiment.executors import make_executor
from handover_sim.experiment.plan import ContentResolver, plan
from handover_sim.experiment.protocol import (ExperimentConfig, ResolvedNames, experiment_from_table, experiment_path,
                                              load_experiment, resolve_names)
from handover_sim.human.profile import participants_file
from handover_sim.physics import steps_per_period
from handover_sim.trial.job import TrialJob
from handover_sim.trial.run import run_trial_row

__all__ = ["DatasetPlan", "collect", "dataset_plan", "is_study"]

log = logging.getLogger(__name__)

#: Objects in the catalogue a population dataset spreads its participants over.
_CATALOGUE_SIZE = 30


class DatasetPlan:
    """A dataset's experiment (methods = the collectors) and its trial jobs."""

    def __init__(self, config: ExperimentConfig, jobs: list[TrialJob], collectors: tuple[str, ...],
                 rate_hz: float) -> None:
        self.config, self.jobs, self.collectors, self.rate_hz = config, jobs, collectors, rate_hz

    def definition(self) -> dict[str, Any]:
        """What the folder is (checked on --resume)."""
        return self.config.to_dict() | {"collectors": list(self.collectors), "rate_hz": self.rate_hz,
                                        "trials": len(self.jobs)}


class _Resolver(ContentResolver):
    """Collector names → the collection policies (not the compared methods' registry)."""

    def policy(self, method: str, overrides=None):
        return collector(method)


def is_study(population: str) -> bool:
    """Whether a population names the study draw (scenarios/study.toml)."""
    return participants_file(population).resolve() == participants_file("study").resolve()


def _population_experiment(source: str, *, objects_per_participant: int, seed: int,
                           max_duration_s: float | None) -> ExperimentConfig:
    path = participants_file(source)
    if not path.is_file():
        raise ConfigError(f"is neither an experiment (experiments/<name>.toml or a file with 'methods') nor a "
                          f"participants file (pilot, study or a path): {path} does not exist", field="SOURCE")
    people = read_toml(path)
    n = len(people) * objects_per_participant
    if n % _CATALOGUE_SIZE:
        raise ConfigError(f"{len(people)} participants × {objects_per_participant} objects = {n} must be a multiple "
                          f"of the {_CATALOGUE_SIZE} catalogue objects (each object meets the same number of people)",
                          field="--objects-per-participant")
    table = {"name": f"dataset-{path.stem}", "population": str(path), "participants": "all", "objects": "all",
             "objects_per_participant": objects_per_participant, "participants_per_object": n // _CATALOGUE_SIZE,
             "methods": ["hold"], "master_seed": seed, "pairing": "common",
             "trial": {} if max_duration_s is None else {"max_duration_s": max_duration_s}}
    return experiment_from_table(table, file=Path.cwd() / "dataset.toml")


def _is_experiment(source: str) -> bool:
    path = experiment_path(source)
    return path.is_file() and "methods" in read_toml(path)


def dataset_plan(source: str, *, collectors: Sequence[str] = ("hold", "probe"), rate_hz: float = DEFAULT_RATE_HZ,
                 objects_per_participant: int = 5, seed: int = 0, max_duration_s: float | None = None,
                 allow_study: bool = False) -> DatasetPlan:
    """The dataset's trials: an experiment's design, or a population's participants."""
    collectors = tuple(collectors)
    if not collectors or len(set(collectors)) != len(collectors):
        raise ConfigError(f"must name distinct collection policies, got {list(collectors)}", field="--collect")
    for name in collectors:
        collector(name)
    if steps_per_period(rate_hz, 1e-3) is None:
        raise ConfigError(f"must divide the 1000 Hz physics rate (e.g. 1000, 500, 200, 100, 50 Hz), got {rate_hz}",
                          field="--rate")
    if _is_experiment(source):
        config = load_experiment(source)
        if max_duration_s is not None:
            config = replace(config, trial=replace(config.trial, max_duration_s=max_duration_s))
    else:
        config = _population_experiment(source, objects_per_participant=objects_per_participant, seed=seed,
                                        max_duration_s=max_duration_s)
    # Participants, objects and the start-pose box are checked as for a protocol; the
    # methods are the collectors (checked above, in their own registry), so a compared
    # method stands in for the check.
    names = resolve_names(replace(config, methods=("force_thr",), policy={}))
    population = names.at(config.population)
    if is_study(population):
        if not allow_study:
            raise ConfigError(f"{source!r} uses the study draw (scenarios/study.toml), the test set of the learned "
                              "methods: a dataset of it is refused; pass --allow-study to record it anyway "
                              "(never train on it)", field="SOURCE")
        log.warning("recording the study draw (scenarios/study.toml): it is the test set, never train on it")
    config = replace(config, methods=collectors, policy={})
    names = ResolvedNames(names.participants, names.objects, collectors, names.located)
    resolver = _Resolver()
    return DatasetPlan(config, [resolver.job(spec) for spec in plan(config, names)], collectors, float(rate_hz))


def _record_one(item: tuple[TrialJob, float]):
    job, rate_hz = item
    recorder = StepRecorder(rate_hz)
    row = run_trial_row(job, recorder=recorder)
    return job.spec.plan_index, row, recorder.table()


def collect(dataset: DatasetPlan, out: str | Path, *, workers: int = 2, resume: bool = False,
            progress: bool = True, command: Sequence[str] = ()) -> DatasetFolder:
    """Record every trial of `dataset` into `out` (resumable: finished trials are kept)."""
    folder = DatasetFolder(out)
    done = folder.begin(dataset.definition(), resume=resume, command=list(command))
    todo = [job for job in dataset.jobs if job.spec.plan_index not in done]
    bar = tqdm(total=len(dataset.jobs), initial=len(dataset.jobs) - len(todo), unit="trial",
               desc=dataset.config.name, disable=not progress, dynamic_ncols=True)
    executor = make_executor("local", workers)
    try:
        for index, row, steps in executor.map_unordered(_record_one, [(job, dataset.rate_hz) for job in todo]):
            folder.write(index, row, steps)
            bar.set_postfix_str(f"{row['trial_id']}: {len(steps)} rows", refresh=False)
            bar.update()
    finally:
        bar.close()
    folder.finish(len(dataset.jobs))
    return folder
