"""The run folder: one row per trial in an append-only Parquet dataset `trials/`
(`part-000000.parquet`, …), plus the resolved experiment, git revision and package
versions.

Finished trials are buffered and written as one part per batch, each part atomically
(temporary file + `os.replace`), so appending costs the same at 100 or 50,000 stored
trials and an interrupted run loses nothing that was flushed; `pd.read_parquet(
"RUN/trials")` and `pyarrow.parquet.read_table` read the parts as one table (the first
part always carries the widest schema, see `_flush_locked`). A run folder of the
earlier layout (one `trials.parquet`) still loads and resumes: new parts go beside it.
"""

from __future__ import annotations

import atexit
import hashlib
import json
import math
import os
import re
import secrets
import threading
import time
import weakref
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from handover_sim.errors import ConfigError
from handover_sim.experiment.provenance import git_revision, hold_writer_lock, package_versions  # noqa: F401

TRIALS_DIR = "trials"
#: The earlier layout: the whole table in one file, rewritten per trial.
LEGACY_TRIALS_FILE = "trials.parquet"
EXPERIMENT_FILE = "experiment.json"
RUN_FILE = "run.json"
PART_NAME = "part-{:06d}.parquet"
_PART_RE = re.compile(r"part-(\d+)\.parquet")

#: A batch is written as one part when it holds this many rows (bounds memory and part size).
FLUSH_ROWS = 1000
#: …or when the previous part is this old (s). Chosen so that a local run (a trial every
#: few seconds) writes each trial at once, while a cluster finishing 100 trials/s writes
#: ~200-row parts (250 parts for 50,000 trials); `kill -9` loses at most this much.
FLUSH_SECONDS = 2.0
#: Part-file metadata key: the fingerprint of the experiment definition that wrote it.
FINGERPRINT_KEY = b"handover_sim.experiment_fingerprint"
#: Columns that identify a stored trial within its experiment (checked on --resume).
IDENTITY_COLUMNS = ("experiment", "participant", "population", "object", "method", "session_order",
                    "plan_index", "seed", "behaviour_override")
#: Keys of experiment.json that are not part of the experiment's identity (a run started
#: with --limit N plans fewer trials but is the same experiment).
_NOT_IDENTITY = ("trials", "fingerprint")

#: Held while a part is written; taken around fork() so a child never inherits it half-way.
_IO_LOCK = threading.Lock()
os.register_at_fork(before=_IO_LOCK.acquire, after_in_parent=_IO_LOCK.release,
                    after_in_child=_IO_LOCK.release)
#: Folders with rows not yet written; flushed at interpreter exit as a last resort.
_PENDING: "weakref.WeakSet[RunFolder]" = weakref.WeakSet()


def atomic_write(path: Path, write: Callable[[Any], None]) -> None:
    """Write `path` through a temporary file in the same folder and `os.replace`.

    The temporary file is created with mode 0666 so the user's umask applies, as for
    any new file (mkstemp would make it 0600)."""
    tmp = path.parent / f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp"
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
    try:
        with os.fdopen(fd, "wb") as handle:
            write(handle)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def write_json(path: Path, data: Any) -> None:
    text = json.dumps(data, indent=2, sort_keys=True, default=str) + "\n"
    atomic_write(path, lambda handle: handle.write(text.encode()))


def jsonable(data: Any) -> Any:
    return json.loads(json.dumps(data, default=str))


def experiment_fingerprint(experiment: dict[str, Any]) -> str:
    """A hash of the experiment definition (without the planned trial count)."""
    identity = {k: v for k, v in jsonable(experiment).items() if k not in _NOT_IDENTITY}
    return hashlib.sha256(json.dumps(identity, sort_keys=True).encode()).hexdigest()[:16]


def _damaged(path: Path, why: str) -> ConfigError:
    return ConfigError(f"is not a readable part of the trial table ({why}); remove this file and run "
                       "`handover-sim protocol … --resume` to run its trials again", file=path)


def _open_part(path: Path) -> pq.ParquetFile:
    try:
        part = pq.ParquetFile(path)
    except (pa.ArrowException, OSError, ValueError) as err:
        raise _damaged(path, f"truncated, empty or not Parquet: {err}") from None
    missing = {"trial_id", "plan_index"} - set(part.schema_arrow.names)
    if missing:
        part.close()
        raise _damaged(path, f"no column {', '.join(sorted(missing))}")
    return part


