"""A dataset folder: its layout, writing (atomic, resumable), reading and fingerprint.

    DIR/dataset.json             what was recorded (experiment, collectors, rate), the command
    DIR/steps/part-NNNNN.parquet one file per trial (NNNNN its plan index): the step rows
    DIR/trials/part-NNNNN.parquet its trial row, written after its steps (a trial is done
                                 once this file exists)
    DIR/trials.parquet           every trial row, in plan order, once all are recorded

``pd.read_parquet(DIR / "steps")`` reads every step row; the identity columns
(trial_id, participant, object, method) make a split by participant or object one line.
"""

from __future__ import annotations

import hashlib
import io
import json
from pathlib import Path
from typing import Any

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from handover_sim.errors import ConfigError
from handover_sim.experiment.store import atomic_write, jsonable, write_json
from handover_sim.trial.result import NONDETERMINISTIC_COLUMNS

__all__ = ["DatasetFolder", "IDENTITY_COLUMNS", "fingerprint", "load_steps", "load_trials"]

#: The trial's identity on every step row (from its trial row).
IDENTITY_COLUMNS = ("trial_id", "participant", "object", "method")
#: Trial-row columns that depend on the machine or the installation, not on the data.
_NOT_DATA = (*NONDETERMINISTIC_COLUMNS, "versions")


def _write_parquet(path: Path, table: pa.Table) -> None:
    def write(handle) -> None:
        buffer = io.BytesIO()
        pq.write_table(table, buffer, compression="zstd")
        handle.write(buffer.getvalue())

    atomic_write(path, write)


class DatasetFolder:
    """Writes one dataset folder (see the module docstring)."""

    def __init__(self, directory: str | Path) -> None:
        self.directory = Path(directory)
        self.steps_dir = self.directory / "steps"
        self.trials_dir = self.directory / "trials"
        self.meta_path = self.directory / "dataset.json"
        self.trials_path = self.directory / "trials.parquet"

    def begin(self, definition: dict[str, Any], *, resume: bool, command: list[str]) -> set[int]:
        """Create the folder (or check it, on resume); the plan indices already recorded."""
        definition = jsonable(definition)
        if self.meta_path.exists():
            if not resume:
                raise ConfigError("already holds a dataset; continue it with --resume or choose another --out",
                                  file=self.directory, field="--out")
            stored = json.loads(self.meta_path.read_text())["definition"]
            changed = sorted(k for k in set(stored) | set(definition) if stored.get(k) != definition.get(k))
            if changed:
                raise ConfigError(f"was recorded with another definition ({', '.join(changed)} differ); resume with "
                                  "the same source and options, or choose another --out", file=self.directory,
                                  field="--resume")
        elif self.directory.exists() and any(self.directory.iterdir()):
            raise ConfigError("exists and is not a dataset folder; choose an empty or new folder", file=self.directory,
                              field="--out")
        self.steps_dir.mkdir(parents=True, exist_ok=True)
        self.trials_dir.mkdir(parents=True, exist_ok=True)
        if not self.meta_path.exists():
            write_json(self.meta_path, {"definition": definition, "command": command})
        return {int(p.stem.split("-")[1]) for p in self.trials_dir.glob("part-*.parquet")}

    def write(self, index: int, row: dict[str, Any], steps: pa.Table) -> None:
        """One trial: its step rows, then its trial row (which marks it done)."""
        identity = {name: pa.array([row[name]] * len(steps), type=pa.string()) for name in IDENTITY_COLUMNS}
        steps = pa.table({**identity, **{name: steps.column(name) for name in steps.column_names}})
        _write_parquet(self.steps_dir / f"part-{index:05d}.parquet", steps)
        trial = pd.DataFrame([row])
        _write_parquet(self.trials_dir / f"part-{index:05d}.parquet", pa.Table.from_pandas(trial, preserve_index=False))

    def finish(self, planned: int) -> None:
        """Once every planned trial is recorded: DIR/trials.parquet in plan order."""
        parts = sorted(self.trials_dir.glob("part-*.parquet"))
        if len(parts) < planned:
            return
        table = pd.concat([pd.read_parquet(p) for p in parts], ignore_index=True).sort_values("plan_index")
        _write_parquet(self.trials_path, pa.Table.from_pandas(table.reset_index(drop=True), preserve_index=False))


def load_trials(directory: str | Path) -> pd.DataFrame:
    """The trial table of a finished dataset folder."""
    path = Path(directory) / "trials.parquet"
    if not path.is_file():
        raise ConfigError("is not a finished dataset folder (no trials.parquet); finish it with "
                          "handover-sim dataset ... --resume", file=directory, field="--data")
    return pd.read_parquet(path)


def load_steps(directory: str | Path, columns: list[str] | None = None) -> pd.DataFrame:
    """Every step row of a dataset folder, in plan order."""
    parts = sorted((Path(directory) / "steps").glob("part-*.parquet"))
    if not parts:
        raise ConfigError("holds no step rows (steps/part-*.parquet)", file=directory, field="--data")
    return pd.concat([pd.read_parquet(p, columns=columns) for p in parts], ignore_index=True)


def fingerprint(trials: pd.DataFrame, steps: pd.DataFrame) -> str:
    """sha256 of the data: the trial table (without wall times and package versions)
    and the step rows, each in plan order, hashed cell by cell (not the file bytes,
    which depend on the Parquet writer)."""
    digest = hashlib.sha256()
    table = trials.drop(columns=[c for c in _NOT_DATA if c in trials.columns]).sort_values("plan_index")
    for frame in (table.reset_index(drop=True), steps):
        digest.update(",".join(frame.columns).encode())
        digest.update(pd.util.hash_pandas_object(frame, index=False).to_numpy().tobytes())
    return digest.hexdigest()
