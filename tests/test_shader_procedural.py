"""Procedural textures (engine/shader/ops_noise.py, ops_procedural.py) against
independent references: the published Jenkins lookup3 ``hashword`` and the JCGT
2020 PCG hashes written here in plain Python / numpy int32, brute-force Voronoi
searches over the neighbouring cells, closed forms of the simple textures, exact
properties of Perlin noise, and a few values read from Cycles 5.0.1 / 3.4.1 renders.
"""
import itertools
import math
import struct

import numba as nb
import numpy as np
import pytest

from engine.shader import ops_noise as N
from engine.shader import ops_procedural as P

M = 0xFFFFFFFF
f32 = np.float32
RNG = np.random.default_rng(7)


# ---------------------------------------------------------------- references --

def _rot(x, k):
    return ((x << k) | (x >> (32 - k))) & M


# lookup3.c's mix() and final() as (target, source, shift) steps:
# "t -= s; t ^= rot(s, k); s2 += ..." written out per the published macros.
_MIX = [("a", "c", 4, "c", "b"), ("b", "a", 6, "a", "c"), ("c", "b", 8, "b", "a"),
        ("a", "c", 16, "c", "b"), ("b", "a", 19, "a", "c"), ("c", "b", 4, "b", "a")]
_FINAL = [("c", "b", 14), ("a", "c", 11), ("b", "a", 25), ("c", "b", 16),
          ("a", "c", 4), ("b", "a", 14), ("c", "b", 24)]


def hashword(keys, initval=0):
    """Bob Jenkins' lookup3.c hashword() of a list of uint32 words."""
    r = dict.fromkeys("abc", (0xDEADBEEF + (len(keys) << 2) + initval) & M)
    k = list(keys)
    while len(k) > 3:
        for name, v in zip("abc", k[:3]):
            r[name] = (r[name] + v) & M
        for t, s, sh, u, v in _MIX:      # t -= s; t ^= rot(s, sh); u += v
            r[t] = ((r[t] - r[s]) & M) ^ _rot(r[s], sh)
            r[u] = (r[u] + r[v]) & M
        k = k[3:]
    if not k:
        return r["c"]
    for name, v in zip("abc", k):
        r[name] = (r[name] + v) & M
    for t, s, sh in _FINAL:              # t ^= s; t -= rot(s, sh)
        r[t] = ((r[t] ^ r[s]) - _rot(r[s], sh)) & M
    return r["c"]


def cycles_hash(keys):
    """util/hash.h hash_uint..hash_uint4: hashword with initval 13."""
    return hashword(keys, initval=13)


def bits(x):
    return struct.unpack("<I", struct.pack("<f", float(x)))[0]


def ref_hash_float(*xs):
    """hash_floatN_to_float: lookup3 of the IEEE bits, times 1/(float)UINT_MAX, in float32."""
    return f32(cycles_hash([bits(x) for x in xs])) * f32(2.0 ** -32)


def ref_pcg(v):
    """hash_pcgNd_i (JCGT 2020, Cycles' signed-int version) with numpy int32 wrap-around."""
    with np.errstate(over="ignore"):
        v = np.array(v, dtype=np.int64).astype(np.int32) * np.int32(1664525) + np.int32(1013904223)
        n = len(v)
        # the coupling pattern of pcg2d / pcg3d / pcg4d
        pairs = {2: [(0, 1, None), (1, 0, None)],
                 3: [(0, 1, 2), (1, 2, 0), (2, 0, 1)],
                 4: [(0, 1, 3), (1, 2, 0), (2, 0, 1), (3, 1, 2)]}[n]
        for rnd in range(2):
            for i, j, k in pairs:
                v[i] += v[j] * (np.int32(1664525) if k is None else v[k])
            if rnd == 0:
                v ^= v >> np.int32(16)
        return tuple(int(x) for x in (v & np.int32(0x7FFFFFFF)))


