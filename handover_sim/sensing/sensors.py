"""Old home of the sensing classes, kept only so `trial/loop.py`'s
``from handover_sim.sensing.sensors import SensingConfig`` works until that import
points at `handover_sim.sensing.config`; new code imports from `sensing.config`,
`sensing.ft`, `sensing.observer`, `sensing.camera`."""

from handover_sim.sensing.config import SensingConfig

__all__ = ["SensingConfig"]
