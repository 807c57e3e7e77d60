"""The registry of the human's behaviour primitives: name → `Primitive` class.

Adding a primitive is one new file in this folder (its ``Params`` dataclass, per-trial
state and step logic, see `handover_sim.human.primitives.base`) plus one entry in
``_BUILT_IN`` below (or one `register` call, e.g. from a test). The behaviour library
and participant files (their sections), the trial draw, the plans and the behaviour
names accepted by ``behaviour = NAME`` all follow the registry.

``BEHAVIOURS`` and ``OVERRIDES`` are read from the registry when accessed, so a
primitive registered later appears in them.
"""

from __future__ import annotations

from handover_sim.errors import ConfigError
from handover_sim.human.primitives.base import Primitive
from handover_sim.human.primitives.firm_grasp import FirmGrasp, FirmGraspParams
from handover_sim.human.primitives.give_up import GiveUp, GiveUpParams
from handover_sim.human.primitives.hold import Hold, HoldParams
from handover_sim.human.primitives.lateral_push import LateralPush, LateralPushParams
from handover_sim.human.primitives.reach import Reach, ReachParams
from handover_sim.human.primitives.touch_from_below import TouchFromBelow, TouchFromBelowParams
from handover_sim.human.primitives.upward_pull import UpwardPull, UpwardPullParams

# The order is the order of sections in participant files and of the population draw
# (part of every drawn participant): a new primitive goes at the end.
_BUILT_IN: tuple[type[Primitive], ...] = (Reach, FirmGrasp, TouchFromBelow, LateralPush, UpwardPull, Hold, GiveUp)

_REGISTRY: dict[str, type[Primitive]] = {}


def register(cls: type[Primitive]) -> type[Primitive]:
    """Add a primitive class under its ``name`` (usable as a class decorator)."""
    if not (isinstance(cls, type) and issubclass(cls, Primitive)) or not cls.name:
        raise TypeError(f"{cls!r} is not a named Primitive subclass")
    if cls.name in _REGISTRY:
        raise ValueError(f"a primitive named {cls.name!r} is already registered")
    _REGISTRY[cls.name] = cls
    return cls


def unregister(name: str) -> None:
    """Remove a primitive added with `register` (the built-in ones stay)."""
    if any(cls.name == name for cls in _BUILT_IN):
        raise ValueError(f"{name!r} is a built-in primitive")
    _REGISTRY.pop(name, None)


def get_primitive(name: str) -> type[Primitive]:
    try:
        return _REGISTRY[name]
    except KeyError:
        raise ConfigError(f"unknown behaviour {name!r}; known: {list(_REGISTRY)}", field="behaviour") from None


def primitives() -> tuple[type[Primitive], ...]:
    """Every registered primitive class, in registry order."""
    return tuple(_REGISTRY.values())


def param_sections() -> dict[str, type]:
    """Primitive name → its parameters dataclass, for the primitives that have one
    (the sections of the behaviour library and of every participant profile)."""
    return {cls.name: cls.Params for cls in _REGISTRY.values() if cls.Params is not None}


def __getattr__(name: str):
    if name == "BEHAVIOURS":
        return tuple(_REGISTRY)
    if name == "OVERRIDES":
        return tuple(n for n, cls in _REGISTRY.items() if cls.override_plan is not None)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


for _cls in _BUILT_IN:
    register(_cls)

__all__ = [
    "BEHAVIOURS", "OVERRIDES", "FirmGraspParams", "GiveUpParams", "HoldParams", "LateralPushParams", "Primitive",
    "ReachParams", "TouchFromBelowParams", "UpwardPullParams", "get_primitive", "param_sections", "primitives",
    "register", "unregister",
]
