"""TOML → frozen config dataclass, with errors that name the file and the field.

Policy configs are flat tables of scalars (and short numeric lists), plus one
``[controller]`` table that maps onto ``ControllerConfig``. Field types come from the
dataclass annotations: ``float`` (ints accepted), ``int``, ``bool``, ``str``,
``Literal[...]``, ``tuple[float, ...]`` and ``ControllerConfig``.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
import typing
from pathlib import Path
from typing import Any, Literal, Mapping, TypeVar

from handover_sim.controller_config import ControllerConfig
from handover_sim.errors import ConfigError

__all__ = ["build_config", "check", "read_toml"]

T = TypeVar("T")


def read_toml(path: str | Path) -> dict[str, Any]:
    """Parse a TOML file; unreadable or malformed files raise ``ConfigError`` naming it."""
    path = Path(path)
    try:
        with path.open("rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise ConfigError("file not found", file=path) from None
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"invalid TOML: {err}", file=path) from None


def check(condition: bool, field: str, message: str) -> None:
    """Raise ``ConfigError`` on ``field`` unless ``condition`` (for ``__post_init__``)."""
    if not condition:
        raise ConfigError(message, field=field)


def build_config(cls: type[T], data: Mapping[str, Any], *, file: str | Path | None = None, entry: str | None = None) -> T:
    """Instantiate the frozen dataclass ``cls`` from a TOML table.

    Unknown fields, wrong types and the dataclass's own validation all raise
    ``ConfigError`` with ``file``, ``entry`` and the offending field.
    """
    hints = typing.get_type_hints(cls)
    known = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - known)
    if unknown:
        raise ConfigError(f"unknown field(s) {unknown}; allowed: {sorted(known)}", file=file, entry=entry, field=unknown[0])
    kwargs = {}
    for name, value in data.items():
        kwargs[name] = _coerce(value, hints[name], name, file=file, entry=entry)
    try:
        return cls(**kwargs)
    except ConfigError as err:
        message = str(err).split(": ", 1)[-1] if err.field else str(err)
        raise ConfigError(message, file=file, entry=entry, field=err.field) from None


def _coerce(value: Any, hint: Any, name: str, *, file, entry) -> Any:
    def bad(expected: str) -> ConfigError:
        return ConfigError(f"expected {expected}, got {value!r} ({type(value).__name__})", file=file, entry=entry, field=name)

    origin = typing.get_origin(hint)
    if hint is ControllerConfig:
        if not isinstance(value, Mapping):
            raise bad("a [controller] table")
        return ControllerConfig.from_mapping(value, file=None if file is None else str(file))
    if origin is Literal:
        allowed = typing.get_args(hint)
        if value not in allowed:
            raise ConfigError(f"expected one of {list(allowed)}, got {value!r}", file=file, entry=entry, field=name)
        return value
    if hint is bool:
        if not isinstance(value, bool):
            raise bad("true or false")
        return value
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise bad("an integer")
        return value
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise bad("a finite number")
        return float(value)
    if hint is str:
        if not isinstance(value, str):
            raise bad("a string")
        return value
    if origin is tuple:
        args = typing.get_args(hint)
        if not isinstance(value, (list, tuple)):
            raise bad("a list of numbers")
        if len(args) == 2 and args[1] is Ellipsis:
            element, length = args[0], None
        else:
            element, length = args[0], len(args)
        if length is not None and len(value) != length:
            raise bad(f"a list of {length} numbers")
        return tuple(_coerce(v, element, name, file=file, entry=entry) for v in value)
    raise TypeError(f"unsupported config field type {hint!r} for {name!r}")  # a programming error
