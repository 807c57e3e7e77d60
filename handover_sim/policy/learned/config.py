"""What the two learned release methods share: the model file setting and its loading."""

from __future__ import annotations

from pathlib import Path

from handover_sim.config import check
from handover_sim.paths import POLICIES
from handover_sim.errors import ConfigError
from handover_sim.policy.learned.model import load_model

__all__ = ["load_release_model", "model_path"]


def model_path(model_file: str) -> Path:
    """A model file named in a policy file: relative paths are found in policies/."""
    path = Path(model_file).expanduser()
    return path if path.is_absolute() else POLICIES / path


def load_release_model(config, release_threshold: float | None, min_contact_age_s: float | None = None) -> None:
    """Read ``config.model_file`` into ``config.model`` (at planning, in the main
    process: jobs carry the model, workers read no file), the threshold replaced by
    ``release_threshold`` and the minimum contact age by ``min_contact_age_s`` where
    given (`handover-sim train --closed-loop` sets both to try its grid)."""
    check(isinstance(config.model_file, str) and bool(config.model_file.strip()), "model_file", "must name a model file (policies/<name>_model.json)")
    if release_threshold is not None:
        check(0 < release_threshold < 1, "release_threshold", f"must be in (0, 1), got {release_threshold}")
    if min_contact_age_s is not None:
        check(min_contact_age_s >= 0, "min_contact_age_s", f"must be ≥ 0 s, got {min_contact_age_s}")
    path = model_path(config.model_file)
    try:
        model, _ = load_model(path)
    except ConfigError as err:  # reported on the policy file's model_file field, naming the model file
        raise ConfigError(f"{path}: {err.message}", field="model_file") from None
    from dataclasses import replace

    if release_threshold is not None:
        model = replace(model, threshold=float(release_threshold))
    if min_contact_age_s is not None:
        model = replace(model, min_contact_age_s=float(min_contact_age_s))
    object.__setattr__(config, "model", model)


