"""Writing `.rrd` files: rerun chunks collected column-wise, written atomically; the
names of recording files.

The chunk API instead of a `RecordingStream`: a stream's batcher threads are never
released in Python (rerun issue #2116), so hundreds of recorded trials per worker would
pile up sleeping threads; chunks are written synchronously.
"""

from __future__ import annotations

import os
import re
import tempfile
from pathlib import Path
from typing import Any, Callable

import numpy as np

__all__ = ["APPLICATION_ID", "TIMELINE", "Chunks", "recording_filename", "recording_path", "write_rrd"]

APPLICATION_ID = "handover_sim"
TIMELINE = "sim_time"


def recording_filename(trial_id: str) -> str:
    """A filesystem-safe file name for a trial id: ``P01/mug/force_thr`` → ``P01__mug__force_thr.rrd``."""
    safe = re.sub(r"[^A-Za-z0-9._-]", "_", trial_id.replace("/", "__")).strip(".")
    return f"{safe or 'trial'}.rrd"


def recording_path(directory: str | Path, trial_id: str) -> Path:
    """Where a trial's recording lives in a recordings folder."""
    return Path(directory) / recording_filename(trial_id)


class Chunks:
    """Collects a recording as rerun chunks, written in one go by `write_rrd`; times
    are snapped to whole physics steps of ``dt_ns``."""

    def __init__(self, dt_ns: int) -> None:
        self.chunks: list[Any] = []
        self.dt_ns = dt_ns

    def time(self, seconds: np.ndarray) -> list[Any]:
        """A ``sim_time`` index column, snapped to whole steps (no float truncation of ns)."""
        import rerun as rr

        steps = np.round(np.asarray(seconds) * 1e9 / self.dt_ns).astype(np.int64)
        return [rr.TimeColumn(TIMELINE, duration=(steps * self.dt_ns).astype("timedelta64[ns]"))]

    def static(self, path: str, archetype: Any) -> None:
        from rerun.chunk import Chunk

        self.chunks.append(Chunk.from_columns(path, [], _one_row(archetype)))

    def columns(self, path: str, indexes: list[Any], columns: Any) -> None:
        from rerun.chunk import Chunk

        self.chunks.append(Chunk.from_columns(path, indexes, columns))

    def at(self, path: str, t_s: float, archetype: Any) -> None:
        import rerun as rr
        from rerun.chunk import Chunk

        ns = np.array([round(t_s * 1e9 / self.dt_ns) * self.dt_ns], dtype=np.int64).astype("timedelta64[ns]")
        self.chunks.append(Chunk.from_columns(path, [rr.TimeColumn(TIMELINE, duration=ns)], _one_row(archetype)))


def _one_row(archetype: Any) -> list[Any]:
    """An archetype's component batches as one row each (all instances in that row)."""
    return [batch.partition([len(batch.as_arrow_array())]) for batch in archetype.as_component_batches()]


def write_rrd(target: Path, write: Callable[[Chunks], None], *, dt_s: float, name: str, recording_id: str) -> None:
    """Collect a recording with ``write`` and write it to a temporary file beside
    ``target``, then rename it into place."""
    import rerun as rr
    from rerun.chunk import LazyChunkStream

    out = Chunks(round(dt_s * 1e9))
    out.static(rr.RECORDING_PROPERTIES_PATH, rr.archetypes.RecordingInfo(name=name))
    write(out)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    os.close(fd)
    try:
        LazyChunkStream.from_iter(out.chunks).write_rrd(tmp, application_id=APPLICATION_ID, recording_id=recording_id)
        os.chmod(tmp, 0o644)  # mkstemp's 0600 would hide recordings from the rest of a team
        os.replace(tmp, target)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
