"""Cost of the robot's control + sensing loop against bare physics, measured side by
side in one run (`handover-sim robot --bench`, `handover-sim bench robot`).

Scenes: the trial scene (robot holding a catalogue object, the human hand at rest in
front of it) for a light, a medium and a heavy object, and the robot alone holding a
test box. (a) is `mj_step` on the scene, (b) the same step with the controller,
gripper, F/T noise and momentum observer; the two are interleaved from the same state
so machine noise hits both alike, and restart from that state every 0.1 s.
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np

from handover_sim.experiment.plan import resolve_job
from handover_sim.trial.spec import TrialSpec
from handover_sim.rig.checks import payload_rig
from handover_sim.rig.robot_rig import RobotRig
from handover_sim.sensing.config import SensingConfig
from handover_sim.trial.loop import Trial

TRIAL_OBJECTS = ("toothbrush", "potted_meat_can", "bleach_cleanser")


def _trial_rig(object_name: str) -> RobotRig:
    spec = TrialSpec(trial_id=f"bench/{object_name}", experiment="bench", participant="X01", population="pilot",
                     object=object_name, method="active_sensing", session_order=0, plan_index=0, seed=0)
    trial = Trial(resolve_job(spec))
    trial.setup()
    return trial.rig


def measure(rig: RobotRig, steps: int, rounds: int = 3, chunk: int = 100) -> tuple[float, float]:
    """Wall time per simulated second of (bare, full), best over `rounds`.

    Both restart from the same state every `chunk` steps (0.1 s), so the uncontrolled
    bare run cannot drift into a different contact state than the controlled one.
    """
    model, data = rig.model, rig.data
    snapshot = mujoco.MjData(model)
    mujoco.mj_copyData(snapshot, model, data)

    def bare() -> None:
        mujoco.mj_step(model, data)

    best = {"bare": np.inf, "full": np.inf}
    for _ in range(rounds):
        spent = {"bare": 0.0, "full": 0.0}
        for _ in range(max(1, steps // chunk)):
            for label, fn in (("bare", bare), ("full", rig.step)):
                mujoco.mj_copyData(data, model, snapshot)
                start = time.perf_counter()
                for _ in range(chunk):
                    fn()
                spent[label] += time.perf_counter() - start
        for label in best:
            best[label] = min(best[label], spent[label] / (max(1, steps // chunk) * chunk * rig.dt))
    mujoco.mj_copyData(data, model, snapshot)
    return best["bare"], best["full"]


def run(args: argparse.Namespace) -> int:
    seconds = args.seconds or 2.0
    scenes = [(f"trial scene, {name}", lambda n=name: _trial_rig(n)) for name in TRIAL_OBJECTS]
    scenes.append(("robot alone holding a 0.5 kg box", lambda: payload_rig(0.5, sensing=SensingConfig())))
    print(f"cost per simulated second, best of 3 interleaved rounds of {seconds:g} s (1 kHz)")
    print(f"{'scene':<40} {'(a) bare ms':>12} {'(b) full ms':>12} {'ratio':>7}")
    ratios = []
    for label, build in scenes:
        rig = build()
        bare, full = measure(rig, round(seconds / rig.dt))
        ratios.append(full / bare)
        print(f"{label:<40} {bare * 1e3:>12.1f} {full * 1e3:>12.1f} {full / bare:>7.2f}")
    trial_mean = float(np.mean(ratios[: len(TRIAL_OBJECTS)]))
    print(f"mean ratio on the trial scenes: {trial_mean:.2f} (target ≤ 1.5); robot-alone scene: {ratios[-1]:.2f}")
    return 0
