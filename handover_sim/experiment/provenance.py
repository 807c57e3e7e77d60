"""Where a run's rows come from: the package versions (`handover_sim.versions`, re-exported)
and the checkout's revision stored with every run, and the lock that keeps a second process from writing the same run
folder (`handover_sim.experiment.store.RunFolder.begin` takes it).
"""

from __future__ import annotations

import os
import socket
import subprocess
from pathlib import Path
from typing import IO

from handover_sim import paths
from handover_sim.errors import ConfigError
from handover_sim.versions import TRACKED_PACKAGES, package_versions

__all__ = ["TRACKED_PACKAGES", "git_revision", "hold_writer_lock", "package_versions"]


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


#: The lock file of a run folder (held by the process that writes it).
WRITER_LOCK = ".writer.lock"


def hold_writer_lock(directory: Path) -> IO | None:
    """Take the folder's writer lock (an advisory `flock`, released when this process
    exits or drops the returned file); a folder another live process writes is refused,
    naming that process. None where `fcntl` does not exist (not POSIX): no lock."""
    try:
        import fcntl
    except ImportError:
        return None
    handle = open(Path(directory) / WRITER_LOCK, "a+")
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        handle.seek(0)
        holder = handle.read().strip() or "another process"
        handle.close()
        raise ConfigError(f"is being written by {holder}; wait for it to finish (or stop it) before resuming, "
                          f"or choose another --out", file=directory) from None
    handle.seek(0)
    handle.truncate()
    handle.write(f"process {os.getpid()} on {socket.gethostname()}\n")
    handle.flush()
    return handle
