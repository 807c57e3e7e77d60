"""Shared fixtures of the human-receiver tests."""

from __future__ import annotations

from dataclasses import replace

import pytest

from handover_sim.human.behaviours import load_behaviours
from handover_sim.human.profile import load_participants
from handover_sim.human.range import Range
from tests.human.robot_probe import fixed_profile


def _fixed(value: float) -> Range:
    return Range(lo=value, hi=value)


@pytest.fixture(scope="session")
def library():
    return load_behaviours()


@pytest.fixture(scope="session")
def pilot(library):
    return load_participants("pilot", library=library)


@pytest.fixture(scope="session")
def person(pilot):
    """A deterministic participant (every range collapsed to its midpoint), K = 400 N/m.
    Its incidental touches are pinned (touch from below: preload 0.93 N, tilt 0.42 rad,
    offset 17 mm, X03's midpoints in the pilot draw of 2b37f76; lateral push 2 N), so
    redrawing the pilot does not change what the incidental-touch physics tests check."""
    base = fixed_profile(pilot["X03"], stiffness_n_per_m=400.0, damping_ratio=1.0)
    below = replace(base.touch_from_below, preload_n=_fixed(0.9336), palm_tilt_rad=_fixed(0.4167),
                    contact_offset_m=_fixed(0.0168))
    push = replace(base.lateral_push, force_n=_fixed(2.0))
    return base.with_params(touch_from_below=below, lateral_push=push)


@pytest.fixture(scope="session")
def quick_person(person):
    """``person`` moving at the top of the library's speeds with short dwells, so the
    registry-wide physics tests stay fast. Forces and impedance are unchanged."""
    return person.with_params(
        reach=replace(person.reach, speed_m_per_s=_fixed(0.6), approach_speed_m_per_s=_fixed(0.15),
                      error_sigma_m=_fixed(0.01)),
        firm_grasp=replace(person.firm_grasp, grip_speed_m_per_s=_fixed(0.3), squeeze_time_s=_fixed(0.1),
                           dwell_s=_fixed(0.2)),
        touch_from_below=replace(person.touch_from_below, duration_s=_fixed(0.5)),
        lateral_push=replace(person.lateral_push, duration_s=_fixed(0.5)),
        upward_pull=replace(person.upward_pull, rise_time_s=_fixed(0.2), hold_s=_fixed(0.5)),
    )


@pytest.fixture(scope="session")
def participants_dir(tmp_path_factory):
    """Where the test participants' files are written (read back by path)."""
    return tmp_path_factory.mktemp("participants")


@pytest.fixture(scope="session")
def objects():
    """The object catalogue."""
    from handover_sim.objects import load_catalog

    return load_catalog()
