"""What a trial of the human is made of, decided at its start: the object facts the
person was told, and the trial draw (aim error, grasp height, expected weight, each
primitive's trial-level values, and the plan of primitives).

Every number is drawn from the person's ranges with the agent's ``rng``, in a fixed
order (part of the trial's result: same seed → same trial): the aim error, the grasp
height, the weight estimate, then the primitives' ``trial_values`` in ``draw_rank``
order, then the plan. A primitive's own per-occurrence values are drawn when it starts
(`handover_sim.human.primitives.base`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from handover_sim.human.aim import grasp_band
from handover_sim.human.behaviours import AgentConstants
from handover_sim.human.hand_model import GraspKind, grasp_kind
from handover_sim.human.primitives import get_primitive, primitives
from handover_sim.human.profile import ParticipantProfile
from handover_sim.physics import GRAVITY_M_PER_S2  # the person expects the object's weight under it



@dataclass(frozen=True, kw_only=True)
class ObjectFacts:
    """What the human knows about the object it was told about (object frame: origin
    at the lowest point, z up)."""

    name: str
    mass_kg: float
    #: Sliding µ of the object's surface (objects carry contact priority, so it counts).
    friction: float
    #: Centre and half extents of the receiver's region (box around the human grasp
    #: parts within the human band), m.
    region_centre_m: tuple[float, float, float]
    region_half_m: tuple[float, float, float]
    #: The receiver's height band [lo, hi] (m).
    human_z_m: tuple[float, float]
    #: Half of the object's bounding box (object frame, m): what the open hand must clear.
    half_size_m: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @property
    def grasp(self) -> GraspKind:
        """The person's grasp for this band: the whole hand or a fingertip pinch."""
        return grasp_kind(*self.human_z_m)

    @classmethod
    def from_spec(cls, spec: Any) -> "ObjectFacts":
        """From a catalogue ``ObjectSpec`` (``handover_sim.objects``). The facts of an
        equal spec are computed once per process (its grasp box reads the part meshes,
        10–30 ms; a protocol's worker meets each object many times)."""
        try:
            cached = _FACTS.get(spec)
        except TypeError:  # an unhashable spec: computed every time
            return cls._from_spec(spec)
        if cached is None or type(cached) is not cls:
            cached = _FACTS[spec] = cls._from_spec(spec)
        return cached

    @classmethod
    def _from_spec(cls, spec: Any) -> "ObjectFacts":
        from handover_sim.objects.geometry import human_grasp_box

        centre, half = human_grasp_box(spec)
        return cls(
            name=spec.name,
            mass_kg=float(spec.mass_kg),
            friction=float(spec.friction),
            region_centre_m=tuple(float(v) for v in centre),
            region_half_m=tuple(float(v) for v in half),
            human_z_m=(float(spec.human_grasp.z_min_m), float(spec.human_grasp.z_max_m)),
            half_size_m=tuple(0.5 * float(v) for v in spec.size_m),
        )


#: ObjectFacts of the specs met in this process (frozen specs → frozen facts).
_FACTS: dict[Any, ObjectFacts] = {}


@dataclass(frozen=True, kw_only=True)
class TrialDraw:
    """Trial-level values drawn at ``reset``. The primitives' values (``values``, e.g.
    ``reach_speed_m_per_s``, ``patience_s``) read as attributes too: ``draw.patience_s``."""

    aim_error_m: tuple[float, float, float]
    grasp_height_m: float
    weight_estimate_n: float
    plan: tuple[str, ...]
    values: Mapping[str, float]

    def __post_init__(self) -> None:
        # The values also as instance attributes, so the agent's reads at 1 kHz are plain
        # attribute lookups (`__getattr__` below runs only for a name never drawn); a
        # value named like a field never shadows it.
        own = {f for f in self.__dataclass_fields__}
        self.__dict__.update({k: v for k, v in self.values.items() if k not in own and not k.startswith("__")})

    def __getattr__(self, name: str) -> float:
        if name.startswith("__") or name == "values":
            raise AttributeError(name)
        try:
            return self.values[name]
        except KeyError:
            raise AttributeError(f"TrialDraw has no value {name!r}; drawn: {sorted(self.values)}") from None


def draw_trial(profile: ParticipantProfile, constants: AgentConstants, obj: ObjectFacts, rng: np.random.Generator,
               override: str | None) -> TrialDraw:
    """The trial draw (see the module docstring for the order)."""
    sigma = profile.reach.error_sigma_m.draw(rng)
    error = rng.normal(0.0, 1.0, 3) * sigma
    z_lo, z_hi = grasp_band(obj)
    grasp_z = z_hi if z_lo >= z_hi else z_lo + (z_hi - z_lo) * rng.random()
    weight = obj.mass_kg * GRAVITY_M_PER_S2 * (1.0 + constants.weight_estimate_error * (2.0 * rng.random() - 1.0))
    values: dict[str, float] = {}
    for cls in sorted(primitives(), key=lambda c: c.draw_rank):  # stable: registry order within a rank
        params = profile.params.get(cls.name)
        for key, field in cls.trial_values:
            values[key] = getattr(params, field).draw(rng)
    plan = ("reach", *draw_plan(profile, rng, override))
    return TrialDraw(aim_error_m=tuple(float(e) for e in error), grasp_height_m=float(grasp_z),
                     weight_estimate_n=float(weight), plan=plan, values=values)


def draw_plan(profile: ParticipantProfile, rng: np.random.Generator, override: str | None) -> list[str]:
    """The primitives after the reach: an override's plan, or 0–3 explorations chosen
    with the person's tendencies, then a firm grasp."""
    if override is not None:
        return list(get_primitive(override).override_plan)
    tend = profile.tendencies
    explorations: list[str] = []
    u = rng.random()
    if u < tend.p_touch_from_below:
        explorations.append("touch_from_below")
    elif u < tend.p_touch_from_below + tend.p_lateral_push:
        explorations.append("lateral_push")
    share = tend.p_touch_from_below + tend.p_lateral_push
    while explorations and len(explorations) < 3 and rng.random() < tend.p_explore_again and share > 0:
        v = rng.random() * share
        explorations.append("touch_from_below" if v < tend.p_touch_from_below else "lateral_push")
    return explorations + ["firm_grasp"]
