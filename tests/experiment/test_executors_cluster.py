"""A real two-node Ray cluster, started as a new user would (`ray start --head`, then
`ray start --address` for a worker node, one CPU each), runs the smoke protocol with
`--executor ray --address`; its table compares IDENTICAL to the local executor's. The
nodes are stopped by their process groups (never `ray stop`, which would stop every
Ray on the machine), and no process of theirs may remain."""

import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

from handover_sim.experiment.compare import compare_runs

pytest.importorskip("ray")
pytestmark = [pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc"),
              # Two Ray nodes start in about 15 s and the 12 smoke trials run twice (the
              # cluster's two 1-CPU nodes, then the local pool): about 1-2 min on an idle
              # 2-core machine, several on a loaded one.
              pytest.mark.slow]

BIN = Path(sys.executable).parent
#: How long a node may take to come up on a loaded machine (s).
START_TIMEOUT_S = 180


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _node(args: list[str], temp_dir: str, log: Path) -> subprocess.Popen:
    """`ray start … --block` in its own process group (so the test can stop exactly it)."""
    command = [str(BIN / "ray"), "start", *args, "--num-cpus", "1", "--node-ip-address", "127.0.0.1",
               "--temp-dir", temp_dir, "--disable-usage-stats", "--block"]
    return subprocess.Popen(command, stdout=log.open("w"), stderr=subprocess.STDOUT, start_new_session=True,
                            env=os.environ | {"RAY_USAGE_STATS_ENABLED": "0"})


def _table() -> dict[int, tuple[int, int, str, str]]:
    """pid → (parent, process group, start time, command line) of every process."""
    out = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text().rsplit(")", 1)[1].split()
                command = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace").strip()
            except OSError:
                continue
            out[int(entry.name)] = (int(stat[1]), int(stat[2]), stat[19], command)
    return out


def _descendants(roots: set[int]) -> set[tuple[int, str]]:
    """(pid, start time) of the processes below `roots` (gcs_server, raylet, ray:: workers, …)."""
    table, found, frontier = _table(), set(), set(roots)
    while frontier:
        frontier = {pid for pid, (parent, *_) in table.items() if parent in frontier and pid not in found}
        found |= frontier
    return {(pid, table[pid][2]) for pid in found}


def _ours(groups: set[int], marker: str, seen: set[tuple[int, str]]) -> list[tuple[int, str]]:
    """Live processes of the nodes: in their process groups, seen below them, or naming
    `marker` (their temp dir) in the command line."""
    return [(pid, command) for pid, (_, pgid, start, command) in _table().items()
            if pgid in groups or (pid, start) in seen or marker in command]


def _alive_cpus(address: str) -> float:
    code = ("import ray; ray.init(address=%r, include_dashboard=False, logging_level='ERROR'); "
            "print(sum(n['Resources'].get('CPU', 0) for n in ray.nodes() if n['Alive']))" % address)
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    return float(done.stdout.strip().splitlines()[-1]) if done.returncode == 0 and done.stdout.strip() else 0.0


def _stop(nodes: list[subprocess.Popen]) -> None:
    for node in nodes:
        try:
            os.killpg(node.pid, signal.SIGTERM)
        except ProcessLookupError:
            pass
    for node in nodes:
        try:
            node.wait(timeout=30)
        except subprocess.TimeoutExpired:
            os.killpg(node.pid, signal.SIGKILL)
            node.wait(timeout=10)


def test_two_node_cluster_runs_the_smoke_protocol_identical_to_local(tmp_path):
    port = _free_port()
    address = f"127.0.0.1:{port}"
    temp_dir = tempfile.mkdtemp(prefix="hs-ray-", dir="/tmp")  # short: Ray's socket paths are length-limited
    nodes = [_node(["--head", "--port", str(port), "--include-dashboard=false"], temp_dir, tmp_path / "head.log")]
    groups, seen = {nodes[0].pid}, set()
    try:
        deadline = time.monotonic() + START_TIMEOUT_S
        while _alive_cpus(address) < 1:
            assert nodes[0].poll() is None and time.monotonic() < deadline, (tmp_path / "head.log").read_text()
            time.sleep(2)
        nodes.append(_node(["--address", address], temp_dir, tmp_path / "worker.log"))
        groups.add(nodes[1].pid)
        while (cpus := _alive_cpus(address)) < 2:
            assert nodes[1].poll() is None and time.monotonic() < deadline, (tmp_path / "worker.log").read_text()
            time.sleep(2)
        assert cpus == 2  # two nodes of one CPU each
        on_cluster = subprocess.run(
            [str(BIN / "handover-sim"), "protocol", "smoke", "--executor", "ray", "--address", address, "--out",
             str(tmp_path / "ray"), "--record", "none"], capture_output=True, text=True, timeout=1800)
        assert on_cluster.returncode == 0, on_cluster.stderr[-3000:]
    finally:
        seen = _descendants(groups)
        _stop(nodes)
        time.sleep(2)
        left = _ours(groups, temp_dir, seen)
        for pid, _ in left:  # never leave them running, also when the test fails
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        shutil.rmtree(temp_dir, ignore_errors=True)
    assert len(seen) >= 4, seen  # at least gcs_server and a raylet per node were watched
    local = subprocess.run([str(BIN / "handover-sim"), "protocol", "smoke", "--workers", "2", "--out",
                            str(tmp_path / "local"), "--record", "none"], capture_output=True, text=True, timeout=1800)
    assert local.returncode == 0, local.stderr[-3000:]
    comparison = compare_runs(str(tmp_path / "local"), str(tmp_path / "ray"))
    assert comparison.rows == 12 and comparison.identical, (comparison.missing_trials, comparison.cells[:5])
    assert not left, f"Ray processes left behind after stopping the nodes: {left}"
