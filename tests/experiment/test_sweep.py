"""Sweeps: parsing and point expansion, cohort redraws, and a tiny real sweep end to end
into one store (axis columns, resume after an interruption, refusals)."""

import importlib.util
import json
import signal
import subprocess
import sys
import textwrap
import time
import tomllib

import pandas as pd
import pytest

from handover_sim import paths
from handover_sim.cli import main
from handover_sim.config import read_toml
from handover_sim.errors import ConfigError
from handover_sim.experiment.executors import SerialExecutor
from handover_sim.experiment.store import RunFolder
from handover_sim.experiment.sweep import expand, load_sweep, prepare_points
from handover_sim.experiment.sweep_report import summarise_sweep
from handover_sim.experiment.sweep_run import run_sweep
from handover_sim.experiment.toml_text import dumps
from handover_sim.human.population import draw_participants, load_population, profiles_to_toml
from handover_sim.human.profile import load_participants
from handover_sim.trial.result import NONDETERMINISTIC_COLUMNS

TINY = """
name = "tiny"
population = "pilot"
participants = ["X01", "X02"]
objects = ["toothbrush", "drink_can"]
objects_per_participant = 1
participants_per_object = 1
methods = ["active_sensing", "force_thr"]
master_seed = 11

[trial]
max_duration_s = 4.0
"""


@pytest.fixture
def folder(tmp_path):
    (tmp_path / "tiny.toml").write_text(textwrap.dedent(TINY))
    return tmp_path


def _sweep(folder, text, name="s.toml"):
    path = folder / name
    path.write_text('name = "s"\nexperiment = "tiny.toml"\n' + textwrap.dedent(text))
    return path


# --------------------------------------------------------------------- parsing


def test_grid_varies_the_last_axis_fastest(folder):
    sweep = load_sweep(_sweep(folder, """
        [[axis]]
        key = "trial.max_duration_s"
        values = [2.0, 3.0]
        [[axis]]
        key = "master_seed"
        values = [1, 2, 3]
    """))
    points = expand(sweep)
    assert [p.id for p in points] == [f"p{i:03d}" for i in range(6)]
    assert [tuple(p.axes.values()) for p in points] == [(2.0, 1), (2.0, 2), (2.0, 3), (3.0, 1), (3.0, 2), (3.0, 3)]
    assert sweep.experiment == (folder / "tiny.toml").resolve()


def test_zip_pairs_the_axes(folder):
    sweep = load_sweep(_sweep(folder, """
        combine = "zip"
        [[axis]]
        key = "trial.max_duration_s"
        values = [2.0, 3.0]
        [[axis]]
        key = "master_seed"
        values = [5, 6]
    """))
    assert [dict(p.axes) for p in expand(sweep)] == [{"trial.max_duration_s": 2.0, "master_seed": 5},
                                                      {"trial.max_duration_s": 3.0, "master_seed": 6}]


def test_each_varies_one_axis_at_a_time_crossed_with_seeds(folder):
    sweep = load_sweep(_sweep(folder, """
        combine = "each"
        [[axis]]
        key = "trial.max_duration_s"
        values = [2.0, 3.0]
        [[axis]]
        key = "master_seed"
        values = [5]
        [[axis]]
        key = "cohort_seed"
        values = [1, 2]
        cross = true
    """))
    assert [dict(p.axes) for p in expand(sweep)] == [
        {"trial.max_duration_s": 2.0, "cohort_seed": 1}, {"trial.max_duration_s": 2.0, "cohort_seed": 2},
        {"trial.max_duration_s": 3.0, "cohort_seed": 1}, {"trial.max_duration_s": 3.0, "cohort_seed": 2},
        {"master_seed": 5, "cohort_seed": 1}, {"master_seed": 5, "cohort_seed": 2}]


AXIS = '[[axis]]\nkey = "trial.max_duration_s"\nvalues = [2.0, 3.0]\n'


