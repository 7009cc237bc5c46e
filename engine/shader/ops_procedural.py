"""Cycles' procedural textures: Checker, Gradient, Voronoi, Wave, Brick, Magic
(and, re-exported from ``ops_noise``, Noise and White Noise).

Maths of Blender 5.0's Cycles SVM kernel (``intern/cycles/kernel/svm/``
``checker.h``, ``gradient.h``, ``voronoi.h``, ``wave.h``, ``brick.h``,
``magic.h``), written anew and computed in float32 as Cycles does (its SVM
stack is float32), with the integer hashes reproduced exactly
(``ops_noise``).  Units: texture space (the node's Vector / W after any
mapping, dimensionless); colours are linear RGB as the node outputs them.
Every public function is ``@nb.njit``, takes scalars and returns a tuple of
float64 (or one float64).

``checker(x, y, z, scale) -> fac``  1 on "Color1" cells, 0 on "Color2" cells.
``gradient(kind, x, y, z) -> fac``  kinds ``GRADIENT``; clamped to [0, 1].
``voronoi_texture(dims, feature, metric, x, y, z, w, scale, detail, roughness,
lacunarity, smoothness, exponent, randomness, normalize, hash_version=0)
-> (distance, r, g, b, px, py, pz, pw, radius)``
    all features (``VORONOI_FEATURES``) and metrics (``VORONOI_METRICS``) in
    1D (reads w; 1D ignores the metric, as Cycles), 2D, 3D and 4D, with the
    fractal octaves (detail, roughness, lacunarity, normalize).  Position is
    (px, py, pz) and the W output pw (1D: position 0, W the point; 2D: pz =
    pw = 0; 3D: pw = 0).  ``hash_version`` picks the cell hash:
    ``VORONOI_HASH["5.0"]`` (0, PCG on integer cells, Blender 5.0+) or
    ``VORONOI_HASH["4.x"]`` (1, Jenkins of the float cell coordinates,
    Blender 2.81-4.5).  Blender 3.4 has the 4.x hash but no fractal inputs
    (call with detail 0 and normalize off); before 4.5 F1 compared exact
    distances rather than squared ones (the same choice).
``wave_texture(kind, bands_dir, rings_dir, profile, x, y, z, scale, distortion,
detail, detail_scale, detail_roughness, phase) -> (r, g, b, fac)``
    (``WAVE_TYPES``, ``WAVE_BANDS_DIRECTIONS``, ``WAVE_RINGS_DIRECTIONS``,
    ``WAVE_PROFILES``).  Blender 3.4's distortion noise clamps detail to
    [0, 15] and roughness to [0, 1] (5.0 passes them through).
``brick_texture(x, y, z, c1r, c1g, c1b, c2r, c2g, c2b, mr, mg, mb, scale,
mortar_size, mortar_smooth, bias, brick_width, row_height, offset,
offset_freq, squash, squash_freq) -> (r, g, b, fac)``  (fac = mortar).
``magic_texture(depth, x, y, z, scale, distortion) -> (r, g, b, fac)``

Floating point: Cycles builds with ``-ffp-contract=fast`` (FMA) and
``-freciprocal-math``, so the last bits can differ.  Measured against Cycles
5.0.1 CPU renders (2304 points per case): Voronoi (every feature, metric and
dimension, fractal octaves) <= 8e-7, Brick, Checker, Gradient <= 1.2e-7, Wave
4e-6 (distortion), Magic 2e-5 at depth 10 (sin/cos rounding grows with
depth); the 4.x Voronoi hash against Blender 3.4.1 renders <= 5e-7.
"""
import math

import numba as nb
import numpy as np

from .ops_noise import (DIMENSIONS, NOISE_TYPES, hash_float2_to_float2,  # noqa: F401
                        hash_float2_to_float3, hash_float3_to_float3, hash_float4_to_float3,
                        hash_float4_to_float4, hash_float_to_float, hash_float_to_float3,
                        hash_int2_to_float2, hash_int3_to_float3, hash_int4_to_float4,
                        noise_fbm, noise_texture, white_noise)

