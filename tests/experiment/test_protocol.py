"""Experiment files → trial plans (experiment/protocol.py, experiment/plan.py): the paper's
balanced design, seeds, bad input."""

import textwrap
from collections import Counter

import numpy as np
import pytest

from handover_sim.errors import ConfigError
from handover_sim.experiment.plan import assign_objects, plan, trial_seed
from handover_sim.experiment.protocol import load_experiment, resolve_names


def _write(tmp_path, body: str, name: str = "exp.toml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(body))
    return path


BASE = """
name = "t"
population = "pilot"
participants = ["X01", "X02"]
objects = ["toothbrush", "mug"]
objects_per_participant = 2
participants_per_object = 2
methods = ["force_thr"]
master_seed = 3
"""


def test_paper_plan_is_the_papers_design():
    specs = plan(load_experiment("paper"))
    assert len(specs) == 360
    pairs = {(s.participant, s.object) for s in specs}
    per_object = Counter(o for _, o in pairs)
    per_participant = Counter(p for p, _ in pairs)
    assert len(per_object) == 30 and set(per_object.values()) == {4}
    assert len(per_participant) == 12 and set(per_participant.values()) == {10}
    # Every participant runs every method on each of their objects, in method blocks.
    for participant in per_participant:
        session = sorted((s for s in specs if s.participant == participant), key=lambda s: s.session_order)
        methods = [s.method for s in session]
        assert Counter(methods) == {"active_sensing": 10, "force_thr": 10, "weight_thr": 10}
        blocks = [methods[i * 10] for i in range(3)]
        assert all(methods[i] == blocks[i // 10] for i in range(30))
    assert len({s.trial_id for s in specs}) == 360
    assert [s.plan_index for s in specs] == list(range(360))


def test_orders_are_randomised_across_participants():
    specs = plan(load_experiment("paper"))
    first_methods = {s.method for s in specs if s.session_order == 0}
    assert len(first_methods) > 1


def test_plan_is_a_function_of_the_master_seed(tmp_path):
    a = plan(load_experiment("paper"))
    b = plan(load_experiment("paper"))
    assert [s.trial_id for s in a] == [s.trial_id for s in b]
    assert [s.seed for s in a] == [s.seed for s in b]
    other = _write(tmp_path, open("experiments/paper.toml").read().replace("master_seed = 20251", "master_seed = 1"))
    c = plan(load_experiment(other))
    assert [s.trial_id for s in c] != [s.trial_id for s in a]


def test_trial_seed_depends_on_identity_only():
    assert trial_seed(5, "P01", "mug", "force_thr") == trial_seed(5, "P01", "mug", "force_thr")
    assert trial_seed(5, "P01", "mug", "force_thr") != trial_seed(5, "P01", "mug", "weight_thr")
    assert trial_seed(5, "P01", "mug", "force_thr") != trial_seed(6, "P01", "mug", "force_thr")


@pytest.mark.parametrize("n_p,n_o,k,m", [(12, 30, 10, 4), (4, 12, 12, 4), (5, 7, 7, 5), (6, 9, 3, 2)])
def test_assignment_meets_every_object_exactly_m_times(n_p, n_o, k, m):
    people = tuple(f"p{i}" for i in range(n_p))
    objects = tuple(f"o{i}" for i in range(n_o))
    result = assign_objects(people, objects, per_participant=k, per_object=m, rng=np.random.default_rng(0))
    assert all(len(set(v)) == k for v in result.values())
    counts = Counter(o for v in result.values() for o in v)
    assert set(counts.values()) == {m} and len(counts) == n_o


@pytest.mark.parametrize("edit,field", [
    (('objects = ["toothbrush", "mug"]', 'objects = ["toothbrush", "teapot"]'), "objects"),
    (('participants = ["X01", "X02"]', 'participants = ["X01", "P99"]'), "participants"),
    (('methods = ["force_thr"]', 'methods = ["magic_thr"]'), "methods"),
    (("objects_per_participant = 2", "objects_per_participant = 3"), "objects_per_participant"),
    (("participants_per_object = 2", "participants_per_object = 1"), "objects_per_participant"),
    (("master_seed = 3", "master_seed = -1"), "master_seed"),
])
def test_bad_experiment_names_file_and_field(tmp_path, edit, field):
    path = _write(tmp_path, BASE.replace(*edit))
    with pytest.raises(ConfigError) as info:
        config = load_experiment(path)
        plan(config, resolve_names(config))
    assert str(path) in str(info.value) and field in str(info.value)


def test_missing_experiment_lists_known_ones(tmp_path):
    with pytest.raises(ConfigError, match="known experiments: .*paper.*pilot"):
        load_experiment(tmp_path / "nope.toml")


def test_unknown_field_is_rejected(tmp_path):
    with pytest.raises(ConfigError, match="unknown field"):
        load_experiment(_write(tmp_path, BASE + "\nspeed = 3\n"))
