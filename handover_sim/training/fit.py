"""``handover-sim train``: fit a learned release method's classifier on a dataset.

    dataset (trials of the method's collection policy: hold for learned_passive, probe
    for learned_active) ─► examples per (window, feature set) ─► grouped
    cross-validation over windows × feature sets × regularisation (GroupKFold by
    participant; the mean held-out log-loss decides) ─► held-out probabilities of the
    chosen model ─► the release threshold with the best replayed success ─► the model
    refitted on every example ─► a JSON model file (`handover_sim.policy.learned.model`)

With ``closed_loop`` (an experiment file on training draws, ``--closed-loop
experiments/train_select.toml``), the refitted model then runs *as the method's
policy* in real trials of that experiment at every point of a small grid — release
thresholds around the replay's choice × minimum contact ages — and the point with the
best success (ties: the shortest minimum contact age, then the threshold nearest the
replay's, then the lower) becomes the file's threshold and minimum contact age
(`select_closed_loop`). The trials are deterministic from their seeds, so the choice is
too, with any number of workers.

Replayed success: for each trial, the first decision step whose held-out probability
reaches the threshold is where the policy would release; the trial succeeds if the
label there (firm at the fingers' opening) holds, and fails if it does not or if no
step reaches the threshold. A collection policy moves the robot exactly as its method
does before the release (same reach, hold or probing, same seed → same person), so
this is the method's own closed loop on the training draws, up to what happens after
the fingers open (a drop). Training needs scikit-learn (extra ``train``); the model
file needs numpy only. Everything is deterministic: the same data and seed give the
same file, byte for byte.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from handover_sim.dataset.collect import is_study, participants_file
from handover_sim.dataset.folder import fingerprint, load_steps, load_trials
from handover_sim.errors import ConfigError
from handover_sim.experiment.store import atomic_write
from handover_sim.policy.learned.features import FEATURE_SETS, SAMPLE_RATE_HZ
from handover_sim.policy.learned.model import FORMAT, ReleaseModel
from handover_sim.training.examples import DECISION_RATE_HZ, OPENING_S, STEP_INPUTS, Examples, build_examples

__all__ = ["COLLECTOR_OF", "choose_closed_loop", "closed_loop_grid", "select_closed_loop", "train"]

#: Which collection policy's trials each learned method learns from.
COLLECTOR_OF = {"learned_passive": "hold", "learned_active": "probe"}
#: Candidate windows (s): from a quarter of the contact model's 1 s window to all of it.
WINDOWS_S = (0.25, 0.5, 1.0)
#: Candidate inverse regularisation strengths of the logistic model.
C_VALUES = (0.1, 1.0, 10.0)
#: Folds of the participant-grouped cross-validation.
N_FOLDS = 4
#: Release thresholds the replay tries (probabilities).
THRESHOLDS = tuple(round(x, 3) for x in (*np.arange(0.30, 0.96, 0.025), 0.97, 0.98, 0.99))
#: Closed-loop grid, thresholds: the replay's choice and these offsets from it (clipped to
#: [CLOSED_LOOP_MIN, CLOSED_LOOP_MAX]). Not from the paper: the replay is a good first guess
#: (its curve is flat within ±0.05 on the training draw), and the closed loop decides
#: between its neighbours at the cost of one trial set per value.
CLOSED_LOOP_OFFSETS = (-0.10, -0.05, 0.0, 0.05)
CLOSED_LOOP_MIN, CLOSED_LOOP_MAX = 0.05, 0.98
#: Closed-loop grid, minimum contact ages as fractions of the model's window: none, a
#: quarter and half a window of contact samples before a release may fire. Not from the
#: paper: right after the first contact the window still holds mostly free-motion
#: samples, and a classifier that bets on the grasp a first touch usually becomes can
#: fire on a touch; the closed loop decides whether waiting pays.
CLOSED_LOOP_AGE_FRACTIONS = (0.0, 0.25, 0.5)


def _fit(x: np.ndarray, y: np.ndarray, c: float, seed: int):
    from sklearn.linear_model import LogisticRegression

    mean, scale = x.mean(axis=0), x.std(axis=0)
    scale = np.where(scale > 0, scale, 1.0)
    model = LogisticRegression(C=c, max_iter=2000, random_state=seed).fit((x - mean) / scale, y)
    return mean, scale, model


def _predict(fitted, x: np.ndarray) -> np.ndarray:
    mean, scale, model = fitted
    return model.predict_proba((x - mean) / scale)[:, 1]


def _folds(examples: Examples, seed: int):
    from sklearn.model_selection import GroupKFold

    groups = examples.groups
    n = min(N_FOLDS, len(set(groups)))
    if n < 2:
        raise ConfigError(f"needs examples of at least 2 participants for grouped cross-validation, got {n}",
                          field="--data")
    # Participants are dealt to folds in an order drawn from the seed.
    order = {p: i for i, p in enumerate(np.random.default_rng(seed).permutation(sorted(set(groups))))}
    return list(GroupKFold(n_splits=n).split(examples.x, examples.y, [order[g] for g in groups]))


def _cross_validate(examples: Examples, c: float, seed: int, folds) -> tuple[float, float, np.ndarray]:
    from sklearn.metrics import log_loss, roc_auc_score

    held_out = np.zeros(len(examples))
    for train_idx, test_idx in folds:
        if len(set(examples.y[train_idx])) < 2:
            held_out[test_idx] = examples.y[train_idx].mean()
            continue
        held_out[test_idx] = _predict(_fit(examples.x[train_idx], examples.y[train_idx], c, seed),
                                      examples.x[test_idx])
    loss = float(log_loss(examples.y, held_out, labels=[False, True]))
    auc = float(roc_auc_score(examples.y, held_out)) if len(set(examples.y)) > 1 else float("nan")
    return loss, auc, held_out


def replay_success(examples: Examples, probability: np.ndarray, threshold: float, trials: list[str]) -> float:
    """The share of `trials` whose first decision with p ≥ threshold meets a firm label."""
    fired = probability >= threshold
    wins = 0
    for trial in trials:
        idx = np.flatnonzero((examples.trial == trial) & fired)
        wins += bool(len(idx) and examples.y[idx[np.argmin(examples.time_s[idx])]])
    return wins / len(trials)


def _choose_threshold(examples: Examples, probability: np.ndarray, trials: list[str]) -> tuple[float, list]:
    curve = [[t, round(replay_success(examples, probability, t, trials), 4)] for t in THRESHOLDS]
    best = max(s for _, s in curve)
    tied = [t for t, s in curve if s == best]
    return tied[len(tied) // 2], curve  # the middle of the best thresholds


def closed_loop_grid(threshold: float, window_s: float) -> list[tuple[float, float]]:
    """The (threshold, minimum contact age s) points the closed loop tries."""
    thresholds = sorted({round(min(max(threshold + d, CLOSED_LOOP_MIN), CLOSED_LOOP_MAX), 3)
                         for d in CLOSED_LOOP_OFFSETS})
    ages = sorted({round(f * window_s, 3) for f in CLOSED_LOOP_AGE_FRACTIONS})
    return [(t, a) for a in ages for t in thresholds]


def choose_closed_loop(points: list[dict[str, Any]], replay_threshold: float) -> dict[str, Any]:
    """The best point by success; ties: the shortest minimum contact age (the least
    change to the classifier), then the threshold nearest the replay's, then the lower."""
    return min(points, key=lambda p: (-p["successes"], p["min_contact_age_s"],
                                      round(abs(p["threshold"] - replay_threshold), 6), p["threshold"]))


