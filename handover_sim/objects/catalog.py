"""The object catalogue: TOML → validated, frozen ``ObjectSpec`` dataclasses.

The schema is documented at the top of ``objects/catalog.toml``; a user's own file uses
the same schema and may hold one or more objects. Each object is checked field by field
(``objects.spec``), its parts expanded (``objects.parts``) and its physical plausibility
checked (``objects.plausibility``) when it is loaded.
"""

from __future__ import annotations

import os
from functools import lru_cache
from pathlib import Path
from typing import Any

from handover_sim import paths
from handover_sim.config import build_config, read_toml, relocate
from handover_sim.errors import ConfigError
from handover_sim.objects.parts import build_parts, check_keys, number, string, strings, vector
from handover_sim.objects.plausibility import check_plausible
from handover_sim.objects.spec import ContactSpec, GraspSpec, HumanGraspSpec, ObjectSpec, PartSpec

__all__ = ["get_object", "is_catalogue_object", "load_catalog"]


def load_catalog(path: str | Path | None = None) -> dict[str, ObjectSpec]:
    """All objects of a catalogue file (default ``objects/catalog.toml``), by name.

    A file other than the main catalogue inherits the main catalogue's ``[defaults]``,
    overridden key by key by its own ``[defaults]`` table.
    """
    file = Path(path) if path is not None else paths.object_catalog()
    file = file.expanduser().resolve()
    if not file.is_file():
        raise ConfigError("no such object file" if not file.exists() else "is not a file", file=file)
    return dict(_load_cached(file, file.stat().st_mtime_ns))


def is_catalogue_object(obj: ObjectSpec) -> bool:
    """Whether `obj` comes from the shipped catalogue (rather than a user's file)."""
    return obj.file is not None and Path(obj.file).resolve() == paths.object_catalog().resolve()


def get_object(name_or_path: str | Path, *, catalog: str | Path | None = None) -> ObjectSpec:
    """An object by catalogue name, or from a user's TOML file.

    ``name_or_path`` is a name in ``catalog`` (default: the main catalogue), a path to a
    ``.toml`` file holding exactly one object, or ``FILE.toml:NAME`` to pick one object
    of a file that holds several.
    """
    text = str(name_or_path)
    file, name = _split_object_ref(text)
    if file is None:
        objects = load_catalog(catalog)
        if text not in objects:
            raise ConfigError(
                f"unknown object {text!r}; valid names: {', '.join(objects)}",
                file=catalog if catalog is not None else paths.object_catalog(),
            )
        return objects[text]
    objects = load_catalog(file)
    if name is None:
        if len(objects) != 1:
            raise ConfigError(
                f"holds {len(objects)} objects; pick one as '{file}:NAME' with NAME in {', '.join(objects)}",
                file=file,
            )
        return next(iter(objects.values()))
    if name not in objects:
        raise ConfigError(f"unknown object {name!r}; valid names: {', '.join(objects)}", file=file)
    return objects[name]


def _split_object_ref(text: str) -> tuple[Path | None, str | None]:
    """(file, name) of a ``FILE.toml[:NAME]`` reference, (None, None) for a plain name."""
    lowered = text.lower()
    marker = lowered.rfind(".toml:")
    if marker >= 0:
        return Path(text[: marker + 5]), text[marker + 6 :]
    if lowered.endswith(".toml") or os.sep in text or "/" in text:
        return Path(text), None
    return None, None


@lru_cache(maxsize=16)
def _load_cached(file: Path, mtime_ns: int) -> tuple[tuple[str, ObjectSpec], ...]:
    raw = read_toml(file)
    main = paths.object_catalog().resolve()
    defaults: dict[str, Any] = {}
    if file != main and main.is_file():
        defaults.update(read_toml(main).get("defaults", {}))
    own_defaults = raw.get("defaults", {})
    if not isinstance(own_defaults, dict):
        raise ConfigError("must be a table", file=file, field="defaults")
    defaults.update(own_defaults)
    try:
        check_keys(defaults, _DEFAULT_KEYS)
    except ConfigError as err:
        raise relocate(err, file=file, entry="defaults") from None
    unknown = sorted(set(raw) - {"defaults", "object"})
    if unknown:
        raise ConfigError(f"unknown top-level tables {unknown}; allowed: defaults, object", file=file)
    entries = raw.get("object")
    if not isinstance(entries, list) or not entries:
        raise ConfigError("holds no [[object]] entries", file=file, field="object")
    objects: dict[str, ObjectSpec] = {}
    for index, entry in enumerate(entries):
        label = entry.get("name") if isinstance(entry, dict) and isinstance(entry.get("name"), str) else f"object #{index + 1}"
        try:
            obj = _build_object(entry, defaults, file)
            check_plausible(obj)
        except ConfigError as err:
            raise relocate(err, file=file, entry=label) from None
        if obj.name in objects:
            raise ConfigError("name used twice", file=file, entry=obj.name, field="name")
        objects[obj.name] = obj
    return tuple(objects.items())


