"""Executors: run a function over trial jobs and yield the results as they finish.

One small interface (`Executor.map_unordered`) with three engines: in this process
(`SerialExecutor`), a local process pool (`ProcessExecutor`) and Ray (`RayExecutor`, the
optional extra `cluster`). A trial's seed comes from its identity, so the rows are the
same whichever executor and worker count.

Interruption (Ctrl-C/SIGINT, and SIGTERM as a scheduler, `timeout` or `kill` sends it):
the executors stop submitting, yield every result a worker has already finished,
terminate the workers (in-flight trials are abandoned, they re-run on --resume) and then
raise KeyboardInterrupt (`interrupt_exit_code` gives 128 + the signal). Pool workers
ignore both signals (a terminal or a scheduler signals the whole process group; the
parent decides) and die with their parent, also after `kill -9` (PR_SET_PDEATHSIG on
Linux, plus a parent-liveness watch).
"""

from __future__ import annotations

import ctypes
import multiprocessing
import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Callable, Iterable, Iterator, Literal, Protocol, TypeVar

from handover_sim.errors import ConfigError
from handover_sim.experiment import ray_reaper

T = TypeVar("T")
R = TypeVar("R")
ExecutorKind = Literal["local", "ray"]
EXECUTOR_KINDS = ("local", "ray")

#: How often a waiting pool executor looks at the interrupt flag (s): bounds the delay
#: between Ctrl-C and the stop.
POLL_S = 0.1
#: Jobs in flight per worker: the next job is queued when one finishes.
IN_FLIGHT_PER_WORKER = 2
#: A pool worker checks this often (s) that its parent is alive (the fallback where
#: PR_SET_PDEATHSIG is not available).
PARENT_WATCH_S = 1.0
_PR_SET_PDEATHSIG = 1
#: The signals that interrupt a run like Ctrl-C.
INTERRUPT_SIGNALS = (signal.SIGINT, signal.SIGTERM)
_last_signal = signal.SIGINT


def interrupt_exit_code() -> int:
    """The exit code for the last interruption: 128 + its signal (130 Ctrl-C, 143 SIGTERM)."""
    return 128 + int(_last_signal)


class Executor(Protocol):
    """Runs `fn` on every item and yields results as they finish (any order); an item
    whose worker process died yields `lost(item, reason)` where the engine can tell."""

    def map_unordered(self, fn: Callable[[T], R], items: Iterable[T], *,
                      lost: Callable[[T, str], R] | None = None) -> Iterator[R]: ...


class _Interrupts:
    """SIGINT or SIGTERM while installed: raise KeyboardInterrupt at once if `busy` (a
    trial runs in this process), else only note it (`requested`) so no finished result
    is dropped half-way; a second signal raises at once."""

    def __init__(self) -> None:
        self.requested = False
        self.busy = False
        self._previous: dict[int, object] = {}

    def __enter__(self) -> "_Interrupts":
        if threading.current_thread() is threading.main_thread():
            self._previous = {sig: signal.signal(sig, self._handle) for sig in INTERRUPT_SIGNALS}
        return self

    def __exit__(self, *exc) -> None:
        for sig, previous in self._previous.items():
            signal.signal(sig, previous)

    def _handle(self, signum, frame) -> None:
        global _last_signal
        _last_signal = signal.Signals(signum)
        if self.busy or self.requested:
            raise KeyboardInterrupt
        self.requested = True


class _Feed:
    """The items, taken one at a time as a worker frees up (a lazy plan is never held
    whole); true while any is left. An item taken and not submitted goes back first."""

    _END = object()

    def __init__(self, items: Iterable[T]) -> None:
        self._items = iter(items)
        self._back: list[T] = []
        self._next = next(self._items, self._END)

    def __bool__(self) -> bool:
        return bool(self._back) or self._next is not self._END

    def popleft(self) -> T:
        if self._back:
            return self._back.pop()
        item, self._next = self._next, next(self._items, self._END)
        return item

    def appendleft(self, item: T) -> None:
        self._back.append(item)


