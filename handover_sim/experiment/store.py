"""The run folder: one row per trial in `trials.parquet`, written atomically so an
interrupted run loses nothing and resumes where it stopped; plus the resolved
experiment, git revision and package versions.
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import tempfile
from importlib import metadata
from pathlib import Path
from typing import Any, Iterable

import pandas as pd

from handover_sim import paths
from handover_sim.errors import ConfigError

TRIALS_FILE = "trials.parquet"
EXPERIMENT_FILE = "experiment.json"
RUN_FILE = "run.json"

#: Packages whose versions are stored with every run (and every trial row).
TRACKED_PACKAGES = ("handover-sim", "mujoco", "numpy", "scipy", "cvxpy", "clarabel", "trimesh", "dm-control")


def package_versions() -> dict[str, str]:
    versions = {"python": platform.python_version()}
    for name in TRACKED_PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = "not installed"
    return versions


def git_revision() -> str:
    """The checkout's commit (with "-dirty" if it has uncommitted changes), or "unknown"."""
    try:
        rev = subprocess.run(["git", "rev-parse", "HEAD"], cwd=paths.ROOT, capture_output=True, text=True,
                             check=True, timeout=10).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=paths.ROOT,
                               capture_output=True, text=True, check=True, timeout=10).stdout.strip()
        return rev + ("-dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def _atomic_write_bytes(path: Path, write) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def write_json(path: Path, data: Any) -> None:
    def write(tmp: str) -> None:
        Path(tmp).write_text(json.dumps(data, indent=2, sort_keys=True, default=str) + "\n")

    _atomic_write_bytes(path, write)


class RunFolder:
    """A protocol run's output folder."""

    def __init__(self, directory: str | Path) -> None:
        self.directory = Path(directory)

    @property
    def trials_path(self) -> Path:
        return self.directory / TRIALS_FILE

    @property
    def recordings(self) -> Path:
        return self.directory / "recordings"

    def prepare(self, *, resume: bool) -> None:
        """Create the folder (or check it can be resumed); fail before any trial runs."""
        d = self.directory
        if d.exists() and not d.is_dir():
            raise ConfigError("exists and is not a folder", file=d)
        if self.trials_path.exists() and not resume:
            raise ConfigError(f"already holds {TRIALS_FILE}; pass --resume to continue it or choose another --out",
                              file=d)
        try:
            d.mkdir(parents=True, exist_ok=True)
            probe = d / ".write-test"
            probe.write_text("ok")
            probe.unlink()
        except OSError as err:
            raise ConfigError(f"output folder is not writable: {err.strerror}", file=d) from None

    def write_metadata(self, experiment: dict[str, Any], command: list[str]) -> None:
        write_json(self.directory / EXPERIMENT_FILE, experiment)
        write_json(self.directory / RUN_FILE, {
            "git_revision": git_revision(),
            "packages": package_versions(),
            "command": command,
        })

    def read_experiment(self) -> dict[str, Any] | None:
        path = self.directory / EXPERIMENT_FILE
        return json.loads(path.read_text()) if path.exists() else None

    def load(self) -> pd.DataFrame:
        if not self.trials_path.exists():
            return pd.DataFrame()
        return pd.read_parquet(self.trials_path)

    def done_ids(self) -> set[str]:
        table = self.load()
        return set(table["trial_id"]) if len(table) else set()

    def append(self, rows: Iterable[dict[str, Any]]) -> pd.DataFrame:
        """Add rows (replacing none), sorted by plan index, written atomically."""
        new = pd.DataFrame(list(rows))
        table = self.load()
        if len(table):
            clash = set(new["trial_id"]) & set(table["trial_id"])
            if clash:
                raise ValueError(f"trials already stored: {sorted(clash)[:5]}")
            new = pd.concat([table, new], ignore_index=True)
        new = new.sort_values("plan_index", kind="stable").reset_index(drop=True)
        _atomic_write_bytes(self.trials_path, lambda tmp: new.to_parquet(tmp, index=False))
        return new
