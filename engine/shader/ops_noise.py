"""Cycles' hashes, Perlin noise, fractal noise, the Noise and White Noise textures.

Maths of Blender 5.0's Cycles (``intern/cycles/util/hash.h``,
``kernel/svm/noise.h``, ``fractal_noise.h``, ``noisetex.h``,
``white_noise.h``), written anew for numba.  Units: texture space
(dimensionless coordinates, the node's Vector / W after any mapping);
every output is a plain number (Noise Fac is [0, 1] with Normalize on,
unbounded otherwise; White Noise values are in [0, 1]).

Exactness.  The hashes are integer maths and are reproduced bit for bit:
Jenkins lookup3 (``hash_uint*``), PCG 2D/3D/4D on signed int32
(``hash_pcg*``), float keys hashed by their IEEE bits.  Everything else is
computed in float32 in the order Cycles' x86 kernel evaluates it (the SSE /
AVX2 versions of ``perlin_2d/3d/4d``: corners mixed along x, then y, then z;
4D mixes along w first; the SIMD ``fmod`` ``a - trunc(a / b) * b`` for 3D and
4D, ``fmodf`` for 1D and 2D).  Cycles builds with ``-ffp-contract=fast`` and
``-freciprocal-math``, so its own result may differ from this one in the
last bits (FMA contraction).  Measured against Cycles 5.0.1 CPU renders
(2304 points per case, all types and dimensions): max |difference| 2e-6
without distortion, 5e-5 with it (distortion feeds rounding into the
coordinates), White Noise bit exact; also at |p| ~ 1e5-1e7 (the period and
the precision correction).

Public (``@nb.njit``, scalars in, tuples out; ``dims`` 1..4, ``w`` the 4th
coordinate, 1D noise reads ``w`` alone, 2D ``x, y``):

``noise_texture(dims, kind, x, y, z, w, scale, detail, roughness, lacunarity,
offset, gain, distortion, normalize, want_color=True) -> (fac, r, g, b)``
    Noise Texture; ``kind`` from ``NOISE_TYPES``; detail clamped to [0, 15],
    roughness to >= 0 (as ``svm_node_tex_noise``).  ``want_color=False``
    skips the two extra fractal sums and returns r = g = b = 0.
``white_noise(dims, x, y, z, w) -> (value, r, g, b)``
``noise_fbm(dims, x, y, z, w, detail, roughness, lacunarity, normalize)``
    the fBM sum (used by Wave); float32 arguments.
``snoise(dims, x, y, z, w)`` signed Perlin noise in about [-1, 1], float32 in/out
    (``snoise_Nd``: period 100000, scaled by 0.25 / 0.6616 / 0.9820 / 0.8344).
Hashes: ``hash_uint``, ``hash_uint2``, ``hash_uint3``, ``hash_uint4`` (uint32
as Python ints in [0, 2^32)), ``hash_pcg2d/3d/4d`` (tuples of int in
[0, 2^31)), ``hash_float_to_float`` ... ``hash_float4_to_float4``.

Other versions.  4.2-4.4 compute the 3D/4D ``fmod`` with ``fmodf`` (the same
result while |p| < 100000).  4.0/4.1 have no ``fmod(p, 100000)`` period and no
+0.5 precision correction above 1e6 (both 4.2).  4.0 has Lacunarity and
Normalize but no Noise Type (Musgrave was its own node until 4.1).  Blender
3.4: always fBM with lacunarity 2, normalised, roughness clamped to [0, 1] and
each octave summed as ``noise_Nd`` in [0, 1] (the same sum up to rounding), no
period.  The hashes and the colour / distortion seed offsets are the same in
all of them.
"""
import numba as nb
import numpy as np

from ..accel.intrinsics import f32_as_i32

F = np.float32
M32 = 0xFFFFFFFF

NOISE_TYPES = {"MULTIFRACTAL": 0, "FBM": 1, "HYBRID_MULTIFRACTAL": 2,
               "RIDGED_MULTIFRACTAL": 3, "HETERO_TERRAIN": 4}