def ref_cell_point(dims, cell, hv):
    """Voronoi feature-point offset of an integer cell, in float32."""
    if hv == 0:
        return np.array(ref_pcg(cell), np.float32) * f32(2.0 ** -31)
    c = [f32(v) for v in cell]
    if dims == 2:
        return np.array([ref_hash_float(*c), ref_hash_float(c[0], c[1], 1.0)], np.float32)
    if dims == 3:
        return np.array([ref_hash_float(*c), ref_hash_float(*c, 1.0), ref_hash_float(*c, 2.0)],
                        np.float32)
    x, y, z, w = c
    return np.array([ref_hash_float(x, y, z, w), ref_hash_float(w, x, y, z),
                     ref_hash_float(z, w, x, y), ref_hash_float(y, z, w, x)], np.float32)


def ref_cell_color(dims, c, hv):
    """Voronoi cell colour: pcg3d(x, y, 0) / pcg3d / pcg4d (5.0), float hashes (4.x)."""
    if hv == 0:
        h = ref_pcg(list(c) + [0] if dims == 2 else list(c))
        return tuple(np.array(h[:3], np.float32) * f32(2.0 ** -31))
    c = [f32(v) for v in c]
    if dims == 4:
        x, y, z, w = c
        return (ref_hash_float(x, y, z, w), ref_hash_float(z, x, w, y), ref_hash_float(w, z, y, x))
    return (ref_hash_float(*c), ref_hash_float(*c, 1.0), ref_hash_float(*c, 2.0))


def ref_points(dims, p, hv, reach=1):
    """(cells, feature points) of the (2 reach + 1)^dims cells around p (float64)."""
    base = np.floor(np.asarray(p, np.float32))
    cells, pts = [], []
    for off in itertools.product(range(-reach, reach + 1), repeat=dims):
        c = tuple(int(b) + o for b, o in zip(base, off))
        cells.append(c)
        pts.append(np.array(c, np.float64) + ref_cell_point(dims, c, hv))
    return cells, np.array(pts)


def metric_dist(metric, d, e=0.5):
    d = np.abs(d)
    if metric == 0:
        return np.sqrt((d * d).sum(-1))
    if metric == 1:
        return d.sum(-1)
    if metric == 2:
        return d.max(-1)
    return ((d ** e).sum(-1)) ** (1.0 / e)


def vor(dims, feature, metric, p, scale=1.0, detail=0.0, rough=0.5, lac=2.0, smooth=1.0,
        expo=0.5, rand=1.0, normalize=False, hv=0):
    x, y, z, w = (list(p) + [0.0] * 4)[:4] if dims > 1 else (0.0, 0.0, 0.0, p[0])
    return P.voronoi_texture(dims, feature, metric, x, y, z, w, scale, detail, rough, lac,
                             smooth, expo, rand, normalize, hv)


def f32_points(n, dims, lo=-6.0, hi=6.0):
    return RNG.uniform(lo, hi, (n, dims)).astype(np.float32).astype(np.float64)


# -------------------------------------------------------------------- hashes --

def test_hash_uint_is_lookup3_hashword():
    keys = [[0], [M], [1, 2], [0x80000000, 7, 9], [1, 2, 3, 4], [M, M, M, M]]
    keys += [list(RNG.integers(0, 2 ** 32, n)) for n in (1, 2, 3, 4) for _ in range(50)]
    fns = {1: N.hash_uint, 2: N.hash_uint2, 3: N.hash_uint3, 4: N.hash_uint4}
    for k in keys:
        k = [int(v) for v in k]
        assert fns[len(k)](*k) == cycles_hash(k), k


def test_hash_uint_wraps_negative_ints():
    """Cycles passes int lattice coordinates to hash_uint: -1 is 0xFFFFFFFF."""
    assert N.hash_uint(-1) == cycles_hash([M])
    assert N.hash_uint3(-5, 3, -70000) == cycles_hash([(-5) & M, 3, (-70000) & M])


