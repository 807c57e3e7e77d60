"""One OpenBLAS kernel for every run (handover_sim/blas.py)."""

from __future__ import annotations

import os
import subprocess
import sys
import warnings

import pytest

from handover_sim import blas

AVX2 = frozenset({"avx2", "fma", "sse2"})


def test_the_kernel_is_pinned_on_x86_64_with_avx2_before_numpy_loads():
    environ: dict[str, str] = {}
    assert blas.pin_kernel(environ, modules={}, machine="x86_64", flags=AVX2) == "Haswell"
    assert environ == {"OPENBLAS_CORETYPE": "Haswell"}


def test_the_user_s_kernel_wins_and_nothing_is_set_where_it_cannot_work():
    environ = {"OPENBLAS_CORETYPE": "Prescott"}
    assert blas.pin_kernel(environ, modules={}, machine="x86_64", flags=AVX2) == "Prescott"
    assert environ == {"OPENBLAS_CORETYPE": "Prescott"}
    for kwargs in ({"modules": {}, "machine": "aarch64", "flags": AVX2},
                   {"modules": {}, "machine": "x86_64", "flags": frozenset({"sse2", "avx"})}):
        environ = {}
        assert blas.pin_kernel(environ, **kwargs) is None
        assert environ == {}


def test_importing_the_package_loads_numpy_with_the_pinned_kernel():
    """In a fresh interpreter without the variable: numpy's and scipy's OpenBLAS run
    Haswell where the CPU has AVX2 (else OpenBLAS's own choice, and the test says so)."""
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_CORETYPE"}
    code = ("import handover_sim, os; from handover_sim.experiment.reference import environment; "
            "print(os.environ.get('OPENBLAS_CORETYPE')); print(environment()['blas'])")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True).stdout
    asked, kernels = out.splitlines()
    if blas.REQUIRED_FLAGS <= blas.cpu_flags() and os.uname().machine == "x86_64":
        assert asked == "Haswell"
        assert kernels.count("Haswell") == 2, kernels
    else:
        assert asked == "None"


def test_numpy_imported_first_leaves_the_variable_alone_and_warns_unless_already_pinned(monkeypatch):
    environ: dict[str, str] = {}
    monkeypatch.setattr(blas, "loaded_kernels", lambda: ["SkylakeX", "Haswell"])
    with pytest.warns(RuntimeWarning, match=r"imported before handover_sim.*SkylakeX, Haswell.*OPENBLAS_CORETYPE=Haswell"):
        assert blas.pin_kernel(environ, modules={"numpy": object()}, machine="x86_64", flags=AVX2) is None
    assert environ == {}
    monkeypatch.setattr(blas, "loaded_kernels", lambda: ["Haswell", "Haswell"])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert blas.pin_kernel(environ, modules={"numpy": object()}, machine="x86_64", flags=AVX2) is None


def test_a_script_that_imports_numpy_first_is_told_in_a_fresh_interpreter():
    """numpy first, then the package, with OpenBLAS made to pick another kernel: the warning names it."""
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_CORETYPE"}
    if not (blas.REQUIRED_FLAGS <= blas.cpu_flags() and os.uname().machine == "x86_64"):
        pytest.skip("the pin does not apply on this CPU")
    code = ("import os; os.environ['OPENBLAS_CORETYPE'] = 'Sandybridge'; import numpy; "
            "del os.environ['OPENBLAS_CORETYPE']; import warnings; warnings.simplefilter('always'); import handover_sim")
    run = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert "numpy was imported before handover_sim" in run.stderr and "Sandybridge" in run.stderr