NOISE_MULTIFRACTAL, NOISE_FBM, NOISE_HYBRID, NOISE_RIDGED, NOISE_HETERO = 0, 1, 2, 3, 4
DIMENSIONS = {"1D": 1, "2D": 2, "3D": 3, "4D": 4}

_Z = F(0.0)
_ONE = F(1.0)
_HALF = F(0.5)
_TWO = F(2.0)
_INV_2_32 = F(2.0 ** -32)      # 1.0f / (float)0xFFFFFFFFu
_INV_2_31 = F(2.0 ** -31)      # 1.0f / (float)0x7FFFFFFFu
_PERIOD = F(100000.0)
_BIG = F(1000000.0)
_SCALE1, _SCALE2, _SCALE3, _SCALE4 = F(0.25), F(0.6616), F(0.982), F(0.8344)
_C6, _C15, _C10 = F(6.0), F(15.0), F(10.0)
_C100 = F(100.0)
_EPS_W = F(0.001)

_jit = nb.njit(cache=True, error_model="numpy")


# ---------------------------------------------------------------- hashes --

@_jit
def _rot(x, k):
    return ((x << k) | (x >> (32 - k))) & M32


@_jit
def _final(a, b, c):
    c = ((c ^ b) - _rot(b, 14)) & M32
    a = ((a ^ c) - _rot(c, 11)) & M32
    b = ((b ^ a) - _rot(a, 25)) & M32
    c = ((c ^ b) - _rot(b, 16)) & M32
    a = ((a ^ c) - _rot(c, 4)) & M32
    b = ((b ^ a) - _rot(a, 14)) & M32
    c = ((c ^ b) - _rot(b, 24)) & M32
    return a, b, c


@_jit
def _mix(a, b, c):
    a = (a - c) & M32
    a ^= _rot(c, 4)
    c = (c + b) & M32
    b = (b - a) & M32
    b ^= _rot(a, 6)
    a = (a + c) & M32
    c = (c - b) & M32
    c ^= _rot(b, 8)
    b = (b + a) & M32
    a = (a - c) & M32
    a ^= _rot(c, 16)
    c = (c + b) & M32
    b = (b - a) & M32
    b ^= _rot(a, 19)
    a = (a + c) & M32
    c = (c - b) & M32
    c ^= _rot(b, 4)
    b = (b + a) & M32
    return a, b, c


@_jit
def hash_uint(kx):
    """Jenkins lookup3 of one uint32 (any int: taken modulo 2^32)."""
    a = (0xDEADBEEF + (1 << 2) + 13) & M32
    a, b, c = _final((a + kx) & M32, a, a)
    return c


@_jit
def hash_uint2(kx, ky):
    s = (0xDEADBEEF + (2 << 2) + 13) & M32
    a, b, c = _final((s + kx) & M32, (s + ky) & M32, s)
    return c


@_jit
def hash_uint3(kx, ky, kz):
    s = (0xDEADBEEF + (3 << 2) + 13) & M32
    a, b, c = _final((s + kx) & M32, (s + ky) & M32, (s + kz) & M32)
    return c


@_jit
def hash_uint4(kx, ky, kz, kw):
    s = (0xDEADBEEF + (4 << 2) + 13) & M32
    a, b, c = _mix((s + kx) & M32, (s + ky) & M32, (s + kz) & M32)
    a, b, c = _final((a + kw) & M32, b, c)
    return c


@_jit
def _sra16(v):
    """int32 arithmetic v >> 16 of a uint32 bit pattern, as a uint32 pattern."""
    s = v - (1 << 32) if v >= (1 << 31) else v
    return (s >> 16) & M32


@_jit
def hash_pcg2d(x, y):
    """Cycles' hash_pcg2d_i (signed int32 PCG, JCGT 2020) -> ints in [0, 2^31)."""
    x = (x * 1664525 + 1013904223) & M32
    y = (y * 1664525 + 1013904223) & M32
    x = (x + y * 1664525) & M32
    y = (y + x * 1664525) & M32
    x ^= _sra16(x)
    y ^= _sra16(y)
    x = (x + y * 1664525) & M32
    y = (y + x * 1664525) & M32
    return x & 0x7FFFFFFF, y & 0x7FFFFFFF


