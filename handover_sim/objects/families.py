"""Shape families beyond the catalogue, generated through the mesh path.

Spheres and ellipsoids of 4–8 cm (fruit), short wide cylinders (a tuna can, a puck) and
a small irregular mesh (a lumpy potato), each written as a mesh file (OBJ, made with
trimesh) and an object TOML with one ``type = "mesh"`` part, as a user would bring them.
``objects/shapes/`` holds the files this module writes (``write_families``; a test keeps
them equal), and ``experiments/shapes.toml`` runs the three methods and the oracle on them.

Every family is presented as the catalogue presents its objects: the gripper from the
side (−y) with its pads on the upper part, the receiver's band below it (the pad band and
the receiver's band never overlap). The choices the shapes do not dictate are the
constants below, each with its reason.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

__all__ = ["FAMILIES", "Family", "family_mesh", "write_families"]

#: Density of every family (kg/m³): fruit and vegetables are close to water (apple ≈ 0.8,
#: orange ≈ 0.95, potato ≈ 1.08 g/cm³); one value keeps the families comparable.
DENSITY_KG_M3 = 900.0
#: Sliding µ of the surfaces: fruit skin and painted tin, the catalogue's common 0.5.
FRICTION = 0.5
#: Height of the TCP (fraction of the object's height) for round shapes: above the
#: equator, as a side grasp that leaves the lower half to the receiver (the issue's fruit).
#: Raised where the receiver's band below would be too short for the person's hand
#: (`receiver_room_m`), as long as the pads stay on the object.
TCP_HEIGHT_FRACTION = 0.7
#: Half height of the gripper pads' band around the TCP (m): the Franka pads are 17 mm
#: tall (assets/fr3.xml, `left_pad` half size 0.0085 m).
PAD_HALF_HEIGHT_M = 0.0085
#: Half height of the person's pad stack (m), `handover_sim.human.hand_model.WHOLE_HALF_HEIGHT_M`
#: (objects sit below human in the layers; tests/objects/test_families.py keeps them equal).
HAND_PAD_HALF_HEIGHT_M = 0.0195
#: Gap between the top of the receiver's band and the bottom of the pad band (m).
BAND_GAP_M = 0.002
#: Steepest surface (deg from vertical) the gripper's pads may hold when the TCP is
#: raised to make room for the person's hand: a squeeze on a face inclined by α pushes
#: the object out of the pads once tan α exceeds the pads' µ (1.0, assets/fr3.xml), so
#: 45°. The bun raised to 0.8 of its height meets 46.6° there and the hold check fails
#: (20 mm moving error); the potato's 34–44° holds (0.71 mm).
MAX_PAD_SLOPE_DEG = 45.0
#: Seed of the irregular mesh's bumps (fixed: the file is content).
IRREGULAR_SEED = 27


@dataclass(frozen=True)
class Family:
    """One generated shape."""

    name: str
    #: What it stands for, in words.
    what: str
    #: "sphere", "ellipsoid", "cylinder" or "irregular".
    kind: str
    #: Half extents along x, y, z (m); a cylinder's are (r, r, h/2).
    half_m: tuple[float, float, float]


FAMILIES: tuple[Family, ...] = (
    Family("sphere_40", "a 4 cm ball (an apricot, a walnut)", "sphere", (0.02, 0.02, 0.02)),
    Family("sphere_60", "a 6 cm ball (a plum, a lime)", "sphere", (0.03, 0.03, 0.03)),
    Family("sphere_75", "a 7.5 cm ball (an apple, an orange)", "sphere", (0.0375, 0.0375, 0.0375)),
    Family("egg_45x60", "an upright ellipsoid 4.5 × 4.5 × 6 cm (an egg, a lemon)", "ellipsoid",
           (0.0225, 0.0225, 0.03)),
    Family("bun_70x50", "a flat ellipsoid 7 × 6 × 5 cm (a bread roll, a peach)", "ellipsoid",
           (0.035, 0.03, 0.025)),
    Family("can_72x35", "a short wide cylinder ⌀ 7.2 cm × 3.5 cm (a tuna can)", "cylinder",
           (0.036, 0.036, 0.0175)),
    Family("puck_60x25", "a short wide cylinder ⌀ 6 cm × 2.5 cm (a puck, a jar lid)", "cylinder",
           (0.03, 0.03, 0.0125)),
    Family("potato_60", "an irregular lump about 6.5 × 5.5 × 5 cm (a potato)", "irregular",
           (0.0325, 0.0275, 0.025)),
)


def family_mesh(family: Family) -> trimesh.Trimesh:
    """The family's mesh, standing on z = 0, centred on the z axis (object frame)."""
    a, b, c = family.half_m
    if family.kind == "cylinder":
        body = trimesh.creation.cylinder(radius=a, height=2 * c, sections=48)
    else:
        body = trimesh.creation.icosphere(subdivisions=3, radius=1.0)
        if family.kind == "irregular":
            rng = np.random.default_rng(IRREGULAR_SEED)
            # Lumps: a few smooth bumps of ±12 % on the unit sphere, a concave potato.
            centres = rng.normal(size=(6, 3))
            centres /= np.linalg.norm(centres, axis=1, keepdims=True)
            heights = rng.uniform(-0.12, 0.12, size=6)
            v = body.vertices
            radial = 1.0 + sum(h * np.exp(-np.sum((v - p) ** 2, axis=1) / 0.3) for p, h in zip(centres, heights))
            body.vertices = v * radial[:, None]
        lo, hi = body.bounds
        body.apply_transform(np.diag([2 * a / (hi[0] - lo[0]), 2 * b / (hi[1] - lo[1]), 2 * c / (hi[2] - lo[2]), 1.0]))
    lo, hi = body.bounds
    body.apply_translation([-(lo[0] + hi[0]) / 2, -(lo[1] + hi[1]) / 2, -lo[2]])
    return body


