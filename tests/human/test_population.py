"""Participant files and the population model: load, validate, draw deterministically,
and the committed pilot/study files are exactly what their header command draws."""

from __future__ import annotations

import re
import shlex
from dataclasses import replace
from pathlib import Path

import pytest

from handover_sim import paths
from handover_sim.cli import main
from handover_sim.errors import ConfigError
from handover_sim.human.population import draw_participants, load_population, profiles_to_toml
from handover_sim.human.profile import get_participant, load_participants, participants_file


def test_committed_populations_load(library):
    pilot = load_participants("pilot", library=library)
    study = load_participants("study", library=library)
    assert list(pilot) == ["X01", "X02", "X03", "X04"]
    assert list(study) == [f"P{i:02d}" for i in range(1, 13)]
    assert get_participant("P07", library=library) == study["P07"]
    with pytest.raises(ConfigError, match="unknown participant 'P13'"):
        get_participant("P13", library=library)


def test_a_users_file_works_by_path(tmp_path, library):
    path = tmp_path / "mine.toml"
    path.write_text(participants_file("pilot").read_text())
    assert list(load_participants(path, library=library)) == ["X01", "X02", "X03", "X04"]
    assert load_participants(str(path), library=library)["X02"].source == str(path)


def test_study_population_is_varied(library):
    study = load_participants("study", library=library)
    styles = {p.exploration_style for p in study.values()}
    pulls = {p.pull_style for p in study.values()}
    assert styles == {"direct", "from_below", "from_side"}
    assert pulls == {"never", "gentle", "strong"}
    direct = [p for p in study.values() if p.tendencies.p_touch_from_below + p.tendencies.p_lateral_push <= 0.2]
    below = [p for p in study.values() if p.tendencies.p_touch_from_below >= 0.3]
    side = [p for p in study.values() if p.tendencies.p_lateral_push >= 0.3]
    never = [p for p in study.values() if p.tendencies.p_pull == 0.0]
    pullers = [p for p in study.values() if p.tendencies.p_pull >= 0.5]
    assert min(len(direct), len(below), len(side), len(never), len(pullers)) >= 2
    stiffness = sorted(p.arm.stiffness_n_per_m for p in study.values())
    assert stiffness[0] < 350 and stiffness[-1] > 650


@pytest.mark.parametrize("name", ["pilot", "study"])
def test_committed_file_is_the_draw_of_its_header_command(tmp_path, name):
    text = participants_file(name).read_text()
    command = re.search(r"^#\s+(handover-sim participants draw .*)$", text, re.M).group(1)
    argv = shlex.split(command)[1:]
    out = tmp_path / f"{name}.toml"
    argv[argv.index("--out") + 1] = str(out)
    cwd = Path.cwd()
    try:
        import os

        os.chdir(paths.ROOT)
        assert main(argv) == 0
    finally:
        os.chdir(cwd)
    redrawn = out.read_text()
    strip = lambda t: "\n".join(l for l in t.splitlines() if not l.startswith("#"))  # noqa: E731
    assert strip(redrawn) == strip(text)


def test_draw_is_deterministic_for_a_seed(library):
    model = load_population(library=library)
    a = draw_participants(model, count=6, prefix="T", seed=7, library=library)
    b = draw_participants(model, count=6, prefix="T", seed=7, library=library)
    c = draw_participants(model, count=6, prefix="T", seed=8, library=library)
    assert profiles_to_toml(a, header="h") == profiles_to_toml(b, header="h")
    assert profiles_to_toml(a, header="h") != profiles_to_toml(c, header="h")
    # Quota: 6 × weights (0.6, 0.2, 0.2) = (3.6, 1.2, 1.2) → 4/1/1 after largest remainder.
    assert [s["weight"] for s in model.exploration_styles] == [0.6, 0.2, 0.2]
    assert sorted(p.exploration_style for p in a.values()) == ["direct"] * 4 + ["from_below", "from_side"]


def test_drawn_profiles_read_back_identically(tmp_path, library):
    model = load_population(library=library)
    drawn = draw_participants(model, count=4, prefix="R", seed=3, library=library)
    path = tmp_path / "r.toml"
    path.write_text(profiles_to_toml(drawn, header="test"))
    loaded = load_participants(path, library=library)
    assert {k: replace(v, source="") for k, v in loaded.items()} == drawn


