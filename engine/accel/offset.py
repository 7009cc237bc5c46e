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
"""
import numpy as np
from numba import njit

from .intrinsics import f32_as_i32, i32_as_f32
from .._jit import INLINE

_ORIGIN = np.float32(1.0 / 32.0)         # below this |coordinate|, offset absolutely
_FLOAT_SCALE = np.float32(1.0 / 65536.0)  # absolute step near the origin
_INT_SCALE = np.float32(256.0)            # ulps moved per unit of normal component


@njit(cache=True, inline=INLINE, error_model="numpy")
def _offset1(p, n):
    of_i = np.int32(_INT_SCALE * n)
    bits = f32_as_i32(p)
    if p < 0:
        p_i = i32_as_f32(np.int32(bits - of_i))
    else:
        p_i = i32_as_f32(np.int32(bits + of_i))
    if abs(p) < _ORIGIN:
        return np.float32(p + _FLOAT_SCALE * n)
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
    """Origin for a ray leaving point p on a surface with geometric normal ng.

    p: a hit point (any float; rounded to float32, the precision the tracer
    uses). ng: the unit geometric normal on the side the ray leaves from (pass
    -ng for rays going through the back side). Returns (x, y, z) float32.
    """
    px = np.float32(px)
    py = np.float32(py)
    pz = np.float32(pz)
    ngx = np.float32(ngx)
    ngy = np.float32(ngy)
    ngz = np.float32(ngz)
    m = max(abs(px), max(abs(py), abs(pz)))
    # 2**exponent(m) * 2**-15 = 256 ulps of m, and at least the paper's step near 0
    floor = i32_as_f32(np.int32(f32_as_i32(m) & 0x7F800000)) * np.float32(2.0 ** -15)
    if not (floor > _FLOAT_SCALE):
        floor = _FLOAT_SCALE
    return (_lift(px, ngx, _offset1(px, ngx), floor),
            _lift(py, ngy, _offset1(py, ngy), floor),
            _lift(pz, ngz, _offset1(pz, ngz), floor))
