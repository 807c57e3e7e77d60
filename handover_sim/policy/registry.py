"""Policy registry: a plain dict of name → policy class.

The built-in methods (and the oracle diagnostic) are listed explicitly in ``_builtins``; nothing registers
itself on import. Users add their own with ``register`` or name a class directly as
``module:Class`` (see ``handover_sim.policy.loading``).
"""

from __future__ import annotations

from handover_sim.errors import ConfigError
from handover_sim.policy.interface import Policy

__all__ = ["get", "names", "register"]


def _builtins() -> dict[str, type[Policy]]:
    from handover_sim.policy.active_sensing.policy import ActiveSensing
    from handover_sim.policy.baselines.force_thr import ForceThr
    from handover_sim.policy.baselines.oracle import Oracle
    from handover_sim.policy.baselines.weight_thr import WeightThr
    from handover_sim.policy.learned import LearnedActive, LearnedPassive

    # "oracle" is a diagnostic (it reads the ground truth), not a compared method.
    return {"active_sensing": ActiveSensing, "force_thr": ForceThr, "learned_active": LearnedActive,
            "learned_passive": LearnedPassive, "oracle": Oracle, "weight_thr": WeightThr}


_REGISTRY: dict[str, type[Policy]] = _builtins()


def register(name: str, policy_class: type[Policy], *, replace: bool = False) -> None:
    """Make ``policy_class`` available as ``name`` (TOML ``method = name``, CLI names)."""
    if not (isinstance(policy_class, type) and issubclass(policy_class, Policy)):
        raise TypeError(f"{policy_class!r} is not a Policy subclass")
    if name in _REGISTRY and not replace and _REGISTRY[name] is not policy_class:
        raise ConfigError(f"policy {name!r} is already registered ({_REGISTRY[name].__qualname__})")
    _REGISTRY[name] = policy_class


def get(name: str) -> type[Policy]:
    """The policy class registered as ``name``; unknown names list the valid ones."""
    try:
        return _REGISTRY[name]
    except KeyError:
        raise ConfigError(f"unknown policy {name!r}; registered: {list(names())}") from None


def names() -> tuple[str, ...]:
    """Registered policy names, sorted."""
    return tuple(sorted(_REGISTRY))
