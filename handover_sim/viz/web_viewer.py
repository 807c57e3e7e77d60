"""Rerun's web viewer, served for recordings: `rerun --serve-web` run as its own
process group, with the URL to open and the SSH port-forwarding line for a remote
machine; stopped (the whole group) on `stop()`, at exit of the `with` block and at
interpreter exit.

Two ports: the web page (HTTP, `web_port`) and the data (rerun's gRPC relay,
`grpc_port`), both bound to `bind` (127.0.0.1 by default: only this machine, or
whoever forwards the ports over SSH).
"""

from __future__ import annotations

import atexit
import importlib.util
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from urllib.parse import quote

from handover_sim.errors import ConfigError

#: Rerun's default web viewer port; the data port is the next one unless given.
DEFAULT_WEB_PORT = 9090
#: How long the server may take to listen on both ports (s).
START_TIMEOUT_S = 30.0
#: How long a stopped server gets to exit after SIGTERM before SIGKILL (s).
STOP_TIMEOUT_S = 5.0


def rerun_command() -> list[str]:
    """The rerun CLI shipped in the rerun-sdk wheel: its binary when found, else `python -m rerun_cli`."""
    spec = importlib.util.find_spec("rerun_cli")
    if spec is not None and spec.submodule_search_locations:
        binary = Path(next(iter(spec.submodule_search_locations))) / ("rerun.exe" if os.name == "nt" else "rerun")
        if binary.is_file() and os.access(binary, os.X_OK):
            return [str(binary)]
    return [sys.executable, "-m", "rerun_cli"]


