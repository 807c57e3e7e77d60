"""Cost of the robot's control + sensing loop against bare physics, measured side by
side in one run (`handover-sim robot --bench`, `handover-sim bench robot`)."""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np

from handover_sim.robot_check import payload_rig
from handover_sim.sensing import SensingConfig


def _per_sim_second(fn, steps: int, dt: float, repeats: int) -> float:
    """Best wall time (s) per simulated second over `repeats` runs of `steps` steps."""
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(steps):
            fn()
        best = min(best, time.perf_counter() - start)
    return best / (steps * dt)


def run(args: argparse.Namespace) -> int:
    seconds = args.seconds or 5.0
    rig = payload_rig(0.5, sensing=SensingConfig())
    model, data = rig.model, rig.data
    steps = round(seconds / rig.dt)
    snapshot = mujoco.MjData(model)
    mujoco.mj_copyData(snapshot, model, data)

    def bare() -> None:
        mujoco.mj_step(model, data)

    results = {}
    # Interleave the two measurements so machine noise hits both alike.
    for label, fn in (("bare", bare), ("full", rig.step), ("bare", bare), ("full", rig.step)):
        mujoco.mj_copyData(data, model, snapshot)
        cost = _per_sim_second(fn, steps, rig.dt, repeats=1)
        results[label] = min(results.get(label, np.inf), cost)
    ratio = results["full"] / results["bare"]
    print(f"scene: robot holding a 0.5 kg box, nv = {model.nv}, {steps} steps of {rig.dt * 1e3:g} ms")
    print(f"(a) bare mj_step:                          {results['bare'] * 1e3:8.1f} ms per simulated s")
    print(f"(b) mj_step + controller + sensing + observer: {results['full'] * 1e3:8.1f} ms per simulated s")
    print(f"ratio (b)/(a): {ratio:.2f}  (target ≤ 1.5)")
    return 0
