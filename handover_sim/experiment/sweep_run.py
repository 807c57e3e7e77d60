"""Running a sweep: every point's trials through one executor into one store under DIR.

Each row gets its point's columns (`point`, `axis.<key>`); a trial two points plan with
the same content runs once, at the first (`experiment/sweep_share.py`); `--resume`
skips the trials already stored, so an interrupted sweep continues where it stopped. The sweep
definition (with every point's axes) is written to `DIR/sweep.json` before the first
trial; a resume with a different sweep is refused.
"""

from __future__ import annotations

import json
import logging
import sys
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping

from handover_sim.errors import ConfigError
from handover_sim.experiment.executors import make_executor
from handover_sim.experiment.plan import ContentResolver
from handover_sim.experiment.runner import _run_one, refuse_mixed_content
from handover_sim.experiment.store import RunFolder, write_json
from handover_sim.trial.job import TrialJob
from handover_sim.experiment.sweep import SWEEP_FILE, PreparedPoint, SweepConfig, load_sweep, prepare_points
from handover_sim.experiment.sweep_share import (SHARES_TRIALS, axis_cells, local_id, point_of, shared_trials,
                                                 sweep_table)

log = logging.getLogger(__name__)


def _run_rows(jobs: Iterable[tuple[TrialJob, str | None, str]], folder: RunFolder, executor: Any,
              columns: Mapping[str, Mapping[str, Any]], on_row: Callable[[dict[str, Any]], None]) -> None:
    """Run trial jobs (the runner's job function, any executor; `jobs` may be lazy),
    add each row's point columns (by point id), append it to the store as it finishes."""
    for row in executor.map_unordered(_run_one, jobs):
        row = row | dict(columns[point_of(row["trial_id"])])
        folder.append([row])
        on_row(row)


def sweep_metadata(sweep: SweepConfig, prepared: list[PreparedPoint],
                   reads: Mapping[str, str] | None = None) -> dict[str, Any]:
    """sweep.json: the definition and every point; with `reads` (trial id → the trial it
    reads, `sweep_share.shared_trials`) also what each point runs and reads."""
    points = []
    for p in prepared:
        entry = {"id": p.point.id, "axes": dict(p.point.axes), "experiment_file": str(p.experiment_file),
                 "population": p.config.population, "trials": len(p.specs)}
        if reads is not None:
            shared = [[local_id(s.trial_id), reads[s.trial_id], s.plan_index] for s in p.specs if s.trial_id in reads]
            entry |= {"runs": len(p.specs) - len(shared),
                      "trial_population": p.specs[0].population if p.specs else p.config.population}
            entry |= {"reads": shared} if shared else {}
        points.append(entry)
    meta = sweep.to_dict() | {"points": points, "trials": sum(len(p.specs) for p in prepared)}
    if reads is not None:
        meta |= {SHARES_TRIALS: True, "runs": meta["trials"] - len(reads)}
    return meta


def run_sweep(sweep_file: str | Path, out: str | Path, *, workers: int = 2, executor: Any = "local",
              address: str | None = None, resume: bool = False, progress: bool = True,
              record: str = "none", share_trials: bool = True) -> Any:
    """Run (or resume) a sweep into DIR; returns the table of all points' trials (the
    shared ones under every point that reads them, `sweep_share.sweep_table`).

    `executor` is "local", "ray" or an object with `map_unordered` (tests, benches).
    `share_trials` False: every point runs its own trials (the path of folders started
    before sweeps shared trials). A resumed folder keeps the mode it was started with."""
    import pandas as pd
    from tqdm import tqdm

    sweep = load_sweep(sweep_file)
    folder = RunFolder(Path(out).resolve())  # point files name absolute paths: one spelling of DIR
    folder.prepare(resume=resume)
    previous_path = folder.directory / SWEEP_FILE
    if not resume and previous_path.exists():
        raise ConfigError(f"already holds {SWEEP_FILE}; pass --resume to continue it or choose another --out",
                          file=folder.directory)
    if resume and folder.trials_path.exists() and not previous_path.exists():
        raise ConfigError(f"holds trials but no {SWEEP_FILE}: not a sweep folder (a protocol run?); choose another "
                          "--out", file=folder.directory)
    engine = make_executor(executor, workers, address) if isinstance(executor, str) else executor
    previous = json.loads(previous_path.read_text()) if resume and previous_path.exists() else None
    definition = json.loads(json.dumps(sweep.to_dict(), default=str))
    if previous is not None and {k: previous.get(k) for k in definition} != definition:
        changed = sorted(k for k in definition if previous.get(k) != definition[k])
        raise ConfigError(f"the sweep differs ({', '.join(changed)}) from the one this folder was started with; "
                          "resume with the same sweep file or choose another --out", file=folder.directory)
    prepared = prepare_points(sweep, folder.directory, resume=previous is not None)
    specs = [s for p in prepared for s in p.specs]
    resolver = ContentResolver()  # each point's content resolved once per distinct name
    # A folder started before trials were shared resumes as it began: every point runs its own.
    shares = share_trials if previous is None else bool(previous.get(SHARES_TRIALS))
    if previous is not None and not shares:
        log.info("%s was started before sweeps shared trials: every point runs its own", folder.directory)
    reads = shared_trials(specs, resolver) if shares else None
    meta = json.loads(json.dumps(sweep_metadata(sweep, prepared, reads), default=str))
    if previous is not None and previous != meta:
        raise ConfigError("the sweep's points differ from the ones this folder was started with; resume with the "
                          "same sweep file or choose another --out", file=folder.directory)
    folder.write_metadata(meta | {"source": str(sweep.source)}, sys.argv)
    write_json(previous_path, meta)
    columns = {p.point.id: {"point": p.point.id, **axis_cells(p.point.axes)} for p in prepared}
    runs = [s for s in specs if not reads or s.trial_id not in reads]
    done = folder.done_ids()
    if previous is not None and done:  # the stored rows must come from the content this sweep runs
        refuse_mixed_content(folder, [resolver.job(s) for s in runs if s.trial_id in done])
    todo = sum(s.trial_id not in done for s in runs)
    recordings = None if record == "none" else str(folder.recordings)
    desc = sweep.name if not reads else f"{sweep.name} ({len(reads)} shared trials read, not rerun)"
    bar = tqdm(total=len(runs), initial=len(runs) - todo, unit="trial", desc=desc, disable=not progress,
               dynamic_ncols=True)

    def on_row(row: dict[str, Any]) -> None:
        bar.set_postfix_str(f"{row['trial_id']}: {row['outcome']}", refresh=False)
        bar.update()

    # The jobs are made as the executor takes them: never all resolved at once.
    jobs = ((resolver.job(s), recordings, record) for s in runs if s.trial_id not in done)
    try:
        _run_rows(jobs, folder, engine, columns, on_row)
    finally:
        bar.close()
        folder.close()
    table = sweep_table(folder.directory, meta)
    return table if len(table) else pd.DataFrame()


__all__ = ["run_sweep", "sweep_metadata"]
