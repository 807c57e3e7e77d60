"""Property tests (Hypothesis) over the participants-file and population-model schemas:
valid tables load, and any table made from a valid one by replacing, deleting or adding
a value either loads (and then obeys the schema's invariants) or raises the project's
`ConfigError`, never another exception."""

from __future__ import annotations

import copy
import math
import tomllib

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from handover_sim.errors import ConfigError
from handover_sim.human.population import (
    draw_participants,
    load_population,
    parse_population,
    population_file,
    profiles_to_toml,
)
from handover_sim.human.profile import (
    MAX_SHOULDER_DISTANCE_M,
    load_participants,
    parse_profile,
    participants_file,
)

SETTINGS = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])

#: Any value a TOML file can hold (and a few it cannot, such as NaN and ±inf floats).
scalars = st.one_of(
    st.booleans(), st.integers(min_value=-10**6, max_value=10**6), st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=6),
)
values = st.recursive(scalars, lambda inner: st.one_of(st.lists(inner, max_size=4),
                                                       st.dictionaries(st.text(max_size=6), inner, max_size=3)),
                      max_leaves=6)


def _paths(table, prefix=()):
    """Every key path into nested tables and arrays."""
    items = table.items() if isinstance(table, dict) else enumerate(table) if isinstance(table, list) else ()
    for key, value in items:
        yield prefix + (key,)
        yield from _paths(value, prefix + (key,))


@st.composite
def mutated(draw, base):
    """``base`` with 1–3 edits: a value replaced, a key deleted or an unknown key added."""
    table = copy.deepcopy(base)
    for _ in range(draw(st.integers(1, 3))):
        paths = list(_paths(table))
        path = draw(st.sampled_from(paths))
        parent = table
        for key in path[:-1]:
            parent = parent[key]
        action = draw(st.sampled_from(["replace", "replace", "delete", "add"]))
        if action == "replace":
            parent[path[-1]] = draw(values)
        elif action == "delete":
            del parent[path[-1]]
        elif isinstance(parent, dict):
            parent[draw(st.text(min_size=1, max_size=8))] = draw(values)
    return table


def _profile_ok(profile, library) -> None:
    """Invariants of an accepted profile."""
    for name, params in profile.params.items():
        for field, rng in vars(params).items():
            bounds = getattr(library.params[name], field)
            assert bounds.lo <= rng.lo <= rng.hi <= bounds.hi, (name, field)
    t = profile.tendencies
    assert all(0.0 <= p <= 1.0 for p in vars(t).values())
    assert t.p_touch_from_below + t.p_lateral_push <= 1.0 + 1e-9
    offset = profile.placement.shoulder_offset_m
    assert offset[0] > 0 and math.dist(offset, (0, 0, 0)) <= MAX_SHOULDER_DISTANCE_M
    for field, value in vars(profile.arm).items():
        bounds = getattr(library.arm, field)
        assert bounds.lo <= value <= bounds.hi


PILOT = tomllib.loads(participants_file("pilot").read_text())
POPULATION = tomllib.loads(population_file().read_text())


@SETTINGS
@given(table=mutated(PILOT["X02"]))
def test_participant_tables_load_or_raise_config_error(table, library):
    try:
        profile = parse_profile("X02", table, file="generated.toml", library=library)
    except ConfigError as err:
        assert err.file == "generated.toml"
        return
    _profile_ok(profile, library)


@SETTINGS
@given(table=mutated(POPULATION))
def test_population_tables_load_or_raise_config_error(table, library, tmp_path):
    try:
        model = parse_population(table, file="generated.toml", library=library)
    except ConfigError as err:
        assert err.file == "generated.toml"
        return
    # An accepted model only draws valid participants (nothing is clipped into range).
    drawn = draw_participants(model, count=4, prefix="G", seed=0, library=library)
    path = tmp_path / "drawn.toml"
    path.write_text(profiles_to_toml(drawn, header="generated"))
    for profile in load_participants(path, library=library).values():
        _profile_ok(profile, library)


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(seed=st.integers(0, 2**32), count=st.integers(1, 12))
def test_drawn_participant_files_load(seed, count, library, tmp_path):
    """Valid tables: every draw of the project's model writes a file that loads."""
    model = load_population(library=library)
    drawn = draw_participants(model, count=count, prefix="V", seed=seed, library=library)
    path = tmp_path / "valid.toml"
    path.write_text(profiles_to_toml(drawn, header="valid"))
    loaded = load_participants(path, library=library)
    assert list(loaded) == list(drawn)
    for profile in loaded.values():
        _profile_ok(profile, library)


def test_a_shoulder_far_away_is_refused(library):
    table = copy.deepcopy(PILOT["X02"])
    table["placement"]["shoulder_offset_m"] = [50.0, 0.0, 0.3]
    with pytest.raises(ConfigError) as err:
        parse_profile("X02", table, file="far.toml", library=library)
    assert (err.value.file, err.value.entry, err.value.field) == ("far.toml", "X02", "placement.shoulder_offset_m")
    assert "is 50 m from the handover point" in str(err.value) and f"≤ {MAX_SHOULDER_DISTANCE_M} m" in str(err.value)


def _population_with(edit) -> dict:
    table = copy.deepcopy(POPULATION)
    edit(table)
    return table


@pytest.mark.parametrize("edit, field, words", [
    (lambda t: t["pull_style"][2].update(p_pull={"dist": "uniform", "low": 1.3, "high": 1.8}),
     "pull_style[2].p_pull", "outside the allowed [0.0, 1.0]"),
    (lambda t: t["arm"].update(stiffness_n_per_m={"dist": "uniform", "low": -100.0, "high": 400.0}),
     "arm.stiffness_n_per_m", "outside the allowed [200.0, 800.0]"),
    (lambda t: t["arm"].update(damping_ratio={"dist": "normal", "mean": 1.0, "sd": 0.1, "low": 0.5, "high": 1.2}),
     "arm.damping_ratio", "outside the allowed"),
    (lambda t: t["placement"]["shoulder_offset_m"][0].update(low=40.0, high=50.0),
     "placement.shoulder_offset_m[0]", "outside the allowed"),
    (lambda t: t["lateral_push"]["force_n"]["centre"].update(low=0.0),
     "lateral_push.force_n.centre", "outside the allowed [1.0, 4.0]"),
    (lambda t: t["arm"].update(rot_stiffness_nm_per_rad={"dist": "uniform", "low": 5.0}),
     "arm.rot_stiffness_nm_per_rad.high", "needs a finite number 'high'"),
])
def test_a_population_that_would_draw_out_of_range_is_refused(library, edit, field, words):
    with pytest.raises(ConfigError) as err:
        parse_population(_population_with(edit), file="pop.toml", library=library)
    assert err.value.field == field, str(err.value)
    assert words in str(err.value) and "pop.toml" in str(err.value)
