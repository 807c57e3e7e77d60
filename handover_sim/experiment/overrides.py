"""Dotted-key overrides of an experiment file: `--set KEY=VALUE` on the command line
and the axes of a sweep.

An override replaces one value of the experiment's TOML tables before they are
validated, so every field an experiment file can hold can be set the same way, and a
bad value gets the same located error as in the file:

    --set robot.gripper_latency_s=0.3
    --set sensing.ft.bias_n=[0,0,0.5]
    --set policy.force_thr.release_force_n=2.0

VALUE is a TOML value (`0.3`, `[0, 0, 0.5]`, `"text"`, `true`); a bare word that is not
valid TOML is taken as a string (`--set population=pilot`).
"""

from __future__ import annotations

import copy
import re
import tomllib
from typing import Any, Iterable, Mapping

from handover_sim.errors import ConfigError

__all__ = ["apply_overrides", "parse_set", "parse_value"]

_KEY = re.compile(r"^[A-Za-z_][A-Za-z0-9_-]*(\.[A-Za-z_][A-Za-z0-9_-]*)*$")


def parse_value(text: str, *, key: str = "") -> Any:
    """A TOML value; a bare word that is not TOML is a string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        if re.fullmatch(r"[A-Za-z0-9_./:-]+", text) and text not in ("true", "false"):
            return text
        raise ConfigError(f"not a TOML value: {text!r} (e.g. 0.3, [0, 0, 0.5], \"name\", true)",
                          field=key or None) from None


def parse_set(items: Iterable[str] | None) -> dict[str, Any]:
    """`["a.b=1", "c=[1,2]"]` → `{"a.b": 1, "c": [1, 2]}`; a key given twice is an error."""
    out: dict[str, Any] = {}
    for item in items or ():
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or not _KEY.match(key):
            raise ConfigError(f"--set expects KEY=VALUE with a dotted KEY, got {item!r}", field="--set")
        if key in out:
            raise ConfigError(f"--set gives {key!r} twice", field="--set")
        out[key] = parse_value(value.strip(), key=f"--set {key}")
    return out


def apply_overrides(table: Mapping[str, Any], overrides: Mapping[str, Any], *,
                    file: str | None = None) -> dict[str, Any]:
    """A deep copy of `table` with each dotted key set to its value (sub-tables are
    created as needed; setting inside a value that is not a table is an error)."""
    out = copy.deepcopy(dict(table))
    for key, value in overrides.items():
        parts = key.split(".")
        node: Any = out
        for i, part in enumerate(parts[:-1]):
            child = node.get(part)
            if child is None:
                child = node[part] = {}
            elif not isinstance(child, dict):
                raise ConfigError(f"cannot set {key!r}: {'.'.join(parts[:i + 1])!r} is a value, not a table",
                                  file=file, field=key)
            node = child
        node[parts[-1]] = copy.deepcopy(value)
    return out