def _edit(tmp_path: Path, pid: str, section: str, key: str, new: str) -> Path:
    """The pilot file with ``key`` of ``[pid.section]`` replaced by the line ``new``."""
    text = participants_file("pilot").read_text()
    start = text.index(f"[{pid}.{section}]")
    line = re.compile(rf"^{key} = .*$", re.M).search(text, start)
    path = tmp_path / "participants.toml"
    path.write_text(text[: line.start()] + new + text[line.end():])
    return path


@pytest.mark.parametrize(
    "pid, section, key, new, words",
    [
        ("X02", "arm", "stiffness_n_per_m", "stiffness_n_per_m = 1500.0", "outside the allowed [200.0, 800.0]"),
        ("X03", "tendencies", "p_pull", "p_pull = 1.5", "outside [0, 1]"),
        ("X01", "touch_from_below", "preload_n", "preload_n = [0.1, 1.0]", "outside the allowed [0.2, 2.0]"),
        ("X04", "give_up", "patience_s", "patience_s = [40.0, 20.0]", "lo > hi"),
        ("X02", "firm_grasp", "grip_load_ratio", 'grip_load_ratio = "firm"', "range"),
        ("X03", "placement", "shoulder_offset_m", "shoulder_offset_m = [-0.5, 0.0, 0.3]", "+x side"),
    ],
)
def test_bad_participant_names_file_participant_and_field(tmp_path, library, pid, section, key, new, words):
    path = _edit(tmp_path, pid, section, key, new)
    with pytest.raises(ConfigError) as err:
        load_participants(path, library=library)
    e = err.value
    assert (e.file, e.entry, e.field) == (str(path), pid, f"{section}.{key}")
    assert str(path) in str(e) and pid in str(e) and f"{section}.{key}" in str(e) and words in str(e)


def test_missing_section_and_unknown_key(tmp_path, library):
    text = participants_file("pilot").read_text()
    path = tmp_path / "p.toml"
    path.write_text(text.replace("[X02.hold]", "[X02.holding]", 1))
    with pytest.raises(ConfigError) as err:
        load_participants(path, library=library)
    assert err.value.entry == "X02" and err.value.field in ("holding", "hold")


def test_cli_list_prints_a_table(capsys):
    assert main(["participants", "list", "--population", "pilot"]) == 0
    out = capsys.readouterr().out
    lines = out.strip().splitlines()
    assert lines[1].split()[:3] == ["id", "explore", "pull"]
    assert [l.split()[0] for l in lines[2:]] == ["X01", "X02", "X03", "X04"]


def test_cli_reports_bad_file(tmp_path, capsys):
    path = _edit(tmp_path, "X01", "tendencies", "p_pull", "p_pull = -1.0")
    assert main(["participants", "list", "--population", str(path)]) == 2
    err = capsys.readouterr().err
    assert str(path) in err and "X01" in err and "tendencies.p_pull" in err


@pytest.mark.parametrize("args, words", [
    (["--prefix", "1 x", "--seed", "1"], "--prefix"),
    (["--prefix", "P", "--seed", "-1"], "--seed must be an integer ≥ 0"),
    (["--prefix", "P", "--seed", "1", "--count", "0"], "--count must be ≥ 1"),
])
def test_cli_draw_refuses_bad_arguments_before_writing(tmp_path, capsys, args, words):
    out = tmp_path / "drawn.toml"
    argv = ["participants", "draw", "--count", "3", "--out", str(out), *args]
    assert main(argv) == 2
    assert words in capsys.readouterr().err
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_cli_draw_refuses_a_folder_as_out(tmp_path, capsys):
    assert main(["participants", "draw", "--count", "3", "--prefix", "P", "--seed", "1", "--out", str(tmp_path)]) == 2
    assert "--out" in capsys.readouterr().err


def test_cli_draw_without_population_works_outside_the_project(tmp_path, monkeypatch, library):
    """The default population model is the project's file, found from any folder."""
    monkeypatch.chdir(tmp_path)
    assert main(["participants", "draw", "--count", "2", "--prefix", "Q", "--seed", "5", "--out", "q.toml"]) == 0
    drawn = load_participants(tmp_path / "q.toml", library=library)
    assert list(drawn) == ["Q01", "Q02"]
    expected = draw_participants(load_population(library=library), count=2, prefix="Q", seed=5, library=library)
    assert {k: replace(v, source="") for k, v in drawn.items()} == expected
    assert "--population" not in (tmp_path / "q.toml").read_text()  # the header command redraws as written
    assert [p.name for p in tmp_path.iterdir()] == ["q.toml"]  # no temporary file left
