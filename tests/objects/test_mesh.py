"""Object parts from mesh files (handover_sim/objects/mesh.py and its hooks in catalog,
geometry and mjcf). Every mesh is generated here with trimesh: a concave cup (a cylinder
with a cylindrical cavity), a box, an open box and a flat sheet."""

from __future__ import annotations

import math
import textwrap
from dataclasses import replace
from pathlib import Path

import mujoco
import numpy as np
import pytest
import rerun as rr
import trimesh

from handover_sim.objects.geometry import mass_properties
from handover_sim import paths
from handover_sim.errors import ConfigError
from handover_sim.objects import catalog, geometry, mesh, object_spec
from handover_sim.objects.catalog import get_object

#: The cup: outer radius, cavity radius, height, bottom thickness (m); 48 facets around.
CUP_R, CUP_CAVITY_R, CUP_H, CUP_BOTTOM = 0.035, 0.029, 0.09, 0.006
CUP_SECTIONS = 48

OBJECT = """
[[object]]
name = "{name}"
source = "test"
weight_class = "medium"
mass_kg = {mass}
size_m = {size}
friction = 0.5

[object.grasp]
width_m = {width}
z_min_m = {z_lo}
z_max_m = {z_hi}
tcp_in_object_m = [0.0, 0.0, {z_mid}]
approach = "-y"

[object.human_grasp]
z_m = [0.0, {human_hi}]

[[object.part]]
name = "{name}"
type = "mesh"
file = "{file}"
mass_fraction = 1.0
{extra}
"""


def cup_mesh() -> trimesh.Trimesh:
    """A cup standing on z = 0: the profile (r, z) revolved about z, watertight."""
    profile = [[0, 0], [CUP_R, 0], [CUP_R, CUP_H], [CUP_CAVITY_R, CUP_H], [CUP_CAVITY_R, CUP_BOTTOM], [0, CUP_BOTTOM]]
    return trimesh.creation.revolve(np.array(profile), sections=CUP_SECTIONS)


def write_object(folder: Path, name: str, body: trimesh.Trimesh | None, *, file: str | None = None,
                 size, width: float, z_band, human_hi: float, mass: float = 0.15, extra: str = "") -> Path:
    file = file or f"{name}.obj"
    if body is not None:
        body.export(folder / file)
    text = OBJECT.format(name=name, mass=mass, size=list(size), width=width, z_lo=z_band[0], z_hi=z_band[1],
                         z_mid=sum(z_band) / 2, human_hi=human_hi, file=file, extra=textwrap.dedent(extra))
    path = folder / f"{name}.toml"
    path.write_text(text)
    return path


def write_cup(folder: Path) -> Path:
    return write_object(folder, "cup", cup_mesh(), size=[2 * CUP_R, 2 * CUP_R, CUP_H], width=2 * CUP_R,
                        z_band=(0.06, 0.085), human_hi=0.05)


class CountingDecompose:
    """Wraps ``mesh.decompose`` and counts its calls."""

    def __init__(self) -> None:
        self.calls = 0
        self.real = mesh.decompose

    def __call__(self, m):
        self.calls += 1
        return self.real(m)


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    """A fresh mesh cache for this module (paths.CACHE redirected), with a counting CoACD."""
    counter = CountingDecompose()
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(paths, "CACHE", tmp_path_factory.mktemp("cache"))
        patch.setattr(mesh, "decompose", counter)
        yield counter


@pytest.fixture(scope="module")
def cup(cache, tmp_path_factory):
    """(object file, ObjectSpec) of the cup, decomposed once for the module."""
    path = write_cup(tmp_path_factory.mktemp("cup"))
    return path, get_object(path)