@_jit
def hash_pcg3d(x, y, z):
    x = (x * 1664525 + 1013904223) & M32
    y = (y * 1664525 + 1013904223) & M32
    z = (z * 1664525 + 1013904223) & M32
    x = (x + y * z) & M32
    y = (y + z * x) & M32
    z = (z + x * y) & M32
    x ^= _sra16(x)
    y ^= _sra16(y)
    z ^= _sra16(z)
    x = (x + y * z) & M32
    y = (y + z * x) & M32
    z = (z + x * y) & M32
    return x & 0x7FFFFFFF, y & 0x7FFFFFFF, z & 0x7FFFFFFF


@_jit
def hash_pcg4d(x, y, z, w):
    x = (x * 1664525 + 1013904223) & M32
    y = (y * 1664525 + 1013904223) & M32
    z = (z * 1664525 + 1013904223) & M32
    w = (w * 1664525 + 1013904223) & M32
    x = (x + y * w) & M32
    y = (y + z * x) & M32
    z = (z + x * y) & M32
    w = (w + y * z) & M32
    x ^= _sra16(x)
    y ^= _sra16(y)
    z ^= _sra16(z)
    w ^= _sra16(w)
    x = (x + y * w) & M32
    y = (y + z * x) & M32
    z = (z + x * y) & M32
    w = (w + y * z) & M32
    return x & 0x7FFFFFFF, y & 0x7FFFFFFF, z & 0x7FFFFFFF, w & 0x7FFFFFFF


@_jit
def _bits(f):
    """IEEE bits of a float32 as an int in [0, 2^32) (``__float_as_uint``)."""
    return np.int64(f32_as_i32(F(f))) & M32


@_jit
def _u2f(h):
    """uint_to_float_incl: [0, 2^32) -> [0, 1] in float32."""
    return F(h) * _INV_2_32


@_jit
def hash_float_to_float(k):
    return _u2f(hash_uint(_bits(k)))


@_jit
def hash_float2_to_float(kx, ky):
    return _u2f(hash_uint2(_bits(kx), _bits(ky)))


@_jit
def hash_float3_to_float(kx, ky, kz):
    return _u2f(hash_uint3(_bits(kx), _bits(ky), _bits(kz)))


@_jit
def hash_float4_to_float(kx, ky, kz, kw):
    return _u2f(hash_uint4(_bits(kx), _bits(ky), _bits(kz), _bits(kw)))


@_jit
def hash_float_to_float3(k):
    return (hash_float_to_float(k), hash_float2_to_float(k, _ONE),
            hash_float2_to_float(k, _TWO))


@_jit
def hash_float2_to_float2(kx, ky):
    return hash_float2_to_float(kx, ky), hash_float3_to_float(kx, ky, _ONE)


@_jit
def hash_float2_to_float3(kx, ky):
    return (hash_float2_to_float(kx, ky), hash_float3_to_float(kx, ky, _ONE),
            hash_float3_to_float(kx, ky, _TWO))


@_jit
def hash_float3_to_float3(kx, ky, kz):
    return (hash_float3_to_float(kx, ky, kz), hash_float4_to_float(kx, ky, kz, _ONE),
            hash_float4_to_float(kx, ky, kz, _TWO))


@_jit
def hash_float4_to_float3(kx, ky, kz, kw):
    return (hash_float4_to_float(kx, ky, kz, kw), hash_float4_to_float(kz, kx, kw, ky),
            hash_float4_to_float(kw, kz, ky, kx))


@_jit
def hash_float4_to_float4(kx, ky, kz, kw):
    return (hash_float4_to_float(kx, ky, kz, kw), hash_float4_to_float(kw, kx, ky, kz),
            hash_float4_to_float(kz, kw, kx, ky), hash_float4_to_float(ky, kz, kw, kx))


@_jit
def hash_int2_to_float2(x, y):
    hx, hy = hash_pcg2d(x, y)
    return F(hx) * _INV_2_31, F(hy) * _INV_2_31


@_jit
def hash_int3_to_float3(x, y, z):
    hx, hy, hz = hash_pcg3d(x, y, z)
    return F(hx) * _INV_2_31, F(hy) * _INV_2_31, F(hz) * _INV_2_31