def _chord_x(body: trimesh.Trimesh, z: float) -> tuple[float, float]:
    """The mesh's extent along x through (·, 0, z): where the plane z cuts its surface on y = 0."""
    segments = trimesh.intersections.mesh_plane(body, [0.0, 0.0, 1.0], [0.0, 0.0, z])
    xs = []
    for (x0, y0, _), (x1, y1, _) in segments:
        if (y0 <= 0.0 <= y1 or y1 <= 0.0 <= y0) and y0 != y1:
            xs.append(x0 + (x1 - x0) * (0.0 - y0) / (y1 - y0))
    return min(xs), max(xs)


def receiver_room_m() -> float:
    """Shortest receiver band (from the object's bottom) the person's hand fits in (m):
    the hand aims its grasp centre at least ¼ of its pad stack above the band's bottom
    and keeps the stack's top half inside the band (`handover_sim.human.aim.grasp_band`),
    so a band shorter than 1.5 half stacks (29 mm for the 39 mm stack) makes the pads
    close across the gripper's fingers above it (on the 5 cm bun at 0.7 of its height,
    pilot X02's index pad met the robot's left finger 98 times in 15 s and no pad
    touched the bun). Below half a stack (19.5 mm) the person pinches with the
    fingertips instead (`handover_sim.human.hand_model.grasp_kind`)."""
    return 1.5 * HAND_PAD_HALF_HEIGHT_M


def _pad_slope_deg(body: trimesh.Trimesh, z: float, dz: float = 0.002) -> float:
    """Steepest inclination from vertical of the mesh's surface where the pads meet it at
    height z (both ends of the chord along x, from the chords at z ± dz)."""
    below, above = _chord_x(body, z - dz), _chord_x(body, z + dz)
    return max(math.degrees(math.atan(abs(above[i] - below[i]) / (2 * dz))) for i in (0, 1))


def _weight_class(mass: float) -> str:
    return "light" if mass < 0.1 else ("medium" if mass < 0.5 else "heavy")


def object_toml(family: Family, body: trimesh.Trimesh) -> str:
    """The object file of a family (its mesh beside it as ``<name>.obj``)."""
    height = float(body.bounds[1][2])
    if family.kind == "cylinder":  # pads on the upper rim band, as high as the pads allow
        tcp_z = max(height / 2, height - PAD_HALF_HEIGHT_M)
    else:  # above the equator; higher if the hand needs the room below and the pads fit above it
        room = math.ceil((receiver_room_m() + BAND_GAP_M + PAD_HALF_HEIGHT_M) * 1e4) / 1e4  # the file's 0.1 mm
        tcp_z = TCP_HEIGHT_FRACTION * height
        if tcp_z < room <= height - PAD_HALF_HEIGHT_M and _pad_slope_deg(body, room) <= MAX_PAD_SLOPE_DEG:
            tcp_z = room
    x_lo, x_hi = _chord_x(body, tcp_z)
    pad_lo = max(0.0, tcp_z - PAD_HALF_HEIGHT_M)
    receiver_hi = pad_lo - BAND_GAP_M
    mass = DENSITY_KG_M3 * float(body.volume)
    size = [float(v) for v in body.bounds[1] - body.bounds[0]]
    return (
        f"# Generated by handover_sim.objects.families ({family.kind}): {family.what}.\n"
        f"# Do not edit: change the module and regenerate (a test compares).\n"
        f"[[object]]\nname = \"{family.name}\"\nsource = \"generated\"\n"
        f"weight_class = \"{_weight_class(mass)}\"\nbulky = false\n"
        f"mass_kg = {mass:.4f}  # {DENSITY_KG_M3:g} kg/m³ × the mesh volume\n"
        f"size_m = [{size[0]:.4f}, {size[1]:.4f}, {size[2]:.4f}]\nmaterial = \"generated\"\nfriction = {FRICTION}\n\n"
        f"[object.grasp]\nfeature = \"upper part, from the side\"\nwidth_m = {x_hi - x_lo:.5f}\n"
        f"z_min_m = {pad_lo:.4f}\nz_max_m = {min(height, tcp_z + PAD_HALF_HEIGHT_M):.4f}\n"
        f"tcp_in_object_m = [{(x_lo + x_hi) / 2:.5f}, 0.0, {tcp_z:.4f}]\napproach = \"-y\"\n\n"
        f"[object.human_grasp]\nregion = \"below the gripper's pads\"\nz_m = [0.0, {receiver_hi:.4f}]\n\n"
        f"[[object.part]]\nname = \"body\"\ntype = \"mesh\"\nfile = \"{family.name}.obj\"\nmass_fraction = 1.0\n"
        + ("collision = \"decompose\"\n" if family.kind == "irregular" else "")
    )


def write_families(folder: str | Path) -> list[Path]:
    """Write every family's ``<name>.obj`` and ``<name>.toml`` into `folder`; return the TOMLs."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    for family in FAMILIES:
        body = family_mesh(family)
        (folder / f"{family.name}.obj").write_text(trimesh.exchange.obj.export_obj(body, digits=6))
        path = folder / f"{family.name}.toml"
        path.write_text(object_toml(family, body))
        out.append(path)
    return out


if __name__ == "__main__":  # python -m handover_sim.objects.families objects/shapes
    import sys

    for written in write_families(sys.argv[1] if len(sys.argv) > 1 else "objects/shapes"):
        print(written)
