"""One OpenBLAS kernel for every run (handover_sim/blas.py)."""

from __future__ import annotations

import os
import subprocess
import sys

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
    for kwargs in ({"modules": {"numpy": object()}, "machine": "x86_64", "flags": AVX2},  # too late
                   {"modules": {}, "machine": "aarch64", "flags": AVX2},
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
