"""``handover-sim objects`` (handover_sim/commands/objects.py)."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from handover_sim.cli import main
from handover_sim.objects import hold_check, load_catalog

USER_OBJECT = """
[[object]]
name = "my_cup"
source = "user"
weight_class = "medium"
mass_kg = 0.25
size_m = [0.07, 0.07, 0.1]
friction = 0.45
[object.grasp]
width_m = 0.07
z_min_m = 0.06
z_max_m = 0.09
tcp_in_object_m = [0.0, 0.0, 0.075]
approach = "-y"
[object.human_grasp]
z_m = [0.0, 0.05]
[[object.part]]
name = "body"
type = "cylinder"
radius_m = 0.035
length_m = 0.1
axis = "z"
pos_m = [0.0, 0.0, 0.05]
mass_fraction = 1.0
"""


@pytest.fixture
def user_file(tmp_path: Path) -> Path:
    path = tmp_path / "my_objects.toml"
    path.write_text(textwrap.dedent(USER_OBJECT))
    return path


def test_json_lists_the_30_objects_with_their_figures(capsys):
    assert main(["objects", "--json"]) == 0
    records = json.loads(capsys.readouterr().out)
    catalog = load_catalog()
    assert len(records) == 30
    assert [r["name"] for r in records] == list(catalog)
    for record in records:
        assert {"name", "mass_kg", "size_m", "grasp_width_m"} <= set(record)
        obj = catalog[record["name"]]
        assert record["mass_kg"] == obj.mass_kg and record["grasp_width_m"] == obj.grasp.width_m
        assert record["size_m"] == list(obj.size_m) and len(record["size_m"]) == 3


def test_console_script_prints_the_same_json():
    script = shutil.which("handover-sim", path=str(Path(sys.executable).parent))
    assert script, "the handover-sim console script is not installed in this environment"
    run = subprocess.run([script, "objects", "--json"], capture_output=True, text=True, timeout=120, check=True)
    records = json.loads(run.stdout)
    assert len(records) == 30 and records[-1]["name"] == "bleach_cleanser"


def test_table_lists_every_object_with_mass_size_and_grasp_width(capsys):
    assert main(["objects"]) == 0
    out = capsys.readouterr().out
    assert "30 objects" in out
    line = next(row for row in out.splitlines() if row.startswith("bleach_cleanser"))
    assert "1.1310" in line and "66 × 98 × 251" in line and "52.0" in line


def test_users_catalog_file(user_file, capsys):
    assert main(["objects", "--catalog", str(user_file), "--json"]) == 0
    records = json.loads(capsys.readouterr().out)
    assert [(r["name"], r["mass_kg"], r["grasp_width_m"]) for r in records] == [("my_cup", 0.25, 0.07)]


def test_bad_user_file_is_a_clear_error_not_a_traceback(user_file, capsys):
    user_file.write_text(textwrap.dedent(USER_OBJECT).replace("width_m = 0.07", "width_m = 0.085"))
    assert main(["objects", "--catalog", str(user_file)]) == 2
    err = capsys.readouterr().err
    assert "my_cup" in err and "width_m" in err and "Traceback" not in err


def test_check_rejects_an_unknown_name_before_simulating(capsys):
    assert main(["objects", "--check", "teapot"]) == 2
    assert "valid names" in capsys.readouterr().err


def test_check_prints_the_results_of_the_hook(monkeypatch, capsys, user_file):
    seen = []

    def fake(names, catalog=None):
        seen.extend(names)
        return [
            hold_check.HoldCheckResult(
                name=n, rest_position_error_mm=0.4, rest_angle_error_deg=0.1,
                moving_position_error_mm=1.25, moving_angle_error_deg=0.3, load_vs_weight_pct=99.5,
            )  # fmt: skip
            for n in names
        ]

    monkeypatch.setattr(hold_check, "run_hold_checks", fake)
    assert main(["objects", "--check", "drink_can", str(user_file), "--no-receivers"]) == 0
    assert seen == ["drink_can", str(user_file)]
    out = capsys.readouterr().out
    assert "drink_can" in out and "1.25" in out and "99.5" in out and "2 passed, 0 failed" in out


def test_check_looks_names_up_in_the_given_catalog(monkeypatch, capsys, user_file):
    seen = []

    def fake(names, catalog=None):
        from handover_sim.objects import get_object

        seen.append((list(names), catalog))
        return [hold_check.HoldCheckResult(
            name=get_object(n, catalog=catalog).name, rest_position_error_mm=0.1, rest_angle_error_deg=0.1,
            moving_position_error_mm=0.2, moving_angle_error_deg=0.1, load_vs_weight_pct=100.0) for n in names]

    monkeypatch.setattr(hold_check, "run_hold_checks", fake)
    name = load_catalog(user_file).popitem()[0]
    assert name not in load_catalog()
    assert main(["objects", "--check", name, "--catalog", str(user_file), "--no-receivers"]) == 0
    assert seen == [([name], str(user_file))]
    assert "1 passed, 0 failed" in capsys.readouterr().out


def test_check_exits_non_zero_when_an_object_slips(monkeypatch, capsys):
    def slipping(names, catalog=None):
        return [hold_check.HoldCheckResult(
            name="drink_can", rest_position_error_mm=0.1, rest_angle_error_deg=0.1,
            moving_position_error_mm=2.5, moving_angle_error_deg=0.3, load_vs_weight_pct=100.0)]

    monkeypatch.setattr(hold_check, "run_hold_checks", slipping)
    assert main(["objects", "--check", "drink_can"]) == 1
    assert "FAIL" in capsys.readouterr().out


def test_export_meshes_writes_into_the_cache(monkeypatch, tmp_path, user_file, capsys):
    from handover_sim import paths

    monkeypatch.setattr(paths, "CACHE", tmp_path / "cache")
    assert main(["objects", "--catalog", str(user_file), "--export-meshes"]) == 0
    target = tmp_path / "cache" / "objects" / "my_cup.stl"
    assert capsys.readouterr().out.strip() == str(target) and target.stat().st_size > 0
