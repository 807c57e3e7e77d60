"""Physical plausibility of an object, checked when it is loaded (catalogue or user's).

The dataclasses of `objects.spec` check each field on its own (finite, positive, in
its band); this module checks what only the whole object shows, so a physically absurd
object is refused at load instead of running as trials that count as method failures:

- the density of each solid part, from its share of the mass and its volume;
- a minimum part thickness;
- the sliding, torsional and rolling friction within physical ranges;
- the grasp width equal to the object's extent along the closing axis at the TCP;
- the receiver's region apart from the pads' (else the hand and the fingers take the
  object at the same place).

The 30 catalogue objects lie well inside every bound (parts 178–11,300 kg/m³, thinnest
part 2.5 mm, µ 0.3–0.5, grasp widths within 0.3 mm of the geometry).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial import ConvexHull

from handover_sim.errors import ConfigError
from handover_sim.objects.geometry import human_grasp_box, line_intervals_m
from handover_sim.objects.spec import LENGTH_TOL_M, ObjectSpec, PartSpec

__all__ = ["DENSITY_RANGE_KG_M3", "FRICTION_RANGE", "MIN_THICKNESS_M", "PAD_HALF_WIDTH_M", "check_plausible"]

#: Density of a solid part (kg/m³). 10 kg/m³ is below the lightest rigid foams
#: (expanded polystyrene ≈ 15–30 kg/m³); 25,000 kg/m³ is above the densest element
#: (osmium 22,590 kg/m³). A hollow object modelled as solid parts (a box of crackers:
#: 178 kg/m³) still lies far inside.
DENSITY_RANGE_KG_M3 = (10.0, 25_000.0)
#: Thinnest part (m): the contact impedance of every object (solimp width 1 mm in
#: objects/catalog.toml) spans 1 mm of penetration, so a thinner part is pushed through.
MIN_THICKNESS_M = 1e-3
#: Sliding friction µ of an object's surface: from PTFE on steel (≈ 0.05) to soft
#: rubber (≈ 2); handover objects lie at 0.3–0.5.
FRICTION_RANGE = (0.05, 2.0)
#: Torsional friction (m) ≈ µ × contact-patch radius: at most µ = 2 on a 2.5 cm patch.
MAX_TORSIONAL_FRICTION_M = 0.05
#: Rolling friction (m): MuJoCo's default is 1e-4 m; 1 cm already stops a rolling can.
MAX_ROLLING_FRICTION_M = 0.01
#: Half the width of a fingertip pad across the closing axis (m): the Franka Hand's
#: pads are 17 mm wide (assets/fr3.xml, `left_pad`), rounded up.
PAD_HALF_WIDTH_M = 0.01
#: Overlap of the receiver's region and the pads' (m, on every axis) that is refused;
#: touching bands (the potted meat can's meet at 3 cm) are fine.
MAX_REGION_OVERLAP_M = 1e-3


def _volume_and_thickness(part: PartSpec) -> tuple[float, float]:
    """Volume (m³) and smallest width (m) of the exact primitive."""
    if part.type == "box":
        return float(np.prod(part.size_m)), min(part.size_m)
    if part.type == "cylinder":
        return math.pi * part.radius_m**2 * part.length_m, min(2 * part.radius_m, part.length_m)
    if part.type == "capsule":
        return math.pi * part.radius_m**2 * (part.length_m + 4 * part.radius_m / 3), 2 * part.radius_m
    if part.type == "ellipsoid":
        return 4 / 3 * math.pi * float(np.prod(part.radii_m)), 2 * min(part.radii_m)
    hull = ConvexHull(np.asarray(part.vertices_m))
    normals = hull.equations[:, :3]
    projections = hull.points[hull.vertices] @ normals.T
    return float(hull.volume), float(np.min(projections.max(axis=0) - projections.min(axis=0)))


def check_plausible(obj: ObjectSpec) -> None:
    """Raise ``ConfigError`` (field named, bounds given) if `obj` is physically absurd."""
    lo, hi = FRICTION_RANGE
    if not lo <= obj.friction <= hi:
        raise ConfigError(f"µ = {obj.friction} is outside the physical range [{lo}, {hi}]", field="friction")
    if obj.contact.torsional_friction_m > MAX_TORSIONAL_FRICTION_M:
        raise ConfigError(f"{obj.contact.torsional_friction_m} m is above {MAX_TORSIONAL_FRICTION_M} m "
                          "(µ × contact-patch radius)", field="contact.torsional_friction_m")
    if obj.contact.rolling_friction_m > MAX_ROLLING_FRICTION_M:
        raise ConfigError(f"{obj.contact.rolling_friction_m} m is above {MAX_ROLLING_FRICTION_M} m",
                          field="contact.rolling_friction_m")
    dlo, dhi = DENSITY_RANGE_KG_M3
    shapes = [_volume_and_thickness(part) for part in obj.parts]
    volume = sum(v for v, _ in shapes)  # overlaps counted twice: a lower bound on the mean
    if not dlo <= obj.mass_kg / volume <= dhi:
        raise ConfigError(f"{obj.mass_kg} kg in {volume * 1e6:.4g} cm³ of parts is a density of "
                          f"{obj.mass_kg / volume:.4g} kg/m³, outside the physical range {dlo:g}–{dhi:g} kg/m³",
                          field="mass_kg")
    for part, (part_volume, thickness) in zip(obj.parts, shapes):
        if thickness < MIN_THICKNESS_M:
            raise ConfigError(f"{thickness * 1e3:.3g} mm thin; parts must be at least {MIN_THICKNESS_M * 1e3:g} mm thick",
                              field=f"part[{part.group}]")
        density = obj.mass_kg * part.mass_fraction / part_volume
        if not dlo <= density <= dhi:
            raise ConfigError(
                f"density {density:.4g} kg/m³ (mass_kg {obj.mass_kg} × mass_fraction {part.mass_fraction:.4g} over "
                f"{part_volume * 1e6:.4g} cm³) is outside the physical range {dlo:g}–{dhi:g} kg/m³",
                field="mass_kg" if len(obj.parts) == 1 else f"part[{part.group}].mass_fraction",
            )
    tcp = np.asarray(obj.grasp.tcp_in_object_m)
    intervals = line_intervals_m(obj, tcp, np.array([1.0, 0.0, 0.0]))
    holding = [(lo, hi) for lo, hi in intervals if lo <= 1e-9 and hi >= -1e-9]
    if holding:  # the fingers close on the solid around the TCP (a wall, a handle, a body)
        t_lo, t_hi = holding[0]
    elif intervals and intervals[0][0] < 0 < intervals[-1][1]:
        # The TCP in a cavity (a cup held across its rim): the fingers meet the outermost surfaces.
        t_lo, t_hi = intervals[0][0], intervals[-1][1]
    else:
        raise ConfigError(f"{list(obj.grasp.tcp_in_object_m)} is not inside the object, nor between its surfaces "
                          "along the closing axis (x)", field="grasp.tcp_in_object_m")
    extent = t_hi - t_lo
    if abs(extent - obj.grasp.width_m) > LENGTH_TOL_M:
        raise ConfigError(
            f"{obj.grasp.width_m} m, but the object is {extent:.4f} m wide along the closing axis (x) at the TCP; "
            f"they must agree within {LENGTH_TOL_M * 1e3:g} mm", field="grasp.width_m")
    _check_regions_apart(obj)


def _check_regions_apart(obj: ObjectSpec) -> None:
    """The receiver's region (`human_grasp`: its parts clipped to its band) must not
    overlap the box the pads hold (across the grasp width at the TCP, one pad wide, over
    the pads' band). The 30 catalogue objects keep ≥ 0 mm apart on some axis."""
    grasp, band = obj.grasp, obj.human_grasp
    try:
        centre, half = human_grasp_box(obj)
    except ValueError:  # no part in the band: reported where the hand aims
        return
    tcp = np.asarray(grasp.tcp_in_object_m)
    pads_centre = np.array([tcp[0], tcp[1], (grasp.z_min_m + grasp.z_max_m) / 2])
    pads_half = np.array([grasp.width_m / 2, PAD_HALF_WIDTH_M, (grasp.z_max_m - grasp.z_min_m) / 2])
    overlap = (half + pads_half) - np.abs(centre - pads_centre)
    if (overlap > MAX_REGION_OVERLAP_M).all():
        raise ConfigError(
            f"the receiver's region (z {band.z_min_m:g}…{band.z_max_m:g} m"
            + (f" of parts {list(band.parts)}" if band.parts else "")
            + f") overlaps the pads' (grasp z_min_m … z_max_m = {grasp.z_min_m:g}…{grasp.z_max_m:g} m, "
            f"{grasp.width_m:g} m wide at the TCP) by {overlap.min() * 1e3:.3g} mm or more on every axis; the hand "
            "and the fingers would take the object at the same place: move one band", field="human_grasp.z_max_m")