@_jit
def hash_int4_to_float4(x, y, z, w):
    hx, hy, hz, hw = hash_pcg4d(x, y, z, w)
    return F(hx) * _INV_2_31, F(hy) * _INV_2_31, F(hz) * _INV_2_31, F(hw) * _INV_2_31


# ---------------------------------------------------------------- Perlin --

@_jit
def _lerp(a, b, t):
    """Cycles' mix(a, b, t) = a + t (b - a)."""
    return a + t * (b - a)


@_jit
def _fade_scalar(t):
    return t * t * t * (t * (t * _C6 - _C15) + _C10)


@_jit
def _fade(t):
    """The SIMD fade of perlin_2d/3d/4d: (t t)(t (t (6 t - 15) + 10))."""
    return (t * t) * (t * (t * (t * _C6 - _C15) + _C10))


@_jit
def _neg(v, cond):
    return -v if cond != 0 else v


@_jit
def _grad1(h, x):
    h = h & 15
    return _neg(F(1 + (h & 7)), h & 8) * x


@_jit
def _grad2(h, x, y):
    h = h & 7
    u = x if h < 4 else y
    v = _TWO * (y if h < 4 else x)
    return _neg(u, h & 1) + _neg(v, h & 2)


@_jit
def _grad3(h, x, y, z):
    h = h & 15
    u = x if h < 8 else y
    vt = x if (h == 12 or h == 14) else z
    v = y if h < 4 else vt
    return _neg(u, h & 1) + _neg(v, h & 2)


@_jit
def _grad4(h, x, y, z, w):
    h = h & 31
    u = x if h < 24 else y
    v = y if h < 16 else z
    s = z if h < 8 else w
    return _neg(u, h & 1) + _neg(v, h & 2) + _neg(s, h & 4)


@_jit
def perlin_1d(x):
    f = np.floor(x)
    X = np.int64(f)
    fx = x - f
    return _lerp(_grad1(hash_uint(X), fx), _grad1(hash_uint(X + 1), fx - _ONE),
                 _fade_scalar(fx))


@_jit
def perlin_2d(x, y):
    fx_, fy_ = np.floor(x), np.floor(y)
    X, Y = np.int64(fx_), np.int64(fy_)
    fx, fy = x - fx_, y - fy_
    u, v = _fade(fx), _fade(fy)
    g00 = _grad2(hash_uint2(X, Y), fx, fy)
    g10 = _grad2(hash_uint2(X + 1, Y), fx - _ONE, fy)
    g01 = _grad2(hash_uint2(X, Y + 1), fx, fy - _ONE)
    g11 = _grad2(hash_uint2(X + 1, Y + 1), fx - _ONE, fy - _ONE)
    return _lerp(_lerp(g00, g10, u), _lerp(g01, g11, u), v)


@_jit
def _corner3(X, Y, Z, fx, fy, fz, dx, dy, dz):
    return _grad3(hash_uint3(X + dx, Y + dy, Z + dz),
                  fx - F(dx), fy - F(dy), fz - F(dz))


@_jit
def perlin_3d(x, y, z):
    fx_, fy_, fz_ = np.floor(x), np.floor(y), np.floor(z)
    X, Y, Z = np.int64(fx_), np.int64(fy_), np.int64(fz_)
    fx, fy, fz = x - fx_, y - fy_, z - fz_
    u, v, t = _fade(fx), _fade(fy), _fade(fz)
    # x first (over the four (y, z) corners), then y, then z: tri_mix of the SIMD kernel
    s00 = _lerp(_corner3(X, Y, Z, fx, fy, fz, 0, 0, 0), _corner3(X, Y, Z, fx, fy, fz, 1, 0, 0), u)
    s01 = _lerp(_corner3(X, Y, Z, fx, fy, fz, 0, 0, 1), _corner3(X, Y, Z, fx, fy, fz, 1, 0, 1), u)
    s10 = _lerp(_corner3(X, Y, Z, fx, fy, fz, 0, 1, 0), _corner3(X, Y, Z, fx, fy, fz, 1, 1, 0), u)
    s11 = _lerp(_corner3(X, Y, Z, fx, fy, fz, 0, 1, 1), _corner3(X, Y, Z, fx, fy, fz, 1, 1, 1), u)
    return _lerp(_lerp(s00, s10, v), _lerp(s01, s11, v), t)


