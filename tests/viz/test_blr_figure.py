"""The model-example figure: synthetic generator and the written PNG."""

from __future__ import annotations

import numpy as np

from handover_sim.viz.blr_figure import CONTACTS, SENSING, plot_model_example, synthetic_panels
from handover_sim.policy.active_sensing.contact_model import BayesianContactModel


def test_synthetic_generator_matches_its_documentation():
    panels = synthetic_panels(np.random.default_rng(0), samples=400, noise_std_n=0.0)
    assert set(panels) == {(s, c) for s in SENSING for c in CONTACTS}
    u_passive, _ = panels["passive", "light touch"]
    assert u_passive.max() <= 0.0 and u_passive.min() >= -0.1
    u_active, f_touch = panels["active", "light touch"]
    assert u_active.min() < -0.05 and u_active.max() > 0.05
    np.testing.assert_array_equal(f_touch[u_active > 0], 0.0)  # a touch resists only u < 0
    np.testing.assert_allclose(f_touch[u_active < 0], -30.0 * u_active[u_active < 0])
    _, f_grasp = panels["active", "firm grasp"]
    np.testing.assert_allclose(f_grasp, -30.0 * u_active)  # a grasp resists both ways
    # Passive data of touch and grasp are identical without noise: indistinguishable.
    np.testing.assert_array_equal(panels["passive", "light touch"][1], panels["passive", "firm grasp"][1])


def test_passive_leaves_upward_segment_uncertain_active_resolves_it():
    panels = synthetic_panels(np.random.default_rng(1))
    sd = {}
    for key, (u, f) in panels.items():
        m = BayesianContactModel()
        for ui, fi in zip(u, f):
            m.add(ui, fi)
        sd[key] = np.sqrt(m.predict(0.1)[1])
    assert sd["passive", "firm grasp"] > 4.0  # prior-scale band at u = v_max
    assert sd["active", "firm grasp"] < 0.1


def test_figure_is_written(tmp_path):
    import matplotlib.image

    out = plot_model_example(synthetic_panels(np.random.default_rng(0)), tmp_path / "sub" / "blr.png")
    image = matplotlib.image.imread(out)
    assert image.shape[0] > 500 and image.shape[1] > 800
    assert image[..., :3].std() > 0.05  # not blank


def test_simulated_panels_show_unilateral_touch_and_bilateral_grasp():
    from handover_sim.commands.figure import simulated_panels
    from handover_sim.policy.active_sensing.contact_model import BayesianContactModel

    panels = simulated_panels()

    def fit(u, f):
        model = BayesianContactModel(window=len(u))
        for ui, fi in zip(u, f):
            model.add(ui, fi)
        return model.mean

    for key, (u, f) in panels.items():
        assert len(u) == 200, key  # a full window
    grasp_up, grasp_down = fit(*panels["active", "firm grasp"])
    assert grasp_up < -5.0 and grasp_down < -5.0  # resists upward (f < 0) and downward (f > 0) motion
    touch_up, touch_down = fit(*panels["active", "light touch"])
    assert touch_down < -5.0 and touch_up > 0.0  # pushes back when lowered, never pulls down
    u, _ = panels["passive", "light touch"]
    assert (u < -0.01).sum() > 50  # the passive window holds the lowering move