@pytest.mark.parametrize("text, field, match", [
    ('[[axis]]\nkey = "trial.max_duration_s"\nvalues = []\n', "axis[0].values", "non-empty"),
    ('[[axis]]\nkey = "trial.max_duration_s"\nvalues = [2.0, 2.0]\n', "axis[0].values", "twice"),
    ('[[axis]]\nkey = "x"\nvalues = [1, "a"]\n', "axis[0].values", "all be numbers"),
    ('[[axis]]\nkey = "a..b"\nvalues = [1]\n', "axis[0].key", "dotted key"),
    ('[[axis]]\nkey = "x"\nvalues = [1]\nstep = 2\n', "axis[0]", "unknown field"),
    (AXIS + AXIS, "axis", "two axes"),
    ('combine = "zip"\n' + AXIS + '[[axis]]\nkey = "master_seed"\nvalues = [1]\n', "axis", "same length"),
    ('combine = "random"\n' + AXIS, "combine", "grid"),
    ('[[axis]]\nkey = "cohort_seed"\nvalues = [-1]\n', "axis[0].values", "non-negative"),
    ('[[axis]]\nkey = "population.lateral_push.force_n.centre.low"\nvalues = [1.0]\n', "cohort_seed", "seed"),
    ('cohort_seed = 3\n' + AXIS, "cohort_seed", "population"),
    ('[[axis]]\nkey = "cohort_seed"\nvalues = [1]\ncross = true\n', "axis", "each"),
    ('limit = 0\n' + AXIS, "limit", "positive"),
    ('bogus = 1\n' + AXIS, "bogus", "unknown field"),
    ('[set]\n"trial.max_duration_s" = 1.0\n' + AXIS, "set.trial.max_duration_s", "both an axis"),
    ('[set]\npopulation = "study"\n[[axis]]\nkey = "cohort_seed"\nvalues = [1]\n', "axis", "population"),
    ('population_model = "nope.toml"\n' + AXIS, "population_model", "file not found"),
    ("", "axis", "missing"),
    ('[[axis]]\nkey = "master_seed"\nvalues = [1, 1.0]\n', "axis[0].values", r"1\.0 twice \(the same as 1\)"),
    ('[[axis]]\nkey = "x"\nvalues = [[0, 1], [0.0, 1.0]]\n', "axis[0].values", "twice"),
    ('[set]\n"trial.max_duration_s" = 1.0\n[set.trial]\nmax_duration_s = 2.0\n[[axis]]\nkey = "master_seed"\n'
     'values = [1]\n', "set.trial.max_duration_s", r"gives 'trial.max_duration_s' twice .*1\.0 and 2\.0"),
])
def test_bad_sweep_files_are_refused_with_the_field(folder, text, field, match):
    path = folder / "bad.toml"
    path.write_text('name = "s"\nexperiment = "tiny.toml"\n' + text)
    with pytest.raises(ConfigError, match=match) as err:
        load_sweep(path)
    assert err.value.field == field and err.value.file == str(path)


def test_relative_paths_from_the_sweep_folder_then_the_project(folder):
    (folder / "model.toml").write_text((paths.SCENARIOS / "population.toml").read_text())
    here = load_sweep(_sweep(folder, 'population_model = "model.toml"\n' + AXIS))
    root = load_sweep(_sweep(folder, 'population_model = "scenarios/population.toml"\n' + AXIS))
    assert here.population_model == (folder / "model.toml").resolve()
    assert root.population_model == (paths.SCENARIOS / "population.toml").resolve()


def test_an_unknown_experiment_is_refused(folder):
    path = folder / "bad.toml"
    path.write_text('name = "s"\nexperiment = "no_such_experiment"\n' + AXIS)
    with pytest.raises(ConfigError, match="known experiments") as err:
        load_sweep(path)
    assert err.value.field == "experiment"


