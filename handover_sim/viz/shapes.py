"""The shapes of a compiled scene as rerun primitives: which bodies are drawn, under
which entity path, and each MuJoCo geom as the matching rerun archetype."""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import mujoco
import numpy as np

from handover_sim.robot.model import FINGER_JOINTS

if TYPE_CHECKING:
    from handover_sim.viz.rrd import Chunks

__all__ = ["Body", "Geom", "VISUAL_GROUP", "drawn_bodies", "log_geom", "xyzw"]

#: MuJoCo geom group of visual geoms (menagerie convention).
VISUAL_GROUP = 2


@dataclass(frozen=True)
class Geom:
    """One shape to draw, in its body's frame."""

    name: str
    kind: int
    size: np.ndarray
    pos: np.ndarray
    quat_wxyz: np.ndarray
    rgba: np.ndarray
    mesh: tuple[np.ndarray, np.ndarray] | None


@dataclass(frozen=True)
class Body:
    """A drawn body: entity path, shapes, and how it is placed.

    ``mode``: "world" (welded to the world: one static world pose), "attached" (no joint
    to its drawn parent: a static pose below the parent's entity) or "moving" (a world
    pose per sample).
    """

    id: int
    path: str
    geoms: tuple[Geom, ...]
    mode: Literal["world", "attached", "moving"]


def drawn_bodies(model: mujoco.MjModel, object_id: int) -> tuple[Body, ...]:
    """Bodies with visual geoms (collision geoms where a body has none), with entity paths.

    A body without joints below a drawn moving body (F/T mount, plate, Franka Hand on
    link 7) becomes a child entity with a static pose, so only jointed bodies carry
    poses over time.
    """
    finger_bodies = {int(model.jnt_bodyid[model.joint(j).id]) for j in FINGER_JOINTS}
    by_body: dict[int, list[int]] = {}
    for g in range(model.ngeom):
        if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE:
            continue
        by_body.setdefault(int(model.geom_bodyid[g]), []).append(g)
    drawn: dict[int, Body] = {}
    for body, geoms in sorted(by_body.items()):  # parents have lower ids than children
        visual = [g for g in geoms if model.geom_group[g] == VISUAL_GROUP] or geoms
        name = model.body(body).name or f"body{body}"
        parent = int(model.body_parentid[body])
        if body == 0:
            group, name = "scene", "world"
        elif body == object_id or _is_below(model, body, object_id):
            group = "object"
        elif name.startswith("human_"):
            group, name = "human", name.removeprefix("human_")
        elif body in finger_bodies:
            group = "gripper"
        else:
            group = "robot"
        if body == 0:
            path, mode = "/world/scene", "world"
        elif body == object_id:
            path, mode = "/world/object", "moving"
        elif model.body_weldid[body] == 0 and model.body_mocapid[body] < 0:
            path, mode = f"/world/{group}/{_safe_part(name)}", "world"
        elif model.body_jntnum[body] == 0 and model.body_mocapid[body] < 0 and parent in drawn:
            path, mode = f"{drawn[parent].path}/{_safe_part(name)}", "attached"
        else:
            path, mode = f"/world/{group}/{_safe_part(name)}", "moving"
        drawn[body] = Body(body, path, tuple(_geom(model, g) for g in visual), mode)
    return tuple(drawn.values())


def _is_below(model: mujoco.MjModel, body: int, root: int) -> bool:
    while body > 0:
        if body == root:
            return True
        body = int(model.body_parentid[body])
    return False


def _geom(model: mujoco.MjModel, g: int) -> Geom:
    rgba = model.geom_rgba[g].copy()
    if model.geom_matid[g] >= 0:
        rgba = model.mat_rgba[model.geom_matid[g]].copy()
    mesh = None
    if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH:
        m = model.geom_dataid[g]
        v0, nv = model.mesh_vertadr[m], model.mesh_vertnum[m]
        f0, nf = model.mesh_faceadr[m], model.mesh_facenum[m]
        mesh = (model.mesh_vert[v0:v0 + nv].copy(), model.mesh_face[f0:f0 + nf].copy())
    name = model.geom(g).name or f"geom{g}"
    return Geom(_safe_part(name), int(model.geom_type[g]), model.geom_size[g].copy(), model.geom_pos[g].copy(),
                 model.geom_quat[g].copy(), rgba, mesh)


def log_geom(out: "Chunks", path: str, geom: Geom) -> None:
    """A MuJoCo geom as the matching rerun primitive, placed by a static transform."""
    import rerun as rr

    color = np.clip(np.round(geom.rgba * 255), 0, 255).astype(np.uint8)
    s = geom.size
    kinds = mujoco.mjtGeom
    if geom.kind == kinds.mjGEOM_BOX:
        shape = rr.Boxes3D(half_sizes=[s], colors=[color], fill_mode="solid")
    elif geom.kind == kinds.mjGEOM_SPHERE:
        shape = rr.Ellipsoids3D(half_sizes=[[s[0]] * 3], colors=[color], fill_mode="solid")
    elif geom.kind == kinds.mjGEOM_ELLIPSOID:
        shape = rr.Ellipsoids3D(half_sizes=[s], colors=[color], fill_mode="solid")
    elif geom.kind == kinds.mjGEOM_CAPSULE:
        # rerun's capsule runs from the origin along +z; MuJoCo's is centred (half-length s[1]).
        shape = rr.Capsules3D(lengths=[2 * s[1]], radii=[s[0]], translations=[[0, 0, -s[1]]], colors=[color])
    elif geom.kind == kinds.mjGEOM_CYLINDER:
        shape = rr.Cylinders3D(lengths=[2 * s[1]], radii=[s[0]], colors=[color], fill_mode="solid")
    elif geom.kind == kinds.mjGEOM_MESH and geom.mesh is not None:
        vertices, faces = geom.mesh
        shape = rr.Mesh3D(vertex_positions=vertices, triangle_indices=faces,
                          vertex_normals=_vertex_normals(vertices, faces), albedo_factor=color)
    else:
        return
    out.static(path, shape)
    out.static(path, rr.Transform3D(translation=geom.pos, quaternion=xyzw(geom.quat_wxyz)))


def _vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Area-weighted vertex normals (so rerun shades the mesh)."""
    v = vertices[faces]
    face_n = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
    normals = np.zeros_like(vertices)
    for i in range(3):
        np.add.at(normals, faces[:, i], face_n)
    return normals / np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)


def xyzw(quat_wxyz: np.ndarray) -> np.ndarray:
    """MuJoCo quaternions are (w, x, y, z); rerun's are (x, y, z, w)."""
    return np.roll(np.asarray(quat_wxyz, dtype=float), -1, axis=-1)


def _safe_part(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_-]", "_", name)