def port_is_free(port: int, bind: str = "127.0.0.1") -> bool:
    """Whether a TCP server could listen on `bind:port` now (as servers do, with
    SO_REUSEADDR: connections of a stopped server in TIME_WAIT do not hold the port)."""
    with socket.socket(socket.AF_INET6 if ":" in bind else socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            sock.bind((bind, port))
        except OSError:
            return False
    return True


def free_port(bind: str = "127.0.0.1") -> int:
    """A port the system has free now (for tests and `--port 0`)."""
    with socket.socket(socket.AF_INET6 if ":" in bind else socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind((bind, 0))
        return int(sock.getsockname()[1])


def _listening(host: str, port: int) -> bool:
    try:
        with socket.create_connection((host, port), timeout=0.5):
            return True
    except OSError:
        return False


def _die_with_parent() -> None:
    """In the child before exec: SIGTERM when the parent dies (Linux prctl PR_SET_PDEATHSIG)."""
    import ctypes

    ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM, 0, 0, 0)


class WebViewer:
    """`rerun --serve-web` on `files` (a layout `.rbl` first, then `.rrd` recordings)."""

    def __init__(self, files: Sequence[str | Path], *, web_port: int = DEFAULT_WEB_PORT,
                 grpc_port: int | None = None, bind: str = "127.0.0.1") -> None:
        if web_port == 0:
            web_port = free_port(bind)
        if grpc_port is None or grpc_port == 0:
            grpc_port = web_port + 1 if grpc_port is None else free_port(bind)
        for name, port in (("--port", web_port), ("data port (--port + 1)", grpc_port)):
            if not 1 <= port <= 65535:
                raise ConfigError(f"port {port} is not in 1–65535", field=name)
        if web_port == grpc_port:
            raise ConfigError(f"the web and data ports must differ (both {web_port})", field="--port")
        self.files = [str(f) for f in files]
        self.web_port, self.grpc_port, self.bind = web_port, grpc_port, bind
        self._process: subprocess.Popen | None = None
        self._log = None

    @property
    def host(self) -> str:
        """Where a browser on this machine reaches the server."""
        return "127.0.0.1" if self.bind in ("0.0.0.0", "::", "") else self.bind

    @property
    def url(self) -> str:
        """The page to open: the viewer, told where its data relay is."""
        relay = f"rerun+http://{self.host}:{self.grpc_port}/relay"
        return f"http://{self.host}:{self.web_port}/?url={quote(relay, safe='')}"

    def ssh_line(self, host: str | None = None) -> str:
        """The command that forwards both ports from a remote machine to a local browser."""
        return (f"ssh -L {self.web_port}:127.0.0.1:{self.web_port} "
                f"-L {self.grpc_port}:127.0.0.1:{self.grpc_port} {host or socket.gethostname()}")

    @property
    def pid(self) -> int | None:
        """The server's process id (also its process group id), while started."""
        return None if self._process is None else self._process.pid

    def running(self) -> bool:
        return self._process is not None and self._process.poll() is None

    def start(self, timeout_s: float = START_TIMEOUT_S) -> WebViewer:
        """Start the server and wait until both ports listen; a clear error when it cannot."""
        for name, port in (("--port", self.web_port), ("data port (--port + 1)", self.grpc_port)):
            if not port_is_free(port, self.bind):
                raise ConfigError(f"port {port} on {self.bind} is in use (another server?); choose another "
                                  "with --port N (the data port is N + 1)", field=name)
        command = [*rerun_command(), "--serve-web", "--bind", self.bind, "--port", str(self.grpc_port),
                   "--web-viewer-port", str(self.web_port), *self.files]
        self._log = tempfile.TemporaryFile()
        # Its own session and process group: stop() ends the server and anything it spawned;
        # on Linux it also gets SIGTERM should this process die without stopping it (SIGKILL).
        self._process = subprocess.Popen(command, stdin=subprocess.DEVNULL, stdout=self._log,
                                         stderr=subprocess.STDOUT, start_new_session=True,
                                         preexec_fn=_die_with_parent if sys.platform.startswith("linux") else None)
        atexit.register(self.stop)
        deadline = time.monotonic() + timeout_s
        while not (_listening(self.host, self.web_port) and _listening(self.host, self.grpc_port)):
            if (code := self._process.poll()) is not None:
                output = self.output()
                self.stop()
                raise ConfigError(f"the rerun web viewer exited (code {code}): "
                                  f"{output.strip()[-800:] or 'no output'}", field="--web")
            if time.monotonic() > deadline:
                output = self.output()
                self.stop()
                raise ConfigError(f"the rerun web viewer did not listen on ports {self.web_port} and "
                                  f"{self.grpc_port} within {timeout_s:.0f} s: {output.strip()[-800:]}",
                                  field="--web")
            time.sleep(0.1)
        return self

    def output(self) -> str:
        """What the server printed so far (stdout and stderr)."""
        if self._log is None:
            return ""
        self._log.seek(0)
        return self._log.read().decode("utf-8", "replace")

    def wait(self) -> int:
        """Block until the server exits; its exit code. Waits in short slices, so that
        Ctrl-C or SIGTERM is handled at once even when the OS hands the signal to
        another thread (a blocking wait would only see it when the server ends)."""
        assert self._process is not None, "start() first"
        while True:
            try:
                return self._process.wait(timeout=0.2)
            except subprocess.TimeoutExpired:
                continue

    def stop(self) -> None:
        """End the server's process group: SIGTERM, then SIGKILL after `STOP_TIMEOUT_S`."""
        process = self._process
        if process is None:
            return
        atexit.unregister(self.stop)
        for sig in (signal.SIGTERM, signal.SIGKILL):
            try:
                os.killpg(process.pid, sig)
            except ProcessLookupError:
                break
            try:
                process.wait(timeout=STOP_TIMEOUT_S)
                # The leader is gone; a straggler of its group would still hold the group id.
                os.killpg(process.pid, 0)
            except subprocess.TimeoutExpired:
                continue
            except ProcessLookupError:
                break
        if process.poll() is None:
            process.wait()
        if self._log is not None:
            self._log.close()
            self._log = None
        self._process = None

    def __enter__(self) -> WebViewer:
        return self.start() if self._process is None else self

    def __exit__(self, *exc: object) -> None:
        self.stop()


__all__ = ["DEFAULT_WEB_PORT", "WebViewer", "free_port", "port_is_free", "rerun_command"]
