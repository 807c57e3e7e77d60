"""Active-sensing planner: choice after passive data, rollout = controller loop, and
predicted covariance vs the covariance really obtained in the closed loop."""

from __future__ import annotations

import numpy as np
import pytest

from handover_sim.robot.closed_loop import LoopGains, closed_loop_step
from handover_sim.policy.active_sensing.contact_model import BayesianContactModel
from handover_sim.robot.controller_config import ControllerConfig
from handover_sim.policy.active_sensing.planner import ProbePlanner, information_gain

GAINS = LoopGains.from_controller(ControllerConfig())
LAMBDA = np.array([[3.2, 0.3, -0.2], [0.3, 2.8, 0.4], [-0.2, 0.4, 3.5]])  # operational mass (kg)
Q0 = np.array([0.45, 0.05, 0.30])
V0 = np.array([0.004, -0.002, -0.03])
R0 = Q0 + np.array([0.0005, 0.0, -0.004])


def passive_model(rng: np.random.Generator, w_down: float = -25.0) -> BayesianContactModel:
    """A full window of downward-only motion against a hand that pushes back (touch from below)."""
    model = BayesianContactModel(window=200, noise_var=0.05, prior_cov=np.diag([2500.0, 2500.0]))
    for u in -rng.uniform(0.0, 0.1, 200):
        model.add(u, w_down * u + rng.normal(0.0, np.sqrt(0.05)))
    return model


def test_picks_upward_probe_after_downward_only_data():
    model = passive_model(np.random.default_rng(0))
    plan = ProbePlanner(gains=GAINS).plan(model, position=Q0, velocity=V0, reference=R0, operational_mass=LAMBDA)
    offset = plan.reference_target_m - Q0
    assert offset[2] > 0.0 and np.allclose(offset[:2], 0.0)
    assert plan.index >= 6  # the upper half of the 11 candidates
    up, down = plan.information_gain[6:], plan.information_gain[:5]
    assert up.min() > 1.0 > down.max()  # upward data shrinks the unknown segment's variance
    # The chosen one maximises the objective, and its covariance is mostly reduced in S₀₀.
    assert plan.objective[plan.index] == plan.objective.max()
    assert plan.predicted_cov[plan.index, 0, 0] < 0.05 * model.cov[0, 0]
    np.testing.assert_allclose(
        plan.information_gain, information_gain(model.cov, plan.predicted_cov), rtol=1e-9, atol=1e-12
    )


def test_regularisation_picks_smallest_move_when_nothing_is_to_learn():
    """A huge c_reg outweighs any information gain: the candidate at q wins."""
    model = passive_model(np.random.default_rng(1))
    planner = ProbePlanner(gains=GAINS, regularization_per_m=1e6)
    plan = planner.plan(model, position=Q0, velocity=V0, reference=R0, operational_mass=LAMBDA)
    assert plan.index == 5


def test_rollout_equals_step_by_step_closed_loop():
    model = passive_model(np.random.default_rng(2))
    planner = ProbePlanner(gains=GAINS)
    targets = np.tile(Q0, (11, 1))
    targets[:, 2] += planner.offsets_m
    inv_mass = np.linalg.inv(LAMBDA)
    mean = model.mean
    predicted = planner.rollout(mean, Q0, V0, R0, targets, inv_mass)

    def model_force(u):
        uz = u[..., 2]
        return np.stack([0 * uz, 0 * uz, np.where(uz > 0, mean[0], mean[1]) * uz], axis=-1)

    r, q, v = (np.tile(x, (11, 1)) for x in (R0, Q0, V0))
    stepped = []
    for j in range(1, planner.n_steps + 1):
        r, q, v, u = closed_loop_step(r, q, v, targets, model_force, inv_mass, GAINS)
        if j % planner.steps_per_sample == 0:
            stepped.append(u)
    assert predicted.shape == (50, 11, 3)
    np.testing.assert_allclose(predicted, np.array(stepped), rtol=0, atol=1e-12)


