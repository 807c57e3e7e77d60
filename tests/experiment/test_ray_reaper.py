"""The reaper of a local Ray instance (experiment/ray_reaper.py): when the driver dies
(``kill -9``), the Ray processes it started stop within seconds instead of the node's
agents hanging off init for a minute (issue 26)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

import handover_sim.experiment.ray_reaper as reaper_module

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the reaper reads /proc (Linux)")

REAPER = Path(reaper_module.__file__)

#: A stand-in driver: starts a Ray-named agent (its command line begins with ray::, as
#: Ray's agents' do) and a process that is not Ray's, each in a session of its own (so
#: neither dies with the driver), then the reaper, and sleeps.
DRIVER = textwrap.dedent("""
    import os, subprocess, sys, time
    agent = subprocess.Popen(["bash", "-c", "exec -a ray::FakeAgent sleep 120"], start_new_session=True)
    other = subprocess.Popen(["sleep", "120"], start_new_session=True)
    reaper = subprocess.Popen([sys.executable, "-I", sys.argv[1], str(os.getpid())], stdin=subprocess.PIPE,
                              start_new_session=True)
    print(agent.pid, other.pid, reaper.pid, flush=True)
    time.sleep(120)
""")


def _alive(pid: int) -> bool:
    """Running (a zombie waiting for init to reap it counts as gone)."""
    rest = reaper_module._stat(pid)
    return rest is not None and rest[0] != b"Z"


def _ray_named(name: str, seconds: int, **popen) -> subprocess.Popen:
    """A `sleep` whose command line reads ``ray::NAME`` (as Ray's processes' do), returned
    once it does: until bash has exec'd, /proc shows ``bash -c …`` (on a loaded machine
    for a while), which the reaper rightly ignores."""
    process = subprocess.Popen(["bash", "-c", f"exec -a ray::{name} sleep {seconds}"], **popen)
    deadline = time.monotonic() + 10.0
    while not reaper_module._is_ray(process.pid):
        assert time.monotonic() < deadline and process.poll() is None, "the stand-in never became ray::-named"
        time.sleep(0.01)
    return process


def _cmdline(pid: int) -> bytes:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return b""


def _wait_gone(pids, timeout_s: float) -> list[int]:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        left = [pid for pid in pids if _alive(pid)]
        if not left:
            return []
        time.sleep(0.1)
    return [pid for pid in pids if _alive(pid)]


def _start_driver():
    driver = subprocess.Popen([sys.executable, "-c", DRIVER, str(REAPER)], stdout=subprocess.PIPE, text=True)
    agent, other, reaper = (int(v) for v in driver.stdout.readline().split())
    return driver, agent, other, reaper


def test_a_killed_driver_s_ray_processes_are_stopped_and_nothing_else():
    driver, agent, other, reaper = _start_driver()
    try:
        # The agent must show up in one of the reaper's once-a-second scans first.
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and b"ray::" not in _cmdline(agent):
            time.sleep(0.05)
        time.sleep(2 * reaper_module.SCAN_S + 0.5)
        assert _alive(agent) and _alive(other) and _alive(reaper)
        driver.kill()  # kill -9: no cleanup of the driver's runs
        driver.wait()
        assert _wait_gone([agent, reaper], timeout_s=10) == [], "the Ray-named process outlived its driver"
        assert _alive(other), "the reaper stopped a process that is not Ray's"
    finally:
        for pid in (agent, other, reaper):
            if _alive(pid):
                os.kill(pid, signal.SIGKILL)
        driver.kill()


def test_the_reaper_ends_with_its_input_and_stops_only_its_driver_s_descendants():
    driver = subprocess.Popen(["sleep", "60"])  # a driver with no Ray under it
    bystander = _ray_named("Bystander", 60, start_new_session=True)
    reaper = subprocess.Popen([sys.executable, "-I", str(REAPER), str(driver.pid)], stdin=subprocess.PIPE)
    try:
        time.sleep(reaper_module.SCAN_S + 0.5)
        reaper.stdin.close()  # what the executor does after ray.shutdown()
        assert reaper.wait(timeout=10) == 0
        assert _alive(bystander.pid), "a Ray process of another driver was stopped"
    finally:
        for process in (driver, bystander, reaper):
            process.kill()
            process.wait()


def test_reap_skips_a_reused_pid():
    sleeper = _ray_named("Sleeper", 60)
    try:
        table = reaper_module._processes()
        start = table[sleeper.pid][1]
        assert reaper_module.reap({sleeper.pid: start + 1}, grace_s=0.1) == [], "another start time: not the same process"
        assert sleeper.poll() is None
        assert reaper_module.reap({sleeper.pid: start}, grace_s=2.0) == [sleeper.pid]
        assert sleeper.wait(timeout=5) == -signal.SIGTERM
    finally:
        if sleeper.poll() is None:
            sleeper.kill()


@pytest.mark.slow  # starts a real Ray instance (~15 s on 2 cores)
def test_kill_9_of_a_ray_protocol_leaves_no_ray_process(tmp_path):
    pytest.importorskip("ray", reason="Ray is not installed (pip install -e '.[cluster]')")
    driver = subprocess.Popen([sys.executable, "-m", "handover_sim.cli", "protocol", "smoke", "--executor", "ray",
                               "--workers", "1", "--out", str(tmp_path / "run")],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    seen: dict[int, int] = {}
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            table = reaper_module._processes()
            seen.update({pid: start for pid, start in reaper_module._descendants({driver.pid}, table).items()
                         if reaper_module._is_ray(pid)})
            agents = [pid for pid in seen if b"Agent" in _cmdline(pid)
                      ] if seen else []
            reaping = any(b"ray_reaper" in _cmdline(pid)
                          for pid in reaper_module._descendants({driver.pid}, table))
            if len(agents) >= 2 and reaping:  # the node's DashboardAgent and RuntimeEnvAgent
                break
            time.sleep(0.2)
        else:
            pytest.fail("the Ray instance's agents (and the reaper) did not start within 120 s")
        time.sleep(2 * reaper_module.SCAN_S + 0.5)
        driver.kill()
        driver.wait()
        left = _wait_gone(list(seen), timeout_s=15)
        assert left == [], f"Ray processes outlived the killed driver: {left}"
    finally:
        driver.kill()
        for pid, start in seen.items():
            if reaper_module._same(pid, start):
                os.kill(pid, signal.SIGKILL)
