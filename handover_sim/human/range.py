"""``Range``: the one value type of the behaviour library and of participant profiles.

A library gives the allowed [lo, hi] of every primitive parameter; a participant gives
its own sub-range; each trial draws one value uniformly from the person's range.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from handover_sim.errors import ConfigError


@dataclass(frozen=True, kw_only=True)
class Range:
    """A closed interval [lo, hi] of one parameter (its unit is in the field name)."""

    lo: float
    hi: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.lo) and math.isfinite(self.hi)) or self.lo > self.hi:
            raise ConfigError(f"invalid range [{self.lo}, {self.hi}] (need finite lo ≤ hi)")

    def draw(self, rng: np.random.Generator) -> float:
        """One uniform draw (consumes one number from ``rng`` even when lo == hi)."""
        u = rng.random()
        return self.lo + (self.hi - self.lo) * u

    def contains(self, other: "Range") -> bool:
        return self.lo <= other.lo and other.hi <= self.hi

    def as_list(self) -> list[float]:
        return [self.lo, self.hi]
