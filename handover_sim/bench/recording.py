"""``handover-sim bench recording``: one trial run with recording off and on, interleaved.

The trial is X01 / toothbrush / active_sensing with the lateral-push behaviour (no
release, so every run lasts the full ``--seconds``). "on" buffers every frame and
writes the `.rrd` at the end (`keep="all"`); the write is also timed on its own.
"""

from __future__ import annotations

import statistics
import tempfile
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

from handover_sim.experiment.plan import resolve_job
from handover_sim.trial.spec import TrialSettings, TrialSpec
from handover_sim.trial.loop import Trial
from handover_sim.viz.recorder import TrialRecorder

__all__ = ["run"]


def run(args: Any) -> int:
    seconds = float(args.seconds or 20.0)
    rounds = 3
    spec = TrialSpec(trial_id="bench/toothbrush/active_sensing", experiment="bench", participant="X01",
                     population="pilot", object="toothbrush", method="active_sensing", session_order=0,
                     plan_index=0, seed=0, behaviour="lateral_push",
                     settings=replace(TrialSettings(), max_duration_s=seconds))
    job = resolve_job(spec)
    wall = time.perf_counter()
    import rerun  # noqa: F401  (a one-off per process, reported apart from the per-trial cost)

    import_s = time.perf_counter() - wall
    off, on, writes, sizes, buffering = [], [], [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(rounds):
            for mode in ("off", "on"):
                trial = Trial(job)
                recorder = None
                if mode == "on":
                    recorder = TrialRecorder.to_file(Path(tmp) / f"{i}.rrd")
                    recorder.step = _timed(recorder.step, spent_in_step := [0.0])
                start = time.perf_counter()
                result = trial.run(recorder)
                spent = time.perf_counter() - start
                if recorder is None:
                    off.append(spent)
                    continue
                on.append(spent)
                writes.append(recorder.write_time_s)
                sizes.append(recorder.written.stat().st_size)
                buffering.append(spent_in_step[0] / round(result.sim_time_s / trial.rig.dt))
    t_off, t_on = statistics.median(off), statistics.median(on)
    size_mb = statistics.median(sizes) / 1e6
    per_step = statistics.median(buffering)
    step_s = t_off / (seconds / trial.rig.dt)
    print(f"recording cost per trial: {spec.trial_id}, {seconds:g} s simulated ({spec.behaviour}), "
          f"median of {rounds} interleaved runs")
    print(f"  recording off          {t_off:8.2f} s   (real-time factor {seconds / t_off:5.2f})")
    print(f"  recording on           {t_on:8.2f} s   (real-time factor {seconds / t_on:5.2f}), "
          f"{100 * (t_on - t_off) / t_off:+.1f} % (machine noise included; frames and diagnostics built)")
    print(f"    buffering, timed     {1e6 * per_step:8.2f} µs per 1 kHz step = {100 * per_step / step_s:.1f} % of "
          f"a {1e6 * step_s:.0f} µs step ({per_step * seconds / trial.rig.dt:.3f} s per trial)")
    print(f"    writing the .rrd     {statistics.median(writes):8.3f} s")
    print(f"  file size              {size_mb:8.2f} MB  ({size_mb / seconds:.2f} MB per simulated s)")
    print(f"  one-off rerun import   {import_s:8.3f} s per process")
    return 0


def _timed(fn: Any, total: list[float]) -> Any:
    """``fn`` wrapped to add its wall time to ``total[0]``."""

    def timed(*args: Any) -> None:
        start = time.perf_counter()
        fn(*args)
        total[0] += time.perf_counter() - start

    return timed
