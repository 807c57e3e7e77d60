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
    specs = [s for s in plan(load_experiment("paper")) if not s.diagnostic]
    assert len(specs) == 600  # the paper's 360 and the two learned baselines' 240
    pairs = {(s.participant, s.object) for s in specs}
    per_object = Counter(o for _, o in pairs)
    per_participant = Counter(p for p, _ in pairs)
    assert len(per_object) == 30 and set(per_object.values()) == {4}
    assert len(per_participant) == 12 and set(per_participant.values()) == {10}
    # Every participant runs every method on each of their objects, in method blocks.
    for participant in per_participant:
        session = sorted((s for s in specs if s.participant == participant), key=lambda s: s.session_order)
        methods = [s.method for s in session]
        assert Counter(methods) == {"active_sensing": 10, "force_thr": 10, "weight_thr": 10, "learned_passive": 10,
                                    "learned_active": 10}
        blocks = [methods[i * 10] for i in range(5)]
        assert all(methods[i] == blocks[i // 10] for i in range(50))
    assert len({s.trial_id for s in specs}) == 600
    assert [s.plan_index for s in specs] == list(range(600))


def test_orders_are_randomised_across_participants():
    specs = [s for s in plan(load_experiment("paper")) if not s.diagnostic]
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


def _without_diagnostics(tmp_path, text: str):
    return load_experiment(_write(tmp_path, text.replace('diagnostics = ["oracle"]', ""), name="bare.toml"))


def test_diagnostics_change_no_method_trial_and_meet_each_method_trials_draw(tmp_path):
    paper = open("experiments/paper.toml").read()
    assert 'diagnostics = ["oracle"]' in paper and 'pairing = "independent"' in paper
    bare = plan(_without_diagnostics(tmp_path, paper))
    specs = plan(load_experiment("paper"))
    methods, oracle = specs[:600], specs[600:]  # the five methods' 600 trials, then the oracle's
    fields = ("trial_id", "participant", "object", "method", "session_order", "plan_index", "seed", "diagnostic")
    assert [tuple(getattr(s, f) for f in fields) for s in methods] == [tuple(getattr(s, f) for f in fields) for s in bare]
    # independent pairing: one oracle trial per method trial, under that trial's seed
    assert len(oracle) == 600 and all(s.diagnostic and s.method == "oracle" for s in oracle)
    by_id = {s.trial_id: s for s in methods}
    for s in oracle:
        cell, paired_with = s.trial_id.split("@")
        twin = by_id[cell.rsplit("/", 1)[0] + "/" + paired_with]
        assert (s.seed, s.participant, s.object) == (twin.seed, twin.participant, twin.object)
    assert [s.plan_index for s in specs] == list(range(1200))
    sessions = Counter((s.participant, s.session_order) for s in specs)
    assert set(sessions.values()) == {1}  # session positions stay unique, the oracle's after the methods'


def test_common_pairing_runs_one_diagnostic_trial_per_cell(tmp_path):
    two = BASE.replace('methods = ["force_thr"]', 'methods = ["force_thr", "weight_thr"]')
    specs = plan(load_experiment(_write(tmp_path, two + 'diagnostics = ["oracle"]\npairing = "common"\n')))
    oracle = [s for s in specs if s.diagnostic]
    assert sorted(s.trial_id for s in oracle) == ["X01/mug/oracle", "X01/toothbrush/oracle", "X02/mug/oracle",
                                                  "X02/toothbrush/oracle"]
    seeds = {(s.participant, s.object): s.seed for s in specs if not s.diagnostic}
    assert all(s.seed == seeds[(s.participant, s.object)] for s in oracle)


@pytest.mark.parametrize("edit, words", [
    ('methods = ["force_thr", "oracle"]', "reads the ground truth"),
    ('methods = ["force_thr"]\ndiagnostics = ["force_thr"]', "`methods` lists too"),
    ('methods = ["force_thr"]\ndiagnostics = ["nope"]', "unknown policy"),
])
def test_a_diagnostic_is_not_a_compared_method(tmp_path, edit, words):
    path = _write(tmp_path, BASE.replace('methods = ["force_thr"]', edit))
    with pytest.raises(ConfigError, match=words) as err:
        config = load_experiment(path)
        resolve_names(config)
    assert err.value.field in ("methods", "diagnostics")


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


@pytest.mark.parametrize("edit,field", [
    (("", "[trial]\nstart_pose = 5\n"), "trial.start_pose"),
    (("", "trial = 5\n"), "trial"),
    (("", "[trial.start_pose]\ncenter_m = \"abc\"\n"), "trial.start_pose.center_m"),
    (("", "[trial.start_pose]\ncenter_m = [0.6, 0.0]\n"), "trial.start_pose.center_m"),
    (("", "[trial]\nmax_duration_s = nan\n"), "trial.max_duration_s"),
    (('name = "t"', 'name = ""'), "name"),
    (('name = "t"', "name = 5"), "name"),
    (("master_seed = 3", "master_seed = true"), "master_seed"),
    (('participants = ["X01", "X02"]', "participants = []"), "participants"),
    (('objects = ["toothbrush", "mug"]', "objects = []"), "objects"),
    (('methods = ["force_thr"]', 'methods = ["force_thr", "force_thr"]'), "methods"),
    (('methods = ["force_thr"]', "methods = []"), "methods"),
    (('population = "pilot"', 'population = ""'), "population"),
])
def test_bad_experiment_fields_are_refused_at_load(tmp_path, edit, field):
    body = BASE.replace(*edit) if edit[0] else BASE + edit[1]
    path = _write(tmp_path, body)
    with pytest.raises(ConfigError) as info:
        load_experiment(path)
    assert info.value.file == str(path)
    assert info.value.field == field
    assert str(info.value).count(f"'{field}'") == 1


def test_unreachable_start_pose_is_refused_before_any_trial(tmp_path):
    path = _write(tmp_path, BASE + "\n[trial.start_pose]\ncenter_m = [3.0, 0.0, 0.42]\n")
    config = load_experiment(path)
    with pytest.raises(ConfigError, match="cannot reach") as info:
        resolve_names(config)
    assert info.value.field == "trial.start_pose" and info.value.file == str(path)


def test_partial_start_pose_table_keeps_the_default_half_extents(tmp_path):
    from handover_sim.robot.start_pose import StartPoseRange

    config = load_experiment(_write(tmp_path, BASE + "\n[trial.start_pose]\ncenter_m = [0.62, 0.0, 0.42]\n"))
    assert config.trial.start_pose == StartPoseRange(center_m=(0.62, 0.0, 0.42))


def test_relative_paths_resolve_from_the_experiment_files_folder(tmp_path, monkeypatch):
    from handover_sim import paths

    folder = tmp_path / "study"
    folder.mkdir()
    (folder / "people.toml").write_text((paths.SCENARIOS / "pilot.toml").read_text())
    (folder / "fast.toml").write_text('method = "force_thr"\nrelease_force_n = 2.0\n')
    path = _write(folder, BASE.replace('population = "pilot"', 'population = "people.toml"')
                  .replace('methods = ["force_thr"]', 'methods = ["fast.toml", "weight_thr"]'))
    monkeypatch.chdir(tmp_path)  # not the file's folder
    config = load_experiment(path)
    specs = plan(config, resolve_names(config))
    assert {s.population for s in specs} == {str(folder / "people.toml")}
    assert {s.method for s in specs} == {str(folder / "fast.toml"), "weight_thr"}
    # ids and seeds use the names as written, so they do not depend on where the folder is
    assert {s.trial_id.split("/")[-1] for s in specs} == {"fast.toml", "weight_thr"}


def test_shipped_experiments_load_unchanged():
    for name in ("paper", "pilot", "regression", "smoke"):
        config = load_experiment(name)
        assert config.trial.start_pose.center_m == (0.65, 0.0, 0.42)
        assert len(set(config.methods)) == len(config.methods)