@_jit
def _corner4w(X, Y, Z, W, fx, fy, fz, fw, dx, dy, dz, s):
    """A (dx, dy, dz) corner mixed along w first (the AVX2 quad_mix)."""
    g0 = _grad4(hash_uint4(X + dx, Y + dy, Z + dz, W), fx - F(dx), fy - F(dy), fz - F(dz), fw)
    g1 = _grad4(hash_uint4(X + dx, Y + dy, Z + dz, W + 1),
                fx - F(dx), fy - F(dy), fz - F(dz), fw - _ONE)
    return _lerp(g0, g1, s)


@_jit
def perlin_4d(x, y, z, w):
    fx_, fy_, fz_, fw_ = np.floor(x), np.floor(y), np.floor(z), np.floor(w)
    X, Y, Z, W = np.int64(fx_), np.int64(fy_), np.int64(fz_), np.int64(fw_)
    fx, fy, fz, fw = x - fx_, y - fy_, z - fz_, w - fw_
    u, v, t, s = _fade(fx), _fade(fy), _fade(fz), _fade(fw)
    a = (X, Y, Z, W, fx, fy, fz, fw)
    s00 = _lerp(_corner4w(*a, 0, 0, 0, s), _corner4w(*a, 1, 0, 0, s), u)
    s01 = _lerp(_corner4w(*a, 0, 0, 1, s), _corner4w(*a, 1, 0, 1, s), u)
    s10 = _lerp(_corner4w(*a, 0, 1, 0, s), _corner4w(*a, 1, 1, 0, s), u)
    s11 = _lerp(_corner4w(*a, 0, 1, 1, s), _corner4w(*a, 1, 1, 1, s), u)
    return _lerp(_lerp(s00, s10, v), _lerp(s01, s11, v), t)


@_jit
def _wrap_fmodf(p):
    """snoise_1d/2d: fmodf(p, 100000) + 0.5 where |p| >= 1e6."""
    return np.fmod(p, _PERIOD) + (_HALF if abs(p) >= _BIG else _Z)


@_jit
def _wrap_simd(p):
    """snoise_3d/4d: the SSE4.2 fmod a - trunc(a / b) * b, + 0.5 where |p| >= 1e6."""
    return (p - np.trunc(p / _PERIOD) * _PERIOD) + (_HALF if abs(p) >= _BIG else _Z)


@_jit
def snoise(dims, x, y, z, w):
    """Signed noise snoise_Nd of float32 coordinates (1D reads w)."""
    if dims == 1:
        return _SCALE1 * perlin_1d(_wrap_fmodf(w))
    if dims == 2:
        return _SCALE2 * perlin_2d(_wrap_fmodf(x), _wrap_fmodf(y))
    if dims == 3:
        return _SCALE3 * perlin_3d(_wrap_simd(x), _wrap_simd(y), _wrap_simd(z))
    return _SCALE4 * perlin_4d(_wrap_simd(x), _wrap_simd(y), _wrap_simd(z), _wrap_simd(w))


# ------------------------------------------------------- fractal noise --

@_jit
def noise_fbm(dims, x, y, z, w, detail, roughness, lacunarity, normalize):
    fscale, amp, maxamp, total = _ONE, _ONE, _Z, _Z
    for _ in range(int(detail) + 1):
        t = snoise(dims, fscale * x, fscale * y, fscale * z, fscale * w)
        total += t * amp
        maxamp += amp
        amp *= roughness
        fscale *= lacunarity
    rmd = detail - np.floor(detail)
    if rmd != _Z:
        t = snoise(dims, fscale * x, fscale * y, fscale * z, fscale * w)
        total2 = total + t * amp
        if normalize:
            return _lerp(_HALF * total / maxamp + _HALF,
                         _HALF * total2 / (maxamp + amp) + _HALF, rmd)
        return _lerp(total, total2, rmd)
    return _HALF * total / maxamp + _HALF if normalize else total