_DEFAULT_KEYS = {
    "condim": True,
    "torsional_friction_m": True,
    "rolling_friction_m": True,
    "priority": True,
    "solref": True,
    "solimp": True,
    "max_grasp_width_m": True,
    "human_grasp_sides": True,
    "weight_class_kg": True,
    "tube_segments": True,
    "mesh_sections": True,
}
_OBJECT_KEYS = {
    "name": True, "source": True, "source_ref": False, "weight_class": True, "bulky": False,
    "mass_kg": True, "size_m": True, "material": False, "friction": True,
    "grasp": True, "human_grasp": True, "contact": False, "part": True,
}  # fmt: skip
_GRASP_KEYS = {"feature": False, "width_m": True, "z_min_m": True, "z_max_m": True, "tcp_in_object_m": True,
               "approach": True, "yaw_deg": False}
_HUMAN_KEYS = {"region": False, "z_m": True, "parts": False, "sides": False}
_CONTACT_FIELDS = ("condim", "torsional_friction_m", "rolling_friction_m", "priority", "solref", "solimp")


def _build_object(entry: Any, defaults: dict[str, Any], file: Path) -> ObjectSpec:
    check_keys(entry, _OBJECT_KEYS)
    name = string(entry, "name")
    mass_kg = number(entry, "mass_kg")
    if not mass_kg > 0:
        raise ConfigError(f"must be > 0, got {mass_kg}", field="mass_kg")
    weight_class = string(entry, "weight_class")
    limits = defaults.get("weight_class_kg", {})
    if weight_class in limits:
        lo, hi = limits[weight_class]
        if not lo <= mass_kg < hi:
            raise ConfigError(f"{weight_class!r} needs {lo} ≤ mass_kg < {hi}, mass_kg is {mass_kg}",
                              field="weight_class")
    if "bulky" in entry and not isinstance(entry["bulky"], bool):
        raise ConfigError(f"must be true or false, got {entry['bulky']!r}", field="bulky")

    check_keys(entry["grasp"], _GRASP_KEYS, prefix="grasp.")
    grasp = build_config(GraspSpec, {"feature": "", **entry["grasp"]}, prefix="grasp")
    max_width = float(defaults["max_grasp_width_m"])
    if grasp.width_m >= max_width:
        raise ConfigError(
            f"{grasp.width_m} m does not fit the gripper: must be < the hand's opening {max_width} m",
            field="grasp.width_m",
        )

    human_raw = entry["human_grasp"]
    check_keys(human_raw, _HUMAN_KEYS, prefix="human_grasp.")
    z_band = vector(human_raw, "z_m", 2, "human_grasp.")
    sides_source = human_raw if "sides" in human_raw else {"sides": defaults["human_grasp_sides"]}
    try:
        human = HumanGraspSpec(
            region=string(human_raw, "region", "human_grasp.", default=""),
            z_min_m=z_band[0],
            z_max_m=z_band[1],
            parts=strings(human_raw, "parts", "human_grasp.") if "parts" in human_raw else (),
            sides=strings(sides_source, "sides", "human_grasp."),
        )
    except ConfigError as err:
        raise err if err.field and err.field.startswith("human_grasp.") else relocate(err, prefix="human_grasp") from None

    contact_raw = {k: defaults[k] for k in _CONTACT_FIELDS}
    if "contact" in entry:
        check_keys(entry["contact"], dict.fromkeys(_CONTACT_FIELDS, False), prefix="contact.")
        contact_raw.update(entry["contact"])
    contact = build_config(ContactSpec, contact_raw, prefix="contact")

    part_entries = entry["part"]
    if not isinstance(part_entries, list) or not part_entries:
        raise ConfigError("needs at least one [[object.part]]", field="part")
    parts: list[PartSpec] = []
    segments = int(defaults["tube_segments"])
    for index, part_raw in enumerate(part_entries):
        label = part_raw.get("name") if isinstance(part_raw, dict) and isinstance(part_raw.get("name"), str) else str(index)
        parts.extend(build_parts(part_raw, segments, label=label, base_dir=file.parent))

    return ObjectSpec(
        name=name,
        source=string(entry, "source"),
        source_ref=string(entry, "source_ref", default=""),
        weight_class=weight_class,
        bulky=bool(entry.get("bulky", False)),
        mass_kg=mass_kg,
        size_m=vector(entry, "size_m", 3),
        material=string(entry, "material", default=""),
        friction=number(entry, "friction"),
        grasp=grasp,
        human_grasp=human,
        contact=contact,
        parts=tuple(parts),
        mesh_sections=int(defaults["mesh_sections"]),
        file=file,
    )