F = np.float32
_jit = nb.njit(cache=True, error_model="numpy")

GRADIENT = {"LINEAR": 0, "QUADRATIC": 1, "EASING": 2, "DIAGONAL": 3, "RADIAL": 4,
            "QUADRATIC_SPHERE": 5, "SPHERICAL": 6}
VORONOI_FEATURES = {"F1": 0, "F2": 1, "SMOOTH_F1": 2, "DISTANCE_TO_EDGE": 3,
                    "N_SPHERE_RADIUS": 4}
VORONOI_METRICS = {"EUCLIDEAN": 0, "MANHATTAN": 1, "CHEBYCHEV": 2, "MINKOWSKI": 3}
VORONOI_HASH = {"5.0": 0, "4.x": 1}
WAVE_TYPES = {"BANDS": 0, "RINGS": 1}
WAVE_BANDS_DIRECTIONS = {"X": 0, "Y": 1, "Z": 2, "DIAGONAL": 3}
WAVE_RINGS_DIRECTIONS = {"X": 0, "Y": 1, "Z": 2, "SPHERICAL": 3}
WAVE_PROFILES = {"SIN": 0, "SAW": 1, "TRI": 2}

_F1, _F2, _SMOOTH_F1, _DTE, _NSPHERE = 0, 1, 2, 3, 4
_EUCLIDEAN, _MANHATTAN, _CHEBYCHEV, _MINKOWSKI = 0, 1, 2, 3

_Z, _ONE, _HALF, _TWO, _THREE = F(0.0), F(1.0), F(0.5), F(2.0), F(3.0)
_FLT_MAX = F(3.4028234663852886e38)
_UNIT_EPS, _UNIT_SCALE = F(0.000001), F(0.999999)
_2PI = F(2.0 * math.pi)
_PI_2 = F(0.5 * math.pi)


@_jit
def _lerp(a, b, t):
    return a + t * (b - a)


@_jit
def _sat(a):
    return min(max(a, _Z), _ONE)


# ------------------------------------------------------ checker, gradient --

@_jit
def checker(x, y, z, scale):
    """svm_checker(co * scale): 1.0 where the cell parities say Color1."""
    s = F(scale)
    xi = abs(int(np.floor((F(x) * s + _UNIT_EPS) * _UNIT_SCALE)))
    yi = abs(int(np.floor((F(y) * s + _UNIT_EPS) * _UNIT_SCALE)))
    zi = abs(int(np.floor((F(z) * s + _UNIT_EPS) * _UNIT_SCALE)))
    return 1.0 if int(xi % 2 == yi % 2) == zi % 2 else 0.0


@_jit
def gradient(kind, x, y, z):
    """svm_gradient, saturated as svm_node_tex_gradient does."""
    x, y, z = F(x), F(y), F(z)
    if kind == 0:
        f = x
    elif kind == 1:
        r = max(x, _Z)
        f = r * r
    elif kind == 2:
        r = _sat(x)
        t = r * r
        f = _THREE * t - _TWO * t * r
    elif kind == 3:
        f = (x + y) * _HALF
    elif kind == 4:
        f = math.atan2(y, x) / _2PI + _HALF
    else:
        r = max(F(0.999999) - math.sqrt(x * x + y * y + z * z), _Z)
        f = r * r if kind == 5 else r
    return np.float64(_sat(f))


# ---------------------------------------------------------------- Voronoi --

@_jit
def _cell_point(dims, cx, cy, cz, cw, hv):
    """Feature-point offset of integer cell (cx, cy, cz, cw) in [0, 1]^dims."""
    if hv == 1:
        if dims == 2:
            a, b = hash_float2_to_float2(F(cx), F(cy))
            return a, b, _Z, _Z
        if dims == 3:
            a, b, c = hash_float3_to_float3(F(cx), F(cy), F(cz))
            return a, b, c, _Z
        return hash_float4_to_float4(F(cx), F(cy), F(cz), F(cw))
    if dims == 2:
        a, b = hash_int2_to_float2(cx, cy)
        return a, b, _Z, _Z
    if dims == 3:
        a, b, c = hash_int3_to_float3(cx, cy, cz)
        return a, b, c, _Z
    return hash_int4_to_float4(cx, cy, cz, cw)


