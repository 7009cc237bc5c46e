"""Self-intersection avoidance for secondary rays.

Wächter & Binder, "A Fast and Robust Method for Avoiding Self-Intersection",
Ray Tracing Gems (2019), ch. 6: move a hit point off its surface by a fixed
number of float32 ulps along the geometric normal, which scales with the
magnitude of each coordinate, and by a small absolute step near the origin
where ulps become too fine. No scene-dependent epsilon is involved.

One addition to the paper: a coordinate close to 0 on a surface far from the
origin (a plane y = 0 in a scene 1e5 across) gets only the tiny absolute
step, yet the intersection that produced p was computed from coordinates of
magnitude max|p| and is off by ulps of *that*. So each coordinate moves at
least 256 ulps of max(|px|, |py|, |pz|) times its normal component (the int
offset the paper gives the largest coordinate).

Scene scale.  The paper's two constants (below |coordinate| 1/32, step
1/65536) assume a scene about a metre across: in a scene 1e-6 m across every
coordinate is "near the origin" and the step, 15x the whole scene, throws
each bounce ray past the walls (PATH lost its indirect light: issue 23).  Both
constants are therefore multiplied by the scene's ray scale s, a power of two
that follows the scene's extent S (the largest side of its bounding box):
s = 1 while 1/16 <= S <= 1024 (the constants unchanged, so those scenes give
bit-identical offsets), s = 2**floor(log2(16 S)) below and 2**floor(log2(S / 1024))
above, so that a scene and the same scene scaled by any power of two are
offset alike.  Above 1024 m it also covers what ulps of p miss: a hit near
the world origin in a scene 1e6 across carries errors of ulps of 1e6 (the
ray origin and the triangle's vertices), not of |p|.  ``ray_scale(lo, hi)``
computes s; the BVH build stores it in the root node's spare word (nf[15],
``RAY_SCALE_AT``) and ``spawn(acc, ...)`` reads it from the acceleration data
an integrator traces, ``BVH.data`` or ``SceneAccel.data`` (instance.py sets
the whole scene's, instances included, on its base tree).
"""
import numpy as np
from numba import njit, types
from numba.extending import overload

from .intrinsics import f32_as_i32, i32_as_f32
from .._jit import INLINE

_ORIGIN = np.float32(1.0 / 32.0)         # below this |coordinate|, offset absolutely
_FLOAT_SCALE = np.float32(1.0 / 65536.0)  # absolute step near the origin
_INT_SCALE = np.float32(256.0)            # ulps moved per unit of normal component
RAY_SCALE_AT = 15                          # nf[RAY_SCALE_AT] of a BVH's root node: the ray scale
_BAND_LO, _BAND_HI = 1.0 / 16.0, 1024.0    # scene extents whose ray scale is 1


def ray_scale(lo, hi):
    """The ray scale s (module doc) of a scene whose bounding box is [lo, hi]
    (3-vectors; an empty or non-finite box gives 1): a float32 power of two."""
    lo = np.asarray(lo, np.float64)
    hi = np.asarray(hi, np.float64)
    ext = float(np.max(hi - lo)) if lo.size and hi.size else 0.0
    if not (np.isfinite(ext) and ext > 0.0):
        return np.float32(1.0)
    if ext < _BAND_LO:
        k = int(np.floor(np.log2(ext / _BAND_LO)))
    elif ext > _BAND_HI:
        k = int(np.floor(np.log2(ext / _BAND_HI)))
    else:
        k = 0
    return np.float32(2.0 ** max(-126, min(k, 100)))


def set_ray_scale(data, s):
    """Store ray scale ``s`` in BVH.data ``data`` (its root node's spare word)."""
    data[0][RAY_SCALE_AT] = np.float32(s)


