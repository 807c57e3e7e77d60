"""``handover-sim bench protocol``: an experiment run from scratch, its figures printed."""

from __future__ import annotations

import re

from handover_sim.cli import main


def test_bench_protocol_prints_cpu_success_rates_and_ends_with_the_wall_time(capsys, tmp_path):
    assert main(["bench", "protocol", "--experiment", "smoke", "--workers", "1", "--out", str(tmp_path / "run")]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[0].startswith("experiment smoke: 12 trials")
    cpu = float(re.search(r"CPU time: ([\d.]+) s", "\n".join(lines)).group(1))
    wall = float(re.fullmatch(r"wall time \(target .*\): ([\d.]+) s", lines[-1]).group(1))
    assert 0 < wall and 0 < cpu
    success = next(line for line in lines if line.startswith("success: "))
    assert all(method in success for method in ("active_sensing", "force_thr", "weight_thr"))
    # The run folder holds the 12 trials (the bench runs the real protocol).
    assert len(list((tmp_path / "run" / "trials").glob("part-*.parquet"))) >= 1