def test_cup_is_decomposed_into_convex_pieces_that_keep_its_shape(cup):
    _, obj = cup
    assert len(obj.parts) > 1
    asset = obj.parts[0].source
    assert asset.collision == "decompose"  # chosen by the concavity, not asked for
    hull_volume = math.pi * CUP_R**2 * CUP_H
    assert asset.concavity == pytest.approx(1 - (CUP_R**2 * CUP_H - CUP_CAVITY_R**2 * (CUP_H - CUP_BOTTOM))
                                            / (CUP_R**2 * CUP_H), abs=0.01)
    assert asset.concavity > mesh.CONCAVITY_THRESHOLD
    assert all(p.type == "mesh" and p.group == "cup" and p.source is asset for p in obj.parts)
    assert sum(p.mass_fraction for p in obj.parts) == pytest.approx(1.0)
    np.testing.assert_allclose(obj.aabb_m()[0], [-CUP_R, -CUP_R, 0.0], atol=1e-3)
    np.testing.assert_allclose(obj.aabb_m()[1], [CUP_R, CUP_R, CUP_H], atol=1e-3)
    # the cavity stays open: the pieces' hulls leave the inside of the cup empty (a single
    # hull would fill it) and together hold about the cup's own volume
    pieces = geometry.part_meshes(obj)
    centre = np.array([0.0, 0.0, CUP_H * 0.6])
    assert not any(np.all(p.face_normals @ centre <= np.einsum("ij,ij->i", p.face_normals, p.triangles[:, 0]))
                   for p in pieces)
    assert sum(p.volume for p in pieces) < 0.5 * hull_volume
    # the walls are there: a line across the cup at mid-height crosses two walls
    walls = geometry.line_intervals_m(obj, np.array([0.0, 0.0, CUP_H / 2]), np.array([1.0, 0.0, 0.0]))
    assert walls[0][0] == pytest.approx(-CUP_R, abs=1e-3) and walls[-1][1] == pytest.approx(CUP_R, abs=1e-3)
    assert any(lo > -CUP_CAVITY_R + 0.002 for lo, _ in walls[1:])


def test_cup_mass_properties_come_from_the_mesh(cup):
    path, obj = cup
    props = mass_properties(obj)
    # centre of mass of the solid cup, exact for the faceted prism too (both radii shrink alike)
    outer, cavity = CUP_R**2 * CUP_H, CUP_CAVITY_R**2 * (CUP_H - CUP_BOTTOM)
    com_z = (outer * CUP_H / 2 - cavity * (CUP_BOTTOM + (CUP_H - CUP_BOTTOM) / 2)) / (outer - cavity)
    np.testing.assert_allclose(props.com_m, [0.0, 0.0, com_z], atol=1e-6)
    assert props.mass_kg == pytest.approx(obj.mass_kg)
    solid = trimesh.load(path.with_name("cup.obj"), force="mesh")  # as written: OBJ keeps 8 decimals
    solid.density = obj.mass_kg / solid.volume
    np.testing.assert_allclose(props.inertia_kg_m2, solid.moment_inertia, rtol=1e-9, atol=1e-12)
    assert sum(props.part_masses_kg) == pytest.approx(obj.mass_kg)


def test_second_load_of_the_cup_uses_the_disk_cache(cup, cache):
    path, first = cup
    assert cache.calls == 1
    cached = list((paths.CACHE / "meshes").glob("*.npz"))
    assert len(cached) == 1
    catalog._load_cached.cache_clear()  # forget the parsed file: load it from scratch
    second = get_object(path)
    assert cache.calls == 1  # not decomposed again
    assert second is not first and second == first
    for a, b in zip(first.parts, second.parts):
        np.testing.assert_array_equal(a.vertices_m, b.vertices_m)
    # the key covers what changes the pieces: the bytes, the scale, CoACD's parameters
    data = path.with_name("cup.obj").read_bytes()
    key = mesh._cache_key(data, (1.0, 1.0, 1.0))
    assert cached[0].name == f"{key}.npz"
    assert key != mesh._cache_key(data, (1.01, 1.01, 1.01)) and key != mesh._cache_key(data + b" ", (1.0,) * 3)
    with pytest.MonkeyPatch.context() as patch:
        patch.setitem(mesh.COACD_PARAMS, "threshold", 0.1)
        assert key != mesh._cache_key(data, (1.0, 1.0, 1.0))