@_jit
def _cell_color(dims, cx, cy, cz, cw, hv):
    if hv == 1:
        if dims == 2:
            return hash_float2_to_float3(F(cx), F(cy))
        if dims == 3:
            return hash_float3_to_float3(F(cx), F(cy), F(cz))
        return hash_float4_to_float3(F(cx), F(cy), F(cz), F(cw))
    if dims == 2:
        return hash_int3_to_float3(cx, cy, 0)
    if dims == 3:
        return hash_int3_to_float3(cx, cy, cz)
    a, b, c, _ = hash_int4_to_float4(cx, cy, cz, cw)
    return a, b, c


@_jit
def _dot(dims, x, y, z, w):
    if dims == 2:
        return x * x + y * y
    if dims == 3:
        return x * x + y * y + z * z
    return (x * x + y * y) + (z * z + w * w)


@_jit
def _vsum(dims, x, y, z, w):
    if dims == 2:
        return x + y
    if dims == 3:
        return x + y + z
    return (x + y) + (z + w)


@_jit
def _vbound(dims, metric, dx, dy, dz, dw, e):
    """voronoi_distance_bound of the difference d (same order as the distance)."""
    if metric == _EUCLIDEAN:
        return _dot(dims, dx, dy, dz, dw)
    ax, ay, az, aw = abs(dx), abs(dy), abs(dz), abs(dw)
    if metric == _MANHATTAN:
        return _vsum(dims, ax, ay, az, aw)
    if metric == _CHEBYCHEV:
        return max(max(ax, ay), max(az, aw))
    if metric == _MINKOWSKI:
        return _vsum(dims, ax ** e, ay ** e, az ** e if dims > 2 else _Z,
                     aw ** e if dims > 3 else _Z)
    return _Z


@_jit
def _vdist(dims, metric, dx, dy, dz, dw, e):
    b = _vbound(dims, metric, dx, dy, dz, dw, e)
    if metric == _EUCLIDEAN:
        return math.sqrt(b)
    if metric == _MINKOWSKI:
        return b ** (_ONE / e)
    return b


@_jit
def _extent(dims, r):
    return r, (r if dims >= 3 else 0), (r if dims == 4 else 0)


@_jit
def _floor4(x, y, z, w):
    fx, fy, fz, fw = np.floor(x), np.floor(y), np.floor(z), np.floor(w)
    return fx, fy, fz, fw, x - fx, y - fy, z - fz, w - fw


