"""Low-level numba intrinsics the traversal kernels need and numba lacks.

- ``stack_i32()`` / ``stack_f32()``: a fixed-size scratch array on the machine
  stack (LLVM ``alloca`` placed in the function's entry block), so a per-ray
  traversal stack costs no heap allocation.
- ``f32_as_i32`` / ``i32_as_f32``: reinterpret the bits of a float32 as an
  int32 and back (C++ ``bit_cast``), used by the Wächter-Binder ray offset.
"""
import numba
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic, register_jitable

STACK_SIZE = 128  # entries; the builder bounds the tree depth well below this


@intrinsic
def _alloca_i32(typingctx):
    sig = types.CPointer(types.int32)()

    def codegen(context, builder, signature, args):
        arr = cgutils.alloca_once(builder, ir.ArrayType(ir.IntType(32), STACK_SIZE))
        return builder.bitcast(arr, ir.PointerType(ir.IntType(32)))

    return sig, codegen


@intrinsic
def _alloca_f32(typingctx):
    sig = types.CPointer(types.float32)()

    def codegen(context, builder, signature, args):
        arr = cgutils.alloca_once(builder, ir.ArrayType(ir.FloatType(), STACK_SIZE))
        return builder.bitcast(arr, ir.PointerType(ir.FloatType()))

    return sig, codegen


@register_jitable(inline="always")
def stack_i32():
    """(STACK_SIZE,) int32 scratch array living on the machine stack."""
    return numba.carray(_alloca_i32(), STACK_SIZE)


@register_jitable(inline="always")
def stack_f32():
    """(STACK_SIZE,) float32 scratch array living on the machine stack."""
    return numba.carray(_alloca_f32(), STACK_SIZE)


@intrinsic
def f32_as_i32(typingctx, x):
    """Bits of a float32 as an int32."""
    if x != types.float32:
        return None
    sig = types.int32(types.float32)

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.IntType(32))

    return sig, codegen


@intrinsic
def i32_as_f32(typingctx, x):
    """Bits of an int32 as a float32."""
    if x != types.int32:
        return None
    sig = types.float32(types.int32)

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.FloatType())

    return sig, codegen