def test_cup_mjcf_has_the_pieces_for_contact_and_the_mesh_for_the_eye(cup):
    _, obj = cup
    model = object_spec(obj).compile()
    collision = [g for g in range(model.ngeom) if model.geom_bodyid[g] == model.body("object").id
                 and model.geom_contype[g]]
    assert len(collision) == len(obj.parts)
    assert all(model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH for g in collision)
    visual = model.geom("object_visual")
    assert visual.contype[0] == 0
    mesh_id = visual.dataid[0]
    assert model.mesh_vertnum[mesh_id] == len(cup_mesh().vertices)
    assert model.mesh_facenum[mesh_id] == len(cup_mesh().faces)
    assert model.body("object").mass[0] == pytest.approx(obj.mass_kg)
    # the cup stands on the floor where its mesh says: drop it 1 cm and let it settle
    data = mujoco.MjData(object_spec(obj, drop_m=0.01).compile())
    m = data.model
    for _ in range(1000):
        mujoco.mj_step(m, data)
    body = m.body("object").id
    assert data.xpos[body][2] == pytest.approx(0.0, abs=1e-3)
    np.testing.assert_allclose(data.xmat[body].reshape(3, 3), np.eye(3), atol=1e-3)


def test_box_takes_its_hull_and_matches_the_primitive_box(tmp_path, cache):
    calls = cache.calls
    size = (0.04, 0.05, 0.12)
    box = trimesh.creation.box(extents=size)
    box.apply_translation([0, 0, size[2] / 2])
    path = write_object(tmp_path, "box", box, size=size, width=size[0], z_band=(0.08, 0.11), human_hi=0.06,
                        mass=0.2)
    obj = get_object(path)
    assert cache.calls == calls  # no decomposition for a convex mesh
    assert len(obj.parts) == 1 and obj.parts[0].source.collision == "hull"
    assert obj.parts[0].source.concavity == pytest.approx(0.0, abs=1e-9)
    primitive_file = tmp_path / "primitive.toml"
    primitive_file.write_text(path.read_text().replace(
        'type = "mesh"\nfile = "box.obj"', f'type = "box"\nsize_m = {list(size)}\npos_m = [0.0, 0.0, {size[2] / 2}]'))
    primitive = get_object(primitive_file)
    assert primitive.parts[0].type == "box"
    np.testing.assert_allclose(mass_properties(obj).com_m, mass_properties(primitive).com_m, atol=1e-12)
    np.testing.assert_allclose(mass_properties(obj).inertia_kg_m2, mass_properties(primitive).inertia_kg_m2,
                               rtol=1e-9, atol=1e-15)
    assert geometry.grasp_width_from_geometry_m(obj) == pytest.approx(size[0])


def test_scale_pos_and_quat_place_the_mesh(tmp_path, cache):
    box = trimesh.creation.box(extents=(40.0, 50.0, 120.0))  # in mm, centred
    extra = 'scale = 0.001\npos_m = [0.0, 0.0, 0.025]\nquat = [0.7071067811865476, 0.7071067811865476, 0.0, 0.0]'
    path = write_object(tmp_path, "lying_box", box, size=(0.04, 0.12, 0.05), width=0.04, z_band=(0.03, 0.045),
                        human_hi=0.02, extra=extra)
    obj = get_object(path)  # a quarter turn about x: the 120 mm edge lies along y
    np.testing.assert_allclose(obj.aabb_m()[1] - obj.aabb_m()[0], [0.04, 0.12, 0.05], atol=1e-9)
    visual = geometry.visual_mesh(obj)
    np.testing.assert_allclose(visual.bounds, obj.aabb_m(), atol=1e-9)
    np.testing.assert_allclose(mass_properties(obj).com_m, [0.0, 0.0, 0.025], atol=1e-12)


def test_sheet_is_refused_with_a_clear_error(tmp_path):
    sheet = trimesh.Trimesh(vertices=[[-0.05, -0.05, 0], [0.05, -0.05, 0], [0.05, 0.05, 0], [-0.05, 0.05, 0]],
                            faces=[[0, 1, 2], [0, 2, 3]])
    path = write_object(tmp_path, "sheet", sheet, size=(0.1, 0.1, 0.0), width=0.05, z_band=(0.0, 0.001),
                        human_hi=0.001)
    with pytest.raises(ConfigError) as err:
        get_object(path)
    message = str(err.value)
    assert str(path) in message and "sheet" in message and "part[sheet].file" in message
    assert "not watertight" in message and "com_m" in message and "inertia_kg_m2" in message
    # a flat mesh cannot collide either, even with its mass properties given
    extra = "com_m = [0.0, 0.0, 0.0]\ninertia_kg_m2 = [1e-4, 1e-4, 2e-4, 0.0, 0.0, 0.0]"
    path.write_text(path.read_text() + extra)
    with pytest.raises(ConfigError, match="flat"):
        get_object(path)


