"""ActiveSensing: the paper's method (contact model, firm-grasp check, probing planner)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from handover_sim.robot.closed_loop import LoopGains
from handover_sim.policy.active_sensing.contact_model import BayesianContactModel
from handover_sim.robot.controller_config import ControllerConfig, pilot_tuned
from handover_sim.policy.active_sensing.firmness import (CONFIDENCE, LOAD_FRACTION, OPPOSING_FORCE_N, FirmnessResult,
                                                          chi2_quantile, is_firm_grasp)
from handover_sim.sensing.observation import Action, Observation
from handover_sim.policy.active_sensing.planner import PlanResult, ProbePlanner
from handover_sim.policy.interface import PolicyDiagnostics, RateClock, SeparablePolicy, contact_detected, series
from handover_sim.config import check
from handover_sim.physics import STEP_RATE_HZ, steps_per_period
from handover_sim.policy.reach import vision_target

__all__ = ["ActiveSensing", "ActiveSensingConfig", "ActiveSensingDiagnostics"]


#: Longest prediction horizon accepted (s): a validity bound, not a tuned value (20× the
#: paper's 0.25 s; the planner predicts every step of it, so a huge one would not fit in memory).
MAX_HORIZON_S = 5.0


@dataclass(frozen=True, kw_only=True)
class ActiveSensingConfig:
    """Parameters of ActiveSensing (paper sections "A Bayesian Linear Model of Contact",
    "Evaluating Grasp Firmness", "Deciding Informative Motion")."""

    #: Contact when ‖f‖ ≥ this (N); without contact r_d = p (paper: 0.5 N).
    contact_threshold_n: float = 0.5
    #: Contact-model update rate (Hz) (paper: 200 Hz).
    contact_model_rate_hz: float = 200.0
    #: Sliding window of (u_z, f_z) pairs (paper: the most recent 200).
    window_samples: int = 200
    #: Measurement noise variance β (N²).
    noise_variance_n2: float = 0.05
    #: Prior mean m₀ of the weights (N·s/m), [upward, downward].
    prior_mean_nspm: tuple[float, float] = (0.0, 0.0)
    #: Prior standard deviation of each weight (N·s/m): S₀ = diag(std²).
    prior_std_nspm: tuple[float, float] = (50.0, 50.0)
    #: Empty the window at the first contact sample of each contact episode.
    clear_window_on_contact: bool = False
    #: Firm-grasp check rate (Hz) (paper: 50 Hz).
    firmness_rate_hz: float = 50.0
    #: Confidence level c of the weight ellipsoid (paper: 0.99).
    confidence: float = CONFIDENCE
    #: Target 1: this fraction of the load L must be supportable (paper: 0.5).
    target_load_fraction: float = LOAD_FRACTION
    #: Targets 2, 3: ± this opposing force must be producible (N) (paper: 0.5 N).
    target_opposing_force_n: float = OPPOSING_FORCE_N
    #: How the robust LPs are solved: "closed_form" (fast path) or "cvxpy" (Clarabel reference).
    firmness_solver: Literal["closed_form", "cvxpy"] = "closed_form"
    #: Planner rate (Hz) (paper: 10 Hz).
    planner_rate_hz: float = 10.0
    #: Prediction horizon T (s) (paper: 0.25 s).
    horizon_s: float = 0.25
    #: Number of vertical candidates (paper: 11).
    n_candidates: int = 11
    #: Candidates span q_z ± this (m) (paper: 2 cm).
    candidate_range_m: float = 0.02
    #: Regularisation c_reg of ‖r_d − q‖ (nats per m).
    regularization_per_m: float = 1.0
    #: Robot controller parameters; the planner predicts exactly this loop.
    controller: ControllerConfig = field(default_factory=pilot_tuned)

    def __post_init__(self) -> None:
        check(self.contact_threshold_n > 0, "contact_threshold_n", f"must be > 0 N, got {self.contact_threshold_n}")
        for name in ("contact_model_rate_hz", "firmness_rate_hz", "planner_rate_hz"):
            value = getattr(self, name)
            check(0 < value <= STEP_RATE_HZ, name, f"must be in (0, {STEP_RATE_HZ:g}] Hz, got {value}")
            check(steps_per_period(value) is not None, name,
                  f"must divide the {STEP_RATE_HZ:g} Hz control loop (e.g. 1000, 200, 50, 10 Hz), got {value}")
        per_sample = steps_per_period(self.contact_model_rate_hz)
        check(self.window_samples >= 1, "window_samples", f"must be ≥ 1, got {self.window_samples}")
        check(self.noise_variance_n2 > 0, "noise_variance_n2", f"must be > 0 N², got {self.noise_variance_n2}")
        check(all(s > 0 for s in self.prior_std_nspm), "prior_std_nspm", f"must be > 0, got {list(self.prior_std_nspm)}")
        check(0 < self.confidence < 1, "confidence", f"must be in (0, 1), got {self.confidence}")
        check(self.target_load_fraction > 0, "target_load_fraction", f"must be > 0, got {self.target_load_fraction}")
        check(self.target_opposing_force_n > 0, "target_opposing_force_n", f"must be > 0 N, got {self.target_opposing_force_n}")
        check(math.isfinite(self.horizon_s) and 0 < self.horizon_s <= MAX_HORIZON_S, "horizon_s",
              f"must be in (0, {MAX_HORIZON_S:g}] s, got {self.horizon_s}")
        steps = self.horizon_s * STEP_RATE_HZ
        check(abs(steps - round(steps)) < 1e-9 and per_sample <= round(steps) and round(steps) % per_sample == 0,
              "horizon_s", f"must be a whole number (≥ 1) of contact-model periods, got {self.horizon_s}")
        check(self.n_candidates >= 1, "n_candidates", f"must be ≥ 1, got {self.n_candidates}")
        check(self.candidate_range_m >= 0, "candidate_range_m", f"must be ≥ 0 m, got {self.candidate_range_m}")
        check(self.regularization_per_m >= 0, "regularization_per_m", f"must be ≥ 0, got {self.regularization_per_m}")


@dataclass(frozen=True, kw_only=True, slots=True)
class ActiveSensingDiagnostics(PolicyDiagnostics):
    """ActiveSensing's state: the contact model's posterior, the last firmness check and
    the last plan. Recorders draw the weight means with their c-confidence band and every
    firmness check from these (`handover_sim.viz.recorder`)."""

    #: Posterior mean m of the weights [upward, downward] (N·s/m).
    model_mean: np.ndarray = field(default_factory=lambda: np.zeros(2), metadata=series(record=False))
    #: Posterior covariance S ((N·s/m)², 2×2).
    model_cov: np.ndarray = field(default_factory=lambda: np.zeros((2, 2)), metadata=series(record=False))
    #: The confidence level c of the firmness check (for the band).
    confidence: float = field(default=math.nan, metadata=series(record=False))
    #: Pairs in the contact model's window.
    window_len: int = 0
    #: The latest firm-grasp check (None before the first).
    firmness: FirmnessResult | None = None
    #: The latest probing plan (None before the first contact).
    plan: PlanResult | None = None


class ActiveSensing(SeparablePolicy):
    """Per 1 kHz step, in this order: contact model (200 Hz) ← (u_z, f_z); firm-grasp check
    (50 Hz) → release; planner (10 Hz) → r_d* while in contact, r_d = p otherwise."""

    config_class = ActiveSensingConfig

    def __init__(self, config: ActiveSensingConfig | None = None) -> None:
        super().__init__(config)
        cfg = self.config
        self.model = BayesianContactModel(
            window=cfg.window_samples,
            noise_var=cfg.noise_variance_n2,
            prior_mean=cfg.prior_mean_nspm,
            prior_cov=np.diag(np.square(cfg.prior_std_nspm)),
        )
        self.planner = ProbePlanner(
            gains=LoopGains.from_controller(cfg.controller),
            horizon_s=cfg.horizon_s,
            sample_rate_hz=cfg.contact_model_rate_hz,
            n_candidates=cfg.n_candidates,
            range_m=cfg.candidate_range_m,
            regularization_per_m=cfg.regularization_per_m,
        )
        chi2_quantile(cfg.confidence)  # imports scipy.stats and caches χ²₂(c) now, not mid-trial
        self._model_clock = RateClock(cfg.contact_model_rate_hz)
        self._firmness_clock = RateClock(cfg.firmness_rate_hz)
        self._planner_clock = RateClock(cfg.planner_rate_hz)
        self._target = np.zeros(3)
        self._load_n = 0.0
        self._in_contact = False
        self._model_contact = False
        self._firmness: FirmnessResult | None = None
        self._plan: PlanResult | None = None
        self._time_s = math.nan
        self._diagnostics: ActiveSensingDiagnostics | None = None

    def reset(self, load_n: float, obs: Observation) -> None:
        self.model.reset()
        for clock in (self._model_clock, self._firmness_clock, self._planner_clock):
            clock.reset()
        self._target = np.array(obs.position_m, dtype=float)
        self._load_n = float(load_n)
        self._released = False
        self._in_contact = False
        self._model_contact = False
        self._firmness = None
        self._plan = None
        self._state_changed(obs.time_s)

    def judge(self, obs: Observation) -> bool:
        """The contact model (200 Hz) ← (u_z, f_z), then the firm-grasp check (50 Hz)."""
        cfg = self.config
        t = obs.time_s
        if self._model_clock.due(t):
            self._state_changed(t)
            contact = contact_detected(obs.force_n, cfg.contact_threshold_n)
            if cfg.clear_window_on_contact and contact and not self._model_contact:
                self.model.reset()
            self._model_contact = contact
            self.model.add(obs.desired_velocity_mps[2], obs.force_n[2])
        if self._firmness_clock.due(t):
            self._state_changed(t)
            return self.release_check(obs)
        return False

    def move(self, obs: Observation) -> Action:
        """The planner (10 Hz): r_d* while in contact, r_d = p otherwise."""
        cfg = self.config
        t = obs.time_s
        if self._planner_clock.due(t):
            self._state_changed(t)
            self._in_contact = contact_detected(obs.force_n, cfg.contact_threshold_n)
            if self._in_contact:
                self._plan = self.planner.plan(
                    self.model,
                    position=obs.position_m,
                    velocity=obs.velocity_mps,
                    reference=obs.reference_m,
                    operational_mass=obs.operational_mass_kg,
                )
                self._target = self._plan.reference_target_m
            else:
                self._target = vision_target(obs, self._target)
        return Action(reference_m=self._target.copy(), release=False)

    def release_check(self, obs: Observation) -> bool:
        """The release rule, at the firmness rate: the paper's firm-grasp check on the
        contact model's posterior. A subclass may put another rule here (the learned
        classifier, or none while collecting data); the probing motion is unchanged."""
        cfg = self.config
        m0, m1, s00, s01, s11 = self.model.mean_cov_floats()
        self._firmness = is_firm_grasp(
            (m0, m1),
            ((s00, s01), (s01, s11)),
            self._load_n,
            cfg.controller.max_velocity_mps,
            cfg.confidence,
            cfg.firmness_solver,
            load_fraction=cfg.target_load_fraction,
            opposing_force_n=cfg.target_opposing_force_n,
        )
        return self._firmness.firm

    def hold_target(self) -> np.ndarray:
        return self._target

    def rates_hz(self) -> tuple[float, ...]:
        # Between its clocks' ticks `step` returns the held target and changes nothing.
        cfg = self.config
        return cfg.contact_model_rate_hz, cfg.firmness_rate_hz, cfg.planner_rate_hz

    def _state_changed(self, t: float) -> None:
        """A component ran (or a subclass changed the state): the diagnostics are rebuilt."""
        self._time_s = t
        self._diagnostics = None

    def diagnostics(self) -> ActiveSensingDiagnostics:
        # Rebuilt only after a component ran (200 Hz at most), not every 1 kHz step: a
        # recorder asks every step. ``time_s`` is the time of that last update.
        if self._diagnostics is None:
            self._diagnostics = ActiveSensingDiagnostics(
                time_s=self._time_s, in_contact=self._in_contact, released=self._released,
                reference_target_m=np.array(self._target), model_mean=self.model.mean, model_cov=self.model.cov,
                confidence=self.config.confidence, window_len=len(self.model), firmness=self._firmness,
                plan=self._plan)
        return self._diagnostics
