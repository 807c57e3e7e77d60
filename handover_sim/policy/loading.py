"""Build a policy from a name, a TOML file, or ``module:Class``.

``load_policy`` accepts, wherever a policy is named (CLI, experiment files):

- a registered name, e.g. ``"active_sensing"`` → ``policies/active_sensing.toml`` (or
  the class's default config when no such file exists);
- a path to a TOML file, e.g. ``"my_params.toml"``, whose ``method`` key is a registered
  name or ``module:Class`` and whose other keys are that class's config fields;
- ``"package.module:Class"``, a ``Policy`` subclass built with its default config.

``overrides`` (an experiment's ``[policy.<method>]`` table or ``--set policy.<method>.*``)
are merged onto the policy file's table (sub-tables key by key) before the config is
built, so an override is validated like a line of the file; an error in an override
names where the override was written (``override_file``, ``policy.<method>.<field>``).
"""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import Any, Mapping

from handover_sim.errors import ConfigError
from handover_sim.paths import policy_file
from handover_sim.policy import registry
from handover_sim.policy.guard import PolicyError, instantiate
from handover_sim.policy.interface import Policy
from handover_sim.config import build_config, read_toml

__all__ = ["load_policy", "load_policy_config", "merge_tables", "policy_source", "resolve_method"]


def load_policy(name_or_path: str | Path, overrides: Mapping[str, Any] | None = None, *,
                override_file: str | Path | None = None, override_prefix: str | None = None) -> Policy:
    """A ready policy instance (see module docstring for what may be given)."""
    policy_class, config = load_policy_config(name_or_path, overrides, override_file=override_file,
                                              override_prefix=override_prefix)
    try:
        return instantiate(policy_class, config)
    except PolicyError as err:  # a user's class that cannot even be built
        raise ConfigError(str(err)) from None


def policy_source(name_or_path: str | Path) -> str:
    """The file a policy's parameters are read from, or the name when none is."""
    spec = str(name_or_path)
    if isinstance(name_or_path, Path) or spec.endswith(".toml") or Path(spec).is_file():
        return spec
    if ":" not in spec and spec in registry.names() and policy_file(spec).is_file():
        return str(policy_file(spec))
    return spec


def load_policy_config(name_or_path: str | Path, overrides: Mapping[str, Any] | None = None, *,
                       override_file: str | Path | None = None,
                       override_prefix: str | None = None) -> tuple[type[Policy], Any]:
    """(policy class, its config) without instantiating the policy; `overrides` merged
    onto the file's table first (see the module docstring)."""
    spec = str(name_or_path)
    path = Path(spec)
    prefix = override_prefix or f"policy.{spec}"
    overrides = dict(overrides or {})
    if "method" in overrides:
        raise ConfigError("cannot be overridden; name another method in the experiment's methods instead",
                          file=override_file, field=f"{prefix}.method")
    if isinstance(name_or_path, Path) or spec.endswith(".toml") or path.is_file():
        return _from_file(path, overrides, override_file, prefix)
    if ":" in spec:
        cls = resolve_method(spec)
    else:
        cls = registry.get(spec)  # unknown names raise here, listing the registered ones
        path = policy_file(spec)
        if path.is_file():
            return _from_file(path, overrides, override_file, prefix)
    # A policy without a parameter file: its default config (plus any overrides).
    return cls, _build(cls, {}, overrides, file=None, entry=spec, override_file=override_file, prefix=prefix)


def resolve_method(method: str, *, file: str | Path | None = None) -> type[Policy]:
    """A registered name or ``module:Class`` → the policy class."""
    if ":" not in method:
        try:
            return registry.get(method)
        except ConfigError as err:
            raise ConfigError(str(err), file=file, field="method" if file else None) from None
    module_name, _, class_name = method.partition(":")
    if not module_name.strip() or not class_name.strip():
        raise ConfigError(f"{method!r} is not a policy: give a registered name ({', '.join(registry.names())}), "
                          "a policy TOML file or module:Class", file=file, field="method" if file else None)
    try:
        cls = getattr(importlib.import_module(module_name), class_name)
    except Exception as err:  # a user's module may raise anything on import
        raise ConfigError(f"cannot import policy class {method!r}: {err}", file=file, field="method" if file else None) from None
    if not (isinstance(cls, type) and issubclass(cls, Policy)):
        raise ConfigError(f"{method!r} is not a handover_sim Policy subclass", file=file, field="method" if file else None)
    return cls


def merge_tables(base: Mapping[str, Any], top: Mapping[str, Any]) -> dict[str, Any]:
    """`top` merged onto `base`: sub-tables key by key, other values replaced."""
    out = dict(base)
    for key, value in top.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = merge_tables(out[key], value)
        else:
            out[key] = value
    return out


def _build(cls: type[Policy], data: dict[str, Any], overrides: Mapping[str, Any], *, file, entry,
           override_file, prefix: str) -> Any:
    if not overrides:
        return build_config(cls.config_class, data, file=file, entry=entry)
    try:
        return build_config(cls.config_class, merge_tables(data, overrides), file=file, entry=entry)
    except ConfigError as err:
        top = (err.field or "").split(".")[0]
        if top in overrides:  # the bad value came from the override: say where it was written
            raise ConfigError(err.message, file=override_file, entry=err.entry,
                              field=f"{prefix}.{err.field}") from None
        raise


def _from_file(path: Path, overrides: Mapping[str, Any] | None = None, override_file=None,
               prefix: str = "") -> tuple[type[Policy], Any]:
    data = read_toml(path)
    method = data.pop("method", None)
    if not isinstance(method, str):
        raise ConfigError(
            f"missing or non-string 'method'; registered: {list(registry.names())} or 'module:Class'",
            file=path,
            field="method",
        )
    cls = resolve_method(method, file=path)
    return cls, _build(cls, data, overrides or {}, file=path, entry=method, override_file=override_file,
                       prefix=prefix or f"policy.{path}")