@_jit
def _multi_fractal(dims, x, y, z, w, detail, roughness, lacunarity):
    value, pwr = _ONE, _ONE
    for _ in range(int(detail) + 1):
        value *= pwr * snoise(dims, x, y, z, w) + _ONE
        pwr *= roughness
        x, y, z, w = x * lacunarity, y * lacunarity, z * lacunarity, w * lacunarity
    rmd = detail - np.floor(detail)
    if rmd != _Z:
        value *= rmd * pwr * snoise(dims, x, y, z, w) + _ONE
    return value


@_jit
def _hetero_terrain(dims, x, y, z, w, detail, roughness, lacunarity, offset):
    pwr = roughness
    value = offset + snoise(dims, x, y, z, w)
    x, y, z, w = x * lacunarity, y * lacunarity, z * lacunarity, w * lacunarity
    for _ in range(1, int(detail) + 1):
        value += (snoise(dims, x, y, z, w) + offset) * pwr * value
        pwr *= roughness
        x, y, z, w = x * lacunarity, y * lacunarity, z * lacunarity, w * lacunarity
    rmd = detail - np.floor(detail)
    if rmd != _Z:
        value += rmd * ((snoise(dims, x, y, z, w) + offset) * pwr * value)
    return value


@_jit
def _hybrid_multi_fractal(dims, x, y, z, w, detail, roughness, lacunarity, offset, gain):
    pwr, value, weight = _ONE, _Z, _ONE
    n = int(detail)
    i = 0
    while weight > _EPS_W and i <= n:
        weight = min(weight, _ONE)
        signal = (snoise(dims, x, y, z, w) + offset) * pwr
        pwr *= roughness
        value += weight * signal
        weight *= gain * signal
        x, y, z, w = x * lacunarity, y * lacunarity, z * lacunarity, w * lacunarity
        i += 1
    rmd = detail - np.floor(detail)
    if rmd != _Z and weight > _EPS_W:
        weight = min(weight, _ONE)
        signal = (snoise(dims, x, y, z, w) + offset) * pwr
        value += rmd * weight * signal
    return value


@_jit
def _ridged_multi_fractal(dims, x, y, z, w, detail, roughness, lacunarity, offset, gain):
    pwr = roughness
    signal = offset - abs(snoise(dims, x, y, z, w))
    signal *= signal
    value = signal
    for _ in range(1, int(detail) + 1):
        x, y, z, w = x * lacunarity, y * lacunarity, z * lacunarity, w * lacunarity
        weight = min(max(signal * gain, _Z), _ONE)
        signal = offset - abs(snoise(dims, x, y, z, w))
        signal *= signal
        signal *= weight
        value += signal * pwr
        pwr *= roughness
    return value


@_jit
def _noise_select(dims, kind, x, y, z, w, detail, roughness, lacunarity, offset, gain, normalize):
    if kind == NOISE_MULTIFRACTAL:
        return _multi_fractal(dims, x, y, z, w, detail, roughness, lacunarity)
    if kind == NOISE_HYBRID:
        return _hybrid_multi_fractal(dims, x, y, z, w, detail, roughness, lacunarity, offset, gain)
    if kind == NOISE_RIDGED:
        return _ridged_multi_fractal(dims, x, y, z, w, detail, roughness, lacunarity, offset, gain)
    if kind == NOISE_HETERO:
        return _hetero_terrain(dims, x, y, z, w, detail, roughness, lacunarity, offset)
    return noise_fbm(dims, x, y, z, w, detail, roughness, lacunarity, normalize)


@_jit
def _offset(seed, k):
    """Component k of random_floatN_offset(seed): 100 + 100 hash(seed, k)."""
    return _C100 + hash_float2_to_float(F(seed), F(k)) * _C100