@_jit
def _vor_nd(dims, feature, metric, e, rnd, sm, hv, x, y, z, w):
    """One octave of F1 / F2 / smooth F1 in 2D-4D -> (dist, r, g, b, px, py, pz, pw)."""
    fx, fy, fz, fw, lx, ly, lz, lw = _floor4(x, y, z, w)
    ix, iy, iz, iw = int(fx), int(fy), int(fz), int(fw)
    smooth = feature == _SMOOTH_F1 and sm != _Z
    rj, rk, ru = _extent(dims, 2 if smooth else 1)
    d1 = d2 = _FLT_MAX
    o1 = o2 = (0, 0, 0, 0)
    p1 = p2 = (_Z, _Z, _Z, _Z)
    sd, sc, sp = _Z, (_Z, _Z, _Z), (_Z, _Z, _Z, _Z)
    h = F(-1.0)
    for u in range(-ru, ru + 1):
        for k in range(-rk, rk + 1):
            for j in range(-rj, rj + 1):
                for i in range(-rj, rj + 1):
                    hx, hy, hz, hw = _cell_point(dims, ix + i, iy + j, iz + k, iw + u, hv)
                    p = (F(i) + hx * rnd, F(j) + hy * rnd, F(k) + hz * rnd, F(u) + hw * rnd)
                    dx, dy, dz, dw = p[0] - lx, p[1] - ly, p[2] - lz, p[3] - lw
                    if smooth:
                        d = _vdist(dims, metric, dx, dy, dz, dw, e)
                        h = _ONE if h == F(-1.0) else _smoothstep01(
                            _HALF + _HALF * (sd - d) / sm)
                        corr = sm * h * (_ONE - h)
                        sd = _lerp(sd, d, h) - corr
                        corr /= _ONE + F(3.0) * sm
                        cr, cg, cb = _cell_color(dims, ix + i, iy + j, iz + k, iw + u, hv)
                        sc = (_lerp(sc[0], cr, h) - corr, _lerp(sc[1], cg, h) - corr,
                              _lerp(sc[2], cb, h) - corr)
                        sp = (_lerp(sp[0], p[0], h) - corr, _lerp(sp[1], p[1], h) - corr,
                              _lerp(sp[2], p[2], h) - corr, _lerp(sp[3], p[3], h) - corr)
                    elif feature == _F2:
                        d = _vdist(dims, metric, dx, dy, dz, dw, e)
                        if d < d1:
                            d2, o2, p2 = d1, o1, p1
                            d1, o1, p1 = d, (i, j, k, u), p
                        elif d < d2:
                            d2, o2, p2 = d, (i, j, k, u), p
                    else:
                        d = _vbound(dims, metric, dx, dy, dz, dw, e)
                        if d < d1:
                            d1, o1, p1 = d, (i, j, k, u), p
    if smooth:
        return (sd, sc[0], sc[1], sc[2], fx + sp[0], fy + sp[1],
                fz + sp[2] if dims > 2 else _Z, fw + sp[3] if dims > 3 else _Z)
    if feature == _F2:
        d, o, p = d2, o2, p2
    else:
        d = _vdist(dims, metric, p1[0] - lx, p1[1] - ly, p1[2] - lz, p1[3] - lw, e)
        o, p = o1, p1
    r, g, b = _cell_color(dims, ix + o[0], iy + o[1], iz + o[2], iw + o[3], hv)
    return (d, r, g, b, p[0] + fx, p[1] + fy, p[2] + fz if dims > 2 else _Z,
            p[3] + fw if dims > 3 else _Z)


@_jit
def _smoothstep01(x):
    """Cycles' smoothstep(0, 1, x)."""
    if x < _Z:
        return _Z
    if x >= _ONE:
        return _ONE
    return (_THREE - _TWO * x) * (x * x)


@_jit
def _vor_1d(feature, rnd, sm, c):
    """One octave of F1 / F2 / smooth F1 in 1D -> (dist, r, g, b, 0, 0, 0, position)."""
    cell = np.floor(c)
    loc = c - cell
    smooth = feature == _SMOOTH_F1 and sm != _Z
    rng = 2 if smooth else 1
    d1 = d2 = _FLT_MAX
    o1 = o2 = p1 = p2 = _Z
    sd, sc, sp = _Z, (_Z, _Z, _Z), _Z
    h = F(-1.0)
    for i in range(-rng, rng + 1):
        off = F(i)
        p = off + hash_float_to_float(cell + off) * rnd
        d = abs(p - loc)
        if smooth:
            h = _ONE if h == F(-1.0) else _smoothstep01(_HALF + _HALF * (sd - d) / sm)
            corr = sm * h * (_ONE - h)
            sd = _lerp(sd, d, h) - corr
            corr /= _ONE + F(3.0) * sm
            cr, cg, cb = hash_float_to_float3(cell + off)
            sc = (_lerp(sc[0], cr, h) - corr, _lerp(sc[1], cg, h) - corr,
                  _lerp(sc[2], cb, h) - corr)
            sp = _lerp(sp, p, h) - corr
        elif d < d1:
            d2, o2, p2 = d1, o1, p1
            d1, o1, p1 = d, off, p
        elif d < d2:
            d2, o2, p2 = d, off, p
    if smooth:
        return sd, sc[0], sc[1], sc[2], _Z, _Z, _Z, cell + sp
    if feature == _F2:
        d1, o1, p1 = d2, o2, p2
    r, g, b = hash_float_to_float3(cell + o1)
    return d1, r, g, b, _Z, _Z, _Z, p1 + cell


