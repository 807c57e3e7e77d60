"""Training examples from a dataset: one per decision step of each trial, the same
features a learned policy computes at that step, and the label it must predict.

The target. A release decided at t opens the fingers after the gripper's command
latency (0.75 s) and the time the fingers need to leave the object; the trial judges
the firm-grasp label *then* (`handover_sim.trial.outcome`). So the classifier learns
``firm_now`` at t + h, h = latency + ``OPENING_S``: the label its release would meet.
Not "firm now": a grasp that closes during the latency makes an early release a
success (the sweep's gripper-latency axis shows how much this matters to force_thr),
and a grasp that is firm now but loosens makes it a failure. Collection policies
never release, and until the fingers open a release changes nothing the person feels,
so the data's future rows are the counterfactual of a release at t. Decision steps
whose t + h lies past the trial's end (the person gave up or the cap) have no label
and are left out.
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np
import pandas as pd

from handover_sim.policy.learned.features import FEATURE_SETS, SAMPLE_RATE_HZ, ForceWindow, window_features
from handover_sim.robot.settings import RobotSettings

__all__ = ["DECISION_RATE_HZ", "Examples", "OPENING_S", "build_examples", "horizon_s", "STEP_INPUTS"]

#: The learned policies' release-check rate (Hz), the paper's firmness rate.
DECISION_RATE_HZ = 50.0
#: Fingers start to open → they have left the object (s): measured on the smoke
#: experiment's force_thr and active_sensing trials (gripper_open_time_s −
#: release_time_s − 0.75 s: 5–16 ms in the 8 that released); 10 ms, two grid rows.
OPENING_S = 0.010
#: The step columns the examples read.
STEP_INPUTS = ("trial_id", "participant", "method", "step", "time_s", "on_grid", "f_x_n", "f_y_n", "f_z_n",
               "u_z_mps", "load_n", "firm_now")


def horizon_s(trial_row: pd.Series) -> float:
    """Decision → fingers open for this trial (its gripper latency + OPENING_S)."""
    settings = json.loads(trial_row["settings"]) if isinstance(trial_row.get("settings"), str) else {}
    latency = settings.get("robot", {}).get("gripper_latency_s", RobotSettings().gripper_latency_s)
    return float(latency) + OPENING_S


@dataclass(frozen=True)
class Examples:
    """Decision steps of one feature set and window, with their labels."""

    #: Features (n × k), label (firm at the fingers' opening), participant, trial id, time (s).
    x: np.ndarray
    y: np.ndarray
    groups: np.ndarray
    trial: np.ndarray
    time_s: np.ndarray

    def __len__(self) -> int:
        return len(self.y)


def build_examples(trials: pd.DataFrame, steps: pd.DataFrame, *, collector: str, window_s: float,
                   feature_set: str, contact_threshold_n: float = 0.5) -> Examples:
    """The examples of every trial recorded with `collector` (see the module docstring):
    at each decision step (50 Hz) from the robot's first sensed contact, the features of
    the window a `ForceWindow` holds then (`window_features`, the policies' arithmetic)."""
    every = int(round(1000.0 / SAMPLE_RATE_HZ))
    decide_every = int(round(1000.0 / DECISION_RATE_HZ))
    n = ForceWindow(window_s, contact_threshold_n).n
    xs, ys, groups, ids, times = [], [], [], [], []
    horizons = {row["trial_id"]: horizon_s(row) for _, row in trials[trials["method"] == collector].iterrows()}
    grid = steps[(steps["method"] == collector) & steps["on_grid"]]
    for trial_id, rows in grid.groupby("trial_id", sort=False):
        rows = rows.sort_values("step")
        step = rows["step"].to_numpy()
        samples = rows[["time_s", "f_x_n", "f_y_n", "f_z_n", "u_z_mps"]].to_numpy(dtype=float)
        firm = rows["firm_now"].to_numpy(dtype=bool)
        load = float(rows["load_n"].iloc[0])
        touching = np.flatnonzero(np.linalg.norm(samples[:, 1:4], axis=1) >= contact_threshold_n)
        if not len(touching):
            continue
        onset = touching[0]
        ahead = int(round(horizons[trial_id] * 1000.0 / every)) * every
        target = np.searchsorted(step, step + ahead)
        decide = np.flatnonzero((step % decide_every == 0) & (np.arange(len(step)) >= onset)
                                & (target < len(step)))
        decide = decide[step[np.minimum(target[decide], len(step) - 1)] == step[decide] + ahead]
        if not len(decide):
            continue
        contact = np.full(len(decide), samples[onset, 0])
        full = decide[decide >= n - 1]
        parts = []
        if len(full) < len(decide):  # windows not filled yet: as short as the policy's
            parts += [window_features(samples[None, :i + 1], load, contact[:1], feature_set)
                      for i in decide[decide < n - 1]]
        if len(full):
            windows = np.lib.stride_tricks.sliding_window_view(samples, (n, 5))[:, 0]
            parts.append(window_features(windows[full - n + 1], load, contact[:len(full)], feature_set))
        xs.append(np.concatenate(parts))
        ys.append(firm[target[decide]])
        groups += [rows["participant"].iloc[0]] * len(decide)
        ids += [trial_id] * len(decide)
        times.append(samples[decide, 0])
    k = len(FEATURE_SETS[feature_set])
    return Examples(np.concatenate(xs) if xs else np.zeros((0, k)), np.concatenate(ys) if ys else np.zeros(0, bool),
                    np.asarray(groups), np.asarray(ids), np.concatenate(times) if times else np.zeros(0))
