"""Property tests of experiment files (experiment/protocol.py): a generated table either
loads and plans or raises ConfigError, never another exception."""

from __future__ import annotations

import copy
import json
import math
import tomllib

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from handover_sim.errors import ConfigError
from handover_sim.experiment.plan import plan
from handover_sim.experiment.protocol import load_experiment, resolve_names
from handover_sim.experiment.toml_text import dumps

BASE = tomllib.loads("""
name = "t"
population = "pilot"
participants = ["X01", "X02"]
objects = ["toothbrush", "mug"]
objects_per_participant = 2
participants_per_object = 2
methods = ["force_thr"]
master_seed = 3
[trial]
max_duration_s = 30.0
[trial.start_pose]
center_m = [0.65, 0.0, 0.42]
""")

scalars = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True, min_value=-5, max_value=5),
    st.sampled_from([math.nan, math.inf, 0.0, 3.0]),
    st.integers(min_value=-2, max_value=4),
    st.booleans(),
    st.sampled_from(["", "all", "X01", "toothbrush", "force_thr", "weight_thr", "abc", "pilot"]),
)
values = st.one_of(scalars, st.lists(scalars, max_size=3), st.dictionaries(st.sampled_from(["a", "center_m"]), scalars,
                                                                           max_size=2))
PATHS = [(k,) for k in BASE] + [("trial", "max_duration_s"), ("trial", "settle_after_release_s"),
                                ("trial", "start_pose"), ("trial", "start_pose", "center_m"),
                                ("trial", "start_pose", "half_extent_m"), ("trial", "workspace_half_extent_m"),
                                ("behaviour",), ("speed",)]


@st.composite
def experiment_tables(draw):
    table = copy.deepcopy(BASE)
    for _ in range(draw(st.integers(1, 2))):
        path = draw(st.sampled_from(PATHS))
        parent = table
        try:
            for key in path[:-1]:
                parent = parent[key]
            if draw(st.booleans()):
                parent[path[-1]] = draw(values)
            else:
                parent.pop(path[-1], None)
        except (KeyError, TypeError):
            pass
    return table


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(table=experiment_tables())
def test_any_experiment_table_loads_or_raises_config_error(table, tmp_path_factory):
    path = tmp_path_factory.mktemp("exp") / "exp.toml"
    path.write_text(dumps(table))
    try:
        config = load_experiment(path)
        specs = plan(config, resolve_names(config))
    except ConfigError as err:
        assert err.file is None or str(path) in str(err)
        return
    assert specs and len({s.trial_id for s in specs}) == len(specs)


# ------------------------------------------------------------- --set values

from handover_sim.experiment.overrides import parse_set  # noqa: E402
from handover_sim.robot.settings import RobotSettings  # noqa: E402
from handover_sim.sensing.config import CameraConfig, FTConfig, ObserverConfig  # noqa: E402

SET_KEYS = ([f"robot.{k}" for k in ("gripper_latency_s", "wrist_reach_m", "workspace_half_extent_m")]
            + [f"sensing.ft.{k}" for k in FTConfig.RANGES] + [f"sensing.observer.{k}" for k in ObserverConfig.RANGES]
            + [f"sensing.camera.{k}" for k in CameraConfig.RANGES]
            + ["sensing.load_window_s", "trial.max_duration_s", "trial.settle_after_release_s", "trial.wall_limit_s",
               "policy.force_thr.release_force_n", "robot.nonsense", "sensing.ft"])
magnitudes = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([1e-300, 1e-9, 1e-6, 0.0, 0.5, 1.0, 100.0, 1e4, 1e7, 1e9, 1e300, -1e308, 1e308]),
    st.integers(min_value=-10**12, max_value=10**12),
)
set_values = st.one_of(magnitudes, st.lists(magnitudes, min_size=0, max_size=4), st.booleans(),
                       st.sampled_from(["x", "", "[1,2,3]"]))