def test_open_mesh_is_used_when_its_mass_properties_are_given(tmp_path, cache):
    box = trimesh.creation.box(extents=(0.04, 0.05, 0.1))
    box.apply_translation([0, 0, 0.05])
    top = np.argmax(box.triangles_center[:, 2] + 1e-9 * np.arange(len(box.faces)))
    lid = np.isclose(box.triangles_center[:, 2], box.triangles_center[top, 2])
    box.update_faces(~lid)  # no lid: open, not watertight
    assert not box.is_watertight
    extra = "collision = \"hull\"\ncom_m = [0.0, 0.0, 0.04]\ninertia_kg_m2 = [2e-4, 1.8e-4, 9e-5, 0.0, 0.0, 0.0]"
    path = write_object(tmp_path, "open_box", box, size=(0.04, 0.05, 0.1), width=0.04, z_band=(0.06, 0.09),
                        human_hi=0.05, extra=extra)
    obj = get_object(path)
    props = mass_properties(obj)
    np.testing.assert_allclose(props.com_m, [0.0, 0.0, 0.04])
    np.testing.assert_allclose(np.diag(props.inertia_kg_m2), [2e-4, 1.8e-4, 9e-5])
    assert obj.parts[0].source.concavity is None


@pytest.mark.parametrize(
    ("extra", "field", "words"),
    [
        ('collision = "exact"', "part[box].collision", "hull, decompose"),
        ("scale = -1.0", "part[box].scale", "> 0"),
        ("scale = [1.0, 2.0]", "part[box].scale", "list of 3 numbers"),
        ("com_m = [0.0, 0.0, 0.0]", "part[box].inertia_kg_m2", "both"),
        ("vertices_m = [[0, 0, 0]]", "part[box].vertices_m", "file, scale, collision"),
    ],
)
def test_mesh_file_fields_are_checked(tmp_path, extra, field, words):
    box = trimesh.creation.box(extents=(0.04, 0.05, 0.1))
    box.apply_translation([0, 0, 0.05])
    path = write_object(tmp_path, "box", box, size=(0.04, 0.05, 0.1), width=0.04, z_band=(0.06, 0.09),
                        human_hi=0.05, extra=extra)
    with pytest.raises(ConfigError) as err:
        get_object(path)
    assert f"field '{field}'" in str(err.value) and words in str(err.value) and str(path) in str(err.value)


def test_missing_or_unreadable_mesh_file_names_the_path(tmp_path):
    path = write_object(tmp_path, "ghost", None, size=(0.04, 0.05, 0.1), width=0.04, z_band=(0.06, 0.09),
                        human_hi=0.05)
    with pytest.raises(ConfigError, match=r"no such mesh file .*ghost\.obj"):
        get_object(path)
    (tmp_path / "ghost.xyz3").write_text("nonsense")
    path.write_text(path.read_text().replace("ghost.obj", "ghost.xyz3"))
    with pytest.raises(ConfigError, match="unknown mesh format; allowed: .*obj.*stl"):
        get_object(path)


def test_cup_passes_the_robot_hold_check(cup, capsys):
    from handover_sim.cli import main

    assert main(["objects", "--check", str(cup[0]), "--no-receivers"]) == 0  # `handover-sim objects --check cup.toml --no-receivers`
    out = capsys.readouterr().out
    assert "1 passed, 0 failed" in out and " ok" in out.splitlines()[2]