def test_a_bad_point_fails_before_any_trial(folder, tmp_path):
    path = _sweep(folder, """
        [[axis]]
        key = "trial.max_duration_s"
        values = [2.0, -1.0]
    """)
    with pytest.raises(ConfigError, match=r"must be a number of seconds in \[0.01, 600\], got -1.0") as err:
        run_sweep(path, tmp_path / "out", workers=1, progress=False)
    assert err.value.entry.startswith("point p001") and err.value.field == "trial.max_duration_s"
    assert not RunFolder(tmp_path / "out").trials_path.exists()


def test_an_unknown_set_key_names_the_point(folder, tmp_path):
    path = _sweep(folder, '[[axis]]\nkey = "trial.max_duraton_s"\nvalues = [2.0]\n')
    with pytest.raises(ConfigError, match="max_duraton_s") as err:
        prepare_points(load_sweep(path), tmp_path / "out")
    assert err.value.entry.startswith("point p000") and err.value.file == str(path)


def test_toml_text_reads_back():
    for table in (read_toml(paths.SCENARIOS / "population.toml"), read_toml(paths.EXPERIMENTS / "paper.toml"),
                  {"a": {"b.c": [1, 2.5, "x", True], "d": {"e": []}}, "arr": [{"name": "n", "w": {"v": 1}}]}):
        assert tomllib.loads(dumps(table)) == table


# --------------------------------------------------------------------- cohorts


def test_cohort_redraw_is_reproducible_with_the_base_count_and_prefix(folder, tmp_path):
    sweep = load_sweep(_sweep(folder, '[[axis]]\nkey = "cohort_seed"\nvalues = [1, 2]\n'))
    first, second = prepare_points(sweep, tmp_path / "a"), prepare_points(sweep, tmp_path / "b")
    texts = [p.cohort_file.read_text() for p in first]
    assert texts == [p.cohort_file.read_text() for p in second]
    assert texts[0] != texts[1]
    for p, seed in zip(first, (1, 2)):
        assert p.cohort_file == tmp_path / "a" / "cohorts" / f"{p.point.id}.toml"
        assert p.config.population == str(p.cohort_file)
        assert list(load_participants(p.cohort_file)) == ["X01", "X02", "X03", "X04"]  # as pilot.toml
        drawn = draw_participants(load_population(), count=4, prefix="X", seed=seed)
        body = lambda text: text.split("\n\n", 1)[1]  # noqa: E731 (the header names the file)
        assert body(texts[seed - 1]) == body(profiles_to_toml(drawn, header="x"))
        assert {s.population for s in p.specs} == {str(p.cohort_file)}


def test_a_population_axis_draws_from_the_modified_model(folder, tmp_path):
    sweep = load_sweep(_sweep(folder, """
        cohort_seed = 4
        [[axis]]
        key = "population.exploration_style.direct.weight"
        values = [0.05, 5.0]
    """))
    few, many = prepare_points(sweep, tmp_path / "out")
    model = read_toml(tmp_path / "out" / "cohorts" / "p001-model.toml")
    assert [s["weight"] for s in model["exploration_style"]] == [5.0, 0.2, 0.2]  # from_below, from_side as in the model
    direct = [sum(p.exploration_style == "direct" for p in load_participants(pt.cohort_file).values())
              for pt in (few, many)]
    # quota of 4 people (largest remainder): 4 × 0.05 / 0.45 = 0.44 → none; 4 × 5.0 / 5.4 = 3.7 → 4
    assert direct == [0, 4]


def test_an_unknown_population_entry_is_refused(folder, tmp_path):
    sweep = load_sweep(_sweep(folder, 'cohort_seed = 1\n[[axis]]\nkey = "population.exploration_style.drect.weight"\n'
                                      'values = [1.0]\n'))
    with pytest.raises(ConfigError, match="no entry named 'drect'") as err:
        prepare_points(sweep, tmp_path / "out")
    assert err.value.entry.startswith("point p000")


# ---------------------------------------------------------- a real tiny sweep

TWO_POINTS = """
combine = "zip"
limit = 2
[[axis]]
key = "trial.max_duration_s"
values = [1.5, 2.5]
"""


