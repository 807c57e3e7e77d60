"""A user's policy class behind checks: what it raises and what it answers.

The package's own policies are trusted and run as they are. A class from elsewhere
(`--method my_module:MyPolicy`, or a policy file naming one) is wrapped by
`guarded`: an exception in `__init__`, `reset`, `step`, `rates_hz` or `diagnostics`
(`sys.exit` included), an Action that is not `Action(reference_m=[x, y, z], release=
True/False)` or rates that are not positive numbers become a `PolicyError` naming the
class, the method, the simulated time and what was wrong; the trial ends there
(`trial`: exit 2; `protocol`: that trial's `sim_error` row with the message).
"""

from __future__ import annotations

import math
from typing import Any, Callable

import numpy as np

from handover_sim.errors import HandoverSimError, TrialTimeout
from handover_sim.policy.interface import Policy, PolicyDiagnostics
from handover_sim.sensing.observation import Action, Observation

__all__ = ["GuardedPolicy", "PolicyError", "instantiate", "is_builtin", "make_guarded"]

#: What `step` must return, in words.
ACTION_FORM = "Action(reference_m=[x, y, z] in m, release=True or False)"


class PolicyError(HandoverSimError):
    """A user's policy class raised, or answered something the trial cannot use."""


def is_builtin(cls: type) -> bool:
    """A policy class of this package (trusted: not wrapped)."""
    return cls.__module__.split(".")[0] == "handover_sim"


def class_name(cls: type) -> str:
    return f"{cls.__module__}:{cls.__qualname__}"


def _call(name: str, what: str, fn: Callable, *args: Any) -> Any:
    try:
        return fn(*args)
    except (KeyboardInterrupt, TrialTimeout):
        raise
    except SystemExit as err:
        raise PolicyError(f"policy {name}: {what} tried to end the process (SystemExit: {err.code})") from None
    except BaseException as err:
        raise PolicyError(f"policy {name}: {what} raised {type(err).__name__}: {err}") from err


def instantiate(cls: type[Policy], config: Any) -> Policy:
    """`cls(config)`; for a user's class, what `__init__` raises as a `PolicyError`."""
    return cls(config) if is_builtin(cls) else _call(class_name(cls), "__init__", cls, config)


def make_guarded(cls: type[Policy], config: Any) -> Policy:
    """`cls(config)`, wrapped in `GuardedPolicy` unless the class is the package's own."""
    policy = instantiate(cls, config)
    return policy if is_builtin(cls) else GuardedPolicy(policy)


class GuardedPolicy:
    """A user's policy instance with its calls checked (see the module docstring);
    everything else is the policy's own."""

    def __init__(self, policy: Policy) -> None:
        self.policy = policy
        self.name = class_name(type(policy))

    def __getattr__(self, attribute: str) -> Any:
        if "policy" not in self.__dict__:  # e.g. a copy being built
            raise AttributeError(attribute)
        return getattr(self.__dict__["policy"], attribute)

    @property
    def controller_config(self) -> Any:
        return _call(self.name, "controller_config", lambda: self.policy.controller_config)

    def reset(self, load_n: float, obs: Observation) -> None:
        _call(self.name, "reset", self.policy.reset, load_n, obs)

    def step(self, obs: Observation) -> Action:
        at = f"step at t = {obs.time_s:.3f} s"
        action = _call(self.name, at, self.policy.step, obs)
        if not isinstance(action, Action):
            raise PolicyError(f"policy {self.name}: {at} returned {_short(action)}; expected {ACTION_FORM}")
        release = action.release
        if not isinstance(release, (bool, np.bool_)):
            raise PolicyError(f"policy {self.name}: {at} returned release = {_short(release)}; expected {ACTION_FORM}")
        try:
            reference = np.asarray(action.reference_m, dtype=float)
        except (TypeError, ValueError):
            reference = None
        if reference is None or reference.shape != (3,) or not np.isfinite(reference).all():
            raise PolicyError(f"policy {self.name}: {at} returned reference_m = {_short(action.reference_m)}; "
                              f"expected 3 finite numbers [x, y, z] (m), in {ACTION_FORM}")
        return action if reference is action.reference_m and type(release) is bool \
            else Action(reference, bool(release))

    def rates_hz(self) -> tuple[float, ...] | None:
        rates = _call(self.name, "rates_hz", self.policy.rates_hz)
        good = rates is None or (isinstance(rates, (tuple, list)) and all(
            isinstance(r, (int, float)) and not isinstance(r, bool) and math.isfinite(r) and r > 0 for r in rates))
        if not good:
            raise PolicyError(f"policy {self.name}: rates_hz returned {_short(rates)}; expected None or a tuple of "
                              "positive rates in Hz, e.g. (200.0,)")
        return None if rates is None else tuple(float(r) for r in rates)

    def diagnostics(self) -> PolicyDiagnostics:
        diagnostics = _call(self.name, "diagnostics", self.policy.diagnostics)
        if not isinstance(diagnostics, PolicyDiagnostics):
            raise PolicyError(f"policy {self.name}: diagnostics returned {_short(diagnostics)}; expected a "
                              "PolicyDiagnostics (or a subclass)")
        return diagnostics


def _short(value: Any) -> str:
    text = repr(value)
    return (text if len(text) <= 80 else text[:77] + "...") + f" ({type(value).__name__})"
