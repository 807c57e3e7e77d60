"""MuJoCo bodies for catalogue objects, built with ``mujoco.MjSpec``.

The body frame is the object frame (origin at the lowest point, z up, x the closing
axis). Collision geoms (group 3) are the convex parts with the object's friction and
``priority`` so that its own µ, not the larger µ of a finger pad, governs contact;
one visual mesh geom (group 2, no contact) carries the trimesh model for the viewer.
The inertial is explicit: the catalogue mass with the COM and full inertia from trimesh.
"""

from __future__ import annotations

import zlib
from collections.abc import Sequence
from functools import lru_cache

import mujoco
import numpy as np

from handover_sim.objects.geometry import mass_properties, visual_mesh
from handover_sim.objects.spec import ObjectSpec, PartSpec
from handover_sim.physics import TIMESTEP_S

#: Geom groups (menagerie convention): visual 2, collision 3.
VISUAL_GROUP = 2
COLLISION_GROUP = 3
_COLLISION_RGBA = (0.5, 0.5, 0.55, 0.6)

_GEOM_TYPES = {
    "box": mujoco.mjtGeom.mjGEOM_BOX,
    "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER,
    "capsule": mujoco.mjtGeom.mjGEOM_CAPSULE,
    "ellipsoid": mujoco.mjtGeom.mjGEOM_ELLIPSOID,
    "mesh": mujoco.mjtGeom.mjGEOM_MESH,
}


def mujoco_size(part: PartSpec) -> list[float]:
    """MuJoCo ``size`` of a part's geom (half-lengths)."""
    if part.type == "box":
        return [s / 2 for s in part.size_m]
    if part.type in ("cylinder", "capsule"):
        return [part.radius_m, part.length_m / 2, 0.0]
    if part.type == "ellipsoid":
        return list(part.radii_m)
    return [0.0, 0.0, 0.0]


def add_object_body(
    parent: mujoco.MjsBody,
    obj: ObjectSpec,
    *,
    pos: Sequence[float] = (0.0, 0.0, 0.0),
    quat: Sequence[float] = (1.0, 0.0, 0.0, 0.0),
    name_prefix: str = "object",
    visual: bool = True,
) -> mujoco.MjsBody:
    """Add ``obj`` under ``parent`` as body ``<name_prefix>`` with a free joint.

    Elements: joint ``<prefix>_freejoint``, one collision geom ``<prefix>_<part>`` per
    convex part, a visual mesh geom ``<prefix>_visual`` (mesh asset of the same name) if
    ``visual``. ``pos``/``quat`` place the object frame in ``parent``'s frame; ``parent``
    must be the world body (or a frame in it) because the joint is free.

    The body is built in its own spec and attached, which copies the mesh assets into the
    parent's spec (an ``MjsBody`` gives no access to its spec's assets).
    """
    child = mujoco.MjSpec()
    body = child.worldbody.add_body(pos=list(pos), quat=list(quat))
    body.add_freejoint(name="_freejoint")
    _add_inertial(body, obj)
    for part in obj.parts:
        _add_part_geom(child, body, obj, part)
    if visual:
        vertices, faces = _visual_lists(obj)
        child.add_mesh(
            name="_visual",
            uservert=list(vertices),
            userface=list(faces),
            # overlapping part shells: give MuJoCo a shell inertia it can always compute
            inertia=mujoco.mjtMeshInertia.mjMESH_INERTIA_SHELL,
        )
        body.add_geom(
            name="_visual",
            type=mujoco.mjtGeom.mjGEOM_MESH,
            meshname="_visual",
            contype=0,
            conaffinity=0,
            group=VISUAL_GROUP,
            density=0.0,
            rgba=_visual_rgba(obj.name),
        )
    frame = parent.add_frame()
    attached = frame.attach_body(body, name_prefix, "")
    attached.name = name_prefix  # the unnamed child body keeps no name; give it the prefix
    return attached


@lru_cache(maxsize=64)
def _visual_lists(obj: ObjectSpec) -> tuple[tuple[float, ...], tuple[int, ...]]:
    """The visual mesh's vertices and faces, flat, once per object (trimesh meshing is
    6 ms of a trial's 14 ms build; the three methods' trials of one object share it)."""
    mesh = visual_mesh(obj)
    return tuple(mesh.vertices.ravel().tolist()), tuple(mesh.faces.ravel().tolist())


def object_spec(obj: ObjectSpec, *, timestep_s: float = TIMESTEP_S, drop_m: float = 0.0) -> mujoco.MjSpec:
    """A scene with a floor and ``obj`` standing on it (raised by ``drop_m``), for tests.

    The floor keeps MuJoCo's default friction (µ = 1) and priority 0, so the object's
    friction governs the contact, as it will against the finger pads.
    """
    spec = mujoco.MjSpec()
    spec.modelname = f"object_{obj.name}"
    spec.option.timestep = timestep_s
    spec.worldbody.add_light(name="top", pos=[0, 0, 1.5], dir=[0, 0, -1])
    spec.worldbody.add_geom(
        name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0.5, 0.5, 0.05], rgba=[0.8, 0.8, 0.8, 1]
    )
    add_object_body(spec.worldbody, obj, pos=(0.0, 0.0, drop_m))
    return spec


def _add_inertial(body: mujoco.MjsBody, obj: ObjectSpec) -> None:
    props = mass_properties(obj)
    inertia = np.array(props.inertia_kg_m2)
    body.explicitinertial = True
    body.mass = props.mass_kg
    body.ipos = list(props.com_m)
    # MuJoCo fullinertia order: Ixx Iyy Izz Ixy Ixz Iyz
    body.fullinertia = [inertia[0, 0], inertia[1, 1], inertia[2, 2], inertia[0, 1], inertia[0, 2], inertia[1, 2]]


def _add_part_geom(spec: mujoco.MjSpec, body: mujoco.MjsBody, obj: ObjectSpec, part: PartSpec) -> None:
    contact = obj.contact
    geom = body.add_geom(
        name=f"_{part.name}",
        type=_GEOM_TYPES[part.type],
        pos=list(part.pos_m),
        quat=list(part.quat),
        size=mujoco_size(part),
        friction=list(obj.mujoco_friction),
        condim=contact.condim,
        priority=contact.priority,
        solref=list(contact.solref),
        solimp=list(contact.solimp),
        group=COLLISION_GROUP,
        rgba=list(_COLLISION_RGBA),
        # the body's inertial is explicit; part masses only matter for MuJoCo's checks
        mass=obj.mass_kg * part.mass_fraction,
    )
    if part.type == "mesh":
        mesh_name = f"_{part.name}"
        spec.add_mesh(name=mesh_name, uservert=np.asarray(part.vertices_m).ravel().tolist())
        geom.meshname = mesh_name


def _visual_rgba(name: str) -> list[float]:
    """A stable colour per object name (the viewer tells objects apart)."""
    hue = (zlib.crc32(name.encode()) % 360) / 360.0
    r, g, b = (0.5 + 0.35 * np.cos(2 * np.pi * (hue + k / 3)) for k in range(3))
    return [float(r), float(g), float(b), 1.0]
