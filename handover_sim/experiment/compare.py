"""Two runs' trial tables compared cell by cell, apart from the columns that depend on
the machine (timing) and the package versions: how a refactor shows it changed no
result, and how a change meant to move results lists the trials it moved."""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from handover_sim.errors import ConfigError
from handover_sim.experiment.store import RunFolder
from handover_sim.experiment.sweep import is_sweep_folder
from handover_sim.experiment.sweep_share import sweep_table
from handover_sim.trial.result import NONDETERMINISTIC_COLUMNS

__all__ = ["Comparison", "compare_runs"]

#: Columns never compared: machine-dependent timing, and the versions of the packages.
IGNORED = frozenset(NONDETERMINISTIC_COLUMNS) | {"versions"}


@dataclass
class Comparison:
    """What differs between two trial tables."""

    rows: int
    columns: list[str]
    only_in_one: list[str] = field(default_factory=list)
    missing_trials: list[str] = field(default_factory=list)
    #: (trial id, column, first value, second value) for every differing cell.
    cells: list[tuple[str, str, Any, Any]] = field(default_factory=list)

    @property
    def identical(self) -> bool:
        return not self.missing_trials and not self.cells

    def outcome_changes(self) -> list[tuple[str, Any, Any]]:
        return [(t, a, b) for t, c, a, b in self.cells if c == "outcome"]


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return bool(a == b) if not (a is None or b is None) else a is b


def compare_tables(first: pd.DataFrame, second: pd.DataFrame) -> Comparison:
    for name, table in (("first", first), ("second", second)):
        if "trial_id" not in table:
            raise ConfigError(f"the {name} table has no trial_id column")
    columns = sorted((set(first.columns) & set(second.columns)) - IGNORED - {"trial_id"})
    only = sorted((set(first.columns) ^ set(second.columns)) - IGNORED)
    a, b = first.set_index("trial_id"), second.set_index("trial_id")
    missing = sorted(set(a.index) ^ set(b.index))
    common = sorted(set(a.index) & set(b.index))
    cells = [(tid, col, a.at[tid, col], b.at[tid, col]) for col in columns for tid in common
             if not _same(a.at[tid, col], b.at[tid, col])]
    return Comparison(rows=len(common), columns=columns, only_in_one=only, missing_trials=missing, cells=cells)


def compare_runs(first: str, second: str, *, methods: list[str] | None = None) -> Comparison:
    """Compare the trial tables of two run folders (protocol or sweep: every point's
    trials, a shared trial under each point that reads it); with `methods`, only those
    methods' trials (e.g. a run with a diagnostic added against one without)."""
    return compare_tables(*only_methods([_table(first), _table(second)], methods))


def only_methods(tables: list[pd.DataFrame], methods: list[str] | None) -> list[pd.DataFrame]:
    """The tables' rows of `methods` (all rows without `methods`)."""
    if not methods:
        return tables
    return [t[t["method"].isin(methods)] if "method" in t else t for t in tables]


def _table(directory: str) -> pd.DataFrame:
    table = sweep_table(directory) if is_sweep_folder(directory) else RunFolder(directory).load()
    return inside_run_relative(table, directory)


#: How a path inside the compared run folder is written for the comparison.
RUN_PREFIX = "<run>/"


def inside_run_relative(table: pd.DataFrame, directory: str) -> pd.DataFrame:
    """Paths of files inside the run folder (a sweep's drawn cohorts, in the `population`
    column) written as ``<run>/…``, so that the same sweep run into two folders compares
    equal; every other value as it is."""
    roots = {str(Path(directory)) + os.sep, str(Path(directory).resolve()) + os.sep}

    def relative(value: Any) -> Any:
        if isinstance(value, str):
            for root in roots:
                if value.startswith(root):
                    return RUN_PREFIX + value[len(root):]
        return value

    table = table.copy()
    for column in table.columns:
        if table[column].dtype == object or pd.api.types.is_string_dtype(table[column]):
            table[column] = table[column].map(relative)
    return table