def test_pcg_hashes_match_int32_reference():
    cases = [(0, 0), (1, -1), (123456, -98765)] + [tuple(RNG.integers(-10 ** 6, 10 ** 6, 2))
                                                   for _ in range(40)]
    for c in cases:
        assert N.hash_pcg2d(int(c[0]), int(c[1])) == ref_pcg(c)
    for c in [tuple(RNG.integers(-10 ** 6, 10 ** 6, 3)) for _ in range(40)] + [(0, 0, 0)]:
        assert N.hash_pcg3d(*map(int, c)) == ref_pcg(c)
    for c in [tuple(RNG.integers(-10 ** 6, 10 ** 6, 4)) for _ in range(40)] + [(-1, -1, -1, -1)]:
        assert N.hash_pcg4d(*map(int, c)) == ref_pcg(c)


def test_float_hashes_use_ieee_bits():
    for x in [0.0, 1.0, -2.5, 1e-40, 3.4e38, 0.1]:
        assert f32(N.hash_float_to_float(f32(x))) == ref_hash_float(x)
    # -0.0 and +0.0 are different keys (bits 0x80000000 and 0)
    assert N.hash_float_to_float(f32(-0.0)) == f32(cycles_hash([0x80000000])) * f32(2.0 ** -32)
    assert N.hash_float_to_float(f32(-0.0)) != N.hash_float_to_float(f32(0.0))
    x, y, z, w = (f32(v) for v in (0.3, -1.7, 2.2, 9.0))
    assert N.hash_float4_to_float3(x, y, z, w) == (ref_hash_float(x, y, z, w),
                                                   ref_hash_float(z, x, w, y),
                                                   ref_hash_float(w, z, y, x))


def test_white_noise_hashes_only_its_dimensions():
    for x, y, z, w in f32_points(20, 4):
        v1 = P.white_noise(1, x, y, z, w)
        assert v1 == P.white_noise(1, x + 1.0, y - 3.0, z, w)
        assert v1[0] == v1[1] == ref_hash_float(w)
        assert v1[2:] == (ref_hash_float(w, 1.0), ref_hash_float(w, 2.0))
        v2 = P.white_noise(2, x, y, z, w)
        assert v2 == P.white_noise(2, x, y, z + 1.0, w + 1.0)
        assert v2[1:] == (ref_hash_float(x, y), ref_hash_float(x, y, 1.0), ref_hash_float(x, y, 2.0))
        v3 = P.white_noise(3, x, y, z, w)
        assert v3 == P.white_noise(3, x, y, z, w + 1.0)
        assert v3[1:] == (ref_hash_float(x, y, z), ref_hash_float(x, y, z, 1.0),
                          ref_hash_float(x, y, z, 2.0))
        assert 0.0 <= P.white_noise(4, x, y, z, w)[0] <= 1.0


# ---------------------------------------------- values read from Cycles renders --

# Pixels of a tilted plane rendered by Cycles 5.0.1 (CPU, 1 sample, Gaussian 0.01 px,
# linear EXR): Geometry Position (P), W = P.x + P.y (Math node), and texture outputs.
_PTS = [((-0.6874998211860657, -0.7708331942558289, 0.057724885642528534), -1.4583330154418945),
        ((0.39583346247673035, -0.1458330750465393, -0.29367542266845703), 0.25000038743019104),
        ((-0.5208331942558289, 0.6875000596046448, 0.6053218245506287), 0.16666686534881592),
        ((0.8541667461395264, 0.3125002086162567, -0.3566969633102417), 1.1666669845581055)]
