"""In a real browser (headless Chromium, skipped where it is not installed): a failed
trial served by `view --web` renders in rerun's web viewer — not its loading screen,
no crash — and a run's report.html shows its chart and tables, fetching nothing.

Set HANDOVER_SIM_SCREENSHOTS=DIR to keep the screenshots (the README's come from there).
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import re
import shutil
import time
from pathlib import Path

import pytest

from tests.viz.browser import chromium, missing_reason, picture

pytestmark = pytest.mark.skipif(missing_reason() is not None, reason=missing_reason() or "")

#: A quick failing trial: ForceThr lets go of the mug at the first touch from below,
#: and the mug falls (premature release, ~1.7 s simulated).
TRIAL = ["--object", "mug", "--participant", "P03", "--method", "force_thr", "--behaviour", "touch_from_below",
         "--max-duration", "4"]
#: How long the viewer may take to render (s): its WebAssembly is compiled and the
#: layout drawn in software; on a 2-core machine loaded ~15-fold this took 180-210 s.
RENDER_TIMEOUT_S = 280
#: Texts of the web viewer's crash and load-error pages (its index.html).
CRASH_TEXTS = ("Rerun has crashed", "An error occurred during loading")


def _keep(path: Path, **figures: object) -> None:
    """Copy a screenshot to $HANDOVER_SIM_SCREENSHOTS, with what was measured on it (NAME.json)."""
    if os.environ.get("HANDOVER_SIM_SCREENSHOTS"):
        target = Path(os.environ["HANDOVER_SIM_SCREENSHOTS"])
        target.mkdir(parents=True, exist_ok=True)
        shutil.copy(path, target / path.name)
        (target / path.with_suffix(".json").name).write_text(json.dumps(figures, indent=1, default=str) + "\n")


@pytest.fixture(scope="module")
def failed_trial(tmp_path_factory) -> Path:
    from handover_sim.cli import main

    path = tmp_path_factory.mktemp("browser") / "P03__mug__force_thr.rrd"
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert main(["trial", *TRIAL, "--record", str(path), "--json"]) == 0
    assert json.loads(out.getvalue())["outcome"] == "premature_release"
    return path


def test_a_failed_trial_renders_in_the_web_viewer(failed_trial, tmp_path):
    from handover_sim.commands.view import blueprint_file
    from handover_sim.viz.web_viewer import WebViewer, free_port

    with WebViewer([blueprint_file(), failed_trial], web_port=free_port()) as viewer, chromium() as browser:
        page = browser.page
        start = time.monotonic()

        def screenshot(name: str):
            left_ms = max(30.0, RENDER_TIMEOUT_S - (time.monotonic() - start)) * 1000
            return picture(page.screenshot(path=tmp_path / name, timeout=left_ms))

        page.goto(viewer.url, wait_until="load", timeout=RENDER_TIMEOUT_S * 1000)
        loading = screenshot("viewer_loading.png")
        shots = []

        def rendered(shot) -> bool:
            # The whole layout is drawn: far more drawn pixels and colours than the loading screen.
            return shot.content > max(0.08, 5 * loading.content) and shot.colours > 2 * loading.colours

        shot = loading
        while time.monotonic() - start < RENDER_TIMEOUT_S and not rendered(shot):
            time.sleep(2)
            shot = screenshot("viewer_failed_trial.png")
            shots.append((round(time.monotonic() - start), str(shot)))
        if rendered(shot):  # one more once the plots have settled, for the picture kept
            time.sleep(2)
            shot = screenshot("viewer_failed_trial.png")
        text = page.inner_text("body")
        errors = [line for line in browser.console if "crashed" in line or "panicked" in line]
    _keep(tmp_path / "viewer_failed_trial.png", loading=str(loading), rendered=str(shot), polls=shots,
          seconds=round(time.monotonic() - start))
    assert not any(t in text for t in CRASH_TEXTS) and not errors, (text[:400], errors)
    assert loading.content < 0.03, f"the first screenshot is not the loading screen: {loading}"
    assert rendered(shot), (
        f"after {time.monotonic() - start:.0f} s the viewer still looks like its loading screen "
        f"({loading}): {shots}")


def _report_run(directory: Path, recording: Path) -> Path:
    """A run folder of 40 trials (two methods, known outcomes) with one failure's recording."""
    import numpy as np

    from handover_sim.experiment.report import write_report
    from handover_sim.experiment.store import RunFolder
    from handover_sim.viz.rrd import recording_path

    rng = np.random.default_rng(0)
    rows = []
    for p in range(4):
        for i in range(5):
            for method, p_success in (("active_sensing", 0.9), ("force_thr", 0.6)):
                ok = rng.random() < p_success
                rows.append({"trial_id": f"P0{p}/o{i}/{method}", "plan_index": len(rows), "participant": f"P0{p}",
                             "object": f"o{i}", "method": method, "weight_class": ("light", "heavy")[i % 2],
                             "first_behaviour": ("firm_grasp", "lateral_push")[p % 2],
                             "outcome": "success" if ok else "premature_release", "reason": "",
                             "behaviours": "reach>firm_grasp", "first_contact_time_s": 1.0,
                             "release_time_s": 1.5, "handover_time_s": 0.5, "peak_lateral_force_n": 1.0,
                             "peak_force_n": 2.0})
    folder = RunFolder(directory)
    folder.prepare(resume=False)
    folder.append(rows)
    failed = next(r["trial_id"] for r in rows if r["outcome"] != "success")
    folder.recordings.mkdir(exist_ok=True)
    shutil.copy(recording, recording_path(folder.recordings, failed))
    write_report(directory)
    return directory


def test_report_html_shows_its_chart_and_tables_offline(failed_trial, tmp_path):
    run = _report_run(tmp_path / "run", failed_trial)
    md = (run / "report.md").read_text()
    headings = [line.lstrip("#").strip() for line in md.splitlines() if line.startswith("## ")]
    tables = md.count("\n|---")
    with chromium(1200, 900) as browser:
        page = browser.page
        page.goto((run / "report.html").as_uri())
        page.screenshot(path=tmp_path / "report_html.png", full_page=True)
        shown = page.evaluate("[...document.querySelectorAll('h2')].map(h => h.textContent)")
        rows = page.evaluate("[...document.querySelectorAll('table')].map(t => t.rows.length)")
        image = page.evaluate("(() => { const i = document.images[0]; return [i.complete, i.naturalWidth, "
                              "i.naturalHeight]; })()")
        chart = picture(page.locator("img").first.screenshot())
        command = page.locator("code.command").first.inner_text()
        refused = list(browser.refused)
    _keep(tmp_path / "report_html.png", chart=str(chart), headings=shown, table_rows=rows, refused=refused)
    assert refused == [], f"report.html asked the network for {refused}"
    assert shown == headings and len(headings) >= 4
    assert len(rows) == tables and all(n >= 2 for n in rows)
    assert image[0] and image[1] > 300 and image[2] > 200, image
    assert chart.content > 0.10 and chart.colours > 50, f"the chart looks empty: {chart}"
    assert re.fullmatch(rf"handover-sim view {re.escape(str(run))} --web --trial P0\d/o\d/\w+", command), command
