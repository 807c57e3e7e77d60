"""The paper's model-example figure (paper Fig. "blr-example"): the contact model fitted
to passive (downward-only) and active (bidirectional) probing of a light touch and a
firm grasp — data pairs, posterior mean mᵀφ(u) and the 95 % band of the predictive
distribution (paper eq. (blr-predictive-distribution)).

``plot_model_example`` takes any (u, f) pairs per panel, so recorded pairs of simulated
trials can replace the synthetic ones (``synthetic_panels``) without changing the plot.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

import numpy as np

from handover_sim.policy.active_sensing.contact_model import BayesianContactModel
from handover_sim.policy.active_sensing.policy import ActiveSensing, ActiveSensingDiagnostics
from handover_sim.policy.interface import series
from handover_sim.sensing.observation import Action, Observation
from handover_sim.trial.frame import StepFrame, TrialInfo

__all__ = ["CONTACTS", "SENSING", "PassiveSensing", "WindowedActiveSensing", "WindowSnapshot", "plot_model_example",
           "synthetic_panels"]

#: Rows of the figure: how the robot moved.
SENSING = ("passive", "active")
#: Columns: how the human touches the object.
CONTACTS = ("light touch", "firm grasp")

#: Synthetic impedances (N·s/m), [upward u > 0, downward u < 0] segments of f = wᵀφ(u):
#: a touch from below resists only downward motion; a firm grasp resists both.
SYNTHETIC_WEIGHTS = {"light touch": (0.0, -30.0), "firm grasp": (-30.0, -30.0)}


def synthetic_panels(
    rng: np.random.Generator, *, samples: int = 200, v_max_mps: float = 0.1, noise_std_n: float = 0.2
) -> dict[tuple[str, str], tuple[np.ndarray, np.ndarray]]:
    """(u (m/s), f (N)) per (sensing, contact) panel.

    Passive sensing: u uniform in [−v_max, 0] (the robot only moves down, as when
    reaching into the hand); active: u uniform in [−v_max, v_max]. Forces follow
    ``SYNTHETIC_WEIGHTS`` plus Gaussian noise of ``noise_std_n``. Both contacts share the
    same input draws per row, so passive panels differ only by noise — the paper's
    point that passive data cannot tell them apart.
    """
    panels = {}
    for sensing in SENSING:
        low = -v_max_mps
        high = 0.0 if sensing == "passive" else v_max_mps
        u = rng.uniform(low, high, samples)
        for contact in CONTACTS:
            w_up, w_down = SYNTHETIC_WEIGHTS[contact]
            f = np.where(u > 0, w_up * u, w_down * u) + rng.normal(0.0, noise_std_n, samples)
            panels[sensing, contact] = (u, f)
    return panels


@dataclass(frozen=True, kw_only=True, slots=True)
class WindowDiagnostics(ActiveSensingDiagnostics):
    """ActiveSensing's diagnostics with the pairs in its contact-model window."""

    #: The window's (u (m/s), f (N)) pairs, oldest first.
    window: tuple[np.ndarray, np.ndarray] = field(default=(np.zeros(0), np.zeros(0)),
                                                  metadata=series(record=False))


class WindowedActiveSensing(ActiveSensing):
    """ActiveSensing whose diagnostics carry the contact-model window (copied each step,
    so only for the figure's trials)."""

    def diagnostics(self) -> WindowDiagnostics:
        base = super().diagnostics()
        values = {name: getattr(base, name) for name in ActiveSensingDiagnostics.__dataclass_fields__}
        return WindowDiagnostics(**values, window=self.model.data())


class PassiveSensing(WindowedActiveSensing):
    """ActiveSensing without its planner: at contact the robot makes one 2 cm move down
    (as when it lowers the object into the hand) and holds there, so the model sees
    downward motion only; it never releases. Used for the passive rows of the figure."""

    def reset(self, load_n: float, obs: Observation) -> None:
        super().reset(load_n, obs)
        self._lowered: np.ndarray | None = None

    def step(self, obs: Observation) -> Action:
        super().step(obs)
        if self._in_contact and self._lowered is None:
            self._lowered = np.asarray(obs.position_m, dtype=float) - np.array([0.0, 0.0, 0.02])
            self._state_changed(obs.time_s)
        if self._lowered is not None:
            self._target = self._lowered.copy()
        return Action(reference_m=self._target.copy(), release=False)


class WindowSnapshot:
    """A trial recorder that keeps the policy's contact-model window at a moment: at the
    release, ``after_contact_s`` after the first contact, or at the end."""

    def __init__(self, after_contact_s: float) -> None:
        self.after_contact_s = after_contact_s
        self.data: tuple[np.ndarray, np.ndarray] = (np.zeros(0), np.zeros(0))
        self._taken = False
        self._last: WindowDiagnostics | None = None

    def start(self, info: TrialInfo, frame: StepFrame) -> None:
        pass

    def step(self, frame: StepFrame) -> None:
        if frame.diagnostics is not None:
            self._last = frame.diagnostics
        if self._taken or self._last is None:
            return
        contact = frame.truth.first_contact_time_s
        if "release" in frame.events or (contact is not None and frame.time_s >= contact + self.after_contact_s):
            self.data, self._taken = self._last.window, True

    def finish(self, info: TrialInfo, result) -> None:
        if not self._taken and self._last is not None:
            self.data = self._last.window


def plot_model_example(
    panels: Mapping[tuple[str, str], tuple[np.ndarray, np.ndarray]],
    out: str | Path,
    *,
    v_max_mps: float = 0.1,
    noise_var_n2: float = 0.05,
    prior_std_nspm: float = 50.0,
) -> Path:
    """Fit a contact model per panel and write the 2×2 figure to ``out`` (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    grid = np.linspace(-v_max_mps, v_max_mps, 201)
    # A shared force axis that shows every data point (at least ±6 N).
    limit = max([6.0] + [1.1 * float(np.max(np.abs(f))) for _, f in panels.values() if len(f)])
    fig, axes = plt.subplots(2, 2, figsize=(8, 6), sharex=True, sharey=True, constrained_layout=True)
    letters = iter("abcd")
    for row, sensing in enumerate(SENSING):
        for col, contact in enumerate(CONTACTS):
            ax = axes[row, col]
            u, f = (np.asarray(x, dtype=float) for x in panels[sensing, contact])
            model = BayesianContactModel(
                window=max(len(u), 1), noise_var=noise_var_n2, prior_cov=np.diag([prior_std_nspm**2] * 2)
            )
            for ui, fi in zip(u, f):
                model.add(ui, fi)
            mean, var = model.predict(grid)
            half = 1.959963984540054 * np.sqrt(var)  # 95 % two-sided normal quantile
            ax.scatter(u, f, s=6, color="0.6", label="data (u, f)")
            ax.fill_between(grid, mean - half, mean + half, color="tab:blue", alpha=0.25, label="95 % band")
            ax.plot(grid, mean, color="tab:blue", label="posterior mean")
            ax.axhline(0.0, color="0.3", lw=0.5)
            ax.axvline(0.0, color="0.3", lw=0.5)
            ax.set_title(f"({next(letters)}) {sensing} sensing, {contact}", fontsize=10)
            ax.set_ylim(-limit, limit)
            if row == 1:
                ax.set_xlabel("desired vertical velocity u (m/s)")
            if col == 0:
                ax.set_ylabel("vertical force f (N)")
    axes[0, 0].legend(loc="upper right", fontsize=8)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=150)
    plt.close(fig)
    return out
