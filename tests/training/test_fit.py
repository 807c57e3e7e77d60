"""`handover-sim train`: deterministic byte for byte, honest about its data, and the
policy computes the probabilities it was trained on."""

from __future__ import annotations

import json

import numpy as np
import pyarrow as pa
import pytest

from handover_sim.dataset.folder import DatasetFolder
from handover_sim.dataset.recorder import STEP_COLUMNS
from handover_sim.errors import ConfigError
from handover_sim.paths import POLICIES
from handover_sim.policy.learned.features import ForceWindow
from handover_sim.policy.learned.model import load_model
from handover_sim.training.examples import build_examples
from handover_sim.training.fit import choose_closed_loop, closed_loop_grid, select_closed_loop, train


def _synthetic_dataset(out, *, population="scenarios/train_test.toml", seed=5):
    """4 participants × 3 hold trials of 4 s at 200 Hz: contact at 1 s, a firm grasp from
    a drawn time on (the person then lifts: f_z rises towards L), noisy forces."""
    rng = np.random.default_rng(seed)
    folder = DatasetFolder(out)
    folder.begin({"synthetic": seed}, resume=False, command=[])
    index = 0
    for p in range(4):
        for k in range(3):
            steps = np.arange(0, 4001, 5)
            t = steps / 1000.0
            firm_at = 1.3 + rng.uniform(0.0, 1.5)
            firm = t >= firm_at
            load = 5.0
            contact = t >= 1.0
            fz = np.where(contact, -0.8, 0.0) + np.where(firm, 0.6 * load * np.minimum(1, (t - firm_at) / 0.3), 0.0)
            fz = fz + rng.normal(0, 0.1, len(t))
            cols = {name: np.zeros(len(t)) for name in STEP_COLUMNS}
            cols |= {"step": steps, "time_s": t, "on_grid": np.ones(len(t), bool), "events": [""] * len(t),
                     "f_z_n": fz, "f_x_n": rng.normal(0, 0.1, len(t)), "load_n": np.full(len(t), load),
                     "firm_now": firm, "human_touch": contact, "behaviour": ["firm_grasp"] * len(t),
                     "phase": ["x"] * len(t), "released": np.zeros(len(t), bool),
                     "fingers_open": np.zeros(len(t), bool)}
            table = pa.table({name: pa.array(cols[name], type=kind) for name, kind in STEP_COLUMNS.items()})
            row = {"trial_id": f"S{p}/obj{k}/hold", "participant": f"S{p}", "object": f"obj{k}", "method": "hold",
                   "population": population, "plan_index": index, "seed": index, "outcome": "no_release",
                   "settings": "{}", "wall_time_s": rng.uniform()}
            folder.write(index, row, table)
            index += 1
    folder.finish(index)
    return out


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    return _synthetic_dataset(tmp_path_factory.mktemp("tiny") / "data")


def test_train_twice_gives_the_same_file_byte_for_byte(tiny, tmp_path):
    a, b, c = tmp_path / "a.json", tmp_path / "b.json", tmp_path / "c.json"
    train("learned_passive", tiny, a, seed=3)
    train("learned_passive", tiny, b, seed=3)
    assert a.read_bytes() == b.read_bytes()
    assert len(a.read_bytes()) < 100_000
    content = json.loads(a.read_text())
    info = content["training"]
    assert info["seed"] == 3 and len(info["data_fingerprint"]) == 64
    assert info["trials"] == 12 and info["participants"] == 4 and info["collector"] == "hold"
    # The choice is made: 3 windows × 2 feature sets × 3 C, each with its held-out score.
    assert len(info["candidates"]) == 18
    assert max(c["roc_auc"] for c in info["candidates"]) > 0.9
    model, _ = load_model(a)
    assert 0 < model.threshold < 1 and model.horizon_s == pytest.approx(0.76)
    # Another seed deals participants to other folds: the file records it.
    train("learned_passive", tiny, c, seed=4)
    assert json.loads(c.read_text())["training"]["seed"] == 4


def test_the_fingerprint_follows_the_data_not_the_wall_clock(tiny, tmp_path):
    again = _synthetic_dataset(tmp_path / "again")  # same data, other wall times
    other = _synthetic_dataset(tmp_path / "other", seed=6)
    prints = []
    for data in (tiny, again, other):
        out = tmp_path / f"{len(prints)}.json"
        train("learned_passive", data, out, seed=0)
        prints.append(json.loads(out.read_text())["training"]["data_fingerprint"])
    assert prints[0] == prints[1] != prints[2]


def test_the_study_draw_and_a_missing_collector_are_refused(tmp_path):
    study = _synthetic_dataset(tmp_path / "study", population="study")
    with pytest.raises(ConfigError, match="study draw") as err:
        train("learned_passive", study, tmp_path / "m.json")
    assert err.value.field == "--data"
    with pytest.raises(ConfigError, match="'probe'"):
        train("learned_active", _synthetic_dataset(tmp_path / "hold"), tmp_path / "m.json")
    slow = _synthetic_dataset(tmp_path / "slow")
    (slow / "dataset.json").write_text(json.dumps({"definition": {"rate_hz": 100.0}}))
    with pytest.raises(ConfigError, match="--rate 200"):
        train("learned_passive", slow, tmp_path / "m.json")