@_jit
def _dte_1d(rnd, c):
    cell = np.floor(c)
    loc = c - cell
    mid = hash_float_to_float(cell) * rnd
    left = F(-1.0) + hash_float_to_float(cell - _ONE) * rnd
    right = _ONE + hash_float_to_float(cell + _ONE) * rnd
    return min(abs((mid + left) / _TWO - loc), abs((mid + right) / _TWO - loc))


@_jit
def _dte_nd(dims, rnd, hv, x, y, z, w):
    """voronoi_distance_to_edge in 2D-4D (always Euclidean, as Cycles)."""
    fx, fy, fz, fw, lx, ly, lz, lw = _floor4(x, y, z, w)
    ix, iy, iz, iw = int(fx), int(fy), int(fz), int(fw)
    rj, rk, ru = _extent(dims, 1)
    best = _FLT_MAX
    vc = (_Z, _Z, _Z, _Z)
    for u in range(-ru, ru + 1):
        for k in range(-rk, rk + 1):
            for j in range(-rj, rj + 1):
                for i in range(-rj, rj + 1):
                    hx, hy, hz, hw = _cell_point(dims, ix + i, iy + j, iz + k, iw + u, hv)
                    v = (F(i) + hx * rnd - lx, F(j) + hy * rnd - ly,
                         F(k) + hz * rnd - lz, F(u) + hw * rnd - lw)
                    d = _dot(dims, v[0], v[1], v[2], v[3])
                    if d < best:
                        best, vc = d, v
    best = _FLT_MAX
    for u in range(-ru, ru + 1):
        for k in range(-rk, rk + 1):
            for j in range(-rj, rj + 1):
                for i in range(-rj, rj + 1):
                    hx, hy, hz, hw = _cell_point(dims, ix + i, iy + j, iz + k, iw + u, hv)
                    v = (F(i) + hx * rnd - lx, F(j) + hy * rnd - ly,
                         F(k) + hz * rnd - lz, F(u) + hw * rnd - lw)
                    q = (v[0] - vc[0], v[1] - vc[1], v[2] - vc[2], v[3] - vc[3])
                    qq = _dot(dims, q[0], q[1], q[2], q[3])
                    if qq > F(0.0001):
                        n = math.sqrt(qq)
                        e = _dot4p(dims, (vc[0] + v[0]) / _TWO, (vc[1] + v[1]) / _TWO,
                                   (vc[2] + v[2]) / _TWO, (vc[3] + v[3]) / _TWO,
                                   q[0] / n, q[1] / n, q[2] / n, q[3] / n)
                        best = min(best, e)
    return best


@_jit
def _dot4p(dims, ax, ay, az, aw, bx, by, bz, bw):
    if dims == 2:
        return ax * bx + ay * by
    if dims == 3:
        return ax * bx + ay * by + az * bz
    return (ax * bx + ay * by) + (az * bz + aw * bw)


@_jit
def _nsphere_1d(rnd, c):
    cell = np.floor(c)
    loc = c - cell
    cp, co, best = _Z, _Z, _FLT_MAX
    for i in range(-1, 2):
        off = F(i)
        p = off + hash_float_to_float(cell + off) * rnd
        d = abs(p - loc)
        if d < best:
            best, cp, co = d, p, off
    best, cc = _FLT_MAX, _Z
    for i in (-1, 1):
        off = F(i) + co
        p = off + hash_float_to_float(cell + off) * rnd
        d = abs(cp - p)
        if d < best:
            best, cc = d, p
    return abs(cc - cp) / _TWO


