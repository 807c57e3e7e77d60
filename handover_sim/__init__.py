"""handover_sim: a MuJoCo benchmark for the release decision in robot-to-human handover."""

from handover_sim.robot.controller_config import ControllerConfig
from handover_sim.errors import ConfigError, HandoverSimError, ModelError, SimulationError
from handover_sim.sensing.observation import Action, Observation

__all__ = [
    "Action",
    "ConfigError",
    "ControllerConfig",
    "HandoverSimError",
    "ModelError",
    "Observation",
    "SimulationError",
]

__version__ = "0.1.0"
