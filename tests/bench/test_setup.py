"""``handover-sim bench setup``: a common-pairing experiment with a set-up per trial and
one per paired cell, back to back; the figures and that the rows are identical."""

from __future__ import annotations

import re
import textwrap

from handover_sim.cli import main


def test_bench_setup_prints_both_ways_and_identical_rows(capsys, tmp_path):
    experiment = tmp_path / "tiny.toml"
    experiment.write_text(textwrap.dedent("""\
        name = "tiny"
        population = "pilot"
        participants = ["X01"]
        objects = ["toothbrush"]
        objects_per_participant = 1
        participants_per_object = 1
        methods = ["force_thr", "weight_thr"]
        master_seed = 7
        pairing = "independent"

        [trial]
        max_duration_s = 8.0
    """))
    assert main(["bench", "setup", "--experiment", str(experiment), "--workers", "1"]) == 0
    out = capsys.readouterr().out
    assert "2 trials in 1 paired cells" in out
    assert re.search(r"a set-up per trial: wall +[\d.]+ s, CPU +[\d.]+ s; 2 set-ups simulated", out)
    assert re.search(r"a set-up per cell: wall +[\d.]+ s, CPU +[\d.]+ s; 1 set-ups simulated", out)
    assert "rows identical" in out