@_jit
def _nsphere_nd(dims, rnd, hv, x, y, z, w):
    fx, fy, fz, fw, lx, ly, lz, lw = _floor4(x, y, z, w)
    ix, iy, iz, iw = int(fx), int(fy), int(fz), int(fw)
    rj, rk, ru = _extent(dims, 1)
    best = _FLT_MAX
    cp = (_Z, _Z, _Z, _Z)
    co = (0, 0, 0, 0)
    for u in range(-ru, ru + 1):
        for k in range(-rk, rk + 1):
            for j in range(-rj, rj + 1):
                for i in range(-rj, rj + 1):
                    hx, hy, hz, hw = _cell_point(dims, ix + i, iy + j, iz + k, iw + u, hv)
                    p = (F(i) + hx * rnd, F(j) + hy * rnd, F(k) + hz * rnd, F(u) + hw * rnd)
                    d = _dot(dims, p[0] - lx, p[1] - ly, p[2] - lz, p[3] - lw)
                    if d < best:
                        best, cp, co = d, p, (i, j, k, u)
    best = _FLT_MAX
    cc = (_Z, _Z, _Z, _Z)
    for u in range(-ru, ru + 1):
        for k in range(-rk, rk + 1):
            for j in range(-rj, rj + 1):
                for i in range(-rj, rj + 1):
                    if i == 0 and j == 0 and k == 0 and u == 0:
                        continue
                    a, b, c, dd = i + co[0], j + co[1], k + co[2], u + co[3]
                    hx, hy, hz, hw = _cell_point(dims, ix + a, iy + b, iz + c, iw + dd, hv)
                    p = (F(a) + hx * rnd, F(b) + hy * rnd, F(c) + hz * rnd, F(dd) + hw * rnd)
                    d = _dot(dims, cp[0] - p[0], cp[1] - p[1], cp[2] - p[2], cp[3] - p[3])
                    if d < best:
                        best, cc = d, p
    return math.sqrt(_dot(dims, cc[0] - cp[0], cc[1] - cp[1], cc[2] - cp[2],
                          cc[3] - cp[3])) / _TWO


@_jit
def _octave(dims, feature, metric, e, rnd, sm, hv, x, y, z, w):
    if dims == 1:
        return _vor_1d(feature, rnd, sm, w)
    return _vor_nd(dims, feature, metric, e, rnd, sm, hv, x, y, z, w)


@_jit
def voronoi_texture(dims, feature, metric, x, y, z, w, scale, detail, roughness, lacunarity,
                    smoothness, exponent, randomness, normalize, hash_version=0):
    """svm_node_tex_voronoi -> (distance, r, g, b, px, py, pz, pw, radius) (module doc)."""
    sc = F(scale)
    x, y, z, w = F(x) * sc, F(y) * sc, F(z) * sc, F(w) * sc
    if dims == 1:
        x = y = z = _Z
    elif dims == 2:
        z = w = _Z
    elif dims == 3:
        w = _Z
    detail = min(max(F(detail), _Z), F(15.0))
    rough = _sat(F(roughness))
    rnd = _sat(F(randomness))
    sm = min(max(F(smoothness) / _TWO, _Z), _HALF)
    lac, e = F(lacunarity), F(exponent)
    hv = hash_version
    zero_input = detail == _Z or rough == _Z
    n_oct = int(np.ceil(detail)) + 1
    rem = detail - np.floor(detail)
    zf = np.float64(0.0)
    if feature == _NSPHERE:
        rad = _nsphere_1d(rnd, w) if dims == 1 else _nsphere_nd(dims, rnd, hv, x, y, z, w)
        return zf, zf, zf, zf, zf, zf, zf, zf, np.float64(rad)
    if feature == _DTE:
        maxd = _HALF + _HALF * rnd
        amp, maxamp, s, dist = _ONE, maxd, _ONE, F(8.0)
        for i in range(n_oct):
            od = (_dte_1d(rnd, w * s) if dims == 1
                  else _dte_nd(dims, rnd, hv, x * s, y * s, z * s, w * s))
            if zero_input:
                dist = od
                break
            if F(i) <= detail:
                maxamp = _lerp(maxamp, maxd / s, amp)
                dist = _lerp(dist, min(dist, od / s), amp)
                s *= lac
                amp *= rough
            elif rem != _Z:
                maxamp = _lerp(maxamp, _lerp(maxamp, maxd / s, amp), rem)
                ld = _lerp(dist, min(dist, od / s), amp)
                dist = _lerp(dist, min(dist, ld), rem)
        if normalize:
            dist /= maxamp
        return np.float64(dist), zf, zf, zf, zf, zf, zf, zf, zf
    m = _HALF + _HALF * rnd
    maxd = m if dims == 1 else _vdist(dims, metric, -m, -m, -m, -m, e)
    if feature == _F2:
        maxd *= _TWO
    amp, maxamp, s = _ONE, _Z, _ONE
    dist, cr, cg, cb = _Z, _Z, _Z, _Z
    px, py, pz, pw = _Z, _Z, _Z, _Z
    for i in range(n_oct):
        o = _octave(dims, feature, metric, e, rnd, sm, hv, x * s, y * s, z * s, w * s)
        if zero_input:
            maxamp = _ONE
            dist, cr, cg, cb, px, py, pz, pw = o
            break
        if F(i) <= detail:
            maxamp += amp
            dist += o[0] * amp
            cr, cg, cb = cr + o[1] * amp, cg + o[2] * amp, cb + o[3] * amp
            px, py = _lerp(px, o[4] / s, amp), _lerp(py, o[5] / s, amp)
            pz, pw = _lerp(pz, o[6] / s, amp), _lerp(pw, o[7] / s, amp)
            s *= lac
            amp *= rough
        elif rem != _Z:
            maxamp = _lerp(maxamp, maxamp + amp, rem)
            dist = _lerp(dist, dist + o[0] * amp, rem)
            cr = _lerp(cr, cr + o[1] * amp, rem)
            cg = _lerp(cg, cg + o[2] * amp, rem)
            cb = _lerp(cb, cb + o[3] * amp, rem)
            px = _lerp(px, _lerp(px, o[4] / s, amp), rem)
            py = _lerp(py, _lerp(py, o[5] / s, amp), rem)
            pz = _lerp(pz, _lerp(pz, o[6] / s, amp), rem)
            pw = _lerp(pw, _lerp(pw, o[7] / s, amp), rem)
    if normalize:
        dist /= maxamp * maxd
        cr, cg, cb = cr / maxamp, cg / maxamp, cb / maxamp
    if sc != _Z:
        px, py, pz, pw = px / sc, py / sc, pz / sc, pw / sc
    else:
        px = py = pz = pw = _Z
    return (np.float64(dist), np.float64(cr), np.float64(cg), np.float64(cb),
            np.float64(px), np.float64(py), np.float64(pz), np.float64(pw), zf)


