"""Running a protocol: plan → executor → run folder, resumable, with a progress bar.

The executor is one small interface (`Executor.map_unordered`, experiment/executors.py):
in this process, a local process pool, or Ray. A unit of work is one trial, or with
`pairing = "common"` one paired cell (`paired_cells`): its trials in one worker, one set-up
simulated and restored into the others (`handover_sim.trial.setup_share`).
"""

from __future__ import annotations

import logging
import os
import sys
from pathlib import Path
from typing import Any, Iterator, Literal

import pandas as pd
from tqdm import tqdm

from handover_sim.errors import ConfigError
from handover_sim.experiment.executors import Executor, make_executor
from handover_sim.experiment.plan import plan_jobs
from handover_sim.experiment.protocol import load_experiment, resolve_names
from handover_sim.experiment.store import RunFolder
from handover_sim.objects.hold_check import check_user_objects
from handover_sim.trial.fingerprint import describe_mismatch, job_fingerprints
from handover_sim.trial.job import TrialJob
from handover_sim.trial.run import error_row, run_trial_row
from handover_sim.trial.setup_share import SetupShare
from handover_sim.viz.recorder import TrialRecorder

log = logging.getLogger(__name__)

RecordMode = Literal["failed", "all", "none"]


def _recorder(recordings: str | None, record: RecordMode) -> TrialRecorder | None:
    if recordings is None or record == "none":
        return None
    return TrialRecorder(Path(recordings), keep="all" if record == "all" else "failed")


def _run_one(item: tuple[TrialJob, str | None, RecordMode]) -> dict[str, Any]:
    """One trial in a worker: the job carries all its content (nothing is read here)."""
    job, recordings, record = item
    return run_trial_row(job, recorder=_recorder(recordings, record))


def _lost(item: tuple[TrialJob, str | None, RecordMode], reason: str) -> dict[str, Any]:
    """The row of a trial whose worker process died (the executor tells which)."""
    return error_row(item[0], reason)


Cell = tuple[tuple[TrialJob, ...], str | None, RecordMode]


def cell_key(job: TrialJob) -> tuple:
    """The paired cell of a trial: what its set-up depends on, but the policy (its
    controller config is keyed in the worker, `trial.setup_share.setup_key`)."""
    spec = job.spec
    return (spec.participant, spec.population, spec.object, spec.seed, repr(spec.settings), repr(spec.robot),
            repr(spec.sensing))


def paired_cells(jobs: list[TrialJob]) -> list[tuple[TrialJob, ...]]:
    """The jobs by paired cell (`cell_key`), cells and the jobs in each in plan order."""
    cells: dict[tuple, list[TrialJob]] = {}
    for job in jobs:
        cells.setdefault(cell_key(job), []).append(job)
    return [tuple(cell) for cell in cells.values()]


def _run_cell(item: Cell) -> list[dict[str, Any]]:
    """One paired cell's trials in one worker, one after another: each its own row
    (a crash or a policy failure ends only its trial), under its own wall-clock limit
    and recorder; the set-up simulated once per setup key and restored into the rest
    (`handover_sim.trial.setup_share`)."""
    jobs, recordings, record = item
    share = SetupShare()
    return [run_trial_row(job, recorder=_recorder(recordings, record), share=share) for job in jobs]


def run_cells(executor: Executor, cells: list[Cell]) -> Iterator[dict[str, Any]]:
    """The rows of paired cells (`_run_cell`) as each cell finishes. A cell whose worker
    process died (and died again alone) is run again trial by trial, so only the trial
    that kills its process gets the lost row (`_lost`)."""
    again: list[Cell] = []

    def lost(item: Cell, reason: str) -> list[dict[str, Any]]:
        jobs, recordings, record = item
        if len(jobs) == 1:
            return [error_row(jobs[0], reason)]
        again.extend(((job,), recordings, record) for job in jobs)
        return []

    for rows in executor.map_unordered(_run_cell, cells, lost=lost):
        yield from rows
    if again:
        for rows in executor.map_unordered(_run_cell, again, lost=lost):
            yield from rows


