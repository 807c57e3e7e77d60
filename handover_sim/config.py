"""The one config layer: one TOML reader, and TOML table → frozen dataclass with
errors that name the file, the entry and the field with its allowed values.

Field types come from the dataclass annotations: ``float`` (ints accepted, finite),
``int``, ``bool``, ``str``, ``Literal[...]``, ``tuple[float, ...]``, ``X | None``, and
nested dataclasses (a sub-table, built the same way; when the field has a default
instance, a partial sub-table is merged onto it, so a ``[controller]`` table with one
key keeps the policy's tuned values for the others; without one, a dataclass may offer
``from_mapping(data, file=...)`` to build itself).
Every content reader (objects, participants, behaviours, policies, experiments) reads
its files with `read_toml` and raises `ConfigError` for bad input.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import tomllib
import types
import typing
from pathlib import Path
from typing import Any, Callable, Literal, Mapping, TypeVar

from handover_sim.errors import ConfigError

__all__ = ["build_config", "check", "cli_int", "cli_text", "read_toml", "relocate"]

T = TypeVar("T")


def read_toml(path: str | Path) -> dict[str, Any]:
    """Parse a TOML file; a missing, unreadable or malformed file raises ``ConfigError``
    naming it."""
    path = Path(path)
    try:
        with path.open("rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise ConfigError("file not found", file=path) from None
    except IsADirectoryError:
        raise ConfigError("is a folder, not a TOML file", file=path) from None
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"invalid TOML: {err}", file=path) from None
    except UnicodeDecodeError:
        raise ConfigError("invalid TOML: not UTF-8 text", file=path) from None
    except OSError as err:
        raise ConfigError(f"cannot read: {err.strerror}", file=path) from None


def check(condition: bool, field: str, message: str) -> None:
    """Raise ``ConfigError`` on ``field`` unless ``condition`` (for ``__post_init__``)."""
    if not condition:
        raise ConfigError(message, field=field)


def relocate(err: ConfigError, *, file: str | Path | None = None, entry: str | None = None,
             prefix: str = "") -> ConfigError:
    """The same error, located in `file` / `entry`, its field under `prefix`."""
    field = err.field
    if prefix:
        field = f"{prefix}.{field}" if field else prefix
    return ConfigError(err.message, file=err.file or file, entry=err.entry or entry, field=field)


def build_config(cls: type[T], data: Mapping[str, Any], *, file: str | Path | None = None,
                 entry: str | None = None, prefix: str = "") -> T:
    """Instantiate the frozen dataclass ``cls`` from a TOML table.

    Unknown fields, wrong types and the dataclass's own validation all raise
    ``ConfigError`` with ``file``, ``entry`` and the offending field (dotted under
    ``prefix`` for nested tables).
    """
    def at(name: str) -> str:
        return f"{prefix}.{name}" if prefix else name

    if not isinstance(data, Mapping):
        raise ConfigError(f"expected a table, got {data!r} ({type(data).__name__})", file=file, entry=entry,
                          field=prefix or None)
    hints = typing.get_type_hints(cls)
    init_fields = [f for f in dataclasses.fields(cls) if f.init]
    known = [f.name for f in init_fields]
    unknown = [name for name in data if name not in known]
    if unknown:
        also = f" (also unknown: {', '.join(unknown[1:])})" if len(unknown) > 1 else ""
        raise ConfigError(f"unknown field{also}; allowed: {', '.join(known)}", file=file, entry=entry,
                          field=at(unknown[0]))
    for f in init_fields:
        if f.name not in data and f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise ConfigError("missing required field", file=file, entry=entry, field=at(f.name))
    kwargs = {}
    for f in init_fields:
        if f.name not in data:
            continue
        base = None
        if dataclasses.is_dataclass(hints[f.name]) and f.default_factory is not dataclasses.MISSING:
            base = f.default_factory()  # a partial sub-table keeps the default's other values
        kwargs[f.name] = _coerce(data[f.name], hints[f.name], at(f.name), file=file, entry=entry, base=base)
    try:
        return cls(**kwargs)
    except ConfigError as err:
        raise relocate(err, file=file, entry=entry, prefix=prefix) from None


def _coerce(value: Any, hint: Any, name: str, *, file, entry, base: Any = None) -> Any:
    def bad(expected: str) -> ConfigError:
        return ConfigError(f"expected {expected}, got {value!r} ({type(value).__name__})", file=file, entry=entry,
                           field=name)

    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(hint) if a is not type(None)]
        if len(args) == 1:
            return _coerce(value, args[0], name, file=file, entry=entry)
        raise TypeError(f"unsupported config field type {hint!r} for {name!r}")  # a programming error
    if dataclasses.is_dataclass(hint):
        if not isinstance(value, Mapping):
            raise bad(f"a [{name}] table")
        if base is not None:
            merged = {f.name: dataclasses.asdict(base)[f.name] for f in dataclasses.fields(base) if f.init}
            unknown = [k for k in value if k not in merged]
            if unknown:  # reported by build_config, naming the field
                return build_config(hint, value, file=file, entry=entry, prefix=name)
            merged.update(value)
            return build_config(hint, merged, file=file, entry=entry, prefix=name)
        if hasattr(hint, "from_mapping"):  # a dataclass that builds itself (no default instance)
            try:
                return hint.from_mapping(value, file=None if file is None else str(file))
            except ConfigError as err:
                raise relocate(err, file=file, entry=entry, prefix=name) from None
        return build_config(hint, value, file=file, entry=entry, prefix=name)
    if origin is Literal:
        allowed = typing.get_args(hint)
        if isinstance(value, bool) or not any(value == a and type(value) is type(a) for a in allowed):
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
            raise bad("a list")
        if len(args) == 2 and args[1] is Ellipsis:
            element, length = args[0], None
        else:
            element, length = args[0], len(args)
        if length is not None and len(value) != length:
            raise bad(f"a list of {length} values")
        return tuple(_coerce(v, element, name, file=file, entry=entry) for v in value)
    if hint is Any:
        return value
    raise TypeError(f"unsupported config field type {hint!r} for {name!r}")  # a programming error


def cli_int(minimum: int) -> Callable[[str], int]:
    """An ``argparse`` type: an integer ≥ `minimum` (argparse then exits with code 2 and
    names the option on anything else)."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be an integer ≥ {minimum}, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be ≥ {minimum}, got {value}")
        return value

    parse.__name__ = f"integer ≥ {minimum}"
    return parse


def cli_text(what: str) -> Callable[[str], str]:
    """An ``argparse`` type: a non-empty string (e.g. a path that must be given)."""
    def parse(text: str) -> str:
        if not text.strip():
            raise argparse.ArgumentTypeError(f"must name {what}, got an empty string")
        return text

    parse.__name__ = what
    return parse
