"""The receiver-feasibility check (experiment/receiver_check.py) through `objects --check`:
an object the robot holds but no receiver can take is refused with its figures (k of n
receivers, why each failed), and the result is cached by content."""

import textwrap

import pytest

from handover_sim.cli import main
from handover_sim.experiment import receiver_check
from handover_sim.experiment.receiver_check import RECEIVERS, ReceiverCheckResult, ReceiverTrial

#: A stand: a 5 cm post the gripper holds (its pads at 9–11 cm) on a base 20 cm wide
#: along the receiver's closing axis, and the receiver's band is the base alone. The
#: hand's pads open to 17 cm (assets/human_hand.xml: travel 0.085 m each side), so no
#: receiver can squeeze the base from both sides: the firm-grasp label can never hold,
#: whoever the receiver is, while the robot holds the post as any box.
STAND = """
[[object]]
name = "wide_stand"
source = "test"
weight_class = "medium"
mass_kg = 0.4
size_m = [0.2, 0.08, 0.12]
friction = 0.5

[object.grasp]
width_m = 0.05
z_min_m = 0.09
z_max_m = 0.11
tcp_in_object_m = [0.0, 0.0, 0.1]
approach = "-y"

[object.human_grasp]
z_m = [0.0, 0.04]
parts = ["base"]

[[object.part]]
name = "base"
type = "box"
size_m = [0.2, 0.08, 0.04]
pos_m = [0.0, 0.0, 0.02]
mass_fraction = 0.7

[[object.part]]
name = "post"
type = "box"
size_m = [0.05, 0.05, 0.08]
pos_m = [0.0, 0.0, 0.08]
mass_fraction = 0.3
"""


@pytest.fixture
def caches(tmp_path, monkeypatch):
    from handover_sim.objects import hold_check

    monkeypatch.setattr(receiver_check, "RECEIVER_CACHE", tmp_path / "receiver_checks")
    monkeypatch.setattr(hold_check, "HOLD_CACHE", tmp_path / "hold_checks")
    return tmp_path


def test_an_object_no_receiver_can_take_is_refused_with_figures_then_cached(caches, capsys, monkeypatch):
    path = caches / "stand.toml"
    path.write_text(textwrap.dedent(STAND))
    assert main(["objects", "--check", str(path)]) == 1
    out = capsys.readouterr().out
    assert "1 passed, 0 failed" in out  # the robot holds it: the refusal is the receivers'
    line = next(l for l in out.splitlines() if l.startswith("wide_stand") and "receivers" in l)
    assert f"REFUSED: 0 of {RECEIVERS} firm-grasping receivers took it from the oracle release" in line
    assert line.count("the firm-grasp label never held") == RECEIVERS
    assert line.endswith("; taken with the whole hand (receiver band 40.0 mm)")  # how people would take it
    assert "1 refused by the receiver check" in out
    # Cached by content: the second check runs no trial and says the same.
    monkeypatch.setattr(receiver_check, "receiver_check", lambda *a, **k: pytest.fail("not cached"))
    assert main(["objects", "--check", str(path)]) == 1
    assert line in capsys.readouterr().out


def test_verdicts_follow_the_share_of_receivers():
    def result(outcomes):
        return ReceiverCheckResult(name="x", trials=[ReceiverTrial(receiver=f"R{i}", outcome=o, why="w")
                                                    for i, o in enumerate(outcomes)])

    assert not result(["success", "no_release", "no_release", "no_release"]).passed  # 1 of 4: almost nobody
    assert result(["success", "success", "no_release", "premature_release"]).passed  # 2 of 4: warned
    assert result(["success", "success", "no_release", "no_release"]).summary().startswith(
        "2 of 4 firm-grasping receivers took it")


def test_the_receivers_are_a_fixed_draw_of_the_population_model():
    first, second = receiver_check.receivers(), receiver_check.receivers()
    assert list(first) == [f"R{i:02d}" for i in range(1, RECEIVERS + 1)]
    assert first == second
