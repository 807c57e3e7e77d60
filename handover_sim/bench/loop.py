"""Cost of the whole trial loop against its own bare physics (``handover-sim bench loop``).

Real trials of the three methods on a light, a medium and a heavy object (one study
participant of ``experiments/regression.toml`` who meets all three, with the protocol's
own seeds) run as they do in a protocol. Every ``chunk`` steps of the loop, the trial's
state is copied (``mj_copyData``) into a scratch ``MjData`` and bare ``mj_step`` is timed
for ``chunk`` steps from that copy, in the same process, interleaved with the loop, so
machine noise hits both alike and the physics is timed on the trial's own contact states.

The loop's time is what the trial spends between the hook's bare-physics chunks (setup —
grasp and load measurement — excluded), read once per chunk: a CPU-clock read costs about
as much as a tenth of a step's Python here (~0.8 µs), so reading it twice a step, as this
bench did until issue 24, counted one read per step as loop time. The hook's own work
(the copy and the bare steps) is not counted; its per-step call (a step count) is. Both
are reported in ms of CPU time per simulated second; their ratio is the loop's overhead
over physics (target ≤ 1.4, issue 24).
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass

import mujoco

#: The trials: the experiment, its participant who meets all three objects, and a light,
#: a medium and a heavy object of it (0.02 kg, 0.33 kg, 1.13 kg).
EXPERIMENT = "regression"
PARTICIPANT = "P11"
OBJECTS = ("toothbrush", "mug", "bleach_cleanser")
#: The clock: this process's CPU time, not wall time: the machine is shared (2 cores, other
#: jobs), and a descheduled process would charge the wait to whichever side was running.
_clock = time.process_time
#: Simulated time of the uncounted warm-up trial (s).
WARM_UP_S = 0.3
#: Steps between snapshots, and bare steps timed from each (0.1 s at 1 kHz).
CHUNK = 100


@dataclass
class LoopCost:
    """Timings of one trial (CPU s; steps of the loop and of bare physics)."""

    trial_id: str
    loop_s: float = 0.0
    loop_steps: int = 0
    bare_s: float = 0.0
    bare_steps: int = 0
    dt: float = 0.0

    def per_sim_second(self) -> tuple[float, float]:
        """(loop, bare) CPU seconds per simulated second."""
        return self.loop_s / (self.loop_steps * self.dt), self.bare_s / (self.bare_steps * self.dt)


class _PhysicsTimer:
    """A step clock for `Trial.run(tick=…)`: counts the loop's steps and, every `chunk`
    of them, times them (one clock read) and bare `mj_step` from a copy of the trial's
    state (a trial's last, partial chunk is not counted)."""

    def __init__(self, cost: LoopCost, model: mujoco.MjModel, data: mujoco.MjData, chunk: int = CHUNK) -> None:
        self.cost, self.chunk = cost, chunk
        self.model, self.data = model, data
        cost.dt = float(model.opt.timestep)
        self._scratch = mujoco.MjData(model)
        self._left: float | None = None
        self._steps = 0

    def tick(self) -> None:
        self._steps += 1
        if self._steps < self.chunk and self._left is not None:
            return
        now = _clock()
        cost = self.cost
        if self._left is not None:  # the first call only starts the clock
            cost.loop_s += now - self._left
            cost.loop_steps += self._steps
            model, scratch = self.model, self._scratch
            mujoco.mj_copyData(scratch, model, self.data)
            start = _clock()
            for _ in range(self.chunk):
                mujoco.mj_step(model, scratch)
            cost.bare_s += _clock() - start
            cost.bare_steps += self.chunk
        self._steps = 0
        self._left = _clock()


def trial_specs(experiment: str = EXPERIMENT, participant: str = PARTICIPANT, objects=OBJECTS):
    """The protocol's own specs of `participant` × `objects` × every method."""
    from handover_sim.experiment.plan import plan
    from handover_sim.experiment.protocol import load_experiment

    specs = [s for s in plan(load_experiment(experiment)) if s.participant == participant and s.object in objects]
    specs.sort(key=lambda s: (objects.index(s.object), s.method))
    missing = {o for o in objects} - {s.object for s in specs}
    if missing:
        raise ValueError(f"{experiment}: participant {participant} does not meet {sorted(missing)}")
    return specs


def measure(spec, chunk: int = CHUNK):
    """Run one trial with the timer; (cost, result)."""
    from handover_sim.experiment.plan import resolve_job
    from handover_sim.trial.loop import Trial

    cost = LoopCost(spec.trial_id)
    trial = Trial(resolve_job(spec))
    result = trial.run(tick=_PhysicsTimer(cost, trial.model, trial.data, chunk).tick)
    return cost, result


def run(args: argparse.Namespace) -> int:
    specs = trial_specs()
    # Warm-up, not counted: imports and the numba kernels' cache load once per process
    # (a protocol's worker pays it once, not per trial).
    from dataclasses import replace

    warm = specs[0]
    measure(replace(warm, settings=replace(warm.settings, max_duration_s=WARM_UP_S)))
    print(f"trial loop vs bare mj_step from snapshots of the same trial every {CHUNK} steps "
          f"({EXPERIMENT}, {PARTICIPANT}); ms of CPU time per simulated second")
    print(f"{'trial':<40} {'outcome':<18} {'sim s':>6} {'loop ms':>8} {'bare ms':>8} {'ratio':>6}")
    loop_total = bare_total = loop_sim = bare_sim = 0.0
    for spec in specs:
        cost, result = measure(spec)
        if not cost.bare_steps:
            print(f"{spec.trial_id:<40} {result.outcome:<18} ended before {CHUNK} steps, skipped")
            continue
        loop, bare = cost.per_sim_second()
        print(f"{spec.trial_id:<40} {result.outcome:<18} {cost.loop_steps * cost.dt:>6.2f} "
              f"{loop * 1e3:>8.1f} {bare * 1e3:>8.1f} {loop / bare:>6.2f}")
        loop_total += cost.loop_s
        loop_sim += cost.loop_steps * cost.dt
        bare_total += cost.bare_s
        bare_sim += cost.bare_steps * cost.dt
    loop, bare = loop_total / loop_sim, bare_total / bare_sim
    print(f"overall ({loop_sim:.1f} simulated s): loop {loop * 1e3:.1f} ms, bare physics {bare * 1e3:.1f} ms "
          f"per simulated second (target ≤ 1.4): ratio {loop / bare:.2f}")
    return 0
