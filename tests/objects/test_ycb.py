"""Real YCB scans where a user has the set (handover_sim/objects/ycb.py, ycb_root.py).

The "YCB root" here is a folder the test fills with generated meshes in the standard
layout (``<id>_<name>/google_16k/textured.obj``), written in axes of their own (lying,
shifted) as real scans are: the objects must come out in the catalogue's frame.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
import trimesh

import handover_sim.objects as objects
from handover_sim.objects.geometry import mass_properties
from handover_sim import paths
from handover_sim.errors import ConfigError
from handover_sim.objects import catalog, geometry, ycb
from handover_sim.objects.hold_check import hold_check
from handover_sim.objects.ycb_root import YCB_ROOT_ENV, current_root, use_ycb_root

GELATIN = (0.029, 0.073, 0.09)  # the catalogue's gelatin box, x y z (m)
MARKER_R, MARKER_L = 0.0095, 0.121


def gelatin_scan() -> trimesh.Trimesh:
    """The gelatin box lying on its broad face, its long edge along the file's x, off-centre."""
    box = trimesh.creation.box(extents=(GELATIN[2], GELATIN[1], GELATIN[0]))
    box.apply_translation([0.012, -0.02, GELATIN[0] / 2 + 0.003])
    return box


def marker_scan() -> trimesh.Trimesh:
    """The marker lying along the file's y."""
    marker = trimesh.creation.cylinder(radius=MARKER_R, height=MARKER_L, sections=64)
    marker.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))
    marker.apply_translation([0.0, 0.03, MARKER_R])
    return marker


def write_scan(root: Path, ref: str, mesh: trimesh.Trimesh, layout: str = "google_16k") -> Path:
    path = root / ref / layout / "textured.obj"
    path.parent.mkdir(parents=True, exist_ok=True)
    mesh.export(path)
    return path


@pytest.fixture(autouse=True)
def no_root_in_the_environment(monkeypatch):
    """Empty = no root; monkeypatch removes the variable again after the test, also when
    the test set it through ``use_ycb_root`` (as the CLI does)."""
    monkeypatch.setenv(YCB_ROOT_ENV, "")


@pytest.fixture
def root(tmp_path):
    """A fake YCB root with two catalogue objects."""
    write_scan(tmp_path, "009_gelatin_box", gelatin_scan())
    write_scan(tmp_path, "040_large_marker", marker_scan())
    return tmp_path


def _same_kept_fields(scanned, original) -> None:
    assert scanned.name == original.name and scanned.source == "YCB"
    assert scanned.mass_kg == original.mass_kg and scanned.friction == original.friction
    assert scanned.contact == original.contact and scanned.weight_class == original.weight_class
    for field in ("z_min_m", "z_max_m", "approach", "yaw_deg", "feature"):
        assert getattr(scanned.grasp, field) == getattr(original.grasp, field), field
    assert scanned.grasp.tcp_in_object_m[1:] == original.grasp.tcp_in_object_m[1:]
    band, original_band = scanned.human_grasp, original.human_grasp
    assert (band.z_min_m, band.z_max_m, band.sides) == (original_band.z_min_m, original_band.z_max_m,
                                                        original_band.sides)


def test_gelatin_box_scan_is_placed_in_the_catalogue_frame(root):
    original = catalog.get_object("gelatin_box")
    scanned = ycb.get_object("gelatin_box", ycb_root=root)
    _same_kept_fields(scanned, original)
    assert all(p.source is not None and p.source.file == root / "009_gelatin_box/google_16k/textured.obj"
               for p in scanned.parts)
    assert scanned.parts[0].source.collision == "hull"
    lo, hi = scanned.aabb_m()
    np.testing.assert_allclose(lo, [-GELATIN[0] / 2, -GELATIN[1] / 2, 0.0], atol=1e-9)
    np.testing.assert_allclose(hi, [GELATIN[0] / 2, GELATIN[1] / 2, GELATIN[2]], atol=1e-9)
    assert scanned.grasp.width_m == pytest.approx(GELATIN[0], abs=1e-9)
    # the same box as the catalogue's: the same mass properties, now from the scan
    np.testing.assert_allclose(mass_properties(scanned).com_m, mass_properties(original).com_m, atol=1e-9)
    np.testing.assert_allclose(mass_properties(scanned).inertia_kg_m2, mass_properties(original).inertia_kg_m2,
                               rtol=1e-6, atol=1e-12)
    # the robot holds it (the MJCF is built from the spec alone)
    assert hold_check(scanned).passed


def test_marker_scan_keeps_the_receivers_parts_and_measures_the_grasp(root):
    original = catalog.get_object("large_marker")
    scanned = ycb.get_object("large_marker", ycb_root=root)
    _same_kept_fields(scanned, original)
    np.testing.assert_allclose(scanned.size_m, [2 * MARKER_R, 2 * MARKER_R, MARKER_L], atol=1e-4)
    assert scanned.grasp.width_m == pytest.approx(2 * MARKER_R, abs=1e-4)  # not the catalogue's 19 mm cap
    assert scanned.grasp.width_m != original.grasp.width_m
    assert scanned.human_grasp.parts == ("body",)  # the piece's centroid lies in the catalogue's body
    centre, half = geometry.human_grasp_box(scanned)
    assert centre[2] - half[2] == pytest.approx(0.0, abs=1e-9) and centre[2] + half[2] == pytest.approx(0.09)
    assert len(geometry.visual_mesh(scanned).vertices) == len(marker_scan().vertices)
    model = objects.object_spec(scanned).compile()
    assert model.mesh_vertnum[model.geom("object_visual").dataid[0]] == len(marker_scan().vertices)


