"""Build a policy from a name, a TOML file, or ``module:Class``.

``load_policy`` accepts, wherever a policy is named (CLI, experiment files):

- a registered name, e.g. ``"active_sensing"`` → ``policies/active_sensing.toml`` (or
  the class's default config when no such file exists);
- a path to a TOML file, e.g. ``"my_params.toml"``, whose ``method`` key is a registered
  name or ``module:Class`` and whose other keys are that class's config fields;
- ``"package.module:Class"``, a ``Policy`` subclass built with its default config.
"""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import Any

from handover_sim.errors import ConfigError
from handover_sim.paths import policy_file
from handover_sim.policy import registry
from handover_sim.policy.interface import Policy
from handover_sim.config import build_config, read_toml

__all__ = ["load_policy", "load_policy_config", "resolve_method"]


def load_policy(name_or_path: str | Path) -> Policy:
    """A ready policy instance (see module docstring for what may be given)."""
    policy_class, config = load_policy_config(name_or_path)
    return policy_class(config)


def load_policy_config(name_or_path: str | Path) -> tuple[type[Policy], Any]:
    """(policy class, its config) without instantiating the policy."""
    spec = str(name_or_path)
    path = Path(spec)
    if isinstance(name_or_path, Path) or spec.endswith(".toml") or path.is_file():
        return _from_file(path)
    if ":" in spec:
        cls = resolve_method(spec)
        return cls, cls.config_class()
    cls = registry.get(spec)  # unknown names raise here, listing the registered ones
    path = policy_file(spec)
    if not path.is_file():  # a policy registered in code without a parameter file
        return cls, cls.config_class()
    return _from_file(path)


def resolve_method(method: str, *, file: str | Path | None = None) -> type[Policy]:
    """A registered name or ``module:Class`` → the policy class."""
    if ":" not in method:
        try:
            return registry.get(method)
        except ConfigError as err:
            raise ConfigError(str(err), file=file, field="method" if file else None) from None
    module_name, _, class_name = method.partition(":")
    try:
        cls = getattr(importlib.import_module(module_name), class_name)
    except (ImportError, AttributeError) as err:
        raise ConfigError(f"cannot import policy class {method!r}: {err}", file=file, field="method" if file else None) from None
    if not (isinstance(cls, type) and issubclass(cls, Policy)):
        raise ConfigError(f"{method!r} is not a handover_sim Policy subclass", file=file, field="method" if file else None)
    return cls


def _from_file(path: Path) -> tuple[type[Policy], Any]:
    data = read_toml(path)
    method = data.pop("method", None)
    if not isinstance(method, str):
        raise ConfigError(
            f"missing or non-string 'method'; registered: {list(registry.names())} or 'module:Class'",
            file=path,
            field="method",
        )
    cls = resolve_method(method, file=path)
    return cls, build_config(cls.config_class, data, file=path, entry=method)
