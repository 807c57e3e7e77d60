"""Per-call latency of the ActiveSensing components against their real-time budgets
(``handover-sim bench policies``).

Each component's period is its budget: contact-model update at 200 Hz → 5 ms, firmness
check at 50 Hz → 20 ms, planner at 10 Hz → 100 ms. Targets of this implementation:
update ≤ 20 µs, closed-form firmness ≤ 50 µs, planner ≤ 2 ms. The two firmness solvers
are timed interleaved on the same models, so machine noise hits both alike.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from handover_sim.robot.closed_loop import LoopGains
from handover_sim.policy.active_sensing.contact_model import BayesianContactModel
from handover_sim.robot.controller_config import ControllerConfig
from handover_sim.policy.active_sensing.firmness import is_firm_grasp
from handover_sim.policy.active_sensing.planner import ProbePlanner


def _stats(samples_s: list[float]) -> tuple[float, float]:
    a = np.asarray(samples_s)
    return float(np.median(a)), float(np.percentile(a, 99))


def run(args: argparse.Namespace) -> int:
    scale = 1.0 if args.seconds is None else max(args.seconds, 0.1) / 5.0
    rng = np.random.default_rng(0)
    cfg = ControllerConfig()
    model = BayesianContactModel()
    for u in rng.uniform(-0.1, 0.1, 400):  # full window: every add also removes
        model.add(u, -30.0 * u + rng.normal(0.0, 0.2))
    clock = time.perf_counter

    # Contact-model update (add + remove) followed by reading the posterior.
    n = int(20_000 * scale)
    us, fs = rng.uniform(-0.1, 0.1, n).tolist(), rng.normal(0.0, 2.0, n).tolist()
    update = []
    for u, f in zip(us, fs):
        t0 = clock()
        model.add(u, f)
        model.mean_cov_floats()
        update.append(clock() - t0)

    # Firmness: closed form and cvxpy on the same models, interleaved.
    models = []
    for i in range(50):  # alternately passive (downward-only) and active (both ways) windows
        w = BayesianContactModel()
        for u in rng.uniform(-0.1, 0.0 if i % 2 else 0.1, 200):
            w.add(u, -30.0 * u + rng.normal(0.0, 0.2))
        models.append((w.mean, w.cov, float(rng.uniform(1.0, 10.0))))
    closed, reference = [], []
    rounds = max(1, int(4 * scale))
    for _ in range(rounds):
        for mean, cov, load in models:
            for _ in range(20):
                t0 = clock()
                is_firm_grasp(mean, cov, load, cfg.max_velocity_mps, 0.99, "closed_form")
                closed.append(clock() - t0)
            t0 = clock()
            is_firm_grasp(mean, cov, load, cfg.max_velocity_mps, 0.99, "cvxpy")
            reference.append(clock() - t0)

    # Planner: one decision from a full window of passive data.
    planner = ProbePlanner(gains=LoopGains.from_controller(cfg))
    passive = BayesianContactModel()
    for u in -rng.uniform(0.0, 0.1, 200):
        passive.add(u, -25.0 * u)
    q = np.array([0.45, 0.05, 0.30])
    lam = np.diag([3.0, 3.0, 3.0]) + 0.2
    planning = []
    for i in range(int(300 * scale)):
        v = np.array([0.0, 0.0, -0.05 + 1e-4 * (i % 7)])
        t0 = clock()
        planner.plan(passive, position=q, velocity=v, reference=q + 0.002, operational_mass=lam)
        planning.append(clock() - t0)

    rows = [
        ("contact-model update (add+remove)", update, 5e-3, 20e-6),
        ("firmness, closed form (3 targets)", closed, 20e-3, 50e-6),
        ("firmness, cvxpy + Clarabel", reference, 20e-3, None),
        ("planner step (11 candidates)", planning, 100e-3, 2e-3),
    ]
    head = f"{'component':36s} {'calls':>6s} {'median':>10s} {'p99':>10s} {'med/budget':>11s} {'p99/budget':>11s}  target"
    print(head)
    for name, samples, budget, target in rows:
        med, p99 = _stats(samples)
        verdict = "" if target is None else f"≤ {_fmt(target)} " + ("ok" if med <= target else "MISS")
        print(
            f"{name:36s} {len(samples):6d} {_fmt(med):>10s} {_fmt(p99):>10s} "
            f"{med / budget:11.2%} {p99 / budget:11.2%}  {verdict}"
        )
    ratio = np.median(reference) / np.median(closed)
    print(f"firmness cvxpy / closed form (median): {ratio:.0f}×")
    print("budgets: 5 ms (200 Hz model), 20 ms (50 Hz firmness), 100 ms (10 Hz planner); targets on the median")
    return 0


def _fmt(seconds: float) -> str:
    if seconds < 1e-3:
        return f"{seconds * 1e6:.1f} µs"
    return f"{seconds * 1e3:.2f} ms"
