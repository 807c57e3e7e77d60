"""run_protocol refuses a user object the robot cannot hold before any trial runs
(experiment/runner.py → objects/hold_check.py)."""

from __future__ import annotations

import tomllib
import textwrap

import pytest

from handover_sim import paths
from handover_sim.errors import ConfigError
from handover_sim.experiment.toml_text import dumps


def test_protocol_with_an_unholdable_user_object_stops_before_any_trial(tmp_path, monkeypatch):
    from handover_sim.experiment import runner
    from handover_sim.objects import hold_check as module

    entry = next(e for e in tomllib.loads(paths.object_catalog().read_text())["object"] if e["name"] == "mug")
    entry["name"] = "my_mug"
    (tmp_path / "my_mug.toml").write_text(dumps({"object": [entry]}))
    experiment = tmp_path / "exp.toml"
    experiment.write_text(textwrap.dedent("""
        name = "t"
        population = "pilot"
        participants = ["X01"]
        objects = ["my_mug.toml"]
        objects_per_participant = 1
        participants_per_object = 1
        methods = ["force_thr"]
        master_seed = 1
    """))
    failing = module.HoldCheckResult(name="my_mug", rest_position_error_mm=3.0, rest_angle_error_deg=0.0,
                                     moving_position_error_mm=3.0, moving_angle_error_deg=0.0, load_vs_weight_pct=100.0)
    monkeypatch.setattr(module, "HOLD_CACHE", tmp_path / "cache")
    monkeypatch.setattr(module, "hold_check", lambda obj: failing)
    monkeypatch.setattr(runner, "_run_one", lambda job: (_ for _ in ()).throw(AssertionError("a trial ran")))
    with pytest.raises(ConfigError, match="cannot hold it") as info:
        runner.run_protocol(experiment, tmp_path / "run", workers=1, progress=False)
    assert info.value.entry == "my_mug"
    assert not (tmp_path / "run").exists()
