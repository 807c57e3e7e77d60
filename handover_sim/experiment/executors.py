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
import signal
import sys
import threading
import time
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from typing import Callable, Iterable, Iterator, Literal, Protocol, TypeVar

from handover_sim.errors import ConfigError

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
    """Runs `fn` on every item and yields results as they finish (any order)."""

    def map_unordered(self, fn: Callable[[T], R], items: Iterable[T]) -> Iterator[R]: ...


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
    whole); true while any is left."""

    _END = object()

    def __init__(self, items: Iterable[T]) -> None:
        self._items = iter(items)
        self._next = next(self._items, self._END)

    def __bool__(self) -> bool:
        return self._next is not self._END

    def take(self) -> T:
        item, self._next = self._next, next(self._items, self._END)
        return item


class SerialExecutor:
    """In this process, one after another (debugging, `--workers 1`)."""

    def map_unordered(self, fn: Callable[[T], R], items: Iterable[T]) -> Iterator[R]:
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


class ProcessExecutor:
    """A local process pool with at most `IN_FLIGHT_PER_WORKER × workers` jobs queued."""

    def __init__(self, workers: int) -> None:
        if workers < 1:
            raise ConfigError(f"--workers must be ≥ 1, got {workers}", field="workers")
        self.workers = workers

    def map_unordered(self, fn: Callable[[T], R], items: Iterable[T]) -> Iterator[R]:
        queue = _Feed(items)
        # fork on Linux: workers start at once with the parent's imports, and are the
        # children of the thread that submits (what PR_SET_PDEATHSIG watches).
        context = multiprocessing.get_context("fork") if sys.platform.startswith("linux") else None
        pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=context, initializer=_worker_init,
                                   initargs=(os.getpid(),))
        inflight: set[Future] = set()
        finished = False
        with _Interrupts() as interrupts:
            try:
                while queue or inflight:
                    if interrupts.requested:
                        raise KeyboardInterrupt
                    # The signals blocked while the first submit forks the workers, so
                    # none can get one before its initializer ignores it.
                    signal.pthread_sigmask(signal.SIG_BLOCK, set(INTERRUPT_SIGNALS))
                    try:
                        while queue and len(inflight) < IN_FLIGHT_PER_WORKER * self.workers:
                            inflight.add(pool.submit(fn, queue.take()))
                    finally:
                        signal.pthread_sigmask(signal.SIG_UNBLOCK, set(INTERRUPT_SIGNALS))
                    done, _ = wait(inflight, timeout=POLL_S, return_when=FIRST_COMPLETED)
                    for future in done:
                        inflight.discard(future)
                        yield future.result()
                finished = True
            except KeyboardInterrupt:
                # Keep what the workers have finished; abandon the rest.
                for future in [f for f in inflight if f.done() and not f.cancelled() and f.exception() is None]:
                    inflight.discard(future)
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

    def map_unordered(self, fn: Callable[[T], R], items: Iterable[T]) -> Iterator[R]:
        import ray

        started = False
        if not ray.is_initialized():
            if self.address:
                ray.init(address=self.address, include_dashboard=False)
            else:
                ray.init(num_cpus=self.workers, include_dashboard=False)
                started = True
        try:
            cpus = int(ray.cluster_resources().get("CPU", self.workers)) if self.address else self.workers
            task = ray.remote(num_cpus=1)(fn)
            queue = _Feed(items)
            inflight: list = []
            with _Interrupts() as interrupts:
                try:
                    while queue or inflight:
                        if interrupts.requested:
                            raise KeyboardInterrupt
                        while queue and len(inflight) < IN_FLIGHT_PER_WORKER * max(cpus, 1):
                            inflight.append(task.remote(queue.take()))
                        ready, inflight = ray.wait(inflight, num_returns=1, timeout=POLL_S)
                        for ref in ready:
                            yield ray.get(ref)
                except KeyboardInterrupt:
                    ready, inflight = ray.wait(inflight, num_returns=len(inflight), timeout=0) if inflight \
                        else ([], [])
                    for ref in ready:
                        yield ray.get(ref)
                    raise
                finally:
                    for ref in inflight:
                        ray.cancel(ref, force=True)
        finally:
            if started:
                ray.shutdown()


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
