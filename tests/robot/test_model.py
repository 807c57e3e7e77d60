"""Model loading, named elements and bad input: clear errors, no tracebacks."""

import mujoco
import pytest

from handover_sim import paths
from handover_sim.cli import main
from handover_sim.robot.controller_config import ControllerConfig
from handover_sim.errors import ConfigError, ModelError
from handover_sim.robot.model import RobotIndex, load_model, site_id


def test_missing_mjcf_names_the_path(tmp_path):
    missing = tmp_path / "nope.xml"
    with pytest.raises(ModelError, match="nope.xml: MJCF file not found"):
        load_model(missing)


def test_malformed_mjcf_names_the_path(tmp_path):
    bad = tmp_path / "bad.xml"
    bad.write_text("<mujoco><worldbody><body><geom type='sphere'/></body></worldbody>")
    with pytest.raises(ModelError, match="bad.xml: cannot compile MJCF"):
        load_model(bad)


def test_unknown_site_lists_known_sites():
    model = load_model(paths.robot_mjcf())
    with pytest.raises(ModelError, match=r"unknown site 'wrist_cam'.*ft_site.*tcp"):
        site_id(model, "wrist_cam")


def test_robot_index_resolves_every_named_element():
    model = load_model(paths.scene_mjcf())
    index = RobotIndex.from_model(model)
    assert list(index.dof) == list(range(7))
    assert index.ft_force.stop - index.ft_force.start == 3
    # Plate (0.05) + hand (0.73) + two fingers (0.015 each), kg.
    assert index.gripper_mass_kg == pytest.approx(0.81)
    assert mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_SITE, index.tcp_site) == "tcp"


def test_every_element_of_the_robot_is_named():
    model = load_model(paths.robot_mjcf())
    for kind, count in ((mujoco.mjtObj.mjOBJ_BODY, model.nbody), (mujoco.mjtObj.mjOBJ_JOINT, model.njnt),
                        (mujoco.mjtObj.mjOBJ_GEOM, model.ngeom), (mujoco.mjtObj.mjOBJ_SITE, model.nsite),
                        (mujoco.mjtObj.mjOBJ_ACTUATOR, model.nu), (mujoco.mjtObj.mjOBJ_SENSOR, model.nsensor)):
        start = 1 if kind == mujoco.mjtObj.mjOBJ_BODY else 0  # the world body
        for i in range(start, count):
            assert mujoco.mj_id2name(model, kind, i), f"unnamed {kind.name} {i}"


@pytest.mark.parametrize("field", ["position_gain_per_s", "max_velocity_mps", "velocity_damping_per_s",
                                   "reference_cutoff_hz"])
def test_non_positive_controller_gain_is_rejected(field):
    with pytest.raises(ConfigError, match=field):
        ControllerConfig(**{field: -1.0})


def test_controller_table_with_unknown_field_names_file():
    with pytest.raises(ConfigError, match=r"policy.toml: controller: field .gain.: unknown field"):
        ControllerConfig.from_mapping({"gain": 3.0}, file="policy.toml")


def test_cli_prints_clear_error_not_traceback(capsys, monkeypatch):
    from handover_sim.rig import checks as robot_check

    def broken():
        load_model("/nonexistent/fr3.xml")

    monkeypatch.setattr(robot_check, "run_all", broken)
    assert main(["robot", "--check"]) == 2
    err = capsys.readouterr().err
    assert "error: /nonexistent/fr3.xml: MJCF file not found" in err
    assert "Traceback" not in err
