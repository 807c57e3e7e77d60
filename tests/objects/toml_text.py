"""A small TOML writer for generated tables (property tests): every table inline."""

from __future__ import annotations

import json
import math
from typing import Any


def value_text(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{json.dumps(str(k))} = {value_text(v)}" for k, v in value.items()) + " }"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(value_text(v) for v in value) + "]"
    raise TypeError(f"no TOML for {value!r}")


def dumps(table: dict[str, Any]) -> str:
    """TOML text of `table` (keys at the top level, sub-tables inline)."""
    return "".join(f"{json.dumps(str(k))} = {value_text(v)}\n" for k, v in table.items())
