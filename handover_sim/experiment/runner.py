"""Running a protocol: plan → executor → run folder, resumable, with a progress bar.

The executor is one small interface (`Executor.map_unordered`, experiment/executors.py):
in this process, a local process pool, or Ray.
"""

from __future__ import annotations

import logging
import sys
from pathlib import Path
from typing import Any, Literal

import pandas as pd
from tqdm import tqdm

from handover_sim.experiment.protocol import TrialSpec, load_experiment, plan, resolve_names
from handover_sim.experiment.executors import Executor, make_executor
from handover_sim.experiment.store import RunFolder

log = logging.getLogger(__name__)

RecordMode = Literal["failed", "all", "none"]


def _run_one(job: tuple[TrialSpec, str | None, RecordMode]) -> dict[str, Any]:
    from handover_sim.trial.loop import run_trial_row

    spec, recordings, record = job
    return run_trial_row(spec, recordings_dir=None if recordings is None else Path(recordings), record=record)


def run_protocol(
    experiment: str | Path, out: str | Path, *, workers: int = 2, resume: bool = False,
    record: RecordMode = "failed", progress: bool = True, limit: int | None = None,
    executor: Executor | str = "local", address: str | None = None,
) -> pd.DataFrame:
    """Run (or resume) an experiment into a run folder; returns the results table.

    Every input is checked before the first trial: experiment fields, participant,
    object and method names, the assignment, and that `out` is writable.
    """
    config = load_experiment(experiment)
    names = resolve_names(config)
    specs = plan(config, names)
    if isinstance(executor, str):
        executor = make_executor(executor, workers, address)
    folder = RunFolder(out)
    resolved = config.to_dict() | {"resolved_participants": list(names.participants),
                                   "resolved_objects": list(names.objects), "trials": len(specs)}
    done = folder.begin(resolved, specs, resume=resume, command=sys.argv)
    if limit is not None:
        specs = specs[:limit]
    todo = [s for s in specs if s.trial_id not in done]
    recordings = None if record == "none" else str(folder.recordings)
    bar = tqdm(total=len(specs), initial=len(specs) - len(todo), unit="trial", desc=config.name,
               disable=not progress, dynamic_ncols=True)
    try:
        for row in executor.map_unordered(_run_one, [(s, recordings, record) for s in todo]):
            folder.append([row])
            bar.set_postfix_str(f"{row['trial_id']}: {row['outcome']}", refresh=False)
            bar.update()
    finally:
        bar.close()
        folder.close()
    return folder.load()


def bench(args: Any) -> int:
    """`handover-sim bench protocol`: run an experiment from scratch and print its wall
    time and the real-time factor (simulated / wall seconds) per trial."""
    import tempfile
    import time

    with tempfile.TemporaryDirectory(prefix="handover-bench-") as tmp:
        out = args.out or str(Path(tmp) / "run")
        start = time.perf_counter()
        table = run_protocol(args.experiment, out, workers=args.workers, record="none")
        wall = time.perf_counter() - start
    rtf = table["real_time_factor"].astype(float)
    sim = table["sim_time_s"].astype(float)
    print(f"experiment {args.experiment}: {len(table)} trials, {sim.sum():.0f} simulated s, "
          f"{args.workers} workers")
    print(f"wall time: {wall:.1f} s ({wall / 60:.1f} min; target for the paper protocol ≤ 10 min)")
    print(f"real-time factor per trial: mean {rtf.mean():.2f}, median {rtf.median():.2f}, min {rtf.min():.2f}")
    print(f"simulated seconds per trial: mean {sim.mean():.1f}, max {sim.max():.1f}")
    return 0


__all__ = ["run_protocol"]
