"""The versions of the packages a result depends on, stored with every run and every
trial row (`handover_sim.trial.run`, `handover_sim.experiment.store`)."""

from __future__ import annotations

import platform
from importlib import metadata

__all__ = ["TRACKED_PACKAGES", "package_versions"]

#: Packages whose versions are stored with every run (and every trial row).
TRACKED_PACKAGES = ("handover-sim", "mujoco", "numpy", "scipy", "cvxpy", "clarabel", "trimesh", "dm-control")


def package_versions() -> dict[str, str]:
    """Python's version and each tracked package's ("not installed" if it is not)."""
    versions = {"python": platform.python_version()}
    for name in TRACKED_PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = "not installed"
    return versions
