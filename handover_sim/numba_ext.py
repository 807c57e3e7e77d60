"""What the package's compiled code shares: the `kernel` decorator (numba's ``njit`` with
its on-disk cache, after the content check below) and three intrinsics (`f64_at`,
`i64_at`, `fma`).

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
from pathlib import Path

from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

__all__ = ["PACKAGE", "drop_stale_caches", "f64_at", "fma", "i64_at", "kernel", "kernel_sources", "kernels_digest"]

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


@intrinsic
def fma(typingctx, a, b, c):
    """a·b + c rounded once (IEEE fused multiply-add, as compiled C with FMA contraction:
    OpenBLAS's kernels, CPython's math.hypot)."""
    def codegen(context, builder, signature, args):
        double = ir.DoubleType()
        fn = builder.module.declare_intrinsic("llvm.fma", [double], ir.FunctionType(double, [double] * 3))
        return builder.call(fn, args)
    return types.float64(types.float64, types.float64, types.float64), codegen
