"""Property tests of policy files (policy/loading.py and the config dataclasses): a
generated table either loads or raises ConfigError, never another exception."""

from __future__ import annotations

import dataclasses
import math

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from handover_sim.errors import ConfigError
from handover_sim.policy import load_policy_config
from handover_sim.policy.registry import get, names
from handover_sim.robot.controller_config import ControllerConfig
from handover_sim.experiment.toml_text import dumps

scalars = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -1.0, 1.0, 10.0, 50.0, 200.0, 333.0, 1000.0, 2000.0, math.nan, math.inf]),
    st.integers(min_value=-5, max_value=500),
    st.booleans(),
    st.sampled_from(["latch", "follow", "closed_form", "cvxpy", "x"]),
)
values = st.one_of(scalars, st.lists(scalars, max_size=3))
CONTROLLER_FIELDS = [f.name for f in dataclasses.fields(ControllerConfig)]


@st.composite
def policy_tables(draw):
    method = draw(st.sampled_from([*names(), "nope", 3]))
    table = {"method": method}
    fields = [f.name for f in dataclasses.fields(get(method).config_class)] if method in names() else ["x"]
    for name in draw(st.lists(st.sampled_from([*fields, "unknown_key"]), max_size=4, unique=True)):
        if name == "controller":
            table[name] = draw(st.one_of(
                values, st.dictionaries(st.sampled_from([*CONTROLLER_FIELDS, "gain"]), values, max_size=3)))
        else:
            table[name] = draw(values)
    return table


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(table=policy_tables())
def test_any_policy_table_loads_or_raises_config_error(table, tmp_path_factory):
    path = tmp_path_factory.mktemp("policy") / "policy.toml"
    path.write_text(dumps(table))
    try:
        cls, config = load_policy_config(path)
    except ConfigError as err:
        assert err.file == str(path)
        return
    cls(config)  # an accepted config builds its policy
    for f in dataclasses.fields(config.controller):
        value = getattr(config.controller, f.name)
        assert not isinstance(value, bool) and math.isfinite(value) and value > 0
