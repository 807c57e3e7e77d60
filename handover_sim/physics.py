"""The simulation's physical constants, each defined once and read from the robot's
MJCF (`assets/fr3.xml`, whose `<option>` the composed trial scene keeps): the physics
timestep and the gravity. Modules that need them without a compiled model (the
active-sensing planner's prediction, the human's weight estimate, object defaults)
import them from here; code that has a model reads `model.opt` directly.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import mujoco

from handover_sim import paths

__all__ = ["GRAVITY_M_PER_S2", "STEP_RATE_HZ", "TIMESTEP_S", "steps_per_period"]


def _option() -> dict[str, str]:
    option = ET.parse(paths.robot_mjcf()).getroot().find("option")
    return {} if option is None else dict(option.attrib)


_DEFAULTS = mujoco.MjOption()  # MuJoCo's own defaults where the file is silent
_OPTION = _option()
#: Physics (and control) timestep (s): fr3.xml's `<option timestep>` (1 kHz, the FR3's
#: control rate).
TIMESTEP_S: float = float(_OPTION.get("timestep", _DEFAULTS.timestep))
#: The step rate (Hz), 1 / TIMESTEP_S: the physics and control loop's.
STEP_RATE_HZ: float = 1.0 / TIMESTEP_S
#: Magnitude of gravity (m/s²): fr3.xml's `<option gravity>`, else MuJoCo's default.
GRAVITY_M_PER_S2: float = math.sqrt(sum(float(v) ** 2 for v in _OPTION["gravity"].split())) \
    if "gravity" in _OPTION else float(-_DEFAULTS.gravity[2])


def steps_per_period(rate_hz: float, dt: float = TIMESTEP_S) -> int | None:
    """Steps of ``dt`` per period of ``rate_hz`` when that is a whole number ≥ 1 (the rate
    divides the step rate, so something run at it runs every n-th step exactly), else None."""
    if not (math.isfinite(rate_hz) and rate_hz > 0):
        return None
    steps = 1.0 / (rate_hz * dt)
    return round(steps) if steps >= 1 - 1e-9 and abs(steps - round(steps)) < 1e-9 else None
