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

__all__ = ["GRAVITY_M_PER_S2", "TIMESTEP_S"]


def _option() -> dict[str, str]:
    option = ET.parse(paths.robot_mjcf()).getroot().find("option")
    return {} if option is None else dict(option.attrib)


_DEFAULTS = mujoco.MjOption()  # MuJoCo's own defaults where the file is silent
_OPTION = _option()
#: Physics (and control) timestep (s): fr3.xml's `<option timestep>` (1 kHz, the FR3's
#: control rate).
TIMESTEP_S: float = float(_OPTION.get("timestep", _DEFAULTS.timestep))
#: Magnitude of gravity (m/s²): fr3.xml's `<option gravity>`, else MuJoCo's default.
GRAVITY_M_PER_S2: float = math.sqrt(sum(float(v) ** 2 for v in _OPTION["gravity"].split())) \
    if "gravity" in _OPTION else float(-_DEFAULTS.gravity[2])