# ------------------------------------------------------------------- Wave --

@_jit
def wave_texture(kind, bands_dir, rings_dir, profile, x, y, z, scale, distortion, detail,
                 detail_scale, detail_roughness, phase):
    """svm_wave(co * scale, ...) -> (r, g, b, fac), all equal."""
    sc = F(scale)
    x = (F(x) * sc + _UNIT_EPS) * _UNIT_SCALE
    y = (F(y) * sc + _UNIT_EPS) * _UNIT_SCALE
    z = (F(z) * sc + _UNIT_EPS) * _UNIT_SCALE
    if kind == 0:
        if bands_dir == 0:
            n = x * F(20.0)
        elif bands_dir == 1:
            n = y * F(20.0)
        elif bands_dir == 2:
            n = z * F(20.0)
        else:
            n = (x + y + z) * F(10.0)
    else:
        rx = _Z if rings_dir == 0 else x
        ry = _Z if rings_dir == 1 else y
        rz = _Z if rings_dir == 2 else z
        n = math.sqrt(rx * rx + ry * ry + rz * rz) * F(20.0)
    n += F(phase)
    dist = F(distortion)
    if dist != _Z:
        ds = F(detail_scale)
        fbm = noise_fbm(3, x * ds, y * ds, z * ds, _Z, F(detail), F(detail_roughness), _TWO, True)
        n += dist * (fbm * _TWO - _ONE)
    if profile == 0:
        f = _HALF + _HALF * math.sin(n - _PI_2)
    elif profile == 1:
        n /= _2PI
        f = n - np.floor(n)
    else:
        n /= _2PI
        f = abs(n - np.floor(n + _HALF)) * _TWO
    f64 = np.float64(f)
    return f64, f64, f64, f64


# ------------------------------------------------------------------ Brick --