_CYCLES = {  # name -> one tuple per point
    "white3D": [0.6463571190834045, 0.19649915397167206, 0.6952159404754639, 0.5034140944480896],
    "white4D": [(0.9328783750534058, 0.055389516055583954, 0.4877038300037384),
                (0.1899656504392624, 0.24741433560848236, 0.6044691801071167),
                (0.6913062930107117, 0.481296569108963, 0.03661008179187775),
                (0.3741881549358368, 0.5340669751167297, 0.7686869502067566)],
    # Voronoi scale 4, randomness 1: 3D F1 distance + colour, 2D F2 distance, 4D F1 distance, W
    "vor3_f1": [(0.38533979654312134, 0.14168153703212738, 0.21461424231529236, 0.011853274889290333),
                (0.6382197141647339, 0.031259242445230484, 0.14334674179553986, 0.6584641337394714),
                (0.7500965595245361, 0.6443790793418884, 0.6206875443458557, 0.5491873025894165),
                (0.208869069814682, 0.6091741323471069, 0.3237517774105072, 0.5396251082420349)],
    "vor2_f2": [0.9187309741973877, 0.6939952969551086, 0.7022774815559387, 0.6107348799705505],
    "vor4_f1": [(0.5113067626953125, -1.3604297637939453), (0.08137200027704239, 0.23777873814105988),
                (0.7359945178031921, 0.3125728964805603), (0.7678176760673523, 1.0411295890808105)],
    # Noise FBM 3D, scale 5, detail 2, roughness 0.5, lacunarity 2, normalize: colour
    "noise3": [(0.5003504753112793, 0.6040313243865967, 0.6808699369430542),
               (0.29748231172561646, 0.5468872785568237, 0.5173777937889099),
               (0.46002447605133057, 0.4261225461959839, 0.48224279284477234),
               (0.4605370759963989, 0.42484408617019653, 0.3143123984336853)],
    # Noise ridged multifractal 4D, scale 4, detail 2.5, offset 1, gain 2, distortion 0.2
    "noise4r": [(0.6780682802200317, 0.4613739848136902, 1.345577597618103),
                (1.3920291662216187, 0.8972166776657104, 0.8039859533309937),
                (1.5371646881103516, 0.9534853100776672, 0.6778585314750671),
                (0.8146187663078308, 0.6431369185447693, 1.443179965019226)],
}
# Blender 3.4.1 (the 4.x hash of float cell coordinates): Voronoi 3D F1 distance + colour
_CYCLES_34_VOR3 = [(0.9753846526145935, 0.5841734409332275, 0.5555436611175537, 0.5739820003509521),
                   (0.1625920683145523, 0.4310545325279236, 0.4651465117931366, 0.7953484654426575),
                   (0.7822085618972778, 0.5178471207618713, 0.1829109638929367, 0.7835062146186829),
                   (0.6243070363998413, 0.8936344385147095, 0.35930779576301575, 0.18550951778888702)]


@pytest.mark.parametrize("k", range(4))
def test_matches_cycles_renders(k):
    (x, y, z), w = _PTS[k]
    assert P.white_noise(3, x, y, z, w)[0] == _CYCLES["white3D"][k]          # bit exact
    assert P.white_noise(4, x, y, z, w)[1:] == _CYCLES["white4D"][k]
    e, c = _CYCLES["vor3_f1"][k], P.voronoi_texture(3, 0, 0, x, y, z, w, 4.0, 0.0, 0.5, 2.0,
                                                    1.0, 0.5, 1.0, False)
    assert np.allclose(c[:4], e, rtol=0, atol=1e-6)
    assert abs(P.voronoi_texture(2, 1, 0, x, y, z, w, 4.0, 0, .5, 2, 1, .5, 1, False)[0]
               - _CYCLES["vor2_f2"][k]) < 1e-6
    c = P.voronoi_texture(4, 0, 0, x, y, z, w, 4.0, 0, .5, 2, 1, .5, 1, False)
    assert np.allclose((c[0], c[7]), _CYCLES["vor4_f1"][k], rtol=0, atol=1e-6)
    c = P.voronoi_texture(3, 0, 0, x, y, z, w, 4.0, 0, .5, 2, 1, .5, 1, False,
                          P.VORONOI_HASH["4.x"])
    assert np.allclose(c[:4], _CYCLES_34_VOR3[k], rtol=0, atol=1e-6)
    n = N.noise_texture(3, N.NOISE_TYPES["FBM"], x, y, z, w, 5.0, 2.0, 0.5, 2.0, 0.0, 1.0, 0.0, True)
    assert np.allclose(n[1:], _CYCLES["noise3"][k], rtol=0, atol=1e-5)
    n = N.noise_texture(4, N.NOISE_TYPES["RIDGED_MULTIFRACTAL"], x, y, z, w, 4.0, 2.5, 0.5, 2.0,
                        1.0, 2.0, 0.2, True)
    assert np.allclose(n[1:], _CYCLES["noise4r"][k], rtol=0, atol=1e-4)