def _in_declared_ranges(config) -> None:
    """Every setting that loaded lies in the range its error would state."""
    robot: RobotSettings = config.robot
    assert 0 <= robot.gripper_latency_s <= 5 and 0.3 <= robot.wrist_reach_m <= 0.855
    assert all(0.01 <= h <= 0.5 for h in robot.workspace_half_extent_m)
    for part in (config.sensing.ft, config.sensing.observer, config.sensing.camera):
        for name, (low, high, _) in type(part).RANGES.items():
            value = getattr(part, name)
            assert all(low <= v <= high and math.isfinite(v) for v in (value if isinstance(value, tuple) else (value,)))
    assert 0.001 <= config.sensing.load_window_s <= 5 and 0.01 <= config.trial.max_duration_s <= 600


@settings(max_examples=150, deadline=None)
@given(key=st.sampled_from(SET_KEYS), value=set_values)
def test_any_set_value_loads_in_range_or_names_its_key(key, value):
    try:
        config = load_experiment("smoke", {key: value})
    except ConfigError as err:
        assert err.field is not None and err.field.startswith("--set "), str(err)
        assert key.startswith(err.field[len("--set "):]) or err.field[len("--set "):].startswith(key), str(err)
        return
    _in_declared_ranges(config)


@settings(max_examples=100, deadline=None)
@given(text=st.text(max_size=40))
def test_any_set_text_parses_or_raises_config_error(text):
    try:
        parsed = parse_set([text])
    except ConfigError as err:
        assert err.field is not None and err.field.startswith("--set")
        return
    assert len(parsed) == 1 and "=" in text


# ------------------------------------------------------------------ sweep files

from handover_sim.experiment.sweep import expand, load_sweep, point_count  # noqa: E402

AXIS_KEYS = ["robot.gripper_latency_s", "master_seed", "cohort_seed", "sensing.ft.drift_n_per_s",
             "population.lateral_push.force_n.centre.low", "trial.max_duration_s", "a..b", "", 3]
axis_values = st.lists(st.one_of(st.integers(-2, 3), st.floats(-2, 3, allow_nan=False), st.sampled_from([1, 1.0]),
                                 st.lists(st.integers(0, 2), min_size=3, max_size=3), st.text(max_size=2),
                                 st.booleans()), max_size=4)
axes = st.lists(st.fixed_dictionaries({"key": st.sampled_from(AXIS_KEYS), "values": axis_values},
                                      optional={"cross": st.booleans(), "step": st.integers()}), max_size=3)


@st.composite
def sweep_tables(draw):
    table = {"name": draw(st.sampled_from(["s", ""])), "experiment": draw(st.sampled_from(["smoke", "nope", 3])),
             "axis": draw(axes)}
    if draw(st.booleans()):
        table["combine"] = draw(st.sampled_from(["grid", "zip", "each", "random"]))
    if draw(st.booleans()):
        table["set"] = draw(st.dictionaries(st.sampled_from(["trial.max_duration_s", "trial", "cohort_seed"]),
                                            st.one_of(st.floats(0, 50), st.fixed_dictionaries(
                                                {"max_duration_s": st.floats(0, 50)})), max_size=2))
    for key, strategy in (("limit", st.integers(-1, 3)), ("cohort_seed", st.integers(-1, 3))):
        if draw(st.booleans()):
            table[key] = draw(strategy)
    return table


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(table=sweep_tables())
def test_any_sweep_file_loads_or_raises_config_error_naming_it(table, tmp_path_factory):
    path = tmp_path_factory.mktemp("sweep") / "s.toml"
    path.write_text(dumps(table))
    try:
        sweep = load_sweep(path)
    except ConfigError as err:
        assert err.file == str(path), str(err)
        return
    points = expand(sweep)
    assert len(points) == point_count(sweep) >= 1
    keys = [json.dumps(sorted(p.axes.items()), default=float) for p in points]
    assert len(set(keys)) == len(keys)  # no two identical points (1 and 1.0 are one value)
    for axis in sweep.axes:
        assert len({json.dumps(v if not isinstance(v, int) or isinstance(v, bool) else float(v))
                    for v in axis.values}) == len(axis.values)
