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
