"""`ReleaseEnv`: the robot's release decision as a gymnasium environment.

A thin view of one trial (`handover_sim.trial.loop.Trial`, the core the protocol runs):
`reset` names a trial (`handover_sim.env.draw`) and steps it to the first decision
point; `step` answers that point and advances the same core to the next one. Decision
points are the steps where ``RateClock(decision_rate_hz)`` fires (first at the trial's
first step, then every 1/rate s: at 50 Hz exactly the steps of active_sensing's
firm-grasp check). Between decisions the robot moves by the motion policy:

- ``motion="probe"``: active_sensing's contact model and probing planner (its policy
  file, `policies/active_sensing.toml`), vision reach without contact;
- ``motion="hold"``: the baselines' vision reach, then r_d latched at the contact
  onset (`policies/force_thr.toml`'s reach and hold, `ContactHold`).

The agent answers release or not (`Discrete(2)`); with ``probe_reference=True``
(``handover_sim/ReleaseProbe-v0``) it also sets the vertical probing reference
r_d = q + δ e_z, δ within the planner's ±2 cm, at each decision while the robot senses
contact (without contact the vision reach r_d = p holds, as the planner's). A release
is final: the trial then runs to its outcome within that step.

``info`` carries what a learner may log but not see: the trial id and seed, the time,
``method_release`` (the motion policy's own release rule at this decision point:
active_sensing's firm-grasp check, or force_thr's 1 N threshold checked at the decision
rate), the ground-truth ``firm_now`` (the trial's firm-grasp label now), the first
contact time (−1 before it), the behaviour and phase; at the end the outcome, its
reward class and reason. ``track_labels`` (default True) updates the firm-grasp
labeler every step from the first contact so that ``firm_now`` is exact at every
decision (it changes no result; False saves that per-step work, and ``firm_now`` is
then exact only near the let-go).
"""

from __future__ import annotations

import math
from dataclasses import asdict
from typing import Any, Literal

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from handover_sim.env.draw import TrialSource
from handover_sim.env.observation import CONTACT_THRESHOLD_N, ObservationWindow, observation_space
from handover_sim.env.reward import RewardConfig, outcome_class
from handover_sim.errors import ConfigError
from handover_sim.physics import steps_per_period
from handover_sim.policy.interface import RateClock, SeparablePolicy, contact_detected, step_period
from handover_sim.policy.reach import vision_target
from handover_sim.sensing.observation import Action
from handover_sim.trial.loop import DecisionPoint, Trial
from handover_sim.trial.run import trial_row

__all__ = ["MOTIONS", "ReleaseEnv"]

#: Motion policy → the method whose policy file gives it (and its own release rule).
MOTIONS: dict[str, str] = {"probe": "active_sensing", "hold": "force_thr"}
Motion = Literal["probe", "hold"]


