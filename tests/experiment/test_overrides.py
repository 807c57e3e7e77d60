import pytest

from handover_sim.errors import ConfigError
from handover_sim.experiment.overrides import apply_overrides, parse_set, parse_value


def test_values_are_toml():
    assert parse_set(["robot.gripper_latency_s=0.3", "sensing.ft.bias_n=[0,0,0.5]", "name=demo",
                      "x.flag=true", 'y="a b"']) == {
        "robot.gripper_latency_s": 0.3, "sensing.ft.bias_n": [0, 0, 0.5], "name": "demo",
        "x.flag": True, "y": "a b"}
    assert parse_value("experiments/x.toml") == "experiments/x.toml"


@pytest.mark.parametrize("item", ["novalue", "=3", "a..b=1", "a=[1,", "a b=1"])
def test_malformed_set_is_refused(item):
    with pytest.raises(ConfigError):
        parse_set([item])


def test_key_given_twice_is_refused():
    with pytest.raises(ConfigError, match="twice"):
        parse_set(["a=1", "a=2"])


def test_apply_creates_tables_and_leaves_the_input_alone():
    table = {"name": "x", "trial": {"max_duration_s": 45.0}}
    out = apply_overrides(table, {"trial.max_duration_s": 10.0, "sensing.ft.bias_n": [0, 0, 1]})
    assert out == {"name": "x", "trial": {"max_duration_s": 10.0}, "sensing": {"ft": {"bias_n": [0, 0, 1]}}}
    assert table == {"name": "x", "trial": {"max_duration_s": 45.0}}


def test_setting_inside_a_value_is_refused():
    with pytest.raises(ConfigError, match="is a value"):
        apply_overrides({"name": "x"}, {"name.sub": 1}, file="e.toml")


def test_a_set_value_that_is_not_toml_is_located_at_its_set_option():
    """Found by the property test (`--set A=`): located at `--set A`, not at a field A."""
    import pytest

    from handover_sim.errors import ConfigError

    with pytest.raises(ConfigError, match="not a TOML value") as err:
        parse_set(["robot.gripper_latency_s="])
    assert err.value.field == "--set robot.gripper_latency_s"