def test_the_window_a_policy_fills_gives_the_trained_features(tiny):
    """The examples' features are the ones ForceWindow computes from observations."""
    import pandas as pd

    from handover_sim.dataset.folder import load_steps, load_trials

    trials, steps = load_trials(tiny), load_steps(tiny)
    examples = build_examples(trials, steps, collector="hold", window_s=0.5, feature_set="force_motion")
    first = examples.trial[0]
    rows = steps[(steps.trial_id == first)].sort_values("step")
    window = ForceWindow(0.5)
    for r in rows.itertuples():
        window.add(r.time_s, (r.f_x_n, r.f_y_n, r.f_z_n), r.u_z_mps)
        if r.time_s == examples.time_s[0]:
            break
    np.testing.assert_allclose(window.features(5.0, "force_motion"), examples.x[0], rtol=0, atol=0)
    # The label is firm_now one horizon (0.76 s) later, not now.
    later = rows[rows.step == int(round(examples.time_s[0] * 1000)) + 760]
    assert bool(later.firm_now.iloc[0]) == bool(examples.y[0])
    assert isinstance(rows, pd.DataFrame)


def test_the_closed_loop_grid_surrounds_the_replays_threshold():
    grid = closed_loop_grid(0.9, 1.0)
    assert sorted({t for t, _ in grid}) == [0.8, 0.85, 0.9, 0.95]
    assert sorted({a for _, a in grid}) == [0.0, 0.25, 0.5]  # none, a quarter, half the window
    assert len(grid) == 12
    assert max(t for t, _ in closed_loop_grid(0.97, 0.5)) == 0.98  # clipped


def test_the_closed_loop_choice_takes_the_most_successes_then_the_documented_tie_break():
    def point(t, a, wins):
        return {"threshold": t, "min_contact_age_s": a, "successes": wins}

    points = [point(0.8, 0.0, 20), point(0.9, 0.25, 22), point(0.85, 0.5, 22), point(0.95, 0.25, 22)]
    # Most successes (22); of those the shortest age (0.25); then nearest the replay's 0.9.
    assert choose_closed_loop(points, 0.9) == points[1]
    assert choose_closed_loop(points, 0.96) == points[3]
    # Equally near: the lower threshold.
    assert choose_closed_loop([point(0.95, 0.0, 5), point(0.85, 0.0, 5)], 0.9)["threshold"] == 0.85


def test_closed_loop_selection_refuses_the_study_and_pilot_draws(tmp_path):
    for population in ("study", "pilot"):
        experiment = tmp_path / f"{population}.toml"
        experiment.write_text(f'''name = "x"\npopulation = "{population}"\nparticipants = "all"\n'''
                              '''objects = ["mug"]\nobjects_per_participant = 1\n'''
                              f'''participants_per_object = {4 if population == "pilot" else 12}\n'''
                              '''methods = ["learned_passive"]\nmaster_seed = 1\n''')
        with pytest.raises(ConfigError, match=f"{population} draw"):
            select_closed_loop("learned_passive", POLICIES / "learned_passive_model.json", 0.9, 1.0, experiment)


@pytest.mark.slow  # 2 × 12 closed-loop trials of up to 10 s simulated (~1 min on a shared 2-core machine)
def test_train_with_the_closed_loop_twice_gives_the_same_file_and_records_its_grid(tiny, tmp_path):
    """The whole `train --closed-loop` path is deterministic: the trials are seeded, the
    choice a pure function of their outcomes. One training participant × one object."""
    from handover_sim.paths import ROOT

    experiment = tmp_path / "select.toml"
    experiment.write_text(f'name = "select"\npopulation = "{ROOT / "scenarios/train_3001.toml"}"\n'
                          'participants = ["T01"]\nobjects = ["mug"]\nobjects_per_participant = 1\n'
                          'participants_per_object = 1\nmethods = ["learned_passive"]\nmaster_seed = 3002\n'
                          '[trial]\nmax_duration_s = 10.0\n')
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    train("learned_passive", tiny, a, seed=3, closed_loop=experiment, workers=2)
    train("learned_passive", tiny, b, seed=3, closed_loop=experiment, workers=1)
    assert a.read_bytes() == b.read_bytes()
    info = json.loads(a.read_text())["training"]
    loop = info["closed_loop"]
    assert loop["trials"] == 12 and loop["trials_per_point"] == 1 and loop["population"] == "train_3001.toml"
    model, _ = load_model(a)
    assert (model.threshold, model.min_contact_age_s) == (loop["chosen"]["threshold"],
                                                          loop["chosen"]["min_contact_age_s"])
    assert choose_closed_loop(loop["grid"], info["replay_threshold"]) == next(
        p for p in loop["grid"] if (p["threshold"], p["min_contact_age_s"]) == (model.threshold,
                                                                                 model.min_contact_age_s))