# ---------------------------------------------------------- checker, gradient --

def test_checker_cells():
    assert P.checker(0.5, 0.5, 0.5, 1.0) == 0.0          # cell (0, 0, 0): Color2
    assert P.checker(1.5, 0.5, 0.5, 1.0) == 1.0
    assert P.checker(1.5, 1.5, 0.5, 1.0) == 0.0
    assert P.checker(0.5, 0.5, 1.5, 1.0) == 1.0
    assert P.checker(-0.5, 0.5, 0.5, 1.0) == 1.0         # |floor(-0.5)| = 1
    assert P.checker(0.3, 0.2, 0.1, 4.0) == P.checker(1.2, 0.8, 0.4, 1.0) == 1.0
    # the (p + 1e-6) * 0.999999 bias keeps an exact unit coordinate in the lower cell
    assert P.checker(1.0, 0.5, 0.5, 1.0) == P.checker(0.5, 0.5, 0.5, 1.0)


def test_gradient_kinds_at_known_points():
    G = P.GRADIENT
    assert P.gradient(G["LINEAR"], 0.25, 9.0, 9.0) == 0.25
    assert P.gradient(G["LINEAR"], 2.0, 0, 0) == 1.0 and P.gradient(G["LINEAR"], -2.0, 0, 0) == 0.0
    assert P.gradient(G["QUADRATIC"], 0.5, 0, 0) == 0.25
    assert P.gradient(G["QUADRATIC"], -0.5, 0, 0) == 0.0
    assert P.gradient(G["EASING"], 0.5, 0, 0) == 0.5
    assert P.gradient(G["EASING"], 0.25, 0, 0) == 3 * 0.0625 - 2 * 0.0625 * 0.25
    assert P.gradient(G["DIAGONAL"], 0.25, 0.5, 7.0) == 0.375
    assert P.gradient(G["RADIAL"], 0.0, 1.0, 0) == 0.75
    assert P.gradient(G["RADIAL"], -1.0, 0.0, 0) == 1.0
    assert P.gradient(G["RADIAL"], 1.0, 0.0, 0) == 0.5
    assert P.gradient(G["SPHERICAL"], 0, 0, 0) == f32(0.999999)
    assert P.gradient(G["QUADRATIC_SPHERE"], 0, 0, 0) == f32(0.999999) * f32(0.999999)
    assert P.gradient(G["SPHERICAL"], 0.6, 0.0, 0.8) == 0.0      # the unit sphere is exactly 0
    assert abs(P.gradient(G["SPHERICAL"], 0.0, 0.5, 0.0) - 0.499999) < 1e-7


# --------------------------------------------------------------------- noise --

def test_perlin_is_zero_on_the_lattice():
    for p in RNG.integers(-50, 50, (30, 4)).astype(np.float32):
        for dims in (1, 2, 3, 4):
            assert N.snoise(dims, *p) == 0.0
        # every octave of a lacunarity-2 fBM stays on the lattice: exactly 0.5 normalised
        for dims in (1, 2, 3, 4):
            fac = N.noise_texture(dims, N.NOISE_FBM, *p.astype(float), 1.0, 3.0, 0.5, 2.0,
                                  0.0, 1.0, 0.0, True)[0]
            assert fac == 0.5


def test_normalized_fbm_is_in_unit_interval():
    for dims in (1, 2, 3, 4):
        for p in f32_points(300, 4, -20, 20):
            detail = float(RNG.uniform(0, 8))
            r = N.noise_texture(dims, N.NOISE_FBM, *p, 2.0, detail, float(RNG.uniform(0, 1)),
                                2.0, 0.0, 1.0, 0.0, True)
            assert all(0.0 <= v <= 1.0 for v in r)


