"""Each distinct trial of a sweep once: a trial that two points plan with the same
content (the base setting of a `combine = "each"` sweep, met by every axis; a policy
axis's other methods) is simulated at its first point, and every later point reads it.

Two planned trials are the same computation when their jobs carry the same content —
object, participant profile, behaviour library, policy class and config, trial, robot
and sensing settings (the components of `trial/fingerprint.py`) — and the same trial
identity (participant, object, method, seed, session order, forced behaviour). Where
the content was read from (a point's cohort file, its trial id and plan index) does not
enter: the rows of the shared trial are copied under the reading point's identity when
the table is loaded (`sweep_table`), so reports, plots and `compare` see every point's
trials as if each had been run. `sweep.json` says which trials a point reads (`reads`:
local trial id, the trial it reads, its plan index) and records `shares_trials`; a
folder started before sharing existed has neither and resumes running every point's
trials itself.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any, Iterable, Mapping

import pandas as pd
import pyarrow as pa

from handover_sim.experiment.plan import ContentResolver
from handover_sim.experiment.protocol import TrialSpec
from handover_sim.experiment.store import RunFolder
from handover_sim.experiment.sweep import SWEEP_FILE, axis_column
from handover_sim.trial.fingerprint import canonical

__all__ = ["SHARES_TRIALS", "ContentKeys", "axis_cells", "local_id", "point_of", "shared_trials", "sweep_table"]

#: The sweep.json flag of a folder whose points share trials.
SHARES_TRIALS = "shares_trials"


def point_of(trial_id: str) -> str:
    """The point of a sweep trial id `<point>/<participant>/<object>/<method>`."""
    return trial_id.split("/", 1)[0]


def local_id(trial_id: str) -> str:
    return trial_id.split("/", 1)[1]


def axis_cells(axes: Mapping[str, Any]) -> dict[str, Any]:
    """A point's axis values as table cells (`axis.<key>`; lists as JSON text, one
    column type per axis)."""
    return {axis_column(k): json.dumps(v) if isinstance(v, list) else v for k, v in axes.items()}


class ContentKeys:
    """The content key of planned trials: each component digested once per distinct
    object (the resolver and a point's plan share them), so keying 10^5 trials costs
    one dictionary lookup per component per trial."""

    def __init__(self, resolver: ContentResolver) -> None:
        self.resolver = resolver
        # id → (the object, its digest): the object is held so its id is not reused.
        self._digests: dict[int, tuple[Any, str]] = {}

    def _digest(self, value: Any) -> str:
        hit = self._digests.get(id(value))
        if hit is None:
            text = json.dumps(canonical(value), sort_keys=True)
            hit = self._digests[id(value)] = (value, hashlib.sha256(text.encode()).hexdigest())
        return hit[1]

    def key(self, spec: TrialSpec) -> tuple:
        job = self.resolver.job(spec)
        return (self._digest(job.object), self._digest(job.participant), self._digest(job.behaviours),
                self._digest(job.policy_class), self._digest(job.policy_config), self._digest(spec.settings),
                self._digest(spec.robot), self._digest(spec.sensing), spec.experiment, spec.participant,
                spec.object, spec.method, spec.seed, spec.session_order, spec.behaviour)


def shared_trials(specs: Iterable[TrialSpec], resolver: ContentResolver) -> dict[str, str]:
    """trial id → the earlier trial id with the same content, for every planned trial
    that repeats one (in plan order: the first occurrence runs)."""
    keys = ContentKeys(resolver)
    first: dict[tuple, str] = {}
    reads: dict[str, str] = {}
    for spec in specs:
        owner = first.setdefault(keys.key(spec), spec.trial_id)
        if owner != spec.trial_id:
            reads[spec.trial_id] = owner
    return reads


def sweep_table(directory: str | Path, meta: Mapping[str, Any] | None = None) -> pd.DataFrame:
    """The sweep folder's table with every point's trials: the stored rows, plus each
    shared trial's row under every point that reads it (its trial id, plan index,
    population, point and axis columns), sorted by plan index."""
    directory = Path(directory)
    if meta is None:
        meta = json.loads((directory / SWEEP_FILE).read_text())
    table = RunFolder(directory).load()
    if not len(table) or not meta.get(SHARES_TRIALS):
        return table
    by_id = table.set_index("trial_id", drop=False)
    axes = [c for c in table.columns if c.startswith(axis_column(""))]
    copies = []
    for point in meta["points"]:
        present = [(local, source, index) for local, source, index in point.get("reads", ()) if source in by_id.index]
        if not present:
            continue
        rows = by_id.loc[[source for _, source, _ in present]].copy()
        rows["trial_id"] = [f"{point['id']}/{local}" for local, _, _ in present]
        rows["plan_index"] = [index for _, _, index in present]
        rows["population"] = point["trial_population"]
        rows["point"] = point["id"]
        cells = axis_cells(point["axes"])
        for column in axes:
            rows[column] = cells.get(column)
        copies.append(rows)
    if not copies:
        return table
    # Through Arrow as the store reads its parts, so a copied row's cells (nulls
    # included) have the types a row stored by its own point would have.
    full = pa.Table.from_pandas(pd.concat([table, *copies], ignore_index=True), preserve_index=False).to_pandas()
    return full.sort_values("plan_index", kind="stable").reset_index(drop=True)
