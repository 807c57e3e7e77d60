"""Shared fixtures of the object-library tests."""

from __future__ import annotations

import csv
import textwrap
from pathlib import Path

import pytest

#: The object reference data the catalogue is tested against (docs/reference-data.md §3).
REFERENCE_CSV = Path(__file__).resolve().parent.parent / "reference" / "objects.csv"

#: A valid one-object file in the catalogue schema; tests break one field at a time.
MINIMAL_OBJECT = """
[[object]]
name = "test_block"
source = "test"
weight_class = "light"
mass_kg = 0.05
size_m = [0.03, 0.04, 0.1]
friction = 0.5

[object.grasp]
width_m = 0.03
z_min_m = 0.06
z_max_m = 0.09
tcp_in_object_m = [0.0, 0.0, 0.075]
approach = "-y"

[object.human_grasp]
z_m = [0.0, 0.05]

[[object.part]]
name = "lower"
type = "box"
size_m = [0.03, 0.04, 0.05]
pos_m = [0.0, 0.0, 0.025]
mass_fraction = 0.6

[[object.part]]
name = "upper"
type = "box"
size_m = [0.03, 0.04, 0.05]
pos_m = [0.0, 0.0, 0.075]
mass_fraction = 0.4
"""


@pytest.fixture(scope="session")
def reference_rows() -> dict[str, dict[str, str]]:
    """Rows of tests/reference/objects.csv by object name (the independent reference)."""
    with REFERENCE_CSV.open(newline="") as handle:
        return {row["name"]: row for row in csv.DictReader(handle)}


@pytest.fixture
def write_toml(tmp_path: Path):
    """Write TOML text to a file in tmp_path and return its path."""

    def write(text: str, name: str = "user_objects.toml") -> Path:
        path = tmp_path / name
        path.write_text(textwrap.dedent(text))
        return path

    return write