def _comparable(table):
    return table.drop(columns=list(NONDETERMINISTIC_COLUMNS)).reset_index(drop=True)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    folder = tmp_path_factory.mktemp("sweep")
    (folder / "tiny.toml").write_text(textwrap.dedent(TINY))
    path = _sweep(folder, TWO_POINTS)
    table = run_sweep(path, folder / "out", workers=1, progress=False)
    return path, folder / "out", table


def test_all_points_go_into_one_store_with_their_axis_values(reference):
    _, out, table = reference
    assert len(table) == 4 and table["trial_id"].is_unique
    assert list(table["plan_index"]) == [0, 1, 2, 3]
    assert list(table["point"]) == ["p000", "p000", "p001", "p001"]
    assert list(table["axis.trial.max_duration_s"]) == [1.5, 1.5, 2.5, 2.5]
    assert all(t.startswith(f"{p}/") for t, p in zip(table["trial_id"], table["point"]))
    # the axis acted: no trial ran past its point's cap plus the settle time
    assert (table["sim_time_s"] <= table["axis.trial.max_duration_s"] + 1.0 + 1e-9).all()
    meta = json.loads((out / "sweep.json").read_text())
    assert [p["axes"] for p in meta["points"]] == [{"trial.max_duration_s": 1.5}, {"trial.max_duration_s": 2.5}]
    assert read_toml(out / "points" / "p001.toml")["trial"]["max_duration_s"] == 2.5


class _Interrupting:
    """Runs `n` trials, then stops as a Ctrl-C would."""

    def __init__(self, n):
        self.n = n

    def map_unordered(self, fn, items, **kwargs):
        for i, result in enumerate(SerialExecutor().map_unordered(fn, items)):
            if i == self.n:
                raise KeyboardInterrupt
            yield result


def test_an_interrupted_sweep_resumes_with_each_trial_once(reference, tmp_path):
    path, _, table = reference
    out = tmp_path / "out"
    with pytest.raises(KeyboardInterrupt):
        run_sweep(path, out, executor=_Interrupting(1), progress=False)
    assert len(RunFolder(out).load()) == 1
    partial = summarise_sweep(out)  # a report of a partial sweep shows what is there
    assert [p["trials"] for p in partial["points"]] == [1, 0] and partial["points"][1]["methods"] == {}
    with pytest.raises(ConfigError, match="--resume"):
        run_sweep(path, out, workers=1, progress=False)
    resumed = run_sweep(path, out, workers=1, resume=True, progress=False)
    assert resumed["trial_id"].is_unique and len(resumed) == 4
    pd.testing.assert_frame_equal(_comparable(resumed), _comparable(table))
    again = run_sweep(path, out, workers=1, resume=True, progress=False)  # nothing left to run
    pd.testing.assert_frame_equal(again, resumed)


@pytest.mark.slow
def test_a_killed_sweep_resumes_to_the_uninterrupted_table(reference, tmp_path):
    path, _, table = reference
    out = tmp_path / "killed"
    command = [sys.executable, "-m", "handover_sim.cli", "sweep", str(path), "--out", str(out), "--workers", "1",
               "--no-report"]
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    folder = RunFolder(out)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and process.poll() is None:
        if folder.trials_path.exists() and 1 <= len(folder.load()) < 4:
            break
        time.sleep(0.05)
    process.send_signal(signal.SIGKILL)
    process.wait()
    assert 1 <= len(folder.load()) < 4, "the sweep should have been killed midway"
    resumed = run_sweep(path, out, workers=2, resume=True, progress=False)
    assert resumed["trial_id"].is_unique and len(resumed) == 4
    pd.testing.assert_frame_equal(_comparable(resumed), _comparable(table))


def test_the_command_resumes_a_finished_sweep_and_prints_its_report(reference, capsys):
    path, out, table = reference
    assert main(["sweep", str(path), "--out", str(out), "--workers", "1", "--resume"]) == 0
    assert "## Ranking stability" in capsys.readouterr().out
    pd.testing.assert_frame_equal(RunFolder(out).load(), table)


