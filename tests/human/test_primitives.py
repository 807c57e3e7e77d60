"""The primitive registry: the built-in primitives drive the names, content sections
and overrides, and a primitive defined in the test folder, registered with one call,
runs in a real trial (robot, hand and object in MuJoCo) and acts as it says."""

from __future__ import annotations

import numpy as np
import pytest

from handover_sim.errors import ConfigError
from handover_sim.experiment.plan import resolve_job
from handover_sim.trial.spec import TrialSettings, TrialSpec
from handover_sim.human import primitives
from handover_sim.human.behaviours import load_behaviours
from handover_sim.human.profile import get_participant
from handover_sim.trial.loop import Trial
from tests.human.extra_primitive import Knock, KnockParams


def test_builtin_registry_drives_names_and_sections():
    assert primitives.BEHAVIOURS == ("reach", "firm_grasp", "touch_from_below", "lateral_push", "upward_pull",
                                     "hold", "give_up")
    assert primitives.OVERRIDES == ("firm_grasp", "touch_from_below", "lateral_push", "upward_pull")
    assert list(primitives.param_sections()) == list(primitives.BEHAVIOURS)
    # Still primitives are not blamed for a release; every other one names itself.
    blamed = {n for n in primitives.BEHAVIOURS if primitives.get_primitive(n).released_during}
    assert blamed == set(primitives.BEHAVIOURS) - {"hold", "give_up"}
    with pytest.raises(ConfigError, match="unknown behaviour 'juggle'"):
        primitives.get_primitive("juggle")
    with pytest.raises(ValueError):
        primitives.register(primitives.get_primitive("hold"))  # a name is registered once


@pytest.fixture
def knock():
    primitives.register(Knock)
    yield Knock
    primitives.unregister("knock")
    assert "knock" not in primitives.BEHAVIOURS


class _Watch:
    """Recorder of step frames: the palm's contact force while the knock presses; and
    (reading the trial's MuJoCo data directly, a test's privilege) any applied force."""

    def __init__(self, data) -> None:
        self.data = data
        self.press_palm_n: list[float] = []
        self.applied = False

    def start(self, info, frame) -> None: ...

    def finish(self, info, result) -> None: ...

    def step(self, frame) -> None:
        self.applied |= bool(self.data.xfrc_applied.any() or self.data.qfrc_applied.any())
        if frame.truth.phase == "knock.press" and frame.truth.sense is not None:
            self.press_palm_n.append(float(frame.truth.sense.palm_n))


