"""Property tests of experiment files (experiment/protocol.py): a generated table either
loads and plans or raises ConfigError, never another exception."""

from __future__ import annotations

import copy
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