def error_summary(table: pd.DataFrame) -> str | None:
    """'N of M trials ended in sim_error (e.g. ID: reason)', or None when none did: a
    run with errors exits with code 1 (`protocol`, `sweep`)."""
    if not len(table) or "outcome" not in table:
        return None
    errors = table[table["outcome"] == "sim_error"]
    if not len(errors):
        return None
    first = errors.iloc[0]
    return (f"{len(errors)} of {len(table)} trials ended in sim_error (e.g. {first['trial_id']}: {first['reason']}); "
            "their rows say why")


def note_workers(workers: int, trials: int) -> None:
    """Say when --workers is more than the work (the pool is clamped to it) or the CPUs."""
    cpus = os.cpu_count() or 1
    if workers > 1 and trials and workers > trials:
        log.warning("--workers %d: %d trial(s) to run, so %d worker process(es)", workers, trials, trials)
    if min(workers, trials) > cpus:
        log.warning("--workers %d on %d CPU(s): the trials share the CPUs, nothing runs faster", workers, cpus)


def planned_fingerprints(jobs: list[TrialJob]) -> dict[str, tuple[str, Any]]:
    """trial id → (its job's fingerprint, a function naming what differs from a stored
    row's per-component fingerprints), for the resume check of `RunFolder.begin`."""
    out = {}
    for job in jobs:
        fingerprint, _ = job_fingerprints(job)
        out[job.trial_id] = (fingerprint, lambda stored, job=job: describe_mismatch(job, stored))
    return out


def _same_definition(folder: RunFolder, resolved: dict[str, Any]) -> None:
    """On resume, name the keys of the experiment definition (settings included) that
    differ from the folder's (`RunFolder.begin` refuses any difference)."""
    from handover_sim.experiment.store import jsonable

    previous, now = folder.read_experiment(), jsonable(resolved)
    if not previous:
        return
    changed = sorted(k for k in set(previous) | set(now)
                     if k not in ("trials", "fingerprint") and previous.get(k) != now.get(k))
    if changed:
        raise ConfigError(f"the experiment differs in {', '.join(changed)} from the one this folder was started "
                          "with; resume with the same experiment file and --set options, or choose another --out",
                          file=folder.directory)


def refuse_mixed_content(folder: RunFolder, jobs: list[TrialJob]) -> None:
    """On resume (a sweep folder): every stored row with a fingerprint must have run
    the content its planned job would run; otherwise a `ConfigError` naming what changed."""
    import json

    from handover_sim.experiment.store import _read_part

    planned = planned_fingerprints(jobs)
    for path in folder.part_files():
        for row in _read_part(path, ["trial_id", "fingerprint", "fingerprints"]).to_pylist():
            plan = planned.get(row["trial_id"])
            if plan is not None and row.get("fingerprint") not in (None, plan[0]):
                differs = plan[1](json.loads(row["fingerprints"]) if row.get("fingerprints") else None)
                raise ConfigError(f"holds trial '{row['trial_id']}' run with other content: {differs} changed since; "
                                  "a run must not mix contents — restore it or choose another --out", file=path)