def _closed_loop_trial(item: tuple[int, Any]) -> tuple[int, str]:
    from handover_sim.trial.run import run_trial

    index, job = item
    return index, run_trial(job).outcome


def select_closed_loop(method: str, model_file: Path, replay_threshold: float, window_s: float,
                       experiment: str | Path, *, workers: int = 1, progress=None) -> dict[str, Any]:
    """Run `model_file` as `method`'s policy in `experiment`'s trials at every grid point;
    return the grid's outcomes and the chosen point (`choose_closed_loop`)."""
    from handover_sim.experiment.executors import make_executor
    from handover_sim.experiment.plan import ContentResolver, plan_jobs
    from handover_sim.experiment.protocol import load_experiment, resolve_names

    grid = closed_loop_grid(replay_threshold, window_s)
    jobs, config = [], None
    for point, (threshold, age) in enumerate(grid):
        config = load_experiment(experiment, {"methods": [method], f"policy.{method}.model_file": str(model_file),
                                              f"policy.{method}.release_threshold": threshold,
                                              f"policy.{method}.min_contact_age_s": age})
        names = resolve_names(config)
        population = names.at(config.population)
        for held_out in ("study", "pilot"):  # the test set, and the draw the paper tunes on
            if participants_file(population).resolve() == participants_file(held_out).resolve():
                raise ConfigError(f"runs on the {held_out} draw: select on training draws only", file=experiment,
                                  field="population")
        jobs += [(point, job) for job in plan_jobs(config, names, resolver=ContentResolver())]
    outcomes: list[list[str]] = [[] for _ in grid]
    items = list(enumerate(jobs))
    for index, outcome in make_executor("local", workers).map_unordered(_closed_loop_trial,
                                                                         [(i, job) for i, (_, job) in items]):
        outcomes[items[index][1][0]].append(outcome)
        if progress:
            progress()
    points = [{"threshold": t, "min_contact_age_s": a, "trials": len(o), "successes": o.count("success"),
               "premature_release": o.count("premature_release"), "no_release": o.count("no_release")}
              for (t, a), o in zip(grid, outcomes)]
    chosen = choose_closed_loop(points, replay_threshold)
    return {"experiment": Path(experiment).name, "population": Path(config.population).name,
            "master_seed": config.master_seed, "max_duration_s": config.trial.max_duration_s,
            "trials_per_point": points[0]["trials"], "trials": sum(p["trials"] for p in points),
            "tie_break": "most successes; then the shortest minimum contact age, the threshold nearest the "
                         "replay's, the lower threshold",
            "grid": points, "chosen": {"threshold": chosen["threshold"],
                                       "min_contact_age_s": chosen["min_contact_age_s"]}}


