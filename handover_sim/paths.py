"""The one place that knows where the top-level content folders are."""

from __future__ import annotations

from pathlib import Path

#: Project root: the folder holding ``assets/``, ``objects/``, ``policies/`` …
ROOT = Path(__file__).resolve().parent.parent

ASSETS = ROOT / "assets"
OBJECTS = ROOT / "objects"
POLICIES = ROOT / "policies"
SCENARIOS = ROOT / "scenarios"
EXPERIMENTS = ROOT / "experiments"

#: Generated files (object meshes, …): outside git, rebuilt on demand.
CACHE = ROOT / ".cache"


def robot_mjcf() -> Path:
    """The FR3 + wrist F/T sensor + Franka Hand model."""
    return ASSETS / "fr3.xml"


def scene_mjcf() -> Path:
    """The robot with floor and lights."""
    return ASSETS / "scene.xml"


def object_catalog() -> Path:
    """The 30-object catalogue."""
    return OBJECTS / "catalog.toml"


def policy_file(name: str) -> Path:
    """The parameter file of a registered policy."""
    return POLICIES / f"{name}.toml"
