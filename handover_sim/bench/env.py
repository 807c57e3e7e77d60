"""The environment's cost over the plain trial loop (``handover-sim bench env``).

The same trials both ways, interleaved in one process: the bench-loop trials
(`handover_sim.bench.loop`: one regression participant, a light, a medium and a heavy
object) of active_sensing, run (1) as the protocol runs them (`Trial.run`, the policy
at its step period) and (2) through `ReleaseEnv` with the probe motion and an agent that
answers active_sensing's own verdict (``info["method_release"]``), so both runs are the
same trial to the step (checked: outcome and end time), in REPEATS rounds that
alternate which side runs first. Each side is timed in CPU time
from building the trial to its end (reset and steps for the environment); the
environment's ratio over the plain loop has a target of ≤ 1.1 (issue 22).
"""

from __future__ import annotations

import argparse
import time

from handover_sim.bench.loop import EXPERIMENT, OBJECTS, PARTICIPANT, trial_specs

#: This process's CPU time (the machine is shared).
_clock = time.process_time
METHOD = "active_sensing"
#: Rounds over the trials, alternating which side runs first (the machine is shared:
#: one round's per-trial ratios scatter by ±10 %).
REPEATS = 4


def _trial_alone(job) -> tuple[float, object]:
    """(CPU s, result) of the job run as a plain `Trial`, without the environment."""
    from handover_sim.trial.loop import Trial

    start = _clock()
    result = Trial(job).run()
    return _clock() - start, result


def _through_env(env, trial_id: str) -> tuple[float, int, object]:
    start = _clock()
    _, info = env.reset(options={"trial": trial_id})
    decisions, terminated = 0, False
    while not terminated:
        _, _, terminated, _, info = env.step(int(info["method_release"]))
        decisions += 1
    return _clock() - start, decisions, env.trial.result


def run(args: argparse.Namespace) -> int:
    from handover_sim.env import ReleaseEnv

    specs = [s for s in trial_specs(EXPERIMENT, PARTICIPANT, OBJECTS) if s.method == METHOD]
    env = ReleaseEnv(experiment=EXPERIMENT, motion="probe")
    jobs = {spec.trial_id: env.source.planned(spec.trial_id) for spec in specs}
    # Warm-up, not counted: imports and the numba kernels' cache load once per process.
    _trial_alone(jobs[specs[0].trial_id])
    _through_env(env, specs[0].trial_id)
    print(f"{METHOD} trials of {EXPERIMENT} ({PARTICIPANT}) as the protocol runs them vs through the environment "
          f"(probe motion, {env.decision_rate_hz:g} Hz decisions, the agent answering the method's verdict); CPU s")
    print(f"{'trial':<40} {'outcome':<18} {'sim s':>6} {'plain s':>8} {'env s':>8} {'decisions':>9} {'ratio':>6}")
    plain_total = env_total = 0.0
    decisions_total = 0
    for rep in range(REPEATS):
        for spec in specs:
            # Alternate which side runs first, so a drift of the machine's load hits both.
            if rep % 2:
                env_s, decisions, through = _through_env(env, spec.trial_id)
                plain_s, plain = _trial_alone(jobs[spec.trial_id])
            else:
                plain_s, plain = _trial_alone(jobs[spec.trial_id])
                env_s, decisions, through = _through_env(env, spec.trial_id)
            if (through.outcome, through.end_time_s) != (plain.outcome, plain.end_time_s):
                print(f"{spec.trial_id}: the environment's trial differs ({through.outcome} at "
                      f"{through.end_time_s} s vs {plain.outcome} at {plain.end_time_s} s)")
                return 1
            print(f"{spec.trial_id:<40} {plain.outcome:<18} {plain.end_time_s:>6.2f} {plain_s:>8.2f} {env_s:>8.2f} "
                  f"{decisions:>9} {env_s / plain_s:>6.3f}")
            plain_total += plain_s
            env_total += env_s
            decisions_total += decisions
    print(f"overall: {decisions_total / env_total:.0f} decisions per CPU second; environment / plain loop "
          f"{env_total / plain_total:.3f} (target ≤ 1.1)")
    return 0
