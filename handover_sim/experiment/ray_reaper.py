"""Stop the local Ray instance of a driver that died without shutting it down.

Run as a script by `RayExecutor` when it starts its own local Ray instance (never for a
cluster it joins): ``python -I ray_reaper.py DRIVER_PID``, in a session of its own, with
its standard input a pipe whose write end only the driver holds. It imports nothing of
the package (standard library only), so it starts in milliseconds.

Why: Ray's head processes (gcs_server, raylet, the monitors) share the driver's fate
(they die with it), but the node's agents (``ray::DashboardAgent``,
``ray::RuntimeEnvAgent``) are the raylet's children and only notice a minute later
(issue 26: orphaned for about a minute after ``kill -9`` of ``protocol --executor
ray``). By then the raylet is gone and they hang off init, so nothing can find them by
their parent any more. The reaper therefore keeps, once a second while the driver
lives, the set of the driver's descendants whose command line is Ray's (each by PID and
start time, so a reused PID is never hit); when its input ends (the driver closed it
after `ray.shutdown()`, or the kernel did because the driver died), it sends SIGTERM to
the ones still alive, waits up to `GRACE_S`, and SIGKILLs what is left.

Linux only (it reads /proc); elsewhere `RayExecutor` does not start it.
"""

from __future__ import annotations

import os
import re
import select
import signal
import subprocess
import sys
import time

#: How often the driver's descendants are listed while it lives (s).
SCAN_S = 1.0
#: How long the processes get to end after SIGTERM before SIGKILL (s).
GRACE_S = 2.0


def _stat(pid: int | str) -> list[bytes] | None:
    """The fields of /proc/PID/stat after the command name (which may hold spaces and
    parentheses): state, ppid, …, the start time at index 19 (field 22); None: gone."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as f:
            stat = f.read()
    except OSError:
        return None
    return stat[stat.rindex(b")") + 2:].split()


def _processes() -> dict[int, tuple[int, int]]:
    """Every process: pid → (parent pid, start time in clock ticks since boot)."""
    out: dict[int, tuple[int, int]] = {}
    for name in os.listdir("/proc"):
        if name.isdigit() and (rest := _stat(name)) is not None:
            out[int(name)] = (int(rest[1]), int(rest[19]))
    return out


def _descendants(roots: set[int], table: dict[int, tuple[int, int]]) -> dict[int, int]:
    """The descendants of `roots` in `table`: pid → start time."""
    children: dict[int, list[int]] = {}
    for pid, (parent, _) in table.items():
        children.setdefault(parent, []).append(pid)
    found: dict[int, int] = {}
    stack = list(roots)
    while stack:
        for child in children.get(stack.pop(), ()):
            if child not in found:
                found[child] = table[child][1]
                stack.append(child)
    return found


#: A Ray process's command line: a worker or agent (``ray::IDLE``, ``ray::DashboardAgent``)
#: or a program of the ray package (``…/ray/core/src/ray/raylet/raylet``, ``…/ray/dashboard/…``).
_RAY_COMMAND = re.compile(rb"^ray::|/ray/(core|_private|dashboard|autoscaler)/")


def _is_ray(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as f:
            return _RAY_COMMAND.search(f.read()) is not None
    except OSError:
        return False


def _same(pid: int, start: int) -> bool:
    """`pid` still names the process that started at `start` (not a reused PID)."""
    rest = _stat(pid)
    return rest is not None and int(rest[19]) == start


def reap(known: dict[int, int], grace_s: float = GRACE_S) -> list[int]:
    """SIGTERM, then after `grace_s` SIGKILL, every process of `known` (pid → start
    time) still alive, and their descendants; the PIDs signalled."""
    table = _processes()
    targets = {pid: start for pid, start in known.items() if pid in table and table[pid][1] == start}
    targets.update(_descendants(set(targets), table))
    me = os.getpid()
    targets = {pid: start for pid, start in targets.items() if pid != me and _is_ray(pid)}
    for pid in targets:
        try:
            os.kill(pid, signal.SIGTERM)
        except OSError:
            pass
    deadline = time.monotonic() + grace_s
    while time.monotonic() < deadline and any(_same(pid, start) for pid, start in targets.items()):
        time.sleep(0.05)
    for pid, start in targets.items():
        if _same(pid, start):
            try:
                os.kill(pid, signal.SIGKILL)
            except OSError:
                pass
    return sorted(targets)


def watch(driver: int, stdin_fd: int = 0, scan_s: float = SCAN_S) -> list[int]:
    """Keep the driver's Ray descendants until `stdin_fd` ends, then `reap` them."""
    me = os.getpid()
    known: dict[int, int] = {}
    timeout = 0.0  # the first scan at once
    while True:
        ready, _, _ = select.select([stdin_fd], [], [], timeout)
        if ready and not os.read(stdin_fd, 4096):
            break
        timeout = scan_s
        table = _processes()
        known = {pid: start for pid, start in known.items() if pid in table and table[pid][1] == start}
        for pid, start in _descendants({driver}, table).items():
            if pid != me and _is_ray(pid):
                known[pid] = start
    return reap(known)


#: How long the end of a run waits for the reaper to stop the instance's leftovers (s).
WAIT_S = 10.0


def start() -> "subprocess.Popen | None":
    """Start this script as the watchdog of this process's local Ray instance (for
    `RayExecutor`; its input is the pipe the caller holds); None where not Linux."""
    if not sys.platform.startswith("linux"):
        return None
    return subprocess.Popen([sys.executable, "-I", os.path.abspath(__file__), str(os.getpid())],
                            stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)


def main(argv: list[str]) -> int:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the driver's Ctrl-C is the driver's
    watch(int(argv[1]))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
