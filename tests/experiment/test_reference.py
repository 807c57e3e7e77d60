"""Reference tables: the lock check, the CSV round trip and the comparison."""

import math

import pandas as pd
import pytest

from handover_sim.errors import ConfigError
from handover_sim.experiment import reference
from handover_sim.experiment.reference import (REFERENCE_COLUMNS, compare_to_reference, load_reference,
                                               lock_differences)


def test_lock_differences_name_each_package(tmp_path):
    lock = tmp_path / "lock.txt"
    lock.write_text("numpy==0.0.1 \\\n    --hash=sha256:00\n"
                    "pandas==9.9.9 ; python_full_version < '3.0' \\\n    --hash=sha256:00\n")
    differences = lock_differences(lock)
    # numpy differs; the pandas line's marker does not apply to this interpreter.
    assert len(differences) == 1 and differences[0].startswith("numpy: installed ") and "lock 0.0.1" in differences[0]
    assert lock_differences(tmp_path / "missing.txt") == [f"no lock file at {tmp_path / 'missing.txt'}"]


def test_every_recorded_reference_loads_with_its_columns():
    for name in ("paper", "regression"):
        table = load_reference(name)
        assert tuple(table.columns) == REFERENCE_COLUMNS
        assert table["trial_id"].is_unique and len(table) == {"paper": 1200, "regression": 90}[name]
        assert set(table["outcome"]) <= {"success", "premature_release", "no_release"}


def _row(**changes):
    row = {c: 0.0 for c in REFERENCE_COLUMNS} | {
        "trial_id": "P01/mug/force_thr", "participant": "P01", "object": "mug", "method": "force_thr",
        "seed": 7, "outcome": "success", "reason": "", "released": True, "firm": True, "dropped": False,
        "intervention": False, "behaviours": "reach>firm_grasp", "behaviour_events": '[[0.0, "reach"]]',
        "weight_class": "light", "release_time_s": 1.0 / 3.0}
    return row | changes


def test_a_round_trip_is_identical_and_one_ulp_is_not(tmp_path, monkeypatch):
    monkeypatch.setattr(reference, "REFERENCE_DIR", tmp_path)
    monkeypatch.setattr(reference, "lock_differences", lambda lock=None: [])
    table = pd.DataFrame([_row(), _row(trial_id="P02/mug/force_thr", participant="P02", firm=None, dropped=None,
                                       released=False, outcome="no_release", reason="no release within the 45 s cap")])
    reference.record_reference(table, "tiny")
    assert compare_to_reference(table, "tiny").identical
    nudged = table.copy()
    nudged.loc[0, "release_time_s"] = math.nextafter(1.0 / 3.0, 1.0)
    comparison = compare_to_reference(nudged, "tiny")
    assert [(t, c) for t, c, *_ in comparison.cells] == [("P01/mug/force_thr", "release_time_s")]
    assert (tmp_path / "environment.toml").read_text().count("[tiny]") == 1


def test_an_unknown_reference_lists_the_recorded_ones():
    with pytest.raises(ConfigError, match="recorded references: .*paper"):
        load_reference("nope")


def test_reference_differences_name_the_blas_kernel(tmp_path, monkeypatch):
    monkeypatch.setattr(reference, "REFERENCE_DIR", tmp_path)
    monkeypatch.setattr(reference, "lock_differences", lambda lock=None: [])
    here = reference.environment()
    (tmp_path / "environment.toml").write_text(
        "[same]\n" + "".join(f'{k} = "{v}"\n' for k, v in here.items())
        + "[other]\n" + "".join(f'{k} = "{v if k != "blas" else "openblas 0.3.31 Haswell"}"\n' for k, v in here.items()))
    assert reference.reference_differences("same") == []
    assert reference.reference_differences("other") == [f"blas: here {here['blas']}, reference openblas 0.3.31 Haswell"]
    assert "no recorded environment" in reference.reference_differences("missing")[0]


def test_numba_s_target_cpu_is_shown_but_not_compared(tmp_path, monkeypatch):
    monkeypatch.setattr(reference, "REFERENCE_DIR", tmp_path)
    monkeypatch.setattr(reference, "lock_differences", lambda lock=None: [])
    here = reference.environment()
    (tmp_path / "environment.toml").write_text(
        "[cpu]\n" + "".join(f'{k} = "{v if k != "numba_target_cpu" else "znver4x"}"\n' for k, v in here.items()))
    assert reference.reference_differences("cpu") == []
