"""Interruption and processes: Ctrl-C keeps every finished trial and stops within 2 s;
`kill -9` leaves no worker behind; --resume then completes the plan exactly once."""

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from handover_sim.experiment.store import RunFolder

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc (Linux)")

ROOT = Path(__file__).resolve().parents[2]


def _env() -> dict:
    return os.environ | {"PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))}


def _session_processes(sid: int) -> list[int]:
    """Live (not zombie) processes of session `sid`."""
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[3]) == sid and fields[0] != "Z":
                found.append(int(entry.name))
    return found


def _wait_gone(sid: int, seconds: float) -> list[int]:
    deadline = time.monotonic() + seconds
    while (left := _session_processes(sid)) and time.monotonic() < deadline:
        time.sleep(0.05)
    return left


DRAIN = textwrap.dedent("""
    import json, os, signal, sys, threading, time
    from handover_sim.experiment.executors import ProcessExecutor

    def job(x):
        time.sleep(x)
        return x

    got, start = [], time.monotonic()
    threading.Timer(1.0, lambda: os.kill(os.getpid(), signal.SIGINT)).start()
    try:
        for x in ProcessExecutor(2).map_unordered(job, [0.05, 0.06, 0.07, 0.08, 60.0, 61.0]):
            got.append(x)
            time.sleep(0.6)   # a slow consumer: results wait, finished, in the pool
    except KeyboardInterrupt:
        print(json.dumps({"got": got, "stopped_after_s": time.monotonic() - start - 1.0}), flush=True)
""")


def test_sigint_collects_finished_results_and_stops_the_workers():
    process = subprocess.run([sys.executable, "-c", DRAIN], capture_output=True, text=True, timeout=60,
                             env=_env(), start_new_session=True)
    assert process.returncode == 0, process.stderr
    result = json.loads(process.stdout)
    assert sorted(result["got"]) == [0.05, 0.06, 0.07, 0.08]   # all four finished ones, none of the long ones
    assert result["stopped_after_s"] < 2.0
    assert "Traceback" not in process.stderr


@pytest.fixture
def smoke(tmp_path) -> Path:
    """experiments/smoke.toml with trials capped at 5 s simulated (the test stays short)."""
    path = tmp_path / "smoke.toml"
    text = (ROOT / "experiments" / "smoke.toml").read_text()
    assert "max_duration_s = 30.0" in text
    path.write_text(text.replace("max_duration_s = 30.0", "max_duration_s = 5.0"))
    return path


def _command(experiment: Path, out: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "handover_sim.cli", "protocol", str(experiment), "--out", str(out),
            "--workers", "2", "--record", "none", "--no-report", *extra]


def _protocol(experiment: Path, out: Path, *extra: str) -> subprocess.Popen:
    return subprocess.Popen(_command(experiment, out, *extra), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=_env(), start_new_session=True)


def _children(pid: int) -> list[int]:
    return [p for p in _session_processes(pid) if p != pid]


@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_ctrl_c_keeps_finished_trials_exits_within_2_s_and_resumes_exactly_once(smoke, tmp_path, sig, code):
    """Ctrl-C (SIGINT to the process group) and SIGTERM (a scheduler, `timeout`, `kill`)."""
    out = tmp_path / "run"
    process = _protocol(smoke, out, "--limit", "4")
    folder = RunFolder(out)
    deadline = time.monotonic() + 120
    while process.poll() is None and time.monotonic() < deadline:
        if folder.part_files() and len(RunFolder(out).load()) >= 1:
            break
        time.sleep(0.05)
    assert process.poll() is None, "the run ended before it could be interrupted"
    os.killpg(process.pid, sig)          # Ctrl-C in a terminal; a scheduler's SIGTERM
    start = time.monotonic()
    _, err = process.communicate(timeout=30)
    assert time.monotonic() - start < 2.0
    assert process.returncode == code, err
    message = [line for line in err.splitlines() if "interrupted" in line]
    assert len(message) == 1 and "--resume" in message[0] and "Traceback" not in err
    assert not _wait_gone(process.pid, 2.0), "worker processes outlived the run"
    stored = RunFolder(out).load()
    assert 1 <= len(stored) < 4
    resumed = subprocess.run(_command(smoke, out, "--limit", "4", "--resume"), capture_output=True, text=True,
                             env=_env(), timeout=300)
    assert resumed.returncode == 0, resumed.stderr
    table = RunFolder(out).load()
    assert table["trial_id"].is_unique and list(table["plan_index"]) == list(range(4))
    kept = table.set_index("trial_id").loc[stored["trial_id"], "seed"]
    assert list(kept) == list(stored["seed"])       # the stored trials were kept, not re-run


def test_kill_9_leaves_no_worker_behind(smoke, tmp_path):
    process = _protocol(smoke, tmp_path / "run")
    deadline = time.monotonic() + 120
    while len(_children(process.pid)) < 2 and time.monotonic() < deadline and process.poll() is None:
        time.sleep(0.05)
    workers = _children(process.pid)
    assert len(workers) >= 2, "the pool's workers never started"
    time.sleep(1.0)                                  # the workers are running trials now
    process.kill()
    process.wait()
    assert not _wait_gone(process.pid, 5.0), "processes of the killed run are still alive"


def test_a_second_writer_of_a_run_folder_is_refused_while_the_first_runs(smoke, tmp_path):
    from handover_sim.errors import ConfigError
    from handover_sim.experiment.runner import run_protocol

    out = tmp_path / "run"
    process = _protocol(smoke, out, "--limit", "6")
    try:
        deadline = time.monotonic() + 120
        while not (out / ".writer.lock").exists() or not (out / ".writer.lock").read_text():
            assert process.poll() is None and time.monotonic() < deadline, "the first run never took the folder"
            time.sleep(0.05)
        with pytest.raises(ConfigError, match=f"being written by process {process.pid} "):
            run_protocol(str(smoke), str(out), workers=1, resume=True, record="none")
    finally:
        process.kill()
        process.communicate(timeout=30)
    # Once the writer is gone the folder resumes (the lock dies with its process).
    table = run_protocol(str(smoke), str(out), workers=1, resume=True, record="none", limit=6)
    assert len(table) == 6 and table["trial_id"].is_unique
