"""Property tests of the object schema (objects/catalog.py, spec.py, plausibility.py):
a generated table either loads or raises ConfigError, never another exception; every
accepted object passes the robot hold check."""

from __future__ import annotations

import copy
import math
import tomllib

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from handover_sim.errors import ConfigError
from handover_sim.objects import get_object
from tests.objects.conftest import MINIMAL_OBJECT
from handover_sim.experiment.toml_text import dumps

BASE = tomllib.loads(MINIMAL_OBJECT)["object"][0]

#: Any TOML value: the numbers users get wrong (NaN, ±inf, huge, tiny, negative, bool).
scalars = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -1.0, 1e-9, 1e-6, 1e6, 1e30, math.nan, math.inf]),
    st.integers(min_value=-10, max_value=10),
    st.booleans(),
    st.text(max_size=6),
)
values = st.one_of(scalars, st.lists(scalars, max_size=5), st.dictionaries(st.text(max_size=4), scalars, max_size=2))


def _paths(table, prefix=()):
    for key, value in table.items():
        yield prefix + (key,)
        if isinstance(value, dict):
            yield from _paths(value, prefix + (key,))
        elif isinstance(value, list) and value and isinstance(value[0], dict):
            for i, item in enumerate(value):
                yield from _paths(item, prefix + (key, i))


PATHS = list(_paths(BASE))


@st.composite
def mutated_objects(draw):
    entry = copy.deepcopy(BASE)
    for _ in range(draw(st.integers(1, 3))):
        path = draw(st.sampled_from(PATHS))
        parent = entry
        try:
            for key in path[:-1]:
                parent = parent[key]
            action = draw(st.sampled_from(["replace", "delete", "add"]))
            if action == "replace":
                parent[path[-1]] = draw(values)
            elif action == "delete":
                del parent[path[-1]]
            elif isinstance(parent, dict):
                parent[draw(st.text(min_size=1, max_size=5))] = draw(values)
        except (KeyError, IndexError, TypeError):
            pass  # an earlier mutation removed or replaced this path's parent
    return entry


def _write(tmp_path_factory, entry) -> object:
    path = tmp_path_factory.mktemp("obj") / "object.toml"
    path.write_text(dumps({"object": [entry]}))
    return path


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(entry=mutated_objects())
def test_any_object_table_loads_or_raises_config_error(entry, tmp_path_factory):
    path = _write(tmp_path_factory, entry)
    try:
        obj = get_object(path)
    except ConfigError:
        return
    assert math.isfinite(obj.mass_kg) and all(math.isfinite(v) for v in obj.size_m)


@st.composite
def plausible_blocks(draw):
    """Valid two-box blocks of varied size, mass and friction."""
    x = draw(st.floats(0.02, 0.07))  # the grasp width: below the 0.08 m hand opening
    y = draw(st.floats(0.02, 0.06))
    h = draw(st.floats(0.04, 0.08))  # height of each box
    density = draw(st.floats(200.0, 1500.0))
    mass = density * x * y * 2 * h
    entry = copy.deepcopy(BASE)
    entry.update(mass_kg=mass, weight_class="light" if mass < 0.1 else "medium" if mass < 0.5 else "heavy",
                 size_m=[x, y, 2 * h], friction=draw(st.floats(0.3, 1.0)))
    entry["grasp"].update(width_m=x, z_min_m=1.2 * h, z_max_m=1.8 * h, tcp_in_object_m=[0.0, 0.0, 1.5 * h])
    entry["human_grasp"]["z_m"] = [0.0, h]
    for part, z in zip(entry["part"], (h / 2, 1.5 * h)):
        part.update(size_m=[x, y, h], pos_m=[0.0, 0.0, z])
    return entry


@settings(max_examples=3, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(entry=plausible_blocks())
def test_every_accepted_object_passes_the_hold_check(entry, tmp_path_factory):
    from handover_sim.objects.hold_check import hold_check

    obj = get_object(_write(tmp_path_factory, entry))
    result = hold_check(obj)
    assert result.passed, result
