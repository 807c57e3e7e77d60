"""A user's policy class behind checks: every way it can misbehave gives a clear
PolicyError naming the class, where and what was expected (no traceback at the CLI)."""

import numpy as np
import pytest

from handover_sim.cli import main
from handover_sim.errors import ConfigError
from handover_sim.policy.baselines.force_thr import ForceThr, ForceThrConfig
from handover_sim.policy.guard import GuardedPolicy, PolicyError, make_guarded
from handover_sim.policy.loading import load_policy
from handover_sim.sensing.observation import Action, Observation

from tests.policy import misbehaving


def _obs(t: float = 0.1) -> Observation:
    z = np.zeros(3)
    return Observation(time_s=t, position_m=z, velocity_mps=z, reference_m=z, desired_velocity_mps=z, force_n=z,
                       load_n=2.0, hand_position_m=z, operational_mass_kg=np.eye(3))


def _guarded(name: str) -> GuardedPolicy:
    return make_guarded(getattr(misbehaving, name), ForceThrConfig())


def test_the_packages_own_policies_are_not_wrapped():
    assert type(make_guarded(ForceThr, ForceThrConfig())) is ForceThr
    assert isinstance(_guarded("Sleeps"), GuardedPolicy)


@pytest.mark.parametrize("name, call, match", [
    ("RaisesInReset", "reset", r"misbehaving:RaisesInReset: reset raised ValueError: cannot reset"),
    ("RaisesInStep", "step", r"step at t = 0\.100 s raised ZeroDivisionError: mid-trial"),
    ("ReturnsNone", "step", r"step at t = 0\.100 s returned None \(NoneType\); expected Action\(reference_m="),
    ("ReturnsTuple", "step", r"returned \(array.*\(tuple\); expected Action"),
    ("ReturnsTwoVector", "step", r"returned reference_m = array\(\[0\., 0\.\]\).*expected 3 finite numbers"),
    ("ReleaseNo", "step", r"returned release = 'no' \(str\); expected Action\(.*release=True or False\)"),
    ("RatesString", "rates_hz", r"rates_hz returned 'fast' \(str\); expected None or a tuple of positive rates"),
    ("ExitsOnHeavy", "reset", r"reset tried to end the process \(SystemExit: 3\)"),
])
def test_each_misbehaviour_is_a_policy_error(name, call, match):
    policy = _guarded(name)
    with pytest.raises(PolicyError, match=match):
        if call == "reset":
            policy.reset(2.0, _obs(0.0))
        elif call == "step":
            policy.reset(0.5, _obs(0.0))
            policy.step(_obs())
        else:
            policy.rates_hz()


def test_a_good_answer_passes_unchanged_and_a_list_reference_becomes_an_array():
    policy = _guarded("Sleeps")
    assert policy.rates_hz() == ForceThr().rates_hz()
    policy.policy.step = lambda obs: Action([0.1, 0.2, 0.3], np.bool_(True))
    action = policy.step(_obs())
    assert type(action.release) is bool and action.release
    assert np.array_equal(action.reference_m, [0.1, 0.2, 0.3]) and action.reference_m.dtype == float


def test_an_init_that_raises_is_a_config_error_naming_the_class():
    with pytest.raises(ConfigError, match=r"misbehaving:RaisesInInit: __init__ raised ValueError: no robot today"):
        load_policy("tests.policy.misbehaving:RaisesInInit")


@pytest.mark.parametrize("method, match", [
    ("tests.policy.misbehaving:RaisesInInit", "__init__ raised ValueError: no robot today"),
    ("tests.policy.misbehaving:RaisesInStep", "step at t = 0.051 s raised ZeroDivisionError: mid-trial"),
    (":", "field '--method': ':' is not a policy: give a registered name"),
])
def test_the_trial_command_gives_the_error_not_a_traceback(capsys, method, match):
    code = main(["trial", "--object", "toothbrush", "--participant", "X01", "--population", "pilot", "--method",
                 method, "--max-duration", "0.2"])
    err = capsys.readouterr().err
    assert code == 2 and match in err and "Traceback" not in err
