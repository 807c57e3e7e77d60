"""``handover-sim figure blr`` and ``handover-sim bench policies``."""

from __future__ import annotations

from handover_sim.cli import main


def test_figure_blr_writes_png(tmp_path, capsys):
    out = tmp_path / "fig.png"
    assert main(["figure", "blr", "--out", str(out), "--samples", "50"]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert str(out) in capsys.readouterr().out


def test_bench_policies_prints_every_component(capsys):
    assert main(["bench", "policies", "--seconds", "0.1"]) == 0
    text = capsys.readouterr().out
    for row in ("contact-model update", "firmness, closed form", "firmness, cvxpy", "planner step"):
        assert row in text
    assert "cvxpy / closed form" in text
