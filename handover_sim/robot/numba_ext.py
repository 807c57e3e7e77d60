"""Two numba intrinsics the robot's compiled arithmetic needs (`fused`, `dynamics`).

An intrinsic is generated into each compiled caller, and numba's cache (per file) does
not notice a change here: after editing this file, delete the callers' ``__pycache__``
``*.nbi``/``*.nbc`` files (or touch `fused.py` and `dynamics.py`).
"""

from __future__ import annotations

from llvmlite import ir
from numba import types
from numba.extending import intrinsic

__all__ = ["f64_at", "fma", "i64_at"]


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