@_jit
def _brick_noise(n):
    """Cycles' brick_noise: integer noise of a uint32 -> [0, 1)."""
    n = (n + 1013) & 0x7FFFFFFF
    n = (n >> 13) ^ n
    nn = (n * (n * n * 60493 + 19990303) + 1376312589) & 0x7FFFFFFF
    return _HALF * (F(nn) / F(1073741824.0))


@_jit
def _smoothstepf(f):
    """Cycles' smoothstepf: 3 f^2 - 2 f^3 on [0, 1], clamped outside."""
    if f <= _Z:
        return _Z
    if f >= _ONE:
        return _ONE
    ff = f * f
    return _THREE * ff - _TWO * ff * f


@_jit
def brick_texture(x, y, z, c1r, c1g, c1b, c2r, c2g, c2b, mr, mg, mb, scale, mortar_size,
                  mortar_smooth, bias, brick_width, row_height, offset, offset_freq, squash,
                  squash_freq):
    """svm_node_tex_brick -> (r, g, b, fac); fac is the mortar weight."""
    sc = F(scale)
    px, py = F(x) * sc, F(y) * sc
    bw, rh = F(brick_width), F(row_height)
    msize, msmooth = F(mortar_size), F(mortar_smooth)
    rownum = int(np.floor(py / rh))
    off = _Z
    of, sf = int(offset_freq), int(squash_freq)
    if of != 0 and sf != 0:
        bw = bw * (_ONE if rownum % sf != 0 else F(squash))
        off = _Z if rownum % of != 0 else bw * F(offset)
    bricknum = int(np.floor((px + off) / bw))
    bx = (px + off) - bw * F(bricknum)
    by = py - rh * F(rownum)
    tint = _sat(_brick_noise(((rownum << 16) + (bricknum & 0xFFFF)) & 0xFFFFFFFF) + F(bias))
    md = min(min(bx, by), min(bw - bx, rh - by))
    if md >= msize:
        f = _Z
    elif msmooth == _Z:
        f = _ONE
    else:
        f = _smoothstepf((_ONE - md / msize) / msmooth)
    r, g, b = F(c1r), F(c1g), F(c1b)
    if f != _ONE:
        facm = _ONE - tint
        r, g, b = facm * r + tint * F(c2r), facm * g + tint * F(c2g), facm * b + tint * F(c2b)
    k = _ONE - f
    return (np.float64(r * k + F(mr) * f), np.float64(g * k + F(mg) * f),
            np.float64(b * k + F(mb) * f), np.float64(f))


# ------------------------------------------------------------------ Magic --

@_jit
def magic_texture(depth, x, y, z, scale, distortion):
    """svm_magic(co, scale, depth, distortion) -> (r, g, b, fac = average)."""
    s, d = F(scale), F(distortion)
    px, py, pz = np.fmod(F(x), _2PI), np.fmod(F(y), _2PI), np.fmod(F(z), _2PI)
    c5 = F(5.0)
    a = math.sin((px + py + pz) * c5 * s)
    b = math.cos((-px + py - pz) * c5 * s)
    c = -math.cos((-px - py + pz) * c5 * s)
    n = depth
    if n > 0:
        a, b, c = a * d, b * d, c * d
        b = -math.cos(a - b + c) * d
        if n > 1:
            a = math.cos(a - b - c) * d
            if n > 2:
                c = math.sin(-a - b - c) * d
                if n > 3:
                    a = -math.cos(-a + b - c) * d
                    if n > 4:
                        b = -math.sin(-a + b + c) * d
                        if n > 5:
                            b = -math.cos(-a + b + c) * d
                            if n > 6:
                                a = math.cos(a + b + c) * d
                                if n > 7:
                                    c = math.sin(a + b - c) * d
                                    if n > 8:
                                        a = -math.cos(-a - b + c) * d
                                        if n > 9:
                                            b = -math.sin(a - b + c) * d
    if d != _Z:
        d2 = d * _TWO
        a, b, c = a / d2, b / d2, c / d2
    r, g, bb = _HALF - a, _HALF - b, _HALF - c
    fac = (r + g + bb) * F(1.0 / 3.0)
    return np.float64(r), np.float64(g), np.float64(bb), np.float64(fac)
