"""The behaviour library file: loads, and bad files fail naming file, section and field."""

from __future__ import annotations

from pathlib import Path

import pytest

from handover_sim.errors import ConfigError
from handover_sim.human.behaviours import behaviours_file, load_behaviours
from handover_sim.human.primitives import BEHAVIOURS, param_sections


def test_library_loads_with_the_design_ranges(library):
    assert library.source == str(behaviours_file())
    assert set(param_sections()) == set(BEHAVIOURS)
    # docs/human.md §2 numbers.
    assert library.arm.stiffness_n_per_m.as_list() == [200.0, 800.0]
    assert library.firm_grasp.grip_load_ratio.as_list() == [1.2, 2.0]
    assert library.touch_from_below.preload_n.as_list() == [0.2, 2.0]
    assert library.lateral_push.force_n.as_list() == [1.0, 4.0]
    assert library.give_up.patience_s.as_list() == [10.0, 30.0]
    assert library.upward_pull.lift_m.hi == 0.03


def _broken(tmp_path: Path, old: str, new: str) -> Path:
    text = behaviours_file().read_text()
    assert old in text, old
    path = tmp_path / "behaviours.toml"
    path.write_text(text.replace(old, new, 1))
    return path


@pytest.mark.parametrize(
    "old, new, field, words",
    [
        ("preload_n = [0.2, 2.0]", "preload_n = [2.0, 0.2]", "touch_from_below.preload_n", "lo > hi"),
        ("force_n = [1.0, 4.0]", 'force_n = "strong"', "lateral_push.force_n", "range"),
        ("patience_s = [10.0, 30.0]", "patience_s = [10.0, 30.0]\nmood = [0, 1]", "give_up.mood", "unknown"),
        ("hold_s = [0.3, 3.0]\n", "", "upward_pull.hold_s", "missing"),
        ("grip_min_n = 2.0", "grip_min_n = -2.0", "agent.grip_min_n", "≥ 0"),
        ("lift_m = [0.005, 0.03]", "lift_m = [-0.01, 0.03]", "upward_pull.lift_m", "≥ 0"),
    ],
)
def test_bad_library_names_file_and_field(tmp_path, old, new, field, words):
    path = _broken(tmp_path, old, new)
    with pytest.raises(ConfigError) as err:
        load_behaviours(path)
    assert err.value.file == str(path)
    assert err.value.field == field
    assert str(path) in str(err.value) and field in str(err.value) and words in str(err.value)


def test_missing_and_invalid_files(tmp_path):
    with pytest.raises(ConfigError, match="not found"):
        load_behaviours(tmp_path / "none.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[reach\n")
    with pytest.raises(ConfigError, match="invalid TOML") as err:
        load_behaviours(bad)
    assert err.value.file == str(bad)


def test_agent_constants_check_their_relations():
    from dataclasses import replace

    from handover_sim.errors import ConfigError
    from handover_sim.human.behaviours import load_behaviours

    agent = load_behaviours().agent
    with pytest.raises(ConfigError, match="grip_min_n"):
        replace(agent, grip_min_n=agent.grip_max_n + 1.0)
    with pytest.raises(ConfigError, match="weight_estimate_error"):
        replace(agent, weight_estimate_error=1.0)
    with pytest.raises(ConfigError, match="update_rate_hz"):
        replace(agent, update_rate_hz=300.0)