def run_protocol(
    experiment: str | Path, out: str | Path, *, workers: int = 2, resume: bool = False,
    record: RecordMode = "failed", progress: bool = True, limit: int | None = None,
    executor: Executor | str = "local", address: str | None = None, overrides: dict[str, Any] | None = None,
    share_setups: bool = True,
) -> pd.DataFrame:
    """Run (or resume) an experiment into a run folder; returns the results table.

    With `pairing = "common"` each paired cell (`paired_cells`) is one unit of work and
    its set-up is simulated once (`share_setups`; False: every trial simulates its own,
    for `handover-sim bench setup` and the tests; the rows are the same).

    Every input is checked before the first trial: experiment fields, participant,
    object and method names, the assignment, and that `out` is writable.
    """
    for bad, flag, text in ((not str(out).strip(), "--out", "must name a run folder, got an empty string"),
                            (limit is not None and limit < 1, "--limit", f"must be ≥ 1, got {limit}"),
                            (workers < 1, "--workers", f"must be ≥ 1, got {workers}")):
        if bad:
            raise ConfigError(text, field=flag)
    config = load_experiment(experiment, overrides)
    names = resolve_names(config)
    check_user_objects(names.at(name) for name in names.objects)  # robot hold check, cached
    if isinstance(executor, str):
        executor = make_executor(executor, workers, address)
    # Content (objects, participants, behaviours, policies) is resolved here, once per
    # distinct name; the jobs carry it to the workers.
    jobs = plan_jobs(config, names)
    folder = RunFolder(out)
    resolved = config.to_dict() | {"resolved_participants": list(names.participants),
                                   "resolved_objects": list(names.objects), "trials": len(jobs)}
    if resume:
        _same_definition(folder, resolved)
    done = folder.begin(resolved, [job.spec for job in jobs], resume=resume, command=sys.argv,
                        fingerprints=planned_fingerprints(jobs) if resume else None)
    if limit is not None:
        jobs = jobs[:limit]
    todo = [job for job in jobs if job.trial_id not in done]
    recordings = None if record == "none" else str(folder.recordings)
    note_workers(workers, len(todo))
    bar = tqdm(total=len(jobs), initial=len(jobs) - len(todo), unit="trial", desc=config.name,
               disable=not progress, dynamic_ncols=True)
    if config.pairing == "common" and share_setups:  # one set-up per paired cell, each cell one unit of work
        rows = run_cells(executor, [(cell, recordings, record) for cell in paired_cells(todo)])
    else:
        rows = executor.map_unordered(_run_one, [(job, recordings, record) for job in todo], lost=_lost)
    try:
        for row in rows:
            folder.append([row])
            bar.set_postfix_str(f"{row['trial_id']}: {row['outcome']}", refresh=False)
            bar.update()
    finally:
        bar.close()
        folder.close()
    return folder.load()


def bench(args: Any) -> int:
    """`handover-sim bench protocol`: run an experiment from scratch and print its wall
    time, the CPU time of the run (this process and its workers), the real-time factor
    (simulated / wall seconds) per trial and the success rate of each method (so a
    speed change that moves results shows here too)."""
    import os
    import tempfile
    import time

    experiment = args.experiment or "paper"
    with tempfile.TemporaryDirectory(prefix="handover-bench-") as tmp:
        out = args.out or str(Path(tmp) / "run")
        start, cpu_start = time.perf_counter(), os.times()
        table = run_protocol(experiment, out, workers=args.workers, record="none")
        wall, cpu_end = time.perf_counter() - start, os.times()
    cpu = sum(getattr(cpu_end, k) - getattr(cpu_start, k) for k in ("user", "system", "children_user",
                                                                    "children_system"))
    rtf = table["real_time_factor"].astype(float)
    sim = table["sim_time_s"].astype(float)
    trial_wall = table["wall_time_s"].astype(float)
    print(f"experiment {experiment}: {len(table)} trials, {sim.sum():.0f} simulated s, "
          f"{args.workers} workers")
    print(f"CPU time: {cpu:.1f} s ({cpu / max(args.workers, 1):.1f} s per worker); trials' own wall time "
          f"{trial_wall.sum():.1f} s in all")
    print(f"real-time factor per trial: mean {rtf.mean():.2f}, median {rtf.median():.2f}, min {rtf.min():.2f}")
    print(f"simulated seconds per trial: mean {sim.mean():.1f}, max {sim.max():.1f}")
    rates = table.groupby("method")["outcome"].apply(lambda o: 100.0 * (o == "success").mean())
    print("success: " + ", ".join(f"{method} {rate:.1f} %" for method, rate in rates.items()))
    print(f"wall time (target for the paper protocol on 2 workers ≤ 90 s, issue 15): {wall:.1f} s")
    return 0


__all__ = ["cell_key", "error_summary", "paired_cells", "planned_fingerprints", "refuse_mixed_content", "run_cells",
           "run_protocol"]