def test_missing_model_names_the_expected_paths(root):
    with pytest.raises(ConfigError) as err:
        ycb.get_object("sugar_box", ycb_root=root)
    message = str(err.value)
    assert "sugar_box" in message
    assert str(root / "004_sugar_box" / "google_16k" / "textured.obj") in message
    assert str(root / "004_sugar_box" / "poisson" / "textured.obj") in message


def test_the_environment_variable_and_the_option_choose_the_root(root, monkeypatch):
    assert current_root() is None
    plain = catalog.get_object("gelatin_box")
    assert objects.get_object("gelatin_box") is plain  # no root: exactly the catalogue's spec
    assert use_ycb_root(str(root)) == root.resolve()  # --ycb-root exports the variable (for workers too)
    assert os.environ[YCB_ROOT_ENV] == str(root.resolve())
    assert objects.get_object("gelatin_box").parts[0].source is not None
    assert objects.get_object("tv_remote") is catalog.get_object("tv_remote")  # not from YCB: unchanged
    # planning resolves objects by name for the trial job: it gets the scan
    from handover_sim.experiment.plan import resolve_job
    from handover_sim.trial.spec import TrialSettings, TrialSpec

    spec = TrialSpec(trial_id="P01/gelatin_box/active_sensing", experiment="test", participant="P01",
                     population="study", object="gelatin_box", method="active_sensing", session_order=0,
                     plan_index=0, seed=0, behaviour="firm_grasp", settings=TrialSettings())
    assert resolve_job(spec).object.parts[0].source.file.is_relative_to(root.resolve())


def test_bad_roots_are_clear_errors(tmp_path, monkeypatch):
    with pytest.raises(ConfigError, match="--ycb-root.*no such folder"):
        use_ycb_root(str(tmp_path / "nowhere"))
    monkeypatch.setenv(YCB_ROOT_ENV, str(tmp_path / "nowhere"))
    with pytest.raises(ConfigError, match=YCB_ROOT_ENV):
        objects.get_object("gelatin_box")


def test_cli_objects_with_a_partial_root_names_the_first_missing_model(root, capsys):
    from handover_sim.cli import main

    assert main(["objects", "--ycb-root", str(root)]) == 2
    err = capsys.readouterr().err
    assert "google_16k/textured.obj" in err and "Traceback" not in err


def test_a_scan_of_another_size_is_refused(tmp_path):
    box = gelatin_scan()
    box.apply_scale(2.0)
    write_scan(tmp_path, "009_gelatin_box", box)
    with pytest.raises(ConfigError, match=r"measures .* the catalogue says 29 × 73 × 90 mm"):
        ycb.get_object("gelatin_box", ycb_root=tmp_path)


def test_poisson_is_used_when_google_16k_is_open(tmp_path, monkeypatch):
    monkeypatch.setattr(paths, "CACHE", tmp_path / "cache")  # an open scan is decomposed: cache it here
    open_box = gelatin_scan()
    open_box.update_faces(np.arange(len(open_box.faces)) > 1)  # two triangles gone: a hole
    assert not open_box.is_watertight
    write_scan(tmp_path, "009_gelatin_box", open_box)
    write_scan(tmp_path, "009_gelatin_box", gelatin_scan(), layout="poisson")
    scanned = ycb.get_object("gelatin_box", ycb_root=tmp_path)
    assert scanned.parts[0].source.file.parent.name == "poisson"
    # with the open model only, the catalogue model's centre of mass and inertia stay
    (tmp_path / "009_gelatin_box" / "poisson" / "textured.obj").unlink()
    scanned = ycb.get_object("gelatin_box", ycb_root=tmp_path)
    assert scanned.parts[0].source.file.parent.name == "google_16k"
    original = mass_properties(catalog.get_object("gelatin_box"))
    np.testing.assert_allclose(mass_properties(scanned).com_m, original.com_m, atol=1e-9)
    np.testing.assert_allclose(mass_properties(scanned).inertia_kg_m2, original.inertia_kg_m2, atol=1e-12)


def test_a_resolved_spec_carries_its_meshes_to_a_worker(root):
    """What a worker gets (a pickled spec) builds the MJCF without the YCB folder or a cache."""
    import pickle
    import shutil

    scanned = ycb.get_object("large_marker", ycb_root=root)
    shipped = pickle.dumps(scanned)
    shutil.rmtree(root)
    received = pickle.loads(shipped)
    assert received == scanned and mass_properties(received) == mass_properties(scanned)
    model = objects.object_spec(received).compile()
    assert model.mesh_vertnum[model.geom("object_visual").dataid[0]] == len(marker_scan().vertices)