class SerialExecutor:
    """In this process, one after another (debugging, `--workers 1`)."""

    def map_unordered(self, fn: Callable[[T], R], items: Iterable[T], *,
                      lost: Callable[[T, str], R] | None = None) -> Iterator[R]:
        with _Interrupts() as interrupts:
            for item in items:
                if interrupts.requested:
                    raise KeyboardInterrupt
                interrupts.busy = True
                try:
                    result = fn(item)
                finally:
                    interrupts.busy = False
                yield result
            if interrupts.requested:
                raise KeyboardInterrupt


def _watch_parent(parent: int) -> None:
    while True:
        time.sleep(PARENT_WATCH_S)
        if os.getppid() != parent:
            os.kill(os.getpid(), signal.SIGKILL)


def _worker_init(parent: int) -> None:
    """Pool worker start: ignore SIGINT and SIGTERM (the parent decides), die with the parent."""
    for sig in INTERRUPT_SIGNALS:
        signal.signal(sig, signal.SIG_IGN)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, set(INTERRUPT_SIGNALS))
    if sys.platform.startswith("linux"):
        try:
            ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent:  # the parent died before prctl took effect
        os.kill(os.getpid(), signal.SIGKILL)
    threading.Thread(target=_watch_parent, args=(parent,), daemon=True, name="parent-watch").start()


#: How long a broken one-worker pool's manager thread gets to reap its dead worker (s).
MANAGER_JOIN_S = 5.0


class ProcessExecutor:
    """A local process pool with at most `IN_FLIGHT_PER_WORKER × workers` jobs queued.

    A worker process that dies (a job's `os._exit`, a crash in compiled code) breaks the
    pool: the jobs then in flight are each run again alone in a fresh one-worker pool,
    and the one whose process dies again gets `lost(item, reason)` as its result (without
    `lost`, an error naming the exit code); the pool is rebuilt for the rest."""

    def __init__(self, workers: int) -> None:
        if workers < 1:
            raise ConfigError(f"--workers must be ≥ 1, got {workers}", field="workers")
        self.workers = workers

    def map_unordered(self, fn: Callable[[T], R], items: Iterable[T], *,
                      lost: Callable[[T, str], R] | None = None) -> Iterator[R]:
        # no more processes than jobs (a lazy plan's size is not known here: the runner
        # clamps --workers to the trials)
        workers = min(self.workers, len(items)) if hasattr(items, "__len__") else self.workers
        queue = _Feed(items)
        with _Interrupts() as interrupts:
            while queue:
                suspects = yield from self._run_pool(fn, queue, workers, interrupts)
                for item in suspects:  # the pool broke: find the job that broke it
                    alone = _Feed([item])
                    if (yield from self._run_pool(fn, alone, 1, interrupts)):
                        code = self._last_exit
                        reason = f"the trial's worker process died (exit code {code})"
                        if lost is None:
                            raise RuntimeError(f"a job's worker process died (exit code {code})")
                        yield lost(item, reason)

    def _run_pool(self, fn: Callable[[T], R], queue: _Feed, workers: int,
                  interrupts: _Interrupts) -> Iterator[R]:
        """Run `queue`'s items in a fresh pool of `workers`; returns the items in flight
        when the pool broke (then the rest stays in `queue`), else []."""
        # fork on Linux: workers start at once with the parent's imports, and are the
        # children of the thread that submits (what PR_SET_PDEATHSIG watches).
        context = multiprocessing.get_context("fork") if sys.platform.startswith("linux") else None
        pool = ProcessPoolExecutor(max_workers=workers, mp_context=context, initializer=_worker_init,
                                   initargs=(os.getpid(),))
        inflight: dict[Future, T] = {}
        finished = False
        broken: list[T] = []
        processes: dict = {}  # the pool forgets its processes once broken; their exit codes are kept here
        try:
            while queue or inflight:
                if interrupts.requested:
                    raise KeyboardInterrupt
                # The signals blocked while the first submit forks the workers, so
                # none can get one before its initializer ignores it.
                signal.pthread_sigmask(signal.SIG_BLOCK, set(INTERRUPT_SIGNALS))
                try:
                    while queue and not broken and len(inflight) < IN_FLIGHT_PER_WORKER * workers:
                        item = queue.popleft()
                        try:
                            inflight[pool.submit(fn, item)] = item
                        except BrokenProcessPool:  # broke before its futures say so
                            queue.appendleft(item)
                            break
                finally:
                    signal.pthread_sigmask(signal.SIG_UNBLOCK, set(INTERRUPT_SIGNALS))
                processes.update(getattr(pool, "_processes", None) or {})
                done, _ = wait(inflight, timeout=POLL_S, return_when=FIRST_COMPLETED)
                for future in done:
                    item = inflight.pop(future)
                    if isinstance(future.exception(), BrokenProcessPool):
                        broken.append(item)
                        continue
                    yield future.result()
                if (broken or pool._broken) and not inflight:
                    if workers == 1:  # alone: wait for its exit code
                        # The pool's manager thread reaps the dead worker too; where its
                        # waitpid wins, ours sees none (ECHILD) until the thread has stored
                        # the code: let it finish first (it has one dead process to join).
                        manager = getattr(pool, "_executor_manager_thread", None)
                        if manager is not None:
                            manager.join(timeout=MANAGER_JOIN_S)
                        for process in processes.values():
                            process.join(timeout=1.0)
                    codes = [p.exitcode for p in processes.values() if p.exitcode not in (None, 0)]
                    self._last_exit = codes[0] if codes else "unknown"
                    return broken
            finished = True
            return []
        except KeyboardInterrupt:
            # Keep what the workers have finished; abandon the rest.
            for future in [f for f in inflight if f.done() and not f.cancelled() and f.exception() is None]:
                inflight.pop(future)
                yield future.result()
            raise
        finally:
            _stop(pool, graceful=finished)


