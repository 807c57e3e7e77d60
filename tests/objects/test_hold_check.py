"""Every catalogue object, grasped by the robot, stays put at rest and while moving,
and the F/T sensor weighs it (issue: object library)."""

import pytest

from handover_sim.objects import load_catalog
from handover_sim.objects.hold_check import HoldCheckResult, hold_check

OBJECTS = sorted(load_catalog())


def test_catalogue_has_30_objects():
    assert len(OBJECTS) == 30


@pytest.mark.parametrize("name", OBJECTS)
def test_robot_holds_object_within_2mm_2deg_and_weighs_it(name):
    result = hold_check(load_catalog()[name], hold_s=5.0)
    assert result.rest_position_error_mm <= 2.0
    assert result.moving_position_error_mm <= 2.0
    assert result.rest_angle_error_deg <= 2.0
    assert result.moving_angle_error_deg <= 2.0
    assert result.load_vs_weight_pct == pytest.approx(100.0, abs=result.load_limit_pct)
    assert result.load_limit_pct <= 15.0  # 2 %, or 3 standard errors of the noisy load (16 g marker: 13.7 %)
    assert result.passed


def test_result_fails_past_any_limit():
    ok = dict(name="x", rest_position_error_mm=0.1, rest_angle_error_deg=0.1, moving_position_error_mm=0.3,
              moving_angle_error_deg=0.2, load_vs_weight_pct=100.5)
    assert HoldCheckResult(**ok).passed
    for field, bad in (("moving_position_error_mm", 2.01), ("rest_angle_error_deg", 2.1),
                       ("load_vs_weight_pct", 97.9)):
        assert not HoldCheckResult(**{**ok, field: bad}).passed


# ---------------------------------------------------------------- preflight of user objects


def _user_copy(write_toml, name: str = "toothbrush"):
    """A user's object file holding a copy of a catalogue object's entry."""
    import tomllib

    from handover_sim import paths
    from handover_sim.objects import get_object
    from handover_sim.experiment.toml_text import dumps

    entry = next(e for e in tomllib.loads(paths.object_catalog().read_text())["object"] if e["name"] == name)
    return get_object(write_toml(dumps({"object": [entry]})))


def test_user_object_is_hold_checked_once_then_cached(write_toml, tmp_path, monkeypatch):
    from handover_sim.objects import hold_check as module

    monkeypatch.setattr(module, "HOLD_CACHE", tmp_path / "cache")
    obj = _user_copy(write_toml)
    assert not module.is_catalogue_object(obj)
    result = module.require_hold(obj)
    assert result is not None and result.passed
    assert len(list((tmp_path / "cache").glob("*.json"))) == 1

    def refuse(*args, **kwargs):
        raise AssertionError("hold check ran again despite the cache")

    monkeypatch.setattr(module, "hold_check", refuse)
    assert module.require_hold(obj) == result


def test_catalogue_objects_skip_the_preflight(monkeypatch):
    from handover_sim.objects import get_object
    from handover_sim.objects import hold_check as module

    monkeypatch.setattr(module, "hold_check", lambda *a, **k: (_ for _ in ()).throw(AssertionError("ran")))
    assert module.require_hold(get_object("toothbrush")) is None


def test_user_object_that_fails_the_hold_check_is_refused(write_toml, tmp_path, monkeypatch):
    import dataclasses
    import json

    from handover_sim.errors import ConfigError
    from handover_sim.objects import hold_check as module

    monkeypatch.setattr(module, "HOLD_CACHE", tmp_path / "cache")
    obj = _user_copy(write_toml)
    slipping = HoldCheckResult(name=obj.name, rest_position_error_mm=0.1, rest_angle_error_deg=0.1,
                               moving_position_error_mm=7.5, moving_angle_error_deg=0.3, load_vs_weight_pct=100.0)
    monkeypatch.setattr(module, "hold_check", lambda o: slipping)
    with pytest.raises(ConfigError, match="cannot hold it: moves 7.50 mm") as info:
        module.require_hold(obj)
    assert info.value.entry == obj.name and info.value.file == str(obj.file)
    cached = json.loads(next((tmp_path / "cache").glob("*.json")).read_text())
    assert cached == dataclasses.asdict(slipping)  # remembered: refused again without simulating
    monkeypatch.setattr(module, "hold_check", lambda o: (_ for _ in ()).throw(AssertionError("ran")))
    with pytest.raises(ConfigError):
        module.require_hold(obj)
