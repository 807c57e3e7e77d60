"""The cohort of a sweep point: participants redrawn from a population model (with a
seed, optionally from a modified model), written into the sweep folder."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any, Mapping

from handover_sim.config import read_toml
from handover_sim.errors import ConfigError
from handover_sim.experiment.overrides import apply_overrides
from handover_sim.experiment.toml_text import dumps


def _named_arrays_to_tables(node: Any) -> Any:
    """Arrays of tables whose entries all have a `name` → tables by name (so a dotted key
    can address `exploration_style.direct.weight`); `_tables_to_named_arrays` undoes it."""
    if isinstance(node, dict):
        return {k: _named_arrays_to_tables(v) for k, v in node.items()}
    if (isinstance(node, list) and node and all(isinstance(e, dict) and isinstance(e.get("name"), str) for e in node)
            and len({e["name"] for e in node}) == len(node)):
        return {"__named_array__": [e["name"] for e in node], **{e["name"]: e for e in node}}
    return node


def _tables_to_named_arrays(node: Any, *, file: Path, where: str = "") -> Any:
    if isinstance(node, dict):
        if "__named_array__" in node:
            names = node["__named_array__"]
            extra = sorted(set(node) - {"__named_array__", *names})
            if extra:
                raise ConfigError(f"no entry named {extra[0]!r}; known: {names}", file=file, field=f"{where}.{extra[0]}")
            return [node[name] for name in names]
        return {k: _tables_to_named_arrays(v, file=file, where=f"{where}.{k}" if where else k) for k, v in node.items()}
    return node


#: A redrawn cohort's path in a point file: the folder it names may have been moved.
_COHORT_PATH = re.compile(r'"[^"\n]*/(cohorts/[^"/\n]+)"')


def check_unchanged(path: Path, text: str, *, resume: bool) -> None:
    """On resume, a point's files must be what the sweep folder was started with (the
    folder's own cohort paths aside: a copied sweep folder names its new place)."""
    def same(t: str) -> str:
        return _COHORT_PATH.sub(r'"\1"', t)

    if resume and path.exists() and same(path.read_text(encoding="utf-8")) != same(text):
        raise ConfigError("differs from the file this sweep folder was started with (the base experiment, the "
                          "population model or the sweep changed?); resume with the same content or choose another "
                          "--out", file=path)


def _base_cohort(population: str, *, file: Path) -> tuple[int, str]:
    """Count and id prefix of a participant file (ids `<prefix><digits>`)."""
    from handover_sim.human.profile import load_participants

    ids = list(load_participants(population))
    prefixes = {m.group(1) if (m := re.fullmatch(r"(.*?)\d+", pid)) else None for pid in ids}
    if len(prefixes) != 1 or None in prefixes:
        raise ConfigError(f"a cohort is redrawn with the base population's id prefix, but its ids {ids} do not share "
                          "one '<prefix><number>' form", file=file, field="population")
    return len(ids), prefixes.pop()


def draw_cohort(*, sweep_name: str, point_id: str, population: str, experiment_file: Path, model_file: Path,
                seed: int, model_overrides: Mapping[str, Any], directory: Path, resume: bool) -> Path:
    """`DIR/cohorts/<point>.toml`: the base population's count and prefix drawn with
    `seed` from the population model, modified by `model_overrides` (then written to
    `DIR/cohorts/<point>-model.toml`)."""
    from handover_sim.human.population import draw_participants, load_population, profiles_to_toml
    from handover_sim.human.profile import load_participants

    count, prefix = _base_cohort(population, file=experiment_file)
    cohorts = directory / "cohorts"
    cohorts.mkdir(parents=True, exist_ok=True)
    if model_overrides:
        table = _named_arrays_to_tables(read_toml(model_file))
        table = _tables_to_named_arrays(apply_overrides(table, model_overrides, file=str(model_file)), file=model_file)
        text = (f"# Population model of sweep {sweep_name}, point {point_id}: {model_file} with "
                f"{json.dumps(model_overrides)}\n" + dumps(table))
        model_file = cohorts / f"{point_id}-model.toml"
        check_unchanged(model_file, text, resume=resume)
        model_file.write_text(text, encoding="utf-8")
    model = load_population(model_file)
    profiles = draw_participants(model, count=count, prefix=prefix, seed=seed)
    out = cohorts / f"{point_id}.toml"
    header = (f"Cohort of sweep {sweep_name}, point {point_id}: {count} participants {prefix}… drawn from\n"
              f"{model_file} with seed {seed}. Written by `handover-sim sweep`; do not edit.")
    text = profiles_to_toml(profiles, header=header)
    check_unchanged(out, text, resume=resume)
    out.write_text(text, encoding="utf-8")
    load_participants(out)  # the written file must read back
    return out


__all__ = ["check_unchanged", "draw_cohort"]