def _read_part(path: Path, columns: Sequence[str] | None = None) -> pa.Table:
    part = _open_part(path)
    try:
        if columns is not None:
            columns = [c for c in columns if c in part.schema_arrow.names]
        return part.read(columns=columns)
    except (pa.ArrowException, OSError, ValueError) as err:
        raise _damaged(path, f"truncated or damaged: {err}") from None
    finally:
        part.close()


def _conform(table: pa.Table, schema: pa.Schema) -> pa.Table:
    """`table` with exactly `schema`'s columns (missing ones null), cast to its types."""
    columns = [table.column(f.name).cast(f.type) if f.name in table.column_names else pa.nulls(len(table), f.type)
               for f in schema]
    return pa.Table.from_arrays(columns, schema=schema)


def _concat(tables: list[pa.Table]) -> pa.Table:
    # int → float and null → any type, as one pandas table written at once would have.
    return pa.concat_tables([t.replace_schema_metadata(None) for t in tables], promote_options="permissive")


class RunFolder:
    """A protocol run's output folder and its append-only trial table."""

    def __init__(self, directory: str | Path, *, flush_rows: int = FLUSH_ROWS,
                 flush_seconds: float = FLUSH_SECONDS) -> None:
        self.directory = Path(directory)
        self.flush_rows = flush_rows
        self.flush_seconds = flush_seconds
        #: Written into every part's metadata (set by `begin`).
        self.fingerprint: str | None = None
        self._lock = threading.RLock()
        self._ids: set[str] | None = None
        self._buffer: list[dict[str, Any]] = []
        self._last_flush = -float("inf")
        self._timer: threading.Timer | None = None
        self._error: BaseException | None = None
        self._schema: pa.Schema | None = None
        self._next_part: int | None = None
        self._first_part: Path | None = None

    @property
    def trials_dir(self) -> Path:
        return self.directory / TRIALS_DIR

    @property
    def legacy_path(self) -> Path:
        return self.directory / LEGACY_TRIALS_FILE

    @property
    def trials_path(self) -> Path:
        """What pandas reads as the trial table: `trials/` (or a legacy `trials.parquet`)."""
        if self.trials_dir.exists() or not self.legacy_path.exists():
            return self.trials_dir
        return self.legacy_path

    @property
    def recordings(self) -> Path:
        return self.directory / "recordings"

    def part_files(self) -> list[Path]:
        """The legacy file (if any), then the parts in order."""
        files = [self.legacy_path] if self.legacy_path.is_file() else []
        if self.trials_dir.is_dir():
            names = [p for p in self.trials_dir.iterdir() if not p.name.startswith((".", "_"))]
            files += sorted(names, key=lambda p: (0, int(m[1]), "") if (m := _PART_RE.fullmatch(p.name))
                            else (1, 0, p.name))
        return files

    def prepare(self, *, resume: bool) -> None:
        """Create the folder (or check it can be resumed); fail before any trial runs."""
        d = self.directory
        if d.exists() and not d.is_dir():
            raise ConfigError("exists and is not a folder", file=d)
        if not resume and self.part_files():
            raise ConfigError("already holds trials; pass --resume to continue it or choose another --out", file=d)
        try:
            d.mkdir(parents=True, exist_ok=True)
            probe = d / ".write-test"
            probe.write_text("ok")
            probe.unlink()
        except OSError as err:
            raise ConfigError(f"output folder is not writable: {err.strerror}", file=d) from None

    def lock(self) -> None:
        """Take the folder's writer lock (one writing process per folder; `close` lets go)."""
        if getattr(self, "_writer", None) is None:
            self._writer = hold_writer_lock(self.directory)

    def begin(self, experiment: dict[str, Any], specs: Sequence[Any], *, resume: bool,
              command: list[str], fingerprints: Mapping[str, tuple[str, Callable]] | None = None) -> set[str]:
        """Prepare the folder for `experiment` (its resolved definition) and the full plan
        `specs`; on resume, check that the folder's definition AND its stored rows belong
        to this experiment and (`fingerprints`: trial id → planned fingerprint, what-differs
        function) ran its content. Writes the metadata; returns the stored trials' ids."""
        self.prepare(resume=resume)
        self.lock()
        experiment = jsonable(experiment)
        fingerprint = experiment_fingerprint(experiment)
        if resume:
            previous = self.read_experiment()
            strip = lambda e: {k: v for k, v in e.items() if k not in _NOT_IDENTITY}  # noqa: E731
            if previous is not None and strip(previous) != strip(experiment):
                raise ConfigError("the experiment differs from the one this folder was started with; resume with "
                                  "the same experiment file or choose another --out", file=self.directory)
            self._check_rows(specs, fingerprint, fingerprints or {})
        self.write_metadata(experiment | {"fingerprint": fingerprint}, command)
        self.fingerprint = fingerprint
        return self.done_ids()

    def _check_rows(self, specs: Sequence[Any], fingerprint: str, content: Mapping[str, tuple[str, Callable]]) -> None:
        planned = {s.trial_id: s.to_row() for s in specs}
        hint = "resume with the experiment this folder was started with, or choose another --out"
        for path in self.part_files():
            part = _open_part(path)
            try:
                stored = (part.schema_arrow.metadata or {}).get(FINGERPRINT_KEY)
                names = set(part.schema_arrow.names)
            finally:
                part.close()
            if stored is not None and stored.decode() != fingerprint:
                raise ConfigError(f"holds trials of another experiment definition (fingerprint {stored.decode()}, "
                                  f"this experiment is {fingerprint}); {hint}", file=path)
            extra = [c for c in ("fingerprint", "fingerprints") if content and c in names]
            for row in _read_part(path, ["trial_id", *IDENTITY_COLUMNS, *extra]).to_pylist():
                plan_row = planned.get(row["trial_id"])
                if plan_row is None:
                    raise ConfigError(f"holds trial '{row['trial_id']}' (experiment '{row.get('experiment')}'), "
                                      f"which this experiment does not plan; {hint}", file=path)
                for column in IDENTITY_COLUMNS:
                    if column in row and row[column] != plan_row[column]:
                        raise ConfigError(f"holds trial '{row['trial_id']}' with {column} = {row[column]!r}, "
                                          f"this experiment plans {column} = {plan_row[column]!r}; {hint}",
                                          file=path)
                planned_content = content.get(row["trial_id"])
                if planned_content is not None and row.get("fingerprint") not in (None, planned_content[0]):
                    differs = planned_content[1](json.loads(row["fingerprints"]) if row.get("fingerprints") else None)
                    raise ConfigError(f"holds trial '{row['trial_id']}' run with other content: {differs} changed "
                                      "since; a run must not mix contents — restore it or choose another --out", file=path)

    def write_metadata(self, experiment: dict[str, Any], command: list[str]) -> None:
        write_json(self.directory / EXPERIMENT_FILE, experiment)
        write_json(self.directory / RUN_FILE, {
            "git_revision": git_revision(),
            "packages": package_versions(),
            "command": command,
        })

    def read_experiment(self) -> dict[str, Any] | None:
        path = self.directory / EXPERIMENT_FILE
        if not path.exists():
            return None
        try:
            return json.loads(path.read_text())
        except (OSError, ValueError) as err:
            raise ConfigError(f"cannot be read ({err}); remove it to resume from the stored trials", file=path) from None

    def load(self) -> pd.DataFrame:
        """The whole table (buffered rows included), sorted by plan index."""
        self.flush()
        files = self.part_files()
        if not files:
            return pd.DataFrame()
        parts = [_read_part(p) for p in files]
        self._refuse_other_experiments(files, parts)
        table = _concat(parts).to_pandas()
        duplicated = table["trial_id"][table["trial_id"].duplicated()]
        if len(duplicated):
            raise ConfigError(f"stores trial(s) {sorted(set(duplicated))[:5]} more than once (parts of two runs "
                              "mixed?); remove the surplus part files", file=self.trials_path)
        return table.sort_values("plan_index", kind="stable").reset_index(drop=True)

    def _refuse_other_experiments(self, files: list[Path], parts: list[pa.Table]) -> None:
        """Every part written by a protocol carries its experiment's fingerprint: a part
        of another experiment (copied in) is refused, as `--resume` refuses it."""
        expected = (self.read_experiment() or {}).get("fingerprint")
        for path, part in zip(files, parts):
            stored = (part.schema.metadata or {}).get(FINGERPRINT_KEY)
            expected = expected or (stored.decode() if stored else None)
            if stored is not None and stored.decode() != expected:
                raise ConfigError(f"holds trials of another experiment (fingerprint {stored.decode()}, this folder's "
                                  f"is {expected}); remove the file or move it to its own run folder", file=path)

    def done_ids(self) -> set[str]:
        with self._lock:
            return set(self._stored_ids())

    def _stored_ids(self) -> set[str]:
        if self._ids is None:
            ids: set[str] = set()
            for path in self.part_files():
                column = _read_part(path, ["trial_id"]).column("trial_id").to_pylist()
                if ids.intersection(column) or len(set(column)) != len(column):
                    raise ConfigError("stores a trial more than once (parts of two runs mixed?); remove the "
                                      "surplus part files", file=path)
                ids.update(column)
            self._ids = ids
        return self._ids

    def append(self, rows: Iterable[dict[str, Any]]) -> None:
        """Add finished trials. Refuses a trial id already stored (or buffered). The rows
        are on disk at once if the previous part is older than `flush_seconds`, else
        within `flush_seconds` (a timer), and always after `flush`, `close` or `load`."""
        rows = list(rows)
        with self._lock:
            if self._error is not None:
                self._flush_locked()  # retry; raises if the disk still refuses
            ids = self._stored_ids()
            new = [row["trial_id"] for row in rows]
            clash = (ids & set(new)) | {t for t in new if new.count(t) > 1}
            if clash:
                raise ValueError(f"{self.directory}: trials already stored: {sorted(clash)[:5]}")
            self._buffer.extend(rows)
            ids.update(new)
            _PENDING.add(self)
            wait = self._last_flush + self.flush_seconds - time.monotonic()
            if len(self._buffer) >= self.flush_rows or wait <= 0:
                self._flush_locked()
            elif self._timer is None and math.isfinite(wait):
                self._timer = threading.Timer(wait, self._timed_flush)
                self._timer.daemon = True
                self._timer.start()

    def flush(self) -> None:
        """Write the buffered rows as one part now."""
        with self._lock:
            self._flush_locked()

    def close(self) -> None:
        """Flush, stop the timer and let go of the writer lock (call at the end of a run,
        also when interrupted)."""
        self.flush()
        writer, self._writer = getattr(self, "_writer", None), None
        if writer is not None:
            writer.close()

    def _timed_flush(self) -> None:
        with self._lock:
            self._timer = None
            try:
                self._flush_locked()
            except Exception as err:  # kept; raised by the next append or flush
                self._error = err

    def _flush_locked(self) -> None:
        if self._timer is not None:
            self._timer.cancel()
            self._timer = None
        if not self._buffer:
            self._error = None
            return
        batch = pa.Table.from_pandas(pd.DataFrame(self._buffer), preserve_index=False).replace_schema_metadata(None)
        self.trials_dir.mkdir(parents=True, exist_ok=True)
        if self._next_part is None:  # once per store: later flushes never list the folder
            files = [p for p in self.part_files() if p.parent == self.trials_dir]
            numbers = [int(m[1]) for p in files if (m := _PART_RE.fullmatch(p.name))]
            self._next_part = max(numbers, default=-1) + 1
            self._first_part = files[0] if files else None
            if files:
                first = _open_part(files[0])
                self._schema = first.schema_arrow.remove_metadata()
                first.close()
        schema = batch.schema if self._schema is None else self._unify(self._schema, batch.schema)
        meta = {FINGERPRINT_KEY: self.fingerprint.encode()} if self.fingerprint else None
        with _IO_LOCK:
            if self._schema is not None and schema != self._schema:
                # Readers of the dataset take the first part's schema: widen it (e.g. a
                # column null so far is now bool), keeping its own fingerprint.
                first = _read_part(self._first_part)
                widened = _conform(first.replace_schema_metadata(None), schema).replace_schema_metadata(
                    first.schema.metadata)
                atomic_write(self._first_part, lambda handle: pq.write_table(widened, handle))
            table = _conform(batch, schema).replace_schema_metadata(meta)
            path = self.trials_dir / PART_NAME.format(self._next_part)
            atomic_write(path, lambda handle: pq.write_table(table, handle))
        self._schema = schema
        self._first_part = self._first_part or path
        self._next_part += 1
        self._buffer.clear()
        self._error = None
        self._last_flush = time.monotonic()
        _PENDING.discard(self)

    def _unify(self, stored: pa.Schema, batch: pa.Schema) -> pa.Schema:
        try:
            return pa.unify_schemas([stored, batch], promote_options="permissive")
        except (pa.ArrowTypeError, pa.ArrowInvalid) as err:
            raise ValueError(f"{self.directory}: a row's column types do not match the stored trials: {err}") from None


@atexit.register
def _flush_pending() -> None:
    for folder in list(_PENDING):
        try:
            folder.flush()
        except Exception:  # nothing more can be done at exit; the trials re-run on --resume
            pass
