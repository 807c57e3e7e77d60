"""What the package's compiled code shares: the `kernel` decorator (numba's ``njit`` with
its on-disk cache, after the content check below), five intrinsics (`f64_at`, `i64_at`,
`i32_at`, `b1_at`: pointers at an integer address; `fma`) and `sum3`, three products
summed as numpy's BLAS sums them on this machine (`sum3_modes`, probed).

Why a content check: numba's cache is per file and keyed by that file's own time stamp,
so a cached kernel does not notice an edit of another file's kernel it calls (the rig's
step calls the controller's, the F/T sensor's, the observer's …), nor of an intrinsic
here (generated into each caller). So on import this module hashes the source of every
module of the package that compiles code (`kernel_sources`: each file that imports this
module) and, when the digest differs from the one the caches were built with, deletes
all their cached machine code (`drop_stale_caches`): an edit of any kernel recompiles
every kernel, whatever calls what. No list of callers to keep.
"""

from __future__ import annotations

import hashlib
import os
from functools import lru_cache
from pathlib import Path

import numpy as np

from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

__all__ = ["PACKAGE", "SUM_FUSED", "SUM_NUMPY", "SUM_PLAIN", "b1_at", "drop_stale_caches", "f64_at", "fma", "i32_at",
           "i64_at", "kernel", "kernel_sources", "kernels_digest", "sum3", "sum3_modes"]

PACKAGE = Path(__file__).resolve().parent
#: What marks a module as compiled: it imports this one.
_MARKER = "handover_sim.numba_ext"
#: The digest the caches in the package were built with (next to them, never committed).
_STAMP = "numba_kernels.sha256"


def kernel_sources(package: Path = PACKAGE) -> list[Path]:
    """The package's modules that compile code (they import this module), and this one."""
    own = Path(__file__).resolve()
    found = [p for p in sorted(package.rglob("*.py")) if p.resolve() != own and _MARKER in p.read_text()]
    return [own, *found] if own.parent == package else found


def kernels_digest(sources: list[Path], package: Path = PACKAGE) -> str:
    """SHA-256 over each source's path (relative to ``package``) and content."""
    digest = hashlib.sha256()
    for path in sources:
        digest.update(str(path.resolve().relative_to(package.resolve())).encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


def drop_stale_caches(package: Path = PACKAGE) -> int:
    """Delete the numba cache files (``__pycache__/*.nbi``/``.nbc``) of ``package``'s
    compiled modules when their sources' digest is not the one recorded with the caches
    (`_STAMP` in ``package/__pycache__``), then record it; returns how many went."""
    try:
        sources = kernel_sources(package)
        digest = kernels_digest(sources, package)
        stamp = package / "__pycache__" / _STAMP
        if stamp.is_file() and stamp.read_text() == digest:
            return 0
        folders = {p.parent / "__pycache__" for p in sources}
        stale = [f for folder in sorted(folders) for f in folder.glob("*.nb[ic]")]
        for path in stale:
            path.unlink(missing_ok=True)
        stamp.parent.mkdir(exist_ok=True)
        partial = stamp.with_name(f"{_STAMP}.{os.getpid()}")
        partial.write_text(digest)
        partial.replace(stamp)  # atomic: a process starting now sees the old digest or the new
    except OSError:  # a read-only install: numba then caches elsewhere, or not at all
        return 0
    return len(stale)


drop_stale_caches()


def kernel(function):
    """Compile ``function`` (numba ``njit``, cached on disk; see the module docstring)."""
    return njit(cache=True)(function)


def _pointer_at(kind):
    @intrinsic
    def at(typingctx, address):
        """The pointer to `kind` at an integer address (`numba.carray` views it)."""
        def codegen(context, builder, signature, args):
            return builder.inttoptr(args[0], context.get_value_type(types.CPointer(kind)))
        return types.CPointer(kind)(types.int64), codegen
    return at


f64_at, i64_at = _pointer_at(types.float64), _pointer_at(types.int64)
#: int32 (MuJoCo's ints) and numpy bool (one byte) at an address.
i32_at, b1_at = _pointer_at(types.int32), _pointer_at(types.boolean)


@intrinsic
def fma(typingctx, a, b, c):
    """a·b + c rounded once (IEEE fused multiply-add, as compiled C with FMA contraction:
    OpenBLAS's kernels, CPython's math.hypot)."""
    def codegen(context, builder, signature, args):
        double = ir.DoubleType()
        fn = builder.module.declare_intrinsic("llvm.fma", [double], ir.FunctionType(double, [double] * 3))
        return builder.call(fn, args)
    return types.float64(types.float64, types.float64, types.float64), codegen


#: How numpy's BLAS sums three products (`sum3_modes`): in order from 0, each product
#: rounded, then added; each product fused into the running sum (one rounding); neither
#: of the two (what needs those bits stays numpy's).
SUM_PLAIN, SUM_FUSED, SUM_NUMPY = 0, 1, -1


@kernel
def sum3(a0: float, b0: float, a1: float, b1: float, a2: float, b2: float, mode: int) -> float:
    """a0·b0 + a1·b1 + a2·b2 summed from 0 as OpenBLAS's small kernels sum it, SUM_PLAIN or
    SUM_FUSED (`sum3_modes` says which numpy's does here)."""
    if mode == SUM_FUSED:
        return fma(a2, b2, fma(a1, b1, fma(a0, b0, 0.0)))
    return ((0.0 + a0 * b0) + a1 * b1) + a2 * b2


@lru_cache(maxsize=None)
def sum3_modes() -> tuple[int, int]:
    """How numpy sums three products here, for ``x.dot(y)`` of two 3-vectors (ddot) and
    for ``m.T @ x`` of a C-ordered 3×3 (dgemv): SUM_PLAIN or SUM_FUSED where `sum3` gives
    numpy's bits on 2000 random cases of varied magnitude, else SUM_NUMPY. OpenBLAS picks
    its kernels by CPU (``numpy.show_config``), so this is probed once per process, not
    assumed: a kernel that uses `sum3` follows the machine, or leaves the sum to numpy."""
    rng = np.random.default_rng(20240)
    dot, gemv = {SUM_PLAIN, SUM_FUSED}, {SUM_PLAIN, SUM_FUSED}
    for _ in range(2000):
        m = rng.normal(size=(3, 3)) * 10.0 ** rng.uniform(-3, 3, (3, 3))
        x, y = (rng.normal(size=3) * 10.0 ** rng.uniform(-3, 3, 3) for _ in range(2))
        got, product = float(x.dot(y)), m.T @ x
        for mode in tuple(dot):
            if sum3(x[0], y[0], x[1], y[1], x[2], y[2], mode) != got:
                dot.discard(mode)
        for mode in tuple(gemv):
            if any(sum3(m[0, r], x[0], m[1, r], x[1], m[2, r], x[2], mode) != product[r] for r in range(3)):
                gemv.discard(mode)
    return (dot.pop() if len(dot) == 1 else SUM_NUMPY), (gemv.pop() if len(gemv) == 1 else SUM_NUMPY)
