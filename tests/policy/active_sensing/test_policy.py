"""ActiveSensing in a synthetic closed loop: firm grasp released, touch from below held."""

from __future__ import annotations

import numpy as np

from handover_sim.sensing.observation import Observation
from handover_sim.policy import ActiveSensing, ActiveSensingConfig, load_policy

from policy.world import Q0, firm_grasp, observation, run, touch_from_below

# The hand holds the object where it is; the camera sees it 1 cm lower, so reaching for
# p presses the object into the hand and makes contact.
HAND = Q0 + np.array([0.0, 0.0, -0.01])


def test_releases_on_firm_grasp_after_probing():
    policy = load_policy("active_sensing")
    t_release, actions = run(policy, firm_grasp(Q0[2]), hand_m=HAND, seconds=6.0)
    assert t_release is not None and t_release < 1.0, t_release
    d = policy.diagnostics()
    assert d.released and d.firmness.firm
    # Reaching only pushes down; the release needed an upward probe first.
    assert max(a.reference_m[2] for a in actions) > Q0[2] + 0.005
    w = d.model_mean
    assert w[0] < -15.0 and w[1] < -15.0  # both segments resist


def test_holds_on_touch_from_below():
    policy = load_policy("active_sensing")
    t_release, actions = run(policy, touch_from_below(Q0[2]), hand_m=HAND, seconds=6.0)
    assert t_release is None
    d = policy.diagnostics()
    assert not d.firmness.firm
    assert d.firmness.targets[1].feasible  # it pushes up …
    assert not d.firmness.targets[2].feasible  # … but cannot pull down
    assert max(a.reference_m[2] for a in actions) > Q0[2] + 0.005  # although probed upward


def test_component_rates_on_simulated_time():
    """Model 200 Hz, firmness 50 Hz, planner 10 Hz while in contact; vision reach otherwise."""
    policy = ActiveSensing(ActiveSensingConfig())
    calls = {"plan": 0, "firm": 0}
    real_plan = policy.planner.plan

    def counting_plan(*args, **kwargs):
        calls["plan"] += 1
        return real_plan(*args, **kwargs)

    policy.planner.plan = counting_plan
    policy.reset(5.0, observation(0.0, np.zeros(3)))
    touching = np.array([0.0, 0.0, 0.6])  # ‖f‖ = 0.6 N ≥ 0.5 N: contact
    windows = []
    for k in range(1000):
        policy.step(observation(k * 1e-3, touching, u=np.array([0.0, 0.0, -0.01])))
        windows.append(len(policy.model))
    assert windows[-1] == 200 and windows[4] == 1 and windows[5] == 2  # a sample every 5th step
    assert calls["plan"] == 10
    # No contact: r_d = p, no planning.
    p = Q0 + np.array([0.1, 0.0, 0.0])
    action = policy.step(observation(1.0, np.array([0.3, 0.0, 0.0]), p=p))
    np.testing.assert_allclose(action.reference_m, p)
    assert calls["plan"] == 10


def test_clear_window_on_contact_option():
    policy = ActiveSensing(ActiveSensingConfig(clear_window_on_contact=True))
    policy.reset(5.0, observation(0.0, np.zeros(3)))
    for k in range(100):
        policy.step(observation(k * 1e-3, np.zeros(3)))
    assert len(policy.model) == 20
    policy.step(observation(0.1, np.array([0.0, 0.0, 1.0])))
    assert len(policy.model) == 1


def test_release_is_latched():
    policy = ActiveSensing(ActiveSensingConfig())
    policy.reset(5.0, observation(0.0, np.zeros(3)))
    rng = np.random.default_rng(0)
    # Feed a firmly resisting model directly, then step: the first firmness tick releases.
    for u in rng.uniform(-0.1, 0.1, 200):
        policy.model.add(u, -60.0 * u)
    assert policy.step(observation(0.0, np.zeros(3))).release
    assert policy.step(observation(0.001, np.zeros(3))).release


def test_observation_fields_unchanged():
    """The policy relies on these Observation fields (filled by the robot side)."""
    assert set(Observation.__dataclass_fields__) >= {
        "time_s", "position_m", "velocity_mps", "reference_m", "desired_velocity_mps",
        "force_n", "load_n", "hand_position_m", "operational_mass_kg",
    }


def test_cvxpy_solver_gives_the_same_handover():
    """The Clarabel reference in the loop releases at the same step as the closed form."""
    import dataclasses

    fast = load_policy("active_sensing")
    ref = ActiveSensing(dataclasses.replace(fast.config, firmness_solver="cvxpy"))
    t_fast, _ = run(fast, firm_grasp(Q0[2]), hand_m=HAND, seconds=2.0)
    t_ref, _ = run(ref, firm_grasp(Q0[2]), hand_m=HAND, seconds=2.0)
    assert t_fast is not None and t_ref == t_fast
