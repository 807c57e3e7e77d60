"""One OpenBLAS kernel for every run, so a table reproduces across machines.

Results depend on the BLAS kernel numpy's and scipy's OpenBLAS pick at load time: the
same commit and lock give event times 1–15 ms apart under the Haswell and the SkylakeX
kernels (README, "What moves the table"), and OpenBLAS picks by CPU model — SkylakeX on
one AMD EPYC generation of this project's machines, Haswell on the next. numba's compile
target does not matter (smoke: znver5, znver4 and generic identical).

So on x86-64 with AVX2 and FMA (every such CPU since about 2015, Intel and AMD) the
package asks OpenBLAS for its Haswell kernel, `PINNED_CORETYPE`, by setting
``OPENBLAS_CORETYPE`` before numpy is loaded: `handover_sim/__init__.py` imports this
module first, and worker processes (the process pool, a local Ray instance) inherit the
variable. It changes nothing where:
- ``OPENBLAS_CORETYPE`` is already set (the user's choice wins);
- numpy was imported before handover_sim (the kernel is chosen then): a RuntimeWarning
  says so unless the loaded kernel is the pinned one anyway (`warn_if_unpinned`);
  `handover-sim reference env` shows the one in use, and the reference check reports a
  difference;
- the CPU is not x86-64 or lacks AVX2/FMA, or /proc/cpuinfo cannot be read (not Linux):
  OpenBLAS's own choice stands, and results may differ from the references in the
  4th digit of forces and by milliseconds of event times.
A Ray worker imports handover_sim before numpy, so the trials of a cluster started by
hand (`ray start`) ask for the kernel too; README's cluster section suggests setting the
variable in such a node's environment to be sure.

Standard library only: it must run before anything imports numpy.
"""

from __future__ import annotations

import os
import platform
import sys

#: The kernel every run asks OpenBLAS for (x86-64 with AVX2 and FMA).
PINNED_CORETYPE = "Haswell"
#: What the kernel needs of the CPU.
REQUIRED_FLAGS = frozenset({"avx2", "fma"})


def cpu_flags(path: str = "/proc/cpuinfo") -> frozenset[str]:
    """The CPU's feature flags (empty where /proc/cpuinfo cannot be read)."""
    try:
        with open(path) as f:
            for line in f:
                if line.startswith("flags"):
                    return frozenset(line.split(":", 1)[1].split())
    except OSError:
        pass
    return frozenset()


def pin_kernel(environ=os.environ, modules=sys.modules, machine: str | None = None,
               flags: frozenset[str] | None = None) -> str | None:
    """Set ``OPENBLAS_CORETYPE`` to `PINNED_CORETYPE` where it can take effect and the CPU
    runs it; the kernel asked for (the user's own setting, if any), or None."""
    if "OPENBLAS_CORETYPE" in environ:
        return environ["OPENBLAS_CORETYPE"]
    if (machine or platform.machine()).lower() not in ("x86_64", "amd64"):
        return None
    if not REQUIRED_FLAGS <= (cpu_flags() if flags is None else flags):
        return None
    if "numpy" in modules:
        warn_if_unpinned()
        return None
    environ["OPENBLAS_CORETYPE"] = PINNED_CORETYPE
    return PINNED_CORETYPE


def loaded_kernels() -> list[str] | None:
    """The kernels of the OpenBLAS libraries loaded now (threadpoolctl's 'architecture';
    None where threadpoolctl is not installed)."""
    try:
        from threadpoolctl import threadpool_info
    except ImportError:
        return None
    return [str(i.get("architecture")) for i in threadpool_info() if i.get("internal_api") == "openblas"]


def warn_if_unpinned(kernels: list[str] | None = None) -> bool:
    """numpy came first, so the pin cannot act: warn (RuntimeWarning) unless every loaded
    OpenBLAS already runs `PINNED_CORETYPE`; whether it warned."""
    kernels = loaded_kernels() if kernels is None else kernels
    if kernels is not None and all(k.lower() == PINNED_CORETYPE.lower() for k in kernels):
        return False
    import warnings

    found = ", ".join(kernels) if kernels else "unknown"
    warnings.warn(f"numpy was imported before handover_sim, so OpenBLAS kept its own kernel ({found}) instead "
                  f"of {PINNED_CORETYPE}, the references' (handover_sim/blas.py): trial results may differ from "
                  f"experiments/reference/ in the last digits. Import handover_sim before numpy, or set "
                  f"OPENBLAS_CORETYPE={PINNED_CORETYPE} in the environment.", RuntimeWarning, stacklevel=2)
    return True


#: The kernel asked for at import (None: OpenBLAS's own choice).
REQUESTED = pin_kernel()