def test_resume_refuses_a_changed_base_experiment(reference):
    path, out, table = reference
    changed = path.parent / "tiny.toml"
    original = changed.read_text()
    try:
        changed.write_text(original.replace("master_seed = 11", "master_seed = 12"))
        with pytest.raises(ConfigError, match="differs from the file") as err:
            run_sweep(path, out, workers=1, resume=True, progress=False)
        assert "p000.toml" in str(err.value)
    finally:
        changed.write_text(original)
    pd.testing.assert_frame_equal(RunFolder(out).load(), table)
    assert read_toml(out / "points" / "p000.toml")["master_seed"] == 11


def test_report_on_the_sweep_folder(reference, capsys):
    _, out, _ = reference
    assert main(["report", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert [p["axes"] for p in summary["points"]] == [{"trial.max_duration_s": 1.5}, {"trial.max_duration_s": 2.5}]
    for p in summary["points"]:
        assert set(p["methods"]) <= {"active_sensing", "force_thr"}
        for m in p["methods"].values():
            assert set(m) >= {"success_rate", "ci95", "n"} and len(m["ci95"]) == 2
    assert (out / "sweep_trial_max_duration_s.png").stat().st_size > 1000


@pytest.mark.skipif(importlib.util.find_spec("handover_sim.experiment.executors") is not None,
                    reason="the Ray executor is wired: its own tests cover it")
def test_ray_is_refused_clearly_until_wired(folder, tmp_path):
    path = _sweep(folder, AXIS)
    with pytest.raises(ConfigError, match="ray") as err:
        run_sweep(path, tmp_path / "out", executor="ray", progress=False)
    assert err.value.field == "executor"


def test_the_shipped_sweeps_parse():
    assert [dict(p.axes) for p in expand(load_sweep(paths.EXPERIMENTS / "demo_sweep.toml"))] == [
        {"robot.gripper_latency_s": a, "policy.force_thr.release_force_n": b} for a in (0.5, 1.0) for b in (1.0, 2.0)]
    points = expand(load_sweep(paths.EXPERIMENTS / "sensitivity.toml"))
    assert len(points) == 19 * 5 and {p.axes["cohort_seed"] for p in points} == {101, 102, 103, 104, 105}


def test_the_documented_example_parses(tmp_path):
    import handover_sim.experiment.sweep as module

    doc = module.__doc__
    example = doc[doc.index("    name = "):doc.index("\nArrays of tables")]
    path = tmp_path / "example.toml"
    path.write_text(textwrap.dedent(example))
    sweep = load_sweep(path)
    assert [a.key for a in sweep.axes] == ["policy.force_thr.release_force_n", "cohort_seed",
                                           "population.lateral_push.force_n.centre.low"]
    assert len(expand(sweep)) == 2 * 3 * 2


def test_resume_refuses_trials_run_with_an_edited_policy_file(tmp_path):
    """The stored rows' fingerprints are checked on resume: a policy file the sweep's
    experiment names by path, edited between two sessions, is named."""
    import shutil

    from handover_sim import paths

    shutil.copy(paths.policy_file("force_thr"), tmp_path / "ft.toml")
    (tmp_path / "tiny.toml").write_text(textwrap.dedent(TINY).replace('methods = ["active_sensing", "force_thr"]',
                                                                      'methods = ["ft.toml"]'))
    path = _sweep(tmp_path, 'limit = 1\n[[axis]]\nkey = "trial.max_duration_s"\nvalues = [3.0]\n')
    out = tmp_path / "out"
    table = run_sweep(path, out, workers=1, progress=False)
    assert len(table) == 1 and json.loads(table["settings"][0]) == {"trial": {"max_duration_s": 3.0}}
    policy = tmp_path / "ft.toml"
    policy.write_text(policy.read_text().replace("contact_threshold_n = 0.5", "contact_threshold_n = 0.8"))
    with pytest.raises(ConfigError, match="changed since") as err:
        run_sweep(path, out, workers=1, resume=True, progress=False)
    assert str(policy) in str(err.value)
