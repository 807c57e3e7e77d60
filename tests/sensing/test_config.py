"""Sensing settings: defaults, validation with located errors, the `[sensing]` table."""

import pytest

from handover_sim.errors import ConfigError
from handover_sim.sensing.config import CameraConfig, FTConfig, ObserverConfig, SensingConfig, sensing_from_table


def test_defaults_are_the_published_values():
    config = SensingConfig()
    assert config.ft.noise_force_n == (0.05, 0.05, 0.1)
    assert config.ft.noise_torque_nm == 0.0025
    assert config.observer.gain_per_s == 50.0
    assert (config.camera.noise_m, config.camera.latency_s, config.camera.rate_hz) == (0.01, 0.05, 30.0)
    assert config.load_window_s == 0.2


def test_table_builds_nested_config():
    config = sensing_from_table({"ft": {"noise_force_n": [0.1, 0.1, 0.2]}, "observer": {"gain_per_s": 80},
                                 "camera": {"rate_hz": 15}, "load_window_s": 0.3})
    assert config.ft.noise_force_n == (0.1, 0.1, 0.2)
    assert config.ft.noise_torque_nm == FTConfig().noise_torque_nm
    assert config.observer == ObserverConfig(gain_per_s=80.0)
    assert config.camera == CameraConfig(rate_hz=15.0)
    assert config.load_window_s == 0.3


@pytest.mark.parametrize("table, field", [
    ({"observer": {"gain_per_s": 0.0}}, "sensing.observer.gain_per_s"),
    ({"camera": {"rate_hz": 0.0}}, "sensing.camera.rate_hz"),
    ({"load_window_s": 0.0}, "sensing.load_window_s"),
    ({"ft": {"noise_force_n": [0.1, -0.1, 0.1]}}, "sensing.ft.noise_force_n"),
    ({"ft": {"noise_force_n": [0.1, 0.1]}}, "sensing.ft.noise_force_n"),
    ({"ft": {"noise_force_n": 0.1}}, "sensing.ft.noise_force_n"),
    ({"camera": {"noise_m": -0.01}}, "sensing.camera.noise_m"),
    ({"ft": {"noise": 0.1}}, "sensing.ft.noise"),
    ({"ft": 3}, "sensing.ft"),
])
def test_bad_values_raise_located_errors(table, field):
    with pytest.raises(ConfigError) as err:
        sensing_from_table(table, file="exp.toml", entry="sensing")
    assert err.value.field == field
    assert err.value.file == "exp.toml"


def test_direct_construction_validates_too():
    with pytest.raises(ConfigError, match="gain_per_s"):
        ObserverConfig(gain_per_s=0.0)
    with pytest.raises(ConfigError, match="noise_force_n"):
        FTConfig(noise_force_n=(0.0, 0.0, float("nan")))


def test_noise_free_removes_noise_only():
    config = SensingConfig(observer=ObserverConfig(gain_per_s=70.0)).noise_free()
    assert config.ft.noise_force_n == (0.0, 0.0, 0.0)
    assert config.ft.noise_torque_nm == 0.0
    assert config.camera.noise_m == 0.0
    assert config.camera.rate_hz == 30.0
    assert config.observer.gain_per_s == 70.0


def test_vectors_given_as_lists_become_tuples():
    config = FTConfig(bias_n=[0, 0, 0.5])
    assert config.bias_n == (0, 0, 0.5)
    assert hash(config) == hash(FTConfig(bias_n=(0, 0, 0.5)))
