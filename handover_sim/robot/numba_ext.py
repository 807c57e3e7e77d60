"""Two numba intrinsics the robot's compiled arithmetic needs (`fused`, `dynamics`).

An intrinsic is generated into each compiled caller, and numba's cache (per file) does
not notice a change here. So on import this module drops the cached machine code of its
callers (`CALLERS`) that is older than this file (`drop_stale_caches`): after an edit
here they compile afresh instead of running the old intrinsics.
"""

from __future__ import annotations

from pathlib import Path

from llvmlite import ir
from numba import types
from numba.extending import intrinsic

__all__ = ["CALLERS", "drop_stale_caches", "f64_at", "fma", "i64_at"]

#: The modules (of this folder) whose compiled functions use these intrinsics.
CALLERS = ("fused", "dynamics")


def drop_stale_caches(cache_dir: Path | None = None, *, source: Path = Path(__file__)) -> int:
    """Delete numba cache files (``<caller>.*.nbi``/``.nbc`` in ``cache_dir``, default this
    folder's ``__pycache__``) older than ``source``; returns how many went."""
    cache_dir = source.parent / "__pycache__" if cache_dir is None else cache_dir
    try:
        stamp = source.stat().st_mtime
        stale = [f for caller in CALLERS for f in cache_dir.glob(f"{caller}.*.nb[ic]") if f.stat().st_mtime < stamp]
    except OSError:
        return 0
    for path in stale:
        path.unlink(missing_ok=True)
    return len(stale)


drop_stale_caches()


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