def test_cup_firm_grasp_trial_succeeds_and_the_recording_shows_the_mesh(cup, tmp_path):
    from handover_sim.trial.spec import TrialSettings, TrialSpec
    from handover_sim.experiment.plan import resolve_job
    from handover_sim.trial.run import run_trial
    from handover_sim.viz.recording import TrialRecorder

    path, obj = cup
    spec = TrialSpec(trial_id="P01/cup/active_sensing", experiment="test", participant="P01", population="study",
                     object=str(path), method="active_sensing", session_order=0, plan_index=0, seed=0,
                     behaviour="firm_grasp", settings=replace(TrialSettings(), max_duration_s=8.0))
    recording = tmp_path / "cup.rrd"
    recorder = TrialRecorder.to_file(recording)
    result = run_trial(resolve_job(spec), recorder=recorder)
    assert result.outcome == "success", (result.outcome, result.reason)
    assert result.firm and result.released and not result.dropped
    # the object's entity is the cup's mesh, not a stand-in
    positions = None
    for chunk in rr.chunk.RrdReader(recording).stream().collect().stream():
        if chunk.entity_path == "/world/object/object_visual":
            batch = chunk.to_record_batch()
            if "Mesh3D:vertex_positions" in batch.schema.names:
                positions = np.array(batch.column("Mesh3D:vertex_positions").to_pylist()[0])
    assert positions is not None, "no mesh logged for the object"
    assert len(positions) == len(cup_mesh().vertices)
    extent = positions.max(axis=0) - positions.min(axis=0)
    np.testing.assert_allclose(extent, [2 * CUP_R, 2 * CUP_R, CUP_H], atol=1e-4)


@pytest.mark.parametrize("suffix", ["obj", "stl", "ply", "glb"])
def test_the_formats_trimesh_reads_give_the_same_part(tmp_path, suffix):
    box = trimesh.creation.box(extents=(0.04, 0.05, 0.1))
    box.apply_translation([0, 0, 0.05])
    path = write_object(tmp_path, "box", box, file=f"box.{suffix}", size=(0.04, 0.05, 0.1), width=0.04,
                        z_band=(0.06, 0.09), human_hi=0.05)
    obj = get_object(path)
    assert obj.parts[0].source.file == tmp_path / f"box.{suffix}"
    np.testing.assert_allclose(obj.aabb_m()[1], [0.02, 0.025, 0.1], atol=1e-9)
    np.testing.assert_allclose(mass_properties(obj).com_m, [0.0, 0.0, 0.05], atol=1e-9)


def test_a_mesh_part_needs_vertices_or_a_file(tmp_path):
    path = write_object(tmp_path, "box", None, size=(0.04, 0.05, 0.1), width=0.04, z_band=(0.06, 0.09),
                        human_hi=0.05)
    path.write_text(path.read_text().replace('file = "box.obj"\n', ""))
    with pytest.raises(ConfigError, match=r"part\[box\]\.vertices_m.*mesh file: file = "):
        get_object(path)


@pytest.mark.parametrize("with_mass_properties", [False, True], ids=["plain", "com-and-inertia-given"])
def test_a_nan_vertex_is_refused_naming_it(tmp_path, with_mass_properties):
    """A NaN vertex was dropped silently (with com_m/inertia_kg_m2), or blamed as open
    edges (without them)."""
    box = trimesh.creation.box(extents=(0.04, 0.05, 0.1))
    box.apply_translation([0, 0, 0.05])
    extra = ("com_m = [0.0, 0.0, 0.05]\ninertia_kg_m2 = [2e-4, 1.8e-4, 9e-5, 0.0, 0.0, 0.0]"
             if with_mass_properties else "")
    path = write_object(tmp_path, "nanbox", box, size=(0.04, 0.05, 0.1), width=0.04, z_band=(0.06, 0.09),
                        human_hi=0.05, extra=extra)
    obj_file = tmp_path / "nanbox.obj"
    lines = obj_file.read_text().splitlines()
    first = next(i for i, line in enumerate(lines) if line.startswith("v "))
    lines[first] = "v nan 0.025 0.0"
    obj_file.write_text("\n".join(lines) + "\n")
    with pytest.raises(ConfigError, match=r"1 vertex\(es\) with a non-finite coordinate \(NaN or inf\), e\.g\. "
                                          r"vertex 0 = \[nan, 0\.025, 0\.0\]") as err:
        get_object(path)
    assert "part[nanbox].file" in str(err.value) and "open edges" not in str(err.value)


def test_a_symlink_loop_is_refused_naming_the_file(tmp_path):
    path = write_object(tmp_path, "loop", None, size=(0.04, 0.05, 0.1), width=0.04, z_band=(0.06, 0.09),
                        human_hi=0.05)
    (tmp_path / "loop.obj").symlink_to(tmp_path / "loop.obj")
    with pytest.raises(ConfigError, match=r"cannot resolve 'loop\.obj' .*symlink loop") as err:
        get_object(path)
    assert "part[loop].file" in str(err.value)