def test_noise_types_at_detail_zero():
    """One octave: every type is a closed form of snoise(p)."""
    T = N.NOISE_TYPES
    for p in f32_points(40, 3, -5, 5):
        x, y, z = p
        s = f32(N.snoise(3, f32(x), f32(y), f32(z), f32(0)))
        fac = lambda kind, off=0.0, gain=1.0: f32(N.noise_texture(
            3, T[kind], x, y, z, 0.0, 1.0, 0.0, 0.5, 2.0, off, gain, 0.0, False, False)[0])
        assert fac("FBM") == s
        assert fac("MULTIFRACTAL") == s + f32(1.0)
        assert fac("HETERO_TERRAIN", 0.7) == f32(0.7) + s
        assert fac("HYBRID_MULTIFRACTAL", 0.7) == s + f32(0.7)
        t = f32(0.7) - abs(s)
        assert fac("RIDGED_MULTIFRACTAL", 0.7) == t * t
        assert f32(N.noise_texture(3, T["FBM"], x, y, z, 0.0, 1.0, 0.0, 0.5, 2.0, 0.0, 1.0,
                                   0.0, True)[0]) == f32(0.5) * s / f32(1.0) + f32(0.5)


@pytest.mark.parametrize("dims,seeds", [(1, (1, 2)), (2, (2, 3)), (3, (3, 4)), (4, (4, 5))])
def test_noise_colour_uses_cycles_seed_offsets(dims, seeds):
    """G and B are the same fractal at p + random_floatN_offset(seed) (noisetex.h)."""
    def offset(seed):
        if dims == 1:
            return [0.0, 0.0, 0.0, f32(100) + ref_hash_float(seed) * f32(100)]
        o = [f32(100) + ref_hash_float(seed, k) * f32(100) for k in range(dims)]
        return o + [0.0] * (4 - dims)
    for p in f32_points(10, 4, -3, 3):
        r = N.noise_texture(dims, N.NOISE_FBM, *p, 1.0, 2.5, 0.5, 2.0, 0.0, 1.0, 0.0, True)
        for ch, seed in zip((2, 3), seeds):
            q = [float(f32(a) + f32(b)) for a, b in zip(p, offset(seed))]
            assert N.noise_texture(dims, N.NOISE_FBM, *q, 1.0, 2.5, 0.5, 2.0, 0.0, 1.0, 0.0,
                                   True)[0] == r[ch]


@nb.njit(cache=True)
def _kernel_calls(x, y, z):
    a = N.noise_texture(3, 1, x, y, z, 0.0, 5.0, 2.0, 0.5, 2.0, 0.0, 1.0, 0.3, True)
    b = P.voronoi_texture(3, 0, 0, x, y, z, 0.0, 5.0, 0.0, 0.5, 2.0, 1.0, 0.5, 1.0, False)
    return a[0] + b[0]


def test_callable_from_kernels_and_deterministic():
    v = _kernel_calls(0.1, 0.2, 0.3)
    assert v == _kernel_calls(0.1, 0.2, 0.3)
    assert v == (N.noise_texture(3, 1, 0.1, 0.2, 0.3, 0.0, 5.0, 2.0, 0.5, 2.0, 0.0, 1.0, 0.3, True)[0]
                 + P.voronoi_texture(3, 0, 0, 0.1, 0.2, 0.3, 0.0, 5.0, 0.0, 0.5, 2.0, 1.0, 0.5,
                                     1.0, False)[0])


# ------------------------------------------------------------------- Voronoi --

@pytest.mark.parametrize("dims", [2, 3, 4])
@pytest.mark.parametrize("hv", [0, 1])
def test_voronoi_f1_f2_brute_force(dims, hv):
    for p in f32_points(25, dims, -40, 40):
        cells, pts = ref_points(dims, p, hv)
        for metric in range(4):
            d = metric_dist(metric, pts - p)
            order = np.argsort(d)
            r1 = vor(dims, 0, metric, p, hv=hv)
            tol = 2e-6 * max(1.0, d[order[1]])
            assert abs(r1[0] - d[order[0]]) < tol
            assert np.allclose(r1[4:4 + min(dims, 3)], pts[order[0]][:3], atol=2e-5)
            if dims == 4:
                assert abs(r1[7] - pts[order[0]][3]) < 2e-5
            r2 = vor(dims, 1, metric, p, hv=hv)
            assert abs(r2[0] - d[order[1]]) < tol
        c = cells[np.argmin(metric_dist(0, pts - p))]
        assert tuple(map(f32, vor(dims, 0, 0, p, hv=hv)[1:4])) == ref_cell_color(dims, c, hv)