def test_a_registered_primitive_runs_in_a_trial(knock):
    # One registry entry makes it a behaviour, an override, and a (defaulted) section of
    # the library and of every participant.
    assert "knock" in primitives.BEHAVIOURS and "knock" in primitives.OVERRIDES
    assert load_behaviours().params["knock"] == KnockParams()
    assert get_participant("X03", population="pilot").knock == KnockParams()

    spec = TrialSpec(trial_id="X03/potted_meat_can/knock", experiment="tests", participant="X03",
                     population="pilot", object="potted_meat_can", method="weight_thr", session_order=0,
                     plan_index=0, seed=4, behaviour="knock", settings=TrialSettings(max_duration_s=6.0))
    trial = Trial(resolve_job(spec))
    watch = _Watch(trial.data)
    result = trial.run(watch)

    assert result.outcome != "sim_error", result.reason
    assert result.behaviours[:2] == ["reach", "knock"], result.behaviours
    assert result.behaviours[2:3] == ["hold"]  # drawn back, then waits
    # The palm touched the face and pressed with the knock's 3 N for its 0.6 s: the
    # contact force (MuJoCo's, from the hand driven toward its target) settles near it.
    assert np.isfinite(result.first_contact_time_s)
    pressed = np.array(watch.press_palm_n)
    assert len(pressed) >= 500  # 0.6 s at 1 kHz (less the first touch's step)
    assert np.median(pressed[len(pressed) // 2:]) == pytest.approx(3.0, rel=0.35)
    assert result.peak_lateral_force_n > 1.5  # the robot's observer felt the push
    assert not watch.applied


def _foreign_writes(source: str) -> list[str]:
    """Assignments in ``source`` that write into another object, as ``line: text``. Allowed
    targets: plain names, ``self.x`` (the primitive's own state) and an item of a local
    array the function made (``goal[2] = …``); anything else (``v.hand.target``,
    ``self.view.x``, ``sense.palm_n``, an item of a parameter or of an attribute) is not."""
    import ast

    writes = []
    for func in ast.walk(ast.parse(source)):
        if not isinstance(func, (ast.FunctionDef, ast.AsyncFunctionDef)):
            continue
        params = {a.arg for a in func.args.posonlyargs + func.args.args + func.args.kwonlyargs}
        for node in ast.walk(func):
            if isinstance(node, ast.Assign):
                targets = node.targets
            elif isinstance(node, (ast.AugAssign, ast.AnnAssign)):
                targets = [node.target]
            else:
                continue
            leaves = [leaf for t in targets for leaf in (t.elts if isinstance(t, ast.Tuple) else [t])]
            for leaf in leaves:
                own = (isinstance(leaf, ast.Name)
                       or (isinstance(leaf, ast.Attribute) and isinstance(leaf.value, ast.Name) and leaf.value.id == "self")
                       or (isinstance(leaf, ast.Subscript) and isinstance(leaf.value, ast.Name)
                           and leaf.value.id not in params))
                if not own:
                    writes.append(f"{node.lineno}: {ast.unparse(node)}")
    return writes


def test_no_primitive_writes_another_objects_attributes():
    """A primitive reads the agent through its view and returns a `Command`: it assigns
    only its own attributes (``self.x = …``) and its own locals, never the view's state
    (``v.hand.target = …``, ``self.view.pads[:] = …``)."""
    import inspect
    from pathlib import Path

    import handover_sim.human.primitives as package
    import tests.human.extra_primitive as extra

    files = sorted(Path(package.__file__).parent.glob("*.py")) + [Path(extra.__file__)]
    files = [f for f in files if f.name != "__init__.py"]  # the registry
    assert len(files) >= 8
    for path in files:
        assert _foreign_writes(path.read_text()) == [], path.name
    # The check sees the writes a primitive must not make.
    bad = inspect.cleandoc('''
        def step(self, t, dt, sense):
            v = self.view
            v.hand.target = sense.grasp_pos_m
            self.view.hand.pads[:] = 0.0
            sense.palm_n = 1.0
            self.view.goal = None
            self.duration, goal = 1.0, sense.grasp_pos_m.copy()
            goal[2] = 0.0
        ''')
    assert [w.split(":")[0] for w in _foreign_writes(bad)] == ["3", "4", "5", "6"]


def test_the_agent_is_the_view_its_primitives_read(person, library):
    """Every member of `AgentView` (what a primitive may read) exists on `HumanAgent`,
    and the agent's state records refuse a typo'd attribute (slots)."""
    from handover_sim.human.agent import HumanAgent
    from handover_sim.human.plan import ObjectFacts
    from handover_sim.human.primitives.base import AgentView

    facts = ObjectFacts(name="box", mass_kg=0.3, friction=0.8, region_centre_m=(0.0, 0.0, 0.05),
                        region_half_m=(0.03, 0.03, 0.05), human_z_m=(0.0, 0.1))
    agent = HumanAgent(person, library, facts, np.random.default_rng(0))
    agent.reset(t_s=0.0, hand_pos_m=np.array([0.9, 0.0, 0.85]), object_pos_m=np.array([0.6, 0.0, 0.8]))
    members = [n for n in vars(AgentView) if not n.startswith("_")]
    assert len(members) > 20
    assert [n for n in members if not hasattr(agent, n)] == []
    with pytest.raises(AttributeError):
        agent.hand.taget = np.zeros(3)
    with pytest.raises(AttributeError):
        agent.press_state.force_n = 1.0  # a Press is replaced whole, never edited