@_jit
def noise_texture(dims, kind, x, y, z, w, scale, detail, roughness, lacunarity, offset, gain,
                  distortion, normalize, want_color=True):
    """Cycles' svm_node_tex_noise -> (fac, r, g, b) as float64 (module doc)."""
    sc = F(scale)
    x, y, z, w = F(x) * sc, F(y) * sc, F(z) * sc, F(w) * sc
    detail = min(max(F(detail), _Z), F(15.0))
    roughness = max(F(roughness), _Z)
    lac, off, gn, dist = F(lacunarity), F(offset), F(gain), F(distortion)
    norm = bool(normalize)
    if dims == 1:
        x = y = z = _Z
        if dist != _Z:
            w += snoise(1, _Z, _Z, _Z, w + (_C100 + hash_float_to_float(_Z) * _C100)) * dist
        # colour seeds 1 and 2 of random_float_offset (a hash of the seed alone)
        c1 = (_Z, _Z, _Z, _C100 + hash_float_to_float(_ONE) * _C100)
        c2 = (_Z, _Z, _Z, _C100 + hash_float_to_float(_TWO) * _C100)
    elif dims == 2:
        z = w = _Z
        if dist != _Z:
            dx = snoise(2, x + _offset(0, 0), y + _offset(0, 1), _Z, _Z) * dist
            dy = snoise(2, x + _offset(1, 0), y + _offset(1, 1), _Z, _Z) * dist
            x, y = x + dx, y + dy
        c1 = (_offset(2, 0), _offset(2, 1), _Z, _Z)
        c2 = (_offset(3, 0), _offset(3, 1), _Z, _Z)
    elif dims == 3:
        w = _Z
        if dist != _Z:
            dx = snoise(3, x + _offset(0, 0), y + _offset(0, 1), z + _offset(0, 2), _Z) * dist
            dy = snoise(3, x + _offset(1, 0), y + _offset(1, 1), z + _offset(1, 2), _Z) * dist
            dz = snoise(3, x + _offset(2, 0), y + _offset(2, 1), z + _offset(2, 2), _Z) * dist
            x, y, z = x + dx, y + dy, z + dz
        c1 = (_offset(3, 0), _offset(3, 1), _offset(3, 2), _Z)
        c2 = (_offset(4, 0), _offset(4, 1), _offset(4, 2), _Z)
    else:
        if dist != _Z:
            dx = snoise(4, x + _offset(0, 0), y + _offset(0, 1), z + _offset(0, 2),
                        w + _offset(0, 3)) * dist
            dy = snoise(4, x + _offset(1, 0), y + _offset(1, 1), z + _offset(1, 2),
                        w + _offset(1, 3)) * dist
            dz = snoise(4, x + _offset(2, 0), y + _offset(2, 1), z + _offset(2, 2),
                        w + _offset(2, 3)) * dist
            dw = snoise(4, x + _offset(3, 0), y + _offset(3, 1), z + _offset(3, 2),
                        w + _offset(3, 3)) * dist
            x, y, z, w = x + dx, y + dy, z + dz, w + dw
        c1 = (_offset(4, 0), _offset(4, 1), _offset(4, 2), _offset(4, 3))
        c2 = (_offset(5, 0), _offset(5, 1), _offset(5, 2), _offset(5, 3))
    value = _noise_select(dims, kind, x, y, z, w, detail, roughness, lac, off, gn, norm)
    g = b = _Z
    if want_color:
        g = _noise_select(dims, kind, x + c1[0], y + c1[1], z + c1[2], w + c1[3],
                          detail, roughness, lac, off, gn, norm)
        b = _noise_select(dims, kind, x + c2[0], y + c2[1], z + c2[2], w + c2[3],
                          detail, roughness, lac, off, gn, norm)
    return np.float64(value), np.float64(value), np.float64(g), np.float64(b)


# ------------------------------------------------------------ white noise --

@_jit
def white_noise(dims, x, y, z, w):
    """Cycles' svm_node_tex_white_noise -> (value, r, g, b) as float64."""
    x, y, z, w = F(x), F(y), F(z), F(w)
    if dims == 1:
        r, g, b = hash_float_to_float3(w)
    elif dims == 2:
        r, g, b = hash_float2_to_float3(x, y)
    elif dims == 3:
        r, g, b = hash_float3_to_float3(x, y, z)
    else:
        r, g, b = hash_float4_to_float3(x, y, z, w)
    # the value output is the first colour hash in every dimension
    return np.float64(r), np.float64(r), np.float64(g), np.float64(b)