def test_voronoi_1d_brute_force():
    for (w,) in f32_points(100, 1, -50, 50):
        cell = math.floor(f32(w))
        pts = np.array([cell + i + float(ref_hash_float(f32(cell + i))) for i in (-1, 0, 1)])
        d = np.abs(pts - w)
        order = np.argsort(d)
        r = vor(1, 0, 2, [w])                      # the metric is ignored in 1D
        assert abs(r[0] - d[order[0]]) < 2e-6 and abs(r[7] - pts[order[0]]) < 2e-5
        assert r[4:7] == (0.0, 0.0, 0.0)
        assert abs(vor(1, 1, 0, [w])[0] - d[order[1]]) < 2e-6


def test_voronoi_edge_distance_and_radius_brute_force():
    for p in f32_points(40, 3, -20, 20):
        cells, pts = ref_points(3, p, 0, reach=2)
        near = [i for i, c in enumerate(cells) if max(abs(a - b) for a, b in
                                                      zip(c, np.floor(p))) <= 1]
        v = pts[near] - p
        d2 = (v * v).sum(1)
        vc = v[np.argmin(d2)]
        q = v - vc
        keep = (q * q).sum(1) > 1e-4
        edge = ((d2[keep] - d2.min()) / (2 * np.sqrt((q[keep] ** 2).sum(1)))).min()
        assert abs(vor(3, 3, 0, p)[0] - edge) < 2e-6
        c0 = np.array(cells[near[np.argmin(d2)]])
        around = [i for i, c in enumerate(cells) if 0 < np.abs(np.array(c) - c0).max() <= 1]
        cp = pts[near[np.argmin(d2)]]
        radius = np.sqrt(((pts[around] - cp) ** 2).sum(1)).min() / 2
        assert abs(vor(3, 4, 0, p)[8] - radius) < 2e-6


def test_voronoi_smooth_zero_is_f1_and_normalize():
    for p in f32_points(20, 3, -5, 5):
        f1 = vor(3, 0, 0, p, scale=2.0)
        assert vor(3, 2, 0, p, scale=2.0, smooth=0.0) == f1
        # one octave, normalised: divided by the largest F1 distance sqrt(3) (0.5 + 0.5 r)
        r = vor(3, 0, 0, p, scale=2.0, rand=0.6, normalize=True)[0]
        assert abs(r - vor(3, 0, 0, p, scale=2.0, rand=0.6)[0] / (math.sqrt(3) * 0.8)) < 1e-6
        # two identical octaves (roughness 1, lacunarity 1) add up; position stays
        two = vor(3, 0, 0, p, scale=2.0, detail=1.0, rough=1.0, lac=1.0)
        assert two[0] == 2 * f1[0] and two[1:4] == tuple(2 * f32(c) for c in f1[1:4])
        assert np.allclose(two[4:8], f1[4:8], atol=1e-7)
        half = vor(3, 0, 0, p, scale=2.0, detail=0.5, rough=1.0, lac=1.0)[0]
        assert abs(half - 1.5 * f1[0]) < 1e-6
        # smooth F1 never exceeds F1 (it blends towards the nearer points, minus a correction)
        assert vor(3, 2, 0, p, scale=2.0, smooth=1.0)[0] <= f1[0] + 1e-7


# -------------------------------------------------------- wave, brick, magic --