def fitted_model(rng: np.random.Generator, human: tuple[float, float], upward_share: float) -> BayesianContactModel:
    """A full window of probing a piecewise-linear human, a share of it upward."""
    model = BayesianContactModel(window=200, noise_var=0.05, prior_cov=np.diag([2500.0, 2500.0]))
    u = rng.uniform(0.0, 0.1, 200) * np.where(rng.random(200) < upward_share, 1.0, -1.0)
    for ui in u:
        model.add(ui, (human[0] if ui > 0 else human[1]) * ui + rng.normal(0.0, np.sqrt(0.05)))
    return model


@pytest.mark.parametrize(
    "human, upward_share",
    [
        ((0.0, -25.0), 0.0),  # touch from below, downward-only data: the upward probe is chosen
        ((-40.0, -25.0), 0.1),  # firm grasp, a little upward data already
        ((-80.0, -60.0), 0.3),  # stiff firm grasp
        ((-40.0, -25.0), 0.9),  # mostly upward data: a downward probe is chosen
    ],
)
def test_predicted_covariance_matches_executed_closed_loop(human, upward_share):
    """Execute the chosen r_d through the same closed loop, with the real force coming
    from a synthetic piecewise-linear human f_z = h₊ReLU(u) − h₋ReLU(−u) (+ sensor noise
    in what the model is fed), the contact model fed (u_z, f_z) at 200 Hz: the covariance
    obtained after T = 0.25 s matches the planner's prediction within 5 %. The model was
    fitted to this human, as the planner assumes (it predicts with the model's mean)."""
    rng = np.random.default_rng(5)
    model = fitted_model(rng, human, upward_share)
    planner = ProbePlanner(gains=GAINS)
    plan = planner.plan(model, position=Q0, velocity=V0, reference=R0, operational_mass=LAMBDA)
    inv_mass = np.linalg.inv(LAMBDA)
    h_up, h_down = human

    def human_force(u):
        return np.array([0.0, 0.0, (h_up if u[2] > 0 else h_down) * u[2]])

    executed = model.copy()
    r, q, v = R0.copy(), Q0.copy(), V0.copy()
    for j in range(1, planner.n_steps + 1):
        r, q, v, u = closed_loop_step(r, q, v, plan.reference_target_m, human_force, inv_mass, GAINS)
        if j % planner.steps_per_sample == 0:
            executed.add(u[2], human_force(u)[2] + rng.normal(0.0, np.sqrt(0.05)))
    predicted = plan.predicted_cov[plan.index]
    for i in (0, 1):
        assert executed.cov[i, i] == pytest.approx(predicted[i, i], rel=0.05)
    assert np.linalg.det(executed.cov) == pytest.approx(np.linalg.det(predicted), rel=0.05)
    # Not trivially equal: the probe changes the covariance well beyond 5 %.
    gain = plan.information_gain[plan.index]
    assert gain > 0.1, gain
    probe_up = plan.reference_target_m[2] > Q0[2]
    assert probe_up == (upward_share < 0.5)


def test_prediction_degrades_when_the_model_mean_is_wrong():
    """Documented limitation (paper: the model is 'sufficiently accurate'): with upward
    data missing, the model predicts no upward resistance; a firm grasp slows the probe,
    u stays saturated longer, and the obtained S₀₀ is well below the prediction."""
    rng = np.random.default_rng(5)
    model = fitted_model(rng, (-40.0, -25.0), 0.0)
    planner = ProbePlanner(gains=GAINS)
    plan = planner.plan(model, position=Q0, velocity=V0, reference=R0, operational_mass=LAMBDA)
    inv_mass = np.linalg.inv(LAMBDA)
    executed = model.copy()
    r, q, v = R0.copy(), Q0.copy(), V0.copy()
    force = lambda u: np.array([0.0, 0.0, (-40.0 if u[2] > 0 else -25.0) * u[2]])  # noqa: E731
    for j in range(1, planner.n_steps + 1):
        r, q, v, u = closed_loop_step(r, q, v, plan.reference_target_m, force, inv_mass, GAINS)
        if j % planner.steps_per_sample == 0:
            executed.add(u[2], force(u)[2])
    assert executed.cov[0, 0] < 0.8 * plan.predicted_cov[plan.index, 0, 0]


def test_bad_planner_settings_raise():
    with pytest.raises(ValueError):
        ProbePlanner(gains=GAINS, horizon_s=0.2505)
    with pytest.raises(ValueError):
        ProbePlanner(gains=GAINS, sample_rate_hz=300.0)
