"""Executors: the same results whichever engine, errors propagate, Ray on a local
2-CPU instance (cheap functions and two real trials through run_protocol)."""

import os
import sys
import time

import pandas as pd
import pytest

from handover_sim.errors import ConfigError
from handover_sim.experiment.executors import (IN_FLIGHT_PER_WORKER, ProcessExecutor, RayExecutor, SerialExecutor,
                                              make_executor)
from handover_sim.experiment.runner import run_protocol
from handover_sim.trial.result import NONDETERMINISTIC_COLUMNS


def _square(x: int) -> int:
    return x * x


def _pid_after(delay: float) -> int:
    time.sleep(delay)
    return os.getpid()


def _fail_on_three(x: int) -> int:
    if x == 3:
        raise RuntimeError("three")
    return x


def test_make_executor_kinds_and_bad_values():
    assert isinstance(make_executor("local", 1), SerialExecutor)
    assert isinstance(make_executor("local", 2), ProcessExecutor)
    with pytest.raises(ConfigError, match="allowed: local, ray"):
        make_executor("dask", 2)
    with pytest.raises(ConfigError, match="workers"):
        make_executor("local", 0)
    with pytest.raises(ConfigError, match="--address is for --executor ray"):
        make_executor("local", 2, address="auto")


@pytest.mark.parametrize("executor", [SerialExecutor(), ProcessExecutor(2)], ids=["serial", "process"])
def test_local_executors_yield_every_result_and_raise_errors(executor):
    assert sorted(executor.map_unordered(_square, range(7))) == [x * x for x in range(7)]
    with pytest.raises(RuntimeError, match="three"):
        list(executor.map_unordered(_fail_on_three, range(6)))


def test_process_pool_runs_in_parallel_in_other_processes():
    start = time.monotonic()
    pids = list(ProcessExecutor(2).map_unordered(_pid_after, [0.5] * 4))
    assert os.getpid() not in pids and len(set(pids)) == 2
    assert time.monotonic() - start < 1.8  # two at a time, not one after another


@pytest.mark.parametrize("executor", [SerialExecutor(), ProcessExecutor(2)], ids=["serial", "process"])
def test_executors_take_the_items_as_workers_free_up(executor):
    """A plan handed over lazily is never pulled whole: when the first result arrives,
    at most the in-flight jobs (2 per worker) and the next one have been taken."""
    taken = []

    def items():
        for i in range(100):
            taken.append(i)
            yield i

    results = executor.map_unordered(_square, items())
    first = next(results)
    assert len(taken) <= IN_FLIGHT_PER_WORKER * 2 + 1
    assert sorted([first, *results]) == sorted(x * x for x in range(100)) and len(taken) == 100


ray = pytest.importorskip("ray", reason="Ray is not installed (pip install -e '.[cluster]')")


def _comparable(table: pd.DataFrame) -> pd.DataFrame:
    return table.drop(columns=list(NONDETERMINISTIC_COLUMNS)).reset_index(drop=True)


def test_ray_executor_functions_and_real_trials_match_serial(tmp_path):
    """One local 2-CPU Ray instance started by the executor and shut down after it;
    then two real smoke trials through run_protocol, compared to the serial rows."""
    # This test module is not importable on Ray's workers: send its functions by value.
    ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])
    assert not ray.is_initialized()
    executor = RayExecutor(2)
    assert sorted(executor.map_unordered(_square, range(6))) == [x * x for x in range(6)]
    assert not ray.is_initialized(), "the executor shuts down the instance it started"
    serial = run_protocol("smoke", tmp_path / "serial", workers=1, record="none", progress=False, limit=2)
    ray.init(num_cpus=2, include_dashboard=False)
    try:
        with pytest.raises(RuntimeError, match="three"):
            list(RayExecutor(2).map_unordered(_fail_on_three, range(5)))
        pids = set(RayExecutor(2).map_unordered(_pid_after, [0.2] * 4))
        assert os.getpid() not in pids
        on_ray = run_protocol("smoke", tmp_path / "ray", workers=2, record="none", progress=False, limit=2,
                              executor="ray")
        assert ray.is_initialized(), "an instance the executor did not start is left running"
    finally:
        ray.shutdown()
    assert len(serial) == 2
    pd.testing.assert_frame_equal(_comparable(on_ray), _comparable(serial))


def _die_on_three(x: int) -> int:
    if x == 3:
        os._exit(7)
    return x


def test_a_dying_worker_costs_only_its_item():
    """os._exit in one job broke the whole pool (BrokenProcessPool, no results); now the
    jobs in flight are rerun alone and only the one whose process dies again is lost."""
    out = list(ProcessExecutor(2).map_unordered(_die_on_three, range(6), lost=lambda x, why: (x, why)))
    assert sorted(r for r in out if isinstance(r, int)) == [0, 1, 2, 4, 5]
    assert [r for r in out if isinstance(r, tuple)] == [(3, "the trial's worker process died (exit code 7)")]
    with pytest.raises(RuntimeError, match="exit code 7"):
        list(ProcessExecutor(2).map_unordered(_die_on_three, range(6)))


@pytest.mark.parametrize("address, match", [
    ("not a host!!", "'not a host!!' is not a Ray address; give HOST:PORT"),
    ("127.0.0.1:1", "nothing answers at '127.0.0.1:1'"),  # Ray retried this for minutes
    ("head:99999", "is not a Ray address"),
])
def test_an_address_that_cannot_be_a_cluster_is_refused_before_anything_runs(address, match):
    with pytest.raises(ConfigError, match=match) as err:
        make_executor("ray", 2, address)
    assert err.value.field == "--address"


def test_a_ray_client_address_without_the_client_says_what_to_install():
    import importlib.util

    if importlib.util.find_spec("grpc") is not None:
        pytest.skip("ray[client] is installed here")
    with pytest.raises(ConfigError, match=r"needs pip install 'ray\[client\]'"):
        make_executor("ray", 2, "ray://127.0.0.1:1")


def test_without_an_address_a_local_instance_of_our_own_is_started(monkeypatch):
    """A stale address file of a Ray that ended without `ray stop` made every later
    --executor ray fail (num_cpus given when joining); "local" never joins one."""
    calls = []
    monkeypatch.setattr(ray, "init", lambda **kwargs: calls.append(kwargs))
    monkeypatch.setattr(ray, "is_initialized", lambda: False)
    assert RayExecutor(2)._connect(ray) is True
    assert calls == [{"address": "local", "num_cpus": 2, "include_dashboard": False}]
