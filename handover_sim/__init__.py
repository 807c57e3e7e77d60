"""handover_sim: a MuJoCo benchmark for the release decision in robot-to-human handover."""

# First, before anything loads numpy: one OpenBLAS kernel for every run (handover_sim/blas.py).
from handover_sim import blas as _blas  # noqa: F401  isort: skip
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