class ReleaseEnv(gym.Env):
    """One handover trial per episode; the agent decides when the robot lets go."""

    metadata = {"render_modes": []}

    def __init__(self, *, experiment: str = "pilot", population: str | None = None,
                 objects: list[str] | str | None = None, motion: Motion = "probe",
                 decision_rate_hz: float = 50.0, probe_reference: bool = False, force_window: int = 25,
                 reward: RewardConfig | dict | None = None, track_labels: bool = True) -> None:
        if motion not in MOTIONS:
            raise ConfigError(f"must be one of {sorted(MOTIONS)}, got {motion!r}", field="motion")
        if probe_reference and motion != "probe":
            raise ConfigError('probe_reference needs motion = "probe" (the planner\'s reference)', field="motion")
        self.decision_steps = steps_per_period(decision_rate_hz, 0.001)
        if self.decision_steps is None:
            raise ConfigError(f"must divide the 1000 Hz control loop (e.g. 1000, 200, 50, 10 Hz), got {decision_rate_hz}",
                              field="decision_rate_hz")
        self.source = TrialSource(experiment, population=population, objects=objects)
        self.motion, self.decision_rate_hz, self.probe_reference = motion, float(decision_rate_hz), probe_reference
        self.reward_config = reward if isinstance(reward, RewardConfig) else RewardConfig(**(reward or {}))
        self.track_labels = bool(track_labels)
        self.method = MOTIONS[motion]
        # force_thr's release rule checked at the decision points (its file: every step),
        # so `method_release` is that rule at the agent's rate.
        self._overrides = {"release_check_rate_hz": self.decision_rate_hz} if motion == "hold" else {}
        self._window = ObservationWindow(force_window)
        self.observation_space = observation_space(force_window)
        range_m = self.source.resolver.policy("active_sensing")[1].candidate_range_m
        self.action_space = (spaces.Dict({"release": spaces.Discrete(2),
                                          "probe_m": spaces.Box(-range_m, range_m, (1,), dtype=np.float32)})
                             if probe_reference else spaces.Discrete(2))
        self._range_m = range_m
        self.trial: Trial | None = None
        self._point: DecisionPoint | None = None
        self._verdict = False
        self._obs: dict[str, np.ndarray] | None = None
        self._obs_given = False
        self._target = np.zeros(3)
        self.decisions = 0

    # ------------------------------------------------------------------ gym API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        options = dict(options or {})
        trial_id = options.pop("trial", None)
        if options:
            raise ConfigError(f"unknown reset option(s) {sorted(options)}; known: ['trial']", field="options")
        if trial_id is not None:
            job = self.source.planned(trial_id)
        else:
            trial_seed = seed if seed is not None else int(self.np_random.integers(0, 2**63 - 1))
            job = self.source.drawn(trial_seed, self.method, self._overrides)
        trial = self.trial = Trial(job)
        policy = trial.policy
        if not isinstance(policy, SeparablePolicy):
            raise ConfigError(f"method {job.spec.method!r} ({type(policy).__name__}) has no separable release rule "
                              "(SeparablePolicy): the environment cannot take its release", field="options.trial")
        # The core stops where the policy or the agent is due.
        period = math.gcd(step_period(policy, trial.rig.dt), self.decision_steps)
        trial.start(period=period, track_labels=self.track_labels)
        self._clock = RateClock(self.decision_rate_hz)
        self._window.reset()
        self._obs, self._obs_given = None, False
        self.decisions = 0
        self._target = np.array(trial.rig.state.position, dtype=float)
        point = self._next_decision()
        if point is None:  # ended before its first decision (the setup diverged)
            self._obs = self._window.zeros()
            self._obs["load_n"][:] = min(max(trial.load_n, 0.0), 200.0) if math.isfinite(trial.load_n) else 0.0
            trial.finish()
        return self._fresh_obs(), self._info()

    def step(self, action):
        trial, point = self.trial, self._point
        if trial is None or point is None:
            raise RuntimeError("ReleaseEnv.step: the episode has ended; call reset()")
        release, probe_m = self._parse(action)
        self.decisions += 1
        obs = point.observation
        if release:
            trial.act(Action(reference_m=self._target.copy(), release=True) if self.probe_reference
                      else trial.policy.let_go())
        else:
            if self.probe_reference:
                self._set_probe(obs, probe_m)
            trial.act(self._move(obs))
        started = point.time_s
        self._point = None
        nxt = self._next_decision()
        reward = self.reward_config.time_cost(trial.time_s - started)
        terminated = nxt is None
        if terminated:
            trial.finish()
            reward += self.reward_config.terminal(trial.result)
        return self._fresh_obs(), float(reward), terminated, False, self._info()

    # ------------------------------------------------------------------ helpers
    def trial_row(self) -> dict[str, Any]:
        """The ended episode's results-table row, as the protocol writes it."""
        if self.trial is None or not self.trial.ended:
            raise RuntimeError("ReleaseEnv.trial_row: no ended episode")
        return trial_row(self.trial.job, self.trial.result)

    def _next_decision(self) -> DecisionPoint | None:
        """Run the core to the next decision point; the motion answers the stops between."""
        trial, policy, window = self.trial, self.trial.policy, self._window
        truth = policy.uses_ground_truth  # the oracle's rule reads the label (a diagnostic)
        while (point := trial.advance()) is not None:
            obs = point.observation
            if truth:
                policy.see_truth(trial.truth_now())
            verdict = policy.judge(obs)  # the rule's components run at their own rates
            if self._clock.due(point.time_s):
                self._point, self._verdict = point, bool(verdict)
                self._obs, self._obs_given = window.observe(obs), False
                return point
            window.watch(obs)
            trial.act(self._move(obs))
        return None

    def _fresh_obs(self) -> dict[str, np.ndarray]:
        """The latest observation, its arrays new to the caller: as built the first time,
        a copy when the same one is given again (once the trial ended)."""
        if not self._obs_given:
            self._obs_given = True
            return self._obs
        return self._window.split(np.concatenate([value.reshape(-1) for value in self._obs.values()]))

    def _move(self, obs) -> Action:
        """The motion between decisions: the policy's own, or the agent's probe reference."""
        if self.probe_reference:
            return Action(reference_m=self._target.copy(), release=False)
        return self.trial.policy.move(obs)

    def _set_probe(self, obs, probe_m: float) -> None:
        """r_d = q + δ e_z while the robot senses contact, else the vision reach r_d = p."""
        if contact_detected(obs.force_n, CONTACT_THRESHOLD_N):
            self._target = np.asarray(obs.position_m, dtype=float) + np.array([0.0, 0.0, probe_m])
        else:
            self._target = vision_target(obs, self._target)

    def _parse(self, action) -> tuple[bool, float]:
        if self.probe_reference:
            if not isinstance(action, dict) or set(action) != {"release", "probe_m"}:
                raise ValueError(f"ReleaseProbe action must be a dict with 'release' and 'probe_m', got {action!r}")
            probe = float(np.asarray(action["probe_m"], dtype=float).reshape(-1)[0])
            if not (math.isfinite(probe) and abs(probe) <= self._range_m + 1e-9):
                raise ValueError(f"probe_m must be in [-{self._range_m}, {self._range_m}] m, got {probe}")
            return bool(int(action["release"])), probe
        value = int(action)
        if value not in (0, 1):
            raise ValueError(f"action must be 0 (hold) or 1 (release), got {action!r}")
        return bool(value), 0.0

    def _info(self) -> dict[str, Any]:
        trial = self.trial
        watch, agent = trial.watch, trial.agent
        info: dict[str, Any] = {
            "trial_id": trial.job.trial_id,
            "seed": trial.job.seed,
            "time_s": float(trial.time_s),
            "method_release": self._verdict if self._point is not None else False,
            "firm_now": trial.firm_now(),
            "first_contact_time_s": (-1.0 if watch.first_contact_time_s is None
                                     else float(watch.first_contact_time_s)),
            "behaviour": agent.behaviour,
            "phase": agent.phase_name,
        }
        if trial.ended:
            result = trial.result
            info |= {"outcome": result.outcome, "outcome_class": outcome_class(result), "reason": result.reason}
        return info

    def reward_table(self) -> dict[str, float]:
        return asdict(self.reward_config)