def test_wave_profiles():
    W, B, R, PR = P.WAVE_TYPES, P.WAVE_BANDS_DIRECTIONS, P.WAVE_RINGS_DIRECTIONS, P.WAVE_PROFILES
    for x, y, z in f32_points(30, 3, -2, 2):
        xb = (x + 1e-6) * 0.999999
        n = 20 * xb / (2 * math.pi)
        saw = P.wave_texture(W["BANDS"], B["X"], 0, PR["SAW"], x, y, z, 1.0, 0.0, 2, 1, .5, 0.0)
        if 1e-4 < n % 1.0 < 1 - 1e-4:
            assert abs(saw[3] - n % 1.0) < 2e-5
        tri = P.wave_texture(W["BANDS"], B["X"], 0, PR["TRI"], x, y, z, 1.0, 0.0, 2, 1, .5, 0.0)
        assert abs(tri[3] - abs(n - math.floor(n + 0.5)) * 2) < 2e-5
        sin = P.wave_texture(W["BANDS"], B["X"], 0, PR["SIN"], x, y, z, 1.0, 0.0, 2, 1, .5, 0.7)
        assert abs(sin[0] - (0.5 + 0.5 * math.sin(20 * xb + 0.7 - math.pi / 2))) < 1e-5
        assert sin[0] == sin[1] == sin[2] == sin[3]
        yb, zb = (y + 1e-6) * 0.999999, (z + 1e-6) * 0.999999
        ring = P.wave_texture(W["RINGS"], 0, R["X"], PR["SIN"], x, y, z, 1.0, 0.0, 2, 1, .5, 0.0)
        assert abs(ring[3] - (0.5 - 0.5 * math.cos(20 * math.hypot(yb, zb)))) < 1e-5
    # at the origin (after the unit bias) the bands start at their minimum
    assert P.wave_texture(0, 0, 0, PR["SIN"], -1e-6, 0, 0, 1.0, 0.0, 2, 1, .5, 0.0)[3] < 1e-12


def test_brick_corner_is_mortar_and_bias_picks_colours():
    c1, c2, m = (0.9, 0.3, 0.1), (0.1, 0.5, 0.8), (0.2, 0.25, 0.3)
    args = dict(scale=1.0, mortar_size=0.02, mortar_smooth=0.0, bias=0.0, brick_width=0.5,
                row_height=0.25, offset=0.5, offset_freq=2, squash=1.0, squash_freq=2)

    def brick(x, y, **kw):
        a = {**args, **kw}
        return P.brick_texture(x, y, 0.0, *c1, *c2, *m, a["scale"], a["mortar_size"],
                               a["mortar_smooth"], a["bias"], a["brick_width"], a["row_height"],
                               a["offset"], a["offset_freq"], a["squash"], a["squash_freq"])
    # row 1 is not offset: (0, 0.25) is a brick corner; row 0 is offset by half a brick
    for x, y in [(0.0, 0.25), (0.5, 0.25), (0.25, 0.0), (0.75, 0.0), (1.0, 0.5)]:
        r = brick(x, y)
        assert r[3] == 1.0 and r[:3] == tuple(map(f32, m))
    mid = (0.25, 0.375)                                    # centre of a row-1 brick
    assert brick(*mid)[3] == 0.0
    assert brick(*mid, bias=-1.0)[:3] == tuple(map(f32, c1))
    assert brick(*mid, bias=1.0)[:3] == tuple(map(f32, c2))
    # smooth mortar: half way into a mortar band of width 0.02 with smooth 1 -> 0.5
    assert abs(brick(0.26, 0.25 + 0.01, mortar_smooth=1.0)[3] - 0.5) < 1e-5
    # squash 0.5 on even rows: row 2 bricks are 0.25 wide, offset by 0.125, so x = 0.125
    # is an edge there; unsquashed (offset 0.25) it lies inside a brick
    assert brick(0.125, 0.625, squash=0.5)[3] == 1.0 and brick(0.125, 0.625)[3] == 0.0


def test_magic_depth_zero_closed_form():
    for x, y, z in f32_points(30, 3, -10, 10):
        for d in (0.0, 1.7):
            r = P.magic_texture(0, x, y, z, 3.0, d)
            px, py, pz = (math.fmod(v, 2 * math.pi) for v in (x, y, z))
            k = 2 * d if d else 1.0
            want = (0.5 - math.sin((px + py + pz) * 15) / k, 0.5 - math.cos((-px + py - pz) * 15) / k,
                    0.5 + math.cos((-px - py + pz) * 15) / k)
            assert np.allclose(r[:3], want, atol=5e-5)
            assert abs(r[3] - sum(r[:3]) / 3) < 1e-6
