"""Owen-scrambled Sobol' points for PATH's low-discrepancy option.

Burley 2020, "Practical Hash-based Owen Scrambling" (JCGT 9(4)): the first
four Sobol' dimensions (Joe & Kuo 2008 direction numbers), the sample index
shuffled by a nested uniform scramble and every coordinate Owen-scrambled by
the Laine–Karras hash, each with its own seed.  Every (pixel, bounce) pair
gets its own seed, so bounces are decorrelated ("padding" by scrambling).
PATH draws (filter x, filter y, lens u, lens v) for the camera from one point,
and at every bounce two points with their own seeds (``bounce_dims``), as Cycles'
PRNG_SURFACE_BSDF and PRNG_LIGHT are 3-D patterns of their own: (BSDF u1, u2,
lobe choice) and (light u1, u2, light choice) — so the choice of a lobe and of
an emitter is stratified with the direction it draws (an i.i.d. choice adds a
Bernoulli variance that no number of stratified directions removes).  The
other dimensions (Russian roulette, wavelength) stay random.
"""
import numba as nb
import numpy as np

from ..sampling import mix32, rand
from .._jit import INLINE

M32 = 0xFFFFFFFF


def _direction_numbers():
    """(4, 32) int64 Sobol' direction numbers (Joe–Kuo new-joe-kuo-6.21201)."""
    params = [None, (1, 0, [1]), (2, 1, [1, 3]), (3, 1, [1, 3, 1])]
    V = np.zeros((4, 32), np.int64)
    for k in range(32):
        V[0, k] = 1 << (31 - k)
    for d in range(1, 4):
        s, a, m = params[d]
        for k in range(32):
            if k < s:
                V[d, k] = m[k] << (31 - k)
            else:
                v = V[d, k - s] ^ (V[d, k - s] >> s)
                for l in range(1, s):
                    if (a >> (s - 1 - l)) & 1:
                        v ^= V[d, k - l]
                V[d, k] = v
    return V


SOBOL_V = _direction_numbers()


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _reverse_bits(x):
    x = ((x >> 1) & 0x55555555) | ((x & 0x55555555) << 1)
    x = ((x >> 2) & 0x33333333) | ((x & 0x33333333) << 2)
    x = ((x >> 4) & 0x0F0F0F0F) | ((x & 0x0F0F0F0F) << 4)
    x = ((x >> 8) & 0x00FF00FF) | ((x & 0x00FF00FF) << 8)
    x = ((x >> 16) | (x << 16)) & M32
    return x


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _laine_karras(x, seed):
    x = (x + seed) & M32
    x ^= (x * 0x6C50B47C) & M32
    x ^= (x * 0xB82F1E52) & M32
    x ^= (x * 0xC7AFE638) & M32
    x ^= (x * 0x8D22F6E6) & M32
    return x


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _nested_uniform_scramble(x, seed):
    return _reverse_bits(_laine_karras(_reverse_bits(x), seed))


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _hash_combine(seed, v):
    return (seed ^ ((v + (seed << 6) + (seed >> 2)) & M32)) & M32


@nb.njit(cache=True)
def sobol4(V, index, seed):
    """Four Owen-scrambled Sobol' coordinates in [0, 1) of sample ``index``."""
    seed = seed & M32
    i = _nested_uniform_scramble(index & M32, seed)
    x0 = x1 = x2 = x3 = 0
    k = 0
    while i != 0 and k < 32:
        if i & 1:
            x0 ^= V[0, k]
            x1 ^= V[1, k]
            x2 ^= V[2, k]
            x3 ^= V[3, k]
        i >>= 1
        k += 1
    s = 1.0 / 16777216.0
    return (float(_nested_uniform_scramble(x0, _hash_combine(seed, 0)) >> 8) * s,
            float(_nested_uniform_scramble(x1, _hash_combine(seed, 1)) >> 8) * s,
            float(_nested_uniform_scramble(x2, _hash_combine(seed, 2)) >> 8) * s,
            float(_nested_uniform_scramble(x3, _hash_combine(seed, 3)) >> 8) * s)


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def dims4(V, use_sobol, key, sample, tag, base):
    """Four uniforms of stream ``key``: dimensions base..base+3 of the random
    streams, or an Owen-scrambled Sobol' point seeded by (key, tag)."""
    if use_sobol:
        seed = np.int64(mix32(key ^ mix32(np.uint32(tag * 0x9E3779B9 & M32) + np.uint32(0x68E31DA4))))
        return sobol4(V, sample, seed)
    return rand(key, sample, base), rand(key, sample, base + 1), rand(key, sample, base + 2), \
        rand(key, sample, base + 3)


LIGHT_TAG = 0x5BD1E995          # the light point's seed differs from the BSDF point's of the same bounce


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def bounce_dims(V, use_sobol, key, sample, tag, base):
    """(BSDF u1, u2, lobe u, light u1, u2, light-choice u) of one bounce (module doc);
    random streams: dimensions base..base+5 (base+4 the lobe, base+5 the light choice)."""
    if use_sobol:
        a, b, c, _ = dims4(V, True, key, sample, tag, base)
        d, e, f, _ = dims4(V, True, key, sample, (tag ^ LIGHT_TAG) & M32, base)
        return a, b, c, d, e, f
    return rand(key, sample, base), rand(key, sample, base + 1), rand(key, sample, base + 4), \
        rand(key, sample, base + 2), rand(key, sample, base + 3), rand(key, sample, base + 5)
