"""Typed errors under one root, so the CLI can print a clear message instead of a traceback."""

from __future__ import annotations

from pathlib import Path


class HandoverSimError(Exception):
    """Root of every error this package raises on purpose."""


class ConfigError(HandoverSimError):
    """A content file (TOML, MJCF, catalogue) or a parameter is invalid.

    The message names the file, the entry (object, participant, policy) and the field
    with its allowed values, so a user can fix the input without reading code.
    """

    def __init__(
        self,
        message: str,
        *,
        file: str | Path | None = None,
        entry: str | None = None,
        field: str | None = None,
    ) -> None:
        self.message = message
        self.file = None if file is None else str(file)
        self.entry = entry
        self.field = field
        where = []
        if self.file:
            where.append(self.file)
        if entry:
            where.append(entry)
        if field:
            where.append(f"field '{field}'")
        prefix = ": ".join(where)
        super().__init__(f"{prefix}: {message}" if prefix else message)


class ModelError(HandoverSimError):
    """A MuJoCo model cannot be loaded or lacks a named element."""


class SimulationError(HandoverSimError):
    """The simulation diverged (non-finite state) or MuJoCo raised a warning."""


class TrialTimeout(BaseException):
    """A trial ran past its wall-clock limit (`[trial] wall_limit_s`). A BaseException,
    so that a user policy's `except Exception` cannot swallow it; the trial's row says
    why it ended."""
