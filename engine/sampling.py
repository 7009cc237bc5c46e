"""Deterministic random streams: one per (pixel, sample, dimension).

Every random number is a pure function of (seed, pixel index, sample index,
named dimension) — a counter-based generator, so an image never depends on the
thread count or the order in which tiles run (the habit of pbrt-v4's
``SetSequence(Hash(p, seed))`` and Cycles' named ``PRNG_*`` dimensions).

The hash is the PCG-style integer mixer "lowbias32" (C. Wellons, 2020), applied
to a combination of the inputs; the 32-bit result maps to [0, 1) with 24 bits
(exactly representable in float32 and never 1.0).
"""
import math

import numba as nb
import numpy as np
from ._jit import INLINE

# Named dimensions (Cycles' PRNG_* habit). Bounce b uses DIM_BOUNCE + 16*b + k.
DIM_FILTER_X = 0
DIM_FILTER_Y = 1
DIM_LENS_U = 2
DIM_LENS_V = 3
DIM_TIME = 4
DIM_AA_X = 5       # supersampling pattern (grid / random / jittered)
DIM_AA_Y = 6
DIM_BOUNCE = 16
DIMS_PER_BOUNCE = 16


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def mix32(x):
    """lowbias32: a 32-bit integer hash with low bias (Wellons 2020)."""
    x = np.uint32(x)
    x ^= x >> np.uint32(16)
    x = np.uint32(np.uint64(x) * np.uint64(0x7FEB352D) & np.uint64(0xFFFFFFFF))
    x ^= x >> np.uint32(15)
    x = np.uint32(np.uint64(x) * np.uint64(0x846CA68B) & np.uint64(0xFFFFFFFF))
    x ^= x >> np.uint32(16)
    return x


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def pixel_key(seed, pixel):
    """The stream id of a pixel: a hash of (seed, pixel index)."""
    return mix32(np.uint32(pixel & 0xFFFFFFFF) ^ mix32(np.uint32(seed & 0xFFFFFFFF) + np.uint32(0x9E3779B9)))


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def rand(key, sample, dim):
    """Uniform float in [0, 1) for stream ``key`` at (sample, dimension)."""
    h = mix32(key ^ mix32(np.uint32(sample & 0xFFFFFFFF) * np.uint32(0x9E3779B1)
                          + np.uint32(dim & 0xFFFFFFFF) * np.uint32(0x85EBCA77) + np.uint32(1)))
    return np.float64(h >> np.uint32(8)) * (1.0 / 16777216.0)


@nb.njit(cache=True)
def rand_block(seed, pixels, sample, dim):
    """(N,) uniforms for an array of pixel indices (tests and numpy callers)."""
    out = np.empty(pixels.shape[0], np.float64)
    for i in range(pixels.shape[0]):
        out[i] = rand(pixel_key(seed, pixels[i]), sample, dim)
    return out


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def concentric_disk(u1, u2):
    """Shirley–Chiu 1997 concentric map of [0,1)^2 onto the unit disk (area
    preserving, low distortion): lens apertures, disk lights, soft-light cones."""
    a = 2.0 * u1 - 1.0
    b = 2.0 * u2 - 1.0
    if a == 0.0 and b == 0.0:
        return 0.0, 0.0
    if abs(a) > abs(b):
        r = a
        phi = (math.pi / 4.0) * (b / a)
    else:
        r = b
        phi = (math.pi / 2.0) - (math.pi / 4.0) * (a / b)
    return r * math.cos(phi), r * math.sin(phi)
