"""Active-sensing motion planner (paper section "Deciding Informative Motion").

For each of 11 vertical candidates r_d = q + δ e_z, δ ∈ [−2, 2] cm, the planner rolls
out the controller's own closed loop (``handover_sim.robot.closed_loop``) for T = 0.25 s at
the 1 kHz controller step, with the human force replaced by the contact model's mean
f = [0, 0, mᵀφ(u_z)] (paper eq. (robot-dynamics)), samples u_z at the contact-model
rate, folds those inputs into the current sliding window (exactly: the oldest samples
that would fall out are removed) to predict the covariance S' (paper eq.
(blr-weight-posterior)), and picks

    r_d* = argmax IG(S, S') − c_reg ‖r_d − q‖          paper eq. (planning-optimization)

with IG(S, S') = H(S) − H(S') = ½ (log|S| − log|S'|) (paper eq. (information-gain)).

Timing convention (matches the policy loop: physics → sensors → policy → controller):
the plan is made at a contact-model tick, after that tick's sample has been added; the
controller's next step is the first with the new r_d. The contact model samples the u
of the latest controller step every ``steps_per_sample`` steps, so the predicted new
inputs are u_j at j = s, 2s, …, n (s = 5, n = 250): 50 samples.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from handover_sim.robot.closed_loop import LoopGains
from handover_sim.policy.active_sensing.contact_model import BayesianContactModel

__all__ = ["PlanResult", "ProbePlanner", "information_gain"]


def information_gain(cov: np.ndarray, cov_new: np.ndarray) -> np.ndarray:
    """IG = H(S) − H(S') = ½ (log|S| − log|S'|) (nats), paper eq. (information-gain)."""
    _, logdet = np.linalg.slogdet(cov)
    _, logdet_new = np.linalg.slogdet(cov_new)
    return 0.5 * (logdet - logdet_new)


@dataclass(frozen=True, kw_only=True)
class PlanResult:
    """One planning decision with what a recorder needs to show why."""

    #: Chosen reference target r_d* (m).
    reference_target_m: np.ndarray
    #: Index of the chosen candidate.
    index: int
    #: Candidate reference targets (m), (C, 3).
    candidates_m: np.ndarray
    #: Predicted information gain per candidate (nats), (C,).
    information_gain: np.ndarray
    #: Objective IG − c_reg ‖r_d − q‖ per candidate, (C,).
    objective: np.ndarray
    #: Predicted posterior covariance S' per candidate, (C, 2, 2).
    predicted_cov: np.ndarray
    #: Predicted contact-model inputs u_z (m/s) per candidate, (C, K), oldest first.
    predicted_inputs_mps: np.ndarray


class ProbePlanner:
    """Grid search over vertical probing targets (paper eq. (planning-optimization)).

    Args:
        gains: the controller's discrete loop (shared with the robot controller).
        horizon_s: prediction horizon T (s); paper 0.25 s.
        sample_rate_hz: contact-model rate (Hz); paper 200 Hz.
        n_candidates: grid size; paper 11.
        range_m: candidates span q_z ± range (m); paper 0.02 m.
        regularization_per_m: c_reg (nats per m).
    """

    def __init__(
        self,
        *,
        gains: LoopGains,
        horizon_s: float = 0.25,
        sample_rate_hz: float = 200.0,
        n_candidates: int = 11,
        range_m: float = 0.02,
        regularization_per_m: float = 1.0,
    ) -> None:
        self.gains = gains
        n_steps = horizon_s / gains.dt_s
        per_sample = 1.0 / (sample_rate_hz * gains.dt_s)
        if abs(n_steps - round(n_steps)) > 1e-9 or round(n_steps) < 1:
            raise ValueError(f"horizon {horizon_s} s is not a whole number of {gains.dt_s} s steps")
        if abs(per_sample - round(per_sample)) > 1e-9 or round(per_sample) < 1:
            raise ValueError(f"sample rate {sample_rate_hz} Hz does not divide the control rate {1 / gains.dt_s} Hz")
        self.n_steps = int(round(n_steps))
        self.steps_per_sample = int(round(per_sample))
        self.n_samples = self.n_steps // self.steps_per_sample
        if n_candidates < 1:
            raise ValueError(f"n_candidates must be ≥ 1, got {n_candidates}")
        self.offsets_m = np.linspace(-range_m, range_m, n_candidates) if n_candidates > 1 else np.zeros(1)
        self.regularization_per_m = float(regularization_per_m)
        dt = gains.dt_s
        c = self.offsets_m.size
        # r_j = r_d + (1 − dt α)^j (r₀ − r_d): the explicit-Euler filter recursion in closed form.
        self._decay = ((1.0 - dt * gains.alpha_per_s) ** np.arange(1, self.n_steps + 1))[:, None, None]
        # State columns Z = [q; v; ũ; ReLU(ũ_z)] (10 × C), ũ = u / v_max. One matmul
        # advances [q; v]:  v' = cv v + dt D u + dt Λ⁻¹ e_z (m1 u_z + (m0 − m1) ReLU(u_z)),
        # q' = q + dt v', the force being the contact model's mean mᵀφ(u_z) (paper eq.
        # (robot-dynamics)). Two buffers alternate, so no step copies its state.
        self._z = (np.empty((10, c)), np.empty((10, c)))
        self._e = np.empty((3, c))
        self._gram = np.empty((c, c))
        # Diagonal of eᵀe (‖e‖² per candidate) as a (1, C) view: one matmul gives all norms.
        self._gram_diag = np.lib.stride_tricks.as_strided(
            self._gram, shape=(1, c), strides=(self._gram.itemsize, (c + 1) * self._gram.itemsize)
        )
        self._scale = np.empty((1, c))

    def _step_matrix(self, mean: np.ndarray, inv_mass: np.ndarray) -> np.ndarray:
        """M (6 × 10) with [q'; v'] = M Z for Z = [q; v; ũ; ReLU(ũ_z)], ũ = u / v_max."""
        g = self.gains
        dt = g.dt_s
        cv = 1.0 - dt * g.velocity_damping_per_s
        m0, m1 = float(mean[0]), float(mean[1])
        lz = np.asarray(inv_mass, dtype=float)[:, 2]  # Λ⁻¹ e_z
        dv = np.zeros((3, 10))  # v' = dv Z
        dv[:, 3:6] = cv * np.eye(3)
        dv[:, 6:9] = dt * g.velocity_damping_per_s * np.eye(3)
        dv[:, 8] += dt * m1 * lz
        dv[:, 9] = dt * (m0 - m1) * lz
        dv[:, 6:10] *= g.max_velocity_mps  # the state holds ũ = u / v_max
        dq = dt * dv
        dq[:, 0:3] += np.eye(3)
        return np.vstack([dq, dv])

    def rollout(
        self,
        mean: np.ndarray,
        position: np.ndarray,
        velocity: np.ndarray,
        reference: np.ndarray,
        reference_targets: np.ndarray,
        inv_mass: np.ndarray,
    ) -> np.ndarray:
        """Predicted u (m/s) at the contact-model samples, (K, C, 3), for targets (C, 3).

        The recursion of ``closed_loop.closed_loop_step`` with f = [0, 0, mᵀφ(u_z)],
        vectorised over candidates; u is recorded after steps s, 2s, …, n. The reference
        filter's explicit-Euler recursion is evaluated in closed form,
        r_j = r_d + (1 − dt α)^j (r₀ − r_d). Agreement with step-by-step
        ``closed_loop_step`` to rounding is tested.
        """
        g = self.gains
        c = reference_targets.shape[0]
        if c != self._e.shape[1]:
            raise ValueError(f"expected {self._e.shape[1]} candidates, got {c}")
        step = self._step_matrix(mean, inv_mass)
        refs = reference_targets + self._decay * (np.asarray(reference, dtype=float) - reference_targets)
        blocks = np.ascontiguousarray(refs.transpose(0, 2, 1)).reshape(self.n_samples, self.steps_per_sample, 3, c)
        e, e_t, gram, norm2, scale = self._e, self._e.T, self._gram, self._gram_diag, self._scale
        views = [(z, z[0:3], z[6:9], z[8:9], z[9:10], z[0:6]) for z in self._z]
        z0 = self._z[0]
        z0[0:3] = np.asarray(position, dtype=float)[:, None]
        z0[3:6] = np.asarray(velocity, dtype=float)[:, None]
        k_over_vmax = g.position_gain_per_s / g.max_velocity_mps
        out = np.empty((self.n_samples, 3, c))
        sub, mul, mm, power, minimum, maximum = np.subtract, np.multiply, np.matmul, np.power, np.minimum, np.maximum
        cur, nxt = views
        with np.errstate(divide="ignore"):
            for i, block in enumerate(blocks):
                for ref in block:
                    z, q, u, uz, relu, _ = cur
                    sub(ref, q, e)
                    # u = k e clipped to norm v_max (paper eq. (velocity-dynamics)):
                    # ũ = u / v_max = e · min(k / v_max, 1 / ‖e‖). (Outputs are passed
                    # positionally where numpy allows: cheaper than out= in this loop.)
                    mm(e_t, e, gram)
                    power(norm2, -0.5, scale)
                    minimum(scale, k_over_vmax, out=scale)
                    mul(e, scale, u)
                    maximum(uz, 0.0, out=relu)
                    mm(step, z, nxt[5])
                    cur, nxt = nxt, cur
                out[i] = nxt[2]
        out *= g.max_velocity_mps
        return out.transpose(0, 2, 1)

    def plan(
        self,
        model: BayesianContactModel,
        *,
        position: np.ndarray,
        velocity: np.ndarray,
        reference: np.ndarray,
        operational_mass: np.ndarray,
    ) -> PlanResult:
        """Choose r_d* from the current state (q, v, r), Λ and contact model."""
        position = np.asarray(position, dtype=float)
        candidates = np.tile(position, (self.offsets_m.size, 1))
        candidates[:, 2] += self.offsets_m
        inv_mass = np.linalg.inv(np.asarray(operational_mass, dtype=float))
        u = self.rollout(model.mean, position, velocity, reference, candidates, inv_mass)
        inputs = u[:, :, 2].T  # (C, K), oldest first
        precision = model.predicted_precision(inputs)
        a, d, b = precision[:, 0, 0], precision[:, 1, 1], precision[:, 0, 1]
        det = a * d - b * b
        cov_new = np.empty_like(precision)
        cov_new[:, 0, 0] = d / det
        cov_new[:, 1, 1] = a / det
        cov_new[:, 0, 1] = cov_new[:, 1, 0] = -b / det
        # ½(log|S| − log|S'|) = ½(log|Λ'| − log|Λ|), both from information form.
        gain = 0.5 * (np.log(det) - model.log_det_precision())
        objective = gain - self.regularization_per_m * np.linalg.norm(candidates - position, axis=1)
        best = int(np.argmax(objective))
        return PlanResult(
            reference_target_m=candidates[best].copy(),
            index=best,
            candidates_m=candidates,
            information_gain=gain,
            objective=objective,
            predicted_cov=cov_new,
            predicted_inputs_mps=inputs,
        )
