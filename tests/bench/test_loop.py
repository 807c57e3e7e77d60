"""``handover-sim bench loop``: the timer hook counts what it claims and leaves the trial
untouched."""

from __future__ import annotations

import math
from dataclasses import replace

from handover_sim.bench import loop
from handover_sim.experiment.plan import resolve_job
from handover_sim.trial.loop import Trial


def _short(spec, seconds: float = 0.35):
    return replace(spec, settings=replace(spec.settings, max_duration_s=seconds))


def test_trials_are_the_three_methods_on_a_light_a_medium_and_a_heavy_object():
    from handover_sim.objects import get_object

    specs = loop.trial_specs()
    assert len(specs) == 9
    assert {s.method for s in specs} == {"active_sensing", "force_thr", "weight_thr"}
    assert [get_object(s.object).weight_class for s in specs[::3]] == ["light", "medium", "heavy"]


def test_timer_counts_the_loop_and_a_bare_chunk_per_100_steps_without_moving_the_trial():
    spec = _short(loop.trial_specs()[0])
    plain = Trial(resolve_job(spec)).run()
    cost, timed = loop.measure(spec)
    # The hook only copies the state out: the trial is the one run without it.
    assert timed.to_row().keys() == plain.to_row().keys()
    for key, value in plain.to_row().items():
        if key in ("wall_time_s", "real_time_factor"):
            continue
        other = timed.to_row()[key]
        assert value == other or (isinstance(value, float) and math.isnan(value) and math.isnan(other)), key
    steps = round(timed.sim_time_s / cost.dt)
    # The first step's tick starts the clock; each full chunk of 100 loop steps after it is
    # timed (one clock read) and followed by 100 bare steps; the last, partial one is not.
    assert cost.loop_steps == cost.bare_steps == loop.CHUNK * ((steps - 1) // loop.CHUNK) > 0
    loop_s, bare_s = cost.per_sim_second()
    assert loop_s > 0 and bare_s > 0
