"""A trained release classifier as the policies run it: a logistic model on the
standardised features of a `ForceWindow`, read from a small JSON file (numpy only;
`handover-sim train` writes it, `handover_sim.training`).

    p(firm at the fingers' opening | window) = σ(w · (x − mean) / scale + b)

The file also says what it was trained on (the dataset's sha256 fingerprint, its
populations and trial counts), with which seed, and how the window, features, model
and threshold were chosen.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from handover_sim.errors import ConfigError
from handover_sim.policy.learned.features import FEATURE_SETS

__all__ = ["ReleaseModel", "load_model"]

#: The file format's version (written into every model file).
FORMAT = "handover_sim.release_model/1"


@dataclass(frozen=True, kw_only=True, eq=False)
class ReleaseModel:
    """The classifier's numbers (the file's ``model`` table)."""

    #: Which `FEATURE_SETS` entry the vector holds, and the window length (s).
    feature_set: str
    window_s: float
    #: Standardisation (per feature) and the logistic weights / intercept.
    mean: tuple[float, ...]
    scale: tuple[float, ...]
    coef: tuple[float, ...]
    intercept: float
    #: Release when p ≥ this.
    threshold: float
    #: The training target's look-ahead (s): the label at the fingers' opening, this
    #: long after the decision.
    horizon_s: float
    #: No release before the robot has sensed contact this long (s; 0: none). Chosen with
    #: the threshold by closed-loop success on training draws (`handover-sim train
    #: --closed-loop`); files written before it existed hold none (0).
    min_contact_age_s: float = 0.0

    def __post_init__(self) -> None:
        n = len(FEATURE_SETS.get(self.feature_set, ()))
        if not n:
            raise ConfigError(f"unknown feature set {self.feature_set!r}; allowed: {', '.join(FEATURE_SETS)}",
                              field="model.feature_set")
        for name in ("mean", "scale", "coef"):
            if len(getattr(self, name)) != n:
                raise ConfigError(f"must hold {n} numbers (feature set {self.feature_set}), got "
                                  f"{len(getattr(self, name))}", field=f"model.{name}")
        if not 0 < self.threshold < 1:
            raise ConfigError(f"must be in (0, 1), got {self.threshold}", field="model.threshold")
        if not self.min_contact_age_s >= 0:
            raise ConfigError(f"must be ≥ 0 s, got {self.min_contact_age_s}", field="model.min_contact_age_s")
        if not self.window_s > 0:
            raise ConfigError(f"must be > 0 s, got {self.window_s}", field="model.window_s")
        object.__setattr__(self, "_mean", np.asarray(self.mean, dtype=float))
        object.__setattr__(self, "_weights", np.asarray(self.coef, dtype=float) / np.asarray(self.scale, dtype=float))

    def probability(self, features: np.ndarray) -> float:
        z = float(self._weights @ (features - self._mean)) + self.intercept
        return 1.0 / (1.0 + math.exp(-z)) if z > -700 else 0.0

    def to_table(self) -> dict[str, Any]:
        return {"feature_set": self.feature_set, "window_s": self.window_s, "mean": list(self.mean),
                "scale": list(self.scale), "coef": list(self.coef), "intercept": self.intercept,
                "threshold": self.threshold, "horizon_s": self.horizon_s,
                "min_contact_age_s": self.min_contact_age_s}


def load_model(path: str | Path) -> tuple[ReleaseModel, dict[str, Any]]:
    """(the model, the file's ``training`` provenance table) from a model file."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError("model file not found; train one with: handover-sim train METHOD --data DIR --out FILE",
                          file=path, field="model_file")
    try:
        data = json.loads(path.read_text())
        table = data["model"]
        model = ReleaseModel(feature_set=str(table["feature_set"]), window_s=float(table["window_s"]),
                             mean=tuple(map(float, table["mean"])), scale=tuple(map(float, table["scale"])),
                             coef=tuple(map(float, table["coef"])), intercept=float(table["intercept"]),
                             threshold=float(table["threshold"]), horizon_s=float(table["horizon_s"]),
                             min_contact_age_s=float(table.get("min_contact_age_s", 0.0)))
    except (ValueError, KeyError, TypeError) as err:
        raise ConfigError(f"is not a release-model file ({type(err).__name__}: {err})", file=path,
                          field="model_file") from None
    except ConfigError as err:
        raise ConfigError(err.message, file=path, field=err.field) from None
    if data.get("format") != FORMAT:
        raise ConfigError(f"has format {data.get('format')!r}, expected {FORMAT!r}", file=path, field="format")
    return model, dict(data.get("training", {}))