def _stop(pool: ProcessPoolExecutor, *, graceful: bool) -> None:
    if graceful:
        pool.shutdown(wait=True)
        return
    processes = list((getattr(pool, "_processes", None) or {}).values())
    for process in processes:
        if process.is_alive():
            process.kill()
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        process.join(timeout=2)


class RayExecutor:
    """Ray tasks: joins the cluster at `address` (or an already initialised Ray), else
    starts a local instance with `workers` CPUs and shuts it down at the end. Tasks get
    the picklable job objects, so cluster nodes need no copy of the user's files."""

    def __init__(self, workers: int, address: str | None = None) -> None:
        if workers < 1:
            raise ConfigError(f"--workers must be ≥ 1, got {workers}", field="workers")
        try:
            import ray  # noqa: F401
        except ImportError:
            raise ConfigError("--executor ray needs Ray: pip install -e '.[cluster]'", field="executor") from None
        self.workers = workers
        self.address = address
        self._reaper: subprocess.Popen | None = None
        if address is not None:
            check_ray_address(address)

    def map_unordered(self, fn: Callable[[T], R], items: Iterable[T], *,
                      lost: Callable[[T, str], R] | None = None) -> Iterator[R]:
        import ray

        started = self._connect(ray)
        try:
            cpus = int(ray.cluster_resources().get("CPU", self.workers)) if self.address else self.workers
            task = ray.remote(num_cpus=1)(fn)
            queue = _Feed(items)
            inflight: dict = {}
            crashed = tuple(getattr(ray.exceptions, name) for name in ("WorkerCrashedError", "OutOfMemoryError")
                            if hasattr(ray.exceptions, name))

            def result(ref):
                item = inflight.pop(ref)
                try:
                    return ray.get(ref)
                except crashed as err:  # the task's process died (after Ray's retries)
                    if lost is None:
                        raise
                    return lost(item, f"the trial's Ray worker process died ({type(err).__name__})")

            with _Interrupts() as interrupts:
                try:
                    while queue or inflight:
                        if interrupts.requested:
                            raise KeyboardInterrupt
                        while queue and len(inflight) < IN_FLIGHT_PER_WORKER * max(cpus, 1):
                            item = queue.popleft()
                            inflight[task.remote(item)] = item
                        ready, _ = ray.wait(list(inflight), num_returns=1, timeout=POLL_S)
                        for ref in ready:
                            yield result(ref)
                except KeyboardInterrupt:
                    ready, _ = ray.wait(list(inflight), num_returns=len(inflight), timeout=0) if inflight \
                        else ([], [])
                    for ref in ready:
                        yield result(ref)
                    raise
                finally:
                    for ref in inflight:
                        ray.cancel(ref, force=True)
        finally:
            if started:
                ray.shutdown()
                self._stop_reaper()

    def _connect(self, ray) -> bool:
        """Join `address`, or start a local instance (True: this executor started it)."""
        if ray.is_initialized():
            return False
        if self.address:
            try:
                ray.init(address=self.address, include_dashboard=False)
            except Exception as err:  # e.g. ConnectionError, or a cluster of another Ray version
                raise ConfigError(f"cannot join the Ray cluster at {self.address!r}: {type(err).__name__}: {err}",
                                  field="--address") from None
            return False
        # "local": always a new instance of our own, also where a Ray that ended without
        # `ray stop` left its address file behind (joining that fails).
        # The reaper first: it lists the instance's processes as they start.
        self._reaper = ray_reaper.start()
        try:
            ray.init(address="local", num_cpus=self.workers, include_dashboard=False)
        except BaseException:
            self._stop_reaper()
            raise
        return True

    def _stop_reaper(self) -> None:
        """After `ray.shutdown()`: end the reaper's input, so it stops what is left."""
        reaper, self._reaper = self._reaper, None
        if reaper is None:
            return
        reaper.stdin.close()
        try:
            reaper.wait(timeout=ray_reaper.WAIT_S)
        except subprocess.TimeoutExpired:
            reaper.kill()


