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

STACK_SIZE = 320  # entries: a 4-wide walk keeps <= 3 more per level; the build bounds the depth (<= 88)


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


def _splat(builder, x, n):
    """<n x T> vector with every lane x."""
    vec = ir.VectorType(x.type, n)
    v = ir.Constant(vec, ir.Undefined)
    v = builder.insert_element(v, x, ir.Constant(ir.IntType(32), 0))
    return builder.shuffle_vector(v, ir.Constant(vec, ir.Undefined),
                                  ir.Constant(ir.VectorType(ir.IntType(32), n), [0] * n))


@intrinsic
def slab4(typingctx, nf, b, ox, oy, oz, ix, iy, iz, fx, fy, fz, nxo, nyo, nzo, slack, tc):
    """Robust slab test (traverse.py) of the 4 children of a 4-wide node in
    one <4 x float> pass (engine/accel/wide.py layout; b = 32 * node, nxo /
    nyo / nzo the offsets of the near planes' arrays, far ones at 12 - nxo,
    20 - nyo, 28 - nzo).  Returns (mask, te0, te1, te2, te3): bit c of mask
    set when child c meets [-slack, tc] to within slack, te the entry
    distances less slack.  NaN plane distances (0 * inf) are ignored, as in
    the scalar test.  LLVM vector IR, because numba leaves SLP vectorisation off."""
    f32 = types.float32
    if not (isinstance(nf, types.Array) and nf.dtype == f32 and nf.ndim == 1):
        return None
    sig = types.Tuple((types.int32, f32, f32, f32, f32))(
        nf, b, f32, f32, f32, f32, f32, f32, f32, f32, f32, nxo, nyo, nzo, f32, f32)

    def codegen(context, builder, signature, args):
        arr = context.make_array(signature.args[0])(context, builder, args[0])
        base, pos = arr.data, args[1]
        i64 = ir.IntType(64)
        v4 = ir.VectorType(ir.FloatType(), 4)

        def load4(off):
            idx = builder.add(builder.sext(pos, i64) if pos.type.width < 64 else pos,
                              builder.sext(off, i64) if off.type.width < 64 else off)
            p = builder.bitcast(builder.gep(base, [idx]), v4.as_pointer())
            ld = builder.load(p)
            ld.align = 16
            return ld

        def later(a, x):   # x if x > a else a (NaN x: a)
            return builder.select(builder.fcmp_ordered(">", x, a), x, a)

        def sooner(a, x):  # x if x < a else a
            return builder.select(builder.fcmp_ordered("<", x, a), x, a)

        o = [_splat(builder, args[k], 4) for k in (2, 3, 4)]
        inv = [_splat(builder, args[k], 4) for k in (5, 6, 7)]
        far = [_splat(builder, args[k], 4) for k in (8, 9, 10)]
        sl = _splat(builder, args[14], 4)
        tn = builder.fsub(ir.Constant(v4, [0.0] * 4), sl)
        tf = _splat(builder, args[15], 4)
        for a, (off, span) in enumerate(((args[11], 12), (args[12], 20), (args[13], 28))):
            foff = builder.sub(ir.Constant(off.type, span), off)
            t0 = builder.fmul(builder.fsub(load4(off), o[a]), inv[a])
            t1 = builder.fmul(builder.fsub(load4(foff), o[a]), far[a])
            tn = later(tn, t0)
            tf = sooner(tf, t1)
        te = builder.fsub(tn, sl)
        hit = builder.fcmp_ordered("<=", te, tf)
        mask = builder.zext(builder.bitcast(hit, ir.IntType(4)), ir.IntType(32))
        vals = [mask] + [builder.extract_element(te, ir.Constant(ir.IntType(32), c)) for c in range(4)]
        return context.make_tuple(builder, signature.return_type, vals)

    return sig, codegen