@njit(cache=True, inline=INLINE, error_model="numpy")
def _offset1(p, n, origin, step):
    of_i = np.int32(_INT_SCALE * n)
    bits = f32_as_i32(p)
    if p < 0:
        p_i = i32_as_f32(np.int32(bits - of_i))
    else:
        p_i = i32_as_f32(np.int32(bits + of_i))
    if abs(p) < origin:
        return np.float32(p + step * n)
    return p_i


@njit(cache=True, inline=INLINE, error_model="numpy")
def _lift(p, n, x, floor):
    """x, or p moved by floor * n where that moves further (see module doc)."""
    y = np.float32(p + floor * n)
    if abs(y - p) > abs(x - p):
        return y
    return x


@njit(cache=True)
def offset_ray_origin(px, py, pz, ngx, ngy, ngz):
    """Origin for a ray leaving point p on a surface with geometric normal ng,
    in a scene of ray scale 1 (about a metre to a kilometre across; integrators
    use ``spawn``, which knows the scene's scale).

    p: a hit point (any float; rounded to float32, the precision the tracer
    uses). ng: the unit geometric normal on the side the ray leaves from (pass
    -ng for rays going through the back side). Returns (x, y, z) float32.
    """
    return offset_ray_origin_scaled(px, py, pz, ngx, ngy, ngz, np.float32(1.0))


@njit(cache=True, inline=INLINE, error_model="numpy")
def offset_ray_origin_scaled(px, py, pz, ngx, ngy, ngz, s):
    """offset_ray_origin in a scene of ray scale ``s`` (module doc): the
    absolute step and the band around the origin it applies in are s times
    the paper's; s = 1 gives the paper's offsets bit for bit."""
    s = np.float32(s)
    origin = np.float32(_ORIGIN * s)
    step = np.float32(_FLOAT_SCALE * s)
    px = np.float32(px)
    py = np.float32(py)
    pz = np.float32(pz)
    ngx = np.float32(ngx)
    ngy = np.float32(ngy)
    ngz = np.float32(ngz)
    m = max(abs(px), max(abs(py), abs(pz)))
    # 2**exponent(m) * 2**-15 = 256 ulps of m, and at least the paper's step near 0
    floor = i32_as_f32(np.int32(f32_as_i32(m) & 0x7F800000)) * np.float32(2.0 ** -15)
    if not (floor > step):
        floor = step
    return (_lift(px, ngx, _offset1(px, ngx, origin, step), floor),
            _lift(py, ngy, _offset1(py, ngy, origin, step), floor),
            _lift(pz, ngz, _offset1(pz, ngz, origin, step), floor))


def acc_ray_scale(acc):
    """The ray scale stored in acceleration data ``acc``: BVH.data (nf, ni,
    tri, prim_map) or SceneAccel.data (base BVH.data, top, protos, imats,
    iproto); 1 where none was stored (0: not from build_bvh)."""
    nf = acc[0][0] if isinstance(acc[0], tuple) else acc[0]
    s = float(nf[RAY_SCALE_AT])
    return np.float32(s if s > 0.0 else 1.0)


@overload(acc_ray_scale, inline="always")
def _acc_ray_scale_nb(acc):
    # every BVH.data comes from build_bvh, which stores the scale: no branch
    # here (a conditional in an IR-inlined overload trips numba's scope check)
    if isinstance(acc, types.BaseTuple) and isinstance(acc.types[0], types.BaseTuple):
        def scene_acc(acc):
            return acc[0][0][RAY_SCALE_AT]
        return scene_acc

    def bvh_data(acc):
        return acc[0][RAY_SCALE_AT]
    return bvh_data


@njit(cache=True, inline=INLINE, error_model="numpy")
def spawn(acc, px, py, pz, ngx, ngy, ngz):
    """offset_ray_origin for a ray leaving p in the scene that ``acc``
    (BVH.data or SceneAccel.data) traces, at that scene's ray scale."""
    return offset_ray_origin_scaled(px, py, pz, ngx, ngy, ngz, acc_ray_scale(acc))
