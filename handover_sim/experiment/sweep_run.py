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
from handover_sim.experiment.runner import _lost, _run_one, note_workers, refuse_mixed_content
from handover_sim.experiment.store import RunFolder, write_json
from handover_sim.trial.job import TrialJob
from handover_sim.experiment.sweep import (SWEEP_FILE, PreparedPoint, SweepConfig, load_sweep, point_count,
                                           prepare_points)
from handover_sim.experiment.sweep_share import (SHARES_TRIALS, axis_cells, local_id, point_of, shared_trials,
                                                 sweep_table)

log = logging.getLogger(__name__)

#: Above this many points a sweep is refused unless `max_points` (`--max-points`)
#: allows it: points are prepared at about 64 a second before the first trial.
MAX_POINTS = 1000


def _run_rows(jobs: Iterable[tuple[TrialJob, str | None, str]], folder: RunFolder, executor: Any,
              columns: Mapping[str, Mapping[str, Any]], on_row: Callable[[dict[str, Any]], None]) -> None:
    """Run trial jobs (the runner's job function, any executor; `jobs` may be lazy),
    add each row's point columns (by point id), append it to the store as it finishes."""
    for row in executor.map_unordered(_run_one, jobs, lost=_lost):
        row = row | dict(columns[point_of(row["trial_id"])])
        folder.append([row])
        on_row(row)


def _remove_stale_point_files(directory: Path, prepared: list[PreparedPoint]) -> None:
    """Point and cohort files of an earlier plan in a reused folder would read as this
    sweep's: only this plan's are kept."""
    keep = {p.experiment_file.resolve() for p in prepared} | {p.cohort_file.resolve() for p in prepared
                                                               if p.cohort_file is not None}
    for sub in ("points", "cohorts"):
        for path in sorted((directory / sub).glob("*.toml")) if (directory / sub).is_dir() else ():
            if path.resolve() not in keep:
                path.unlink()


def sweep_metadata(sweep: SweepConfig, prepared: list[PreparedPoint], reads: Mapping[str, str] | None = None,
                   directory: Path | None = None) -> dict[str, Any]:
    """sweep.json: the definition and every point, paths inside `directory` relative to
    it (a copied or moved sweep folder resumes); with `reads` (trial id → the trial it
    reads, `sweep_share.shared_trials`) also what each point runs and reads."""
    def inside(path: Any) -> str:
        return _in_folder(str(path), directory) if directory is not None else str(path)

    points = []
    for p in prepared:
        entry = {"id": p.point.id, "axes": dict(p.point.axes), "experiment_file": inside(p.experiment_file),
                 "population": inside(p.config.population), "trials": len(p.specs)}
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


def _in_folder(path: str, directory: Path) -> str:
    """`path` relative to `directory` if it lies inside it (also as stored by an earlier
    version, absolute), else unchanged."""
    prefix = str(directory).rstrip("/") + "/"
    return path[len(prefix):] if path.startswith(prefix) else path


def _relative_points(meta: dict[str, Any], directory: Path) -> dict[str, Any]:
    points = [p | {k: _in_folder(str(p[k]), directory) for k in ("experiment_file", "population") if k in p}
              for p in meta.get("points", [])]
    return meta | {"points": points}


def run_sweep(sweep_file: str | Path, out: str | Path, *, workers: int = 2, executor: Any = "local",
              address: str | None = None, resume: bool = False, progress: bool = True,
              record: str = "none", max_points: int = MAX_POINTS, share_trials: bool = True) -> Any:
    """Run (or resume) a sweep into DIR; returns the table of all points' trials (the
    shared ones under every point that reads them, `sweep_share.sweep_table`).

    `executor` is "local", "ray" or an object with `map_unordered` (tests, benches).
    `share_trials` False: every point runs its own trials (the path of folders started
    before sweeps shared trials); a resumed folder keeps the mode it was started with.
    The folder's writer lock is held from the start: a second sweep (or protocol) on DIR
    is refused. A sweep of more than `max_points` points is refused before anything is
    prepared."""
    sweep = load_sweep(sweep_file)
    points = point_count(sweep)
    if points > max_points:
        raise ConfigError(f"plans {points:,} points, more than the {max_points:,} allowed; preparing them alone takes "
                          f"about {points / 64 / 60:,.0f} min before the first trial. Reduce the axes, or pass "
                          f"--max-points {points} to run it anyway", file=sweep.source, field="axis")
    log.info("sweep %s: %d point(s) (%s of %d axes)", sweep.name, points, sweep.combine, len(sweep.axes))
    folder = RunFolder(Path(out).resolve())  # point files name absolute paths: one spelling of DIR
    folder.prepare(resume=resume)
    folder.lock()  # before anything is read or written: another sweep may be writing DIR
    try:
        return _run_locked(sweep, folder, workers=workers, executor=executor, address=address, resume=resume,
                           progress=progress, record=record, share_trials=share_trials)
    finally:
        folder.close()


def _run_locked(sweep: SweepConfig, folder: RunFolder, *, workers: int, executor: Any, address: str | None,
                resume: bool, progress: bool, record: str, share_trials: bool) -> Any:
    import pandas as pd
    from tqdm import tqdm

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
    _remove_stale_point_files(folder.directory, prepared)
    specs = [s for p in prepared for s in p.specs]
    resolver = ContentResolver()  # each point's content resolved once per distinct name
    # A folder started before trials were shared resumes as it began: every point runs its own.
    shares = share_trials if previous is None else bool(previous.get(SHARES_TRIALS))
    if previous is not None and not shares:
        log.info("%s was started before sweeps shared trials: every point runs its own", folder.directory)
    reads = shared_trials(specs, resolver) if shares else None
    meta = json.loads(json.dumps(sweep_metadata(sweep, prepared, reads, folder.directory), default=str))
    if previous is not None and _relative_points(previous, folder.directory) != meta:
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
    if isinstance(executor, str):
        note_workers(workers, todo)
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
        folder.flush()
    table = sweep_table(folder.directory, meta)
    return table if len(table) else pd.DataFrame()


__all__ = ["run_sweep", "sweep_metadata"]
