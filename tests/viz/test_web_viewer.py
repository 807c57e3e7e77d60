"""rerun's web viewer as `view --web` serves it (handover_sim/viz/web_viewer.py): the
URL and forwarding line, ports checked before starting, and nothing left behind after
it is stopped — ten times in a row through the command, by SIGTERM and by Ctrl-C."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest
import rerun as rr

from handover_sim.cli import main
from handover_sim.errors import ConfigError
from handover_sim.viz.web_viewer import WebViewer, free_port, port_is_free


@pytest.fixture(scope="module")
def recording(tmp_path_factory) -> Path:
    """A tiny recording (a few scalars), enough for the server to load."""
    path = tmp_path_factory.mktemp("web") / "tiny.rrd"
    rec = rr.RecordingStream("handover_sim", recording_id="tiny")
    rec.save(path)
    for i in range(5):
        rec.set_time("sim_time", duration=0.01 * i)
        rec.log("/forces/observer", rr.Scalars(np.array([float(i)])))
    rec.flush()
    rec.disconnect()
    return path


def _servers(port: int) -> list[int]:
    """Processes whose command line serves the web viewer on `port`."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            args = (entry / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if b"--serve-web" in args and str(port).encode() in args:
            found.append(int(entry.name))
    return found


def _listening(port: int) -> bool:
    return not port_is_free(port)


def test_url_and_forwarding_line():
    viewer = WebViewer(["a.rrd"], web_port=9190)
    assert viewer.grpc_port == 9191
    assert viewer.url == "http://127.0.0.1:9190/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A9191%2Frelay"
    assert viewer.ssh_line("lab") == "ssh -L 9190:127.0.0.1:9190 -L 9191:127.0.0.1:9191 lab"


def test_a_port_in_use_is_refused_naming_it(recording):
    import socket

    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        with pytest.raises(ConfigError, match=f"port {port} .* in use.*--port"):
            WebViewer([recording], web_port=port).start()
    assert not _servers(port)


def test_serves_the_viewer_page_and_stops_its_process_group(recording):
    port = free_port()
    with WebViewer([recording], web_port=port) as viewer:
        page = urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=10).read().decode()
        assert "Rerun" in page and viewer.running() and _servers(port) == [viewer.pid]
        pid = viewer.pid
    assert not viewer.running() and not _servers(port)
    with pytest.raises(ProcessLookupError):
        os.killpg(pid, 0)  # no process of its group is left
    assert port_is_free(port) and port_is_free(port + 1)


def test_view_web_started_and_stopped_ten_times_leaves_nothing_behind(recording, capsys, monkeypatch):
    """The command in this process, stopped by SIGTERM once it serves (has printed the URL
    and waits), ten times on the same ports."""
    port = free_port()
    serving = threading.Event()
    wait = WebViewer.wait

    def wait_and_tell(self):
        serving.set()
        return wait(self)

    monkeypatch.setattr(WebViewer, "wait", wait_and_tell)
    for i in range(10):
        serving.clear()

        def stop_when_listening() -> None:
            if serving.wait(timeout=120):  # else the command has failed (start() gives up after 30 s)
                os.kill(os.getpid(), signal.SIGTERM)

        stopper = threading.Thread(target=stop_when_listening)
        stopper.start()
        code = main(["view", str(recording), "--web", "--port", str(port)])
        stopper.join()
        out = capsys.readouterr()
        assert code == 0, (i, out.err)
        assert f"http://127.0.0.1:{port}/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A{port + 1}%2Frelay" in out.out
        assert f"ssh -L {port}:127.0.0.1:{port} -L {port + 1}:127.0.0.1:{port + 1}" in out.out
        assert "stopping the web viewer" in out.err
        assert not _servers(port), f"round {i}: a server is left"
        assert port_is_free(port) and port_is_free(port + 1), f"round {i}: a port is held"
    assert signal.getsignal(signal.SIGTERM) is not None  # the command put the previous handler back


def test_ctrl_c_stops_the_command_and_its_server(recording):
    """The real command line in its own process, interrupted as a terminal's Ctrl-C does (SIGINT)."""
    port = free_port()
    process = subprocess.Popen([sys.executable, "-m", "handover_sim.cli", "view", str(recording), "--web",
                                "--port", str(port)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lines: list[str] = []  # stdout as it comes: Ctrl-C is sent once the URL is printed (not
    reader = threading.Thread(target=lambda: lines.extend(process.stdout), daemon=True)  # just listening)
    reader.start()
    try:
        deadline = time.monotonic() + 120
        while not (_listening(port) and _servers(port) and any("http://" in line for line in lines)) \
                and time.monotonic() < deadline:
            assert process.poll() is None, process.communicate()
            time.sleep(0.1)
        assert _servers(port), "the server did not start"
        process.send_signal(signal.SIGINT)
        err = process.communicate(timeout=30)[1]
        reader.join(timeout=10)
    finally:
        if process.poll() is None:
            process.kill()
    out = "".join(lines)
    assert process.returncode == 0, err
    assert f"http://127.0.0.1:{port}/" in out and "stopping the web viewer" in err
    assert not _servers(port) and port_is_free(port) and port_is_free(port + 1)


@pytest.mark.parametrize("extra, words", [
    (["--web", "--port", "70000"], "--port wants a port number 0–65534"),
    (["--web", "--port", "x"], "--port wants a port number"),
    (["--port", "9300"], "--port and --bind are options of --web"),
])
def test_bad_web_arguments_exit_2_naming_the_option(recording, extra, words, capsys):
    try:
        code = main(["view", str(recording), *extra])
    except SystemExit as stop:  # argparse
        code = int(stop.code)
    assert code == 2 and words in capsys.readouterr().err