#: A host name or IP address in `--address HOST:PORT`.
_HOST = re.compile(r"^(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9]([A-Za-z0-9.-]*[A-Za-z0-9])?)$")
#: How long to wait for the cluster's head to answer (s).
CONNECT_TIMEOUT_S = 5.0


def check_ray_address(address: str) -> None:
    """Refuse an `--address` that cannot be a Ray cluster, before anything runs: not
    `auto` or HOST:PORT, a `ray://` address without the Ray Client, or a head nothing
    answers at (Ray itself retries such an address for minutes)."""
    if address == "auto":
        return
    usage = "give HOST:PORT of the cluster's head (e.g. 10.0.0.5:6379), or auto"
    text = address
    if address.startswith("ray://"):
        import importlib.util

        if importlib.util.find_spec("grpc") is None:
            raise ConfigError(f"{address!r} is a Ray Client address, which needs pip install 'ray[client]'; or "
                              f"{usage}", field="--address")
        text = address[len("ray://"):]
    host, sep, port = text.rpartition(":")
    if not sep or not _HOST.match(host) or not port.isdigit() or not 0 < int(port) < 65536:
        raise ConfigError(f"{address!r} is not a Ray address; {usage}", field="--address")
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=CONNECT_TIMEOUT_S).close()
    except OSError as err:
        raise ConfigError(f"nothing answers at {address!r} ({err.strerror or err}); is the cluster's head running "
                          "(ray start --head)?", field="--address") from None


def make_executor(kind: str = "local", workers: int = 1, address: str | None = None) -> Executor:
    """`local`: in this process for one worker, else a process pool; `ray`: Ray."""
    if kind == "ray":
        return RayExecutor(workers, address)
    if kind != "local":
        raise ConfigError(f"unknown executor '{kind}'; allowed: {', '.join(EXECUTOR_KINDS)}", field="executor")
    if address is not None:
        raise ConfigError("--address is for --executor ray", field="address")
    if workers < 1:
        raise ConfigError(f"--workers must be ≥ 1, got {workers}", field="workers")
    return SerialExecutor() if workers == 1 else ProcessExecutor(workers)


__all__ = ["EXECUTOR_KINDS", "Executor", "ProcessExecutor", "RayExecutor", "SerialExecutor", "make_executor"]