def train(method: str, data: str | Path, out: str | Path, *, seed: int = 0, progress=None,
          closed_loop: str | Path | None = None, workers: int = 1, trial_progress=None) -> dict[str, Any]:
    """Fit `method`'s classifier on the dataset folder `data`; write the model file `out`
    (with `closed_loop`: its threshold and minimum contact age chosen in closed-loop
    trials of that experiment, on `workers` processes)."""
    from threadpoolctl import threadpool_limits

    # One BLAS thread: the fits are small (15 features), and on a shared machine a
    # second thread made each L-BFGS iteration ~50x slower.
    with threadpool_limits(1):
        return _train(method, data, out, seed=seed, progress=progress, closed_loop=closed_loop, workers=workers,
                      trial_progress=trial_progress)


def _train(method: str, data: str | Path, out: str | Path, *, seed: int, progress, closed_loop, workers,
           trial_progress) -> dict[str, Any]:
    if method not in COLLECTOR_OF:
        raise ConfigError(f"unknown learned method {method!r}; allowed: {', '.join(COLLECTOR_OF)}", field="METHOD")
    collector = COLLECTOR_OF[method]
    trials = load_trials(data)
    populations = sorted(set(trials["population"]))
    study = [p for p in populations if is_study(p)]
    if study:
        raise ConfigError(f"holds trials of the study draw ({study[0]}), the test set: train on training draws only",
                          file=data, field="--data")
    meta = Path(data) / "dataset.json"
    rate = json.loads(meta.read_text()).get("definition", {}).get("rate_hz", SAMPLE_RATE_HZ) if meta.is_file() \
        else SAMPLE_RATE_HZ
    if rate != SAMPLE_RATE_HZ:
        raise ConfigError(f"was recorded at {rate:g} Hz; the learned methods' windows are sampled at "
                          f"{SAMPLE_RATE_HZ:g} Hz: record it with --rate {SAMPLE_RATE_HZ:g}", file=data, field="--data")
    steps = load_steps(data)
    digest = fingerprint(trials, steps)
    mine = trials[trials["method"] == collector]
    if mine.empty:
        raise ConfigError(f"holds no trials of the '{collector}' collection policy, which {method} learns from; "
                          f"record them with handover-sim dataset ... --collect {collector}", file=data, field="--data")
    steps = steps.loc[:, list(STEP_INPUTS)]
    trial_ids = list(mine["trial_id"])
    candidates, best = [], None
    for window in WINDOWS_S:
        # The "force" set is the first columns of "force_motion": built once per window.
        every = build_examples(mine, steps, collector=collector, window_s=window, feature_set="force_motion")
        for feature_set in FEATURE_SETS:
            k = len(FEATURE_SETS[feature_set])
            examples = Examples(every.x[:, :k], every.y, every.groups, every.trial, every.time_s)
            if len(set(examples.y)) < 2:
                raise ConfigError(f"needs firm and not-firm examples; its {len(examples)} decision steps are all "
                                  f"{bool(examples.y[0]) if len(examples) else 'absent'}", file=data, field="--data")
            folds = _folds(examples, seed)
            for c in C_VALUES:
                loss, auc, held_out = _cross_validate(examples, c, seed, folds)
                candidates.append({"window_s": window, "feature_set": feature_set, "C": c,
                                   "log_loss": round(loss, 5), "roc_auc": round(auc, 5)})
                if best is None or loss < best[0]:
                    best = (loss, window, feature_set, c, examples, held_out)
                if progress:
                    progress()
    _, window, feature_set, c, examples, held_out = best
    threshold, curve = _choose_threshold(examples, held_out, trial_ids)
    mean, scale, fitted = _fit(examples.x, examples.y, c, seed)
    model = ReleaseModel(feature_set=feature_set, window_s=window, mean=tuple(map(float, mean)),
                         scale=tuple(map(float, scale)), coef=tuple(map(float, fitted.coef_[0])),
                         intercept=float(fitted.intercept_[0]), threshold=threshold,
                         horizon_s=float(np.round(examples_horizon(mine), 6)))
    content = {
        "format": FORMAT,
        "method": method,
        "model": model.to_table(),
        "training": {
            "data": Path(data).name, "data_fingerprint": digest, "seed": seed, "collector": collector,
            "populations": [Path(p).name for p in populations], "participants": int(mine["participant"].nunique()),
            "trials": len(mine), "examples": len(examples), "firm_examples": int(examples.y.sum()),
            "target": f"firm_now at the decision + {model.horizon_s:g} s (the gripper latency + "
                      f"{OPENING_S:g} s of opening): the label at the fingers' opening",
            "decision_rate_hz": DECISION_RATE_HZ,
            "selection": f"GroupKFold({N_FOLDS}) by participant, mean held-out log-loss over windows x feature "
                         "sets x C; threshold: best replayed success of the held-out probabilities (middle of ties)",
            "candidates": candidates,
            "threshold_curve": curve,
        },
    }
    if closed_loop is not None:
        import tempfile
        from dataclasses import replace

        with tempfile.TemporaryDirectory(prefix="handover-sim-train-") as tmp:
            provisional = Path(tmp) / "model.json"
            provisional.write_text(json.dumps(content, indent=1) + "\n")
            selection = select_closed_loop(method, provisional, threshold, window, closed_loop, workers=workers,
                                           progress=trial_progress)
        model = replace(model, threshold=selection["chosen"]["threshold"],
                        min_contact_age_s=selection["chosen"]["min_contact_age_s"])
        content["model"] = model.to_table()
        info = content["training"]
        info["replay_threshold"] = threshold
        info["selection"] += ("; then threshold and minimum contact age by closed-loop success of the model as the "
                              "method's policy in the trials of the closed_loop experiment (training draws)")
        info["closed_loop"] = selection
    text = json.dumps(content, indent=1) + "\n"
    atomic_write(Path(out), lambda handle: handle.write(text.encode()))
    return content


def examples_horizon(trials: pd.DataFrame) -> float:
    """The look-ahead of the trials (one value: a dataset has one gripper latency)."""
    from handover_sim.training.examples import horizon_s

    values = {round(horizon_s(row), 6) for _, row in trials.iterrows()}
    if len(values) != 1:
        raise ConfigError(f"mixes gripper latencies (look-aheads {sorted(values)} s); train on one", field="--data")
    return values.pop()
