"""Anti-aliasing by supersampling: regular grid, random and jittered patterns,
and Whitted's (1980) adaptive subdivision.

Patterns (``settings.aa_pattern``, N = ``settings.samples`` per pixel):

* GRID — an m × m regular grid of cell centres, m = ceil(sqrt(N)) (so the
  sample count is the nearest square ≥ N, see ``samples_for``).
  Deterministic: aliasing turns into regular (not noisy) error.
* RANDOM — N independent uniform positions (Cook 1984's plain Monte Carlo).
* JITTERED — stratified: one uniform position inside each cell of an m × m
  grid when N = m² (Cook 1986's jitter); for other N, "N-rooks" (Shirley
  1991): the x strata are the sample index, the y strata a per-pixel
  affine permutation s → (a s + b) mod N with gcd(a, N) = 1 and b uniform,
  which keeps each sample's position uniform over the pixel (unbiased).

A pattern gives a point (ux, uy) in [0, 1)²; the integrators map it through
the film's inverse filter CDF (``film.filter_sample``), i.e. the pattern
REPLACES the uniform numbers the film's importance-sampled filter offset
would use: with BOX the pattern lands on the pixel square itself, with a
Gaussian or Blackman–Harris filter the strata are strata of the filter's
footprint, so every sample still has weight 1 and the average is the
filtered pixel value.

Adaptive supersampling (``settings.options["adaptive"] = True``, Whitted
1980): a pixel is first sampled at its four corners and its centre; a
square whose corners differ from its centre by more than
``options["adaptive_threshold"]`` (default 0.05, max over RGB of the
absolute difference) is split into four, each needing its edge midpoints
and a new centre, recursively up to ``options["adaptive_depth"]`` (default 3)
levels.  A leaf square's value is (mean of its corners + centre) / 2, the
pixel is the area-weighted sum over the leaves (box pixel: adaptive mode
ignores the film's filter — the corners are the pixel's own).  Corner rays
are not shared between neighbouring pixels (5 rays for a flat pixel).  The
kernel lives beside the ray tree (engine/integrators/raytree.py,
``adaptive_pixel``); this module has the pattern, the criterion and the
stack layout.
"""
import math

import numba as nb
import numpy as np

from .sampling import DIM_AA_X, DIM_AA_Y, mix32, pixel_key, rand
from ._jit import INLINE

AA_GRID, AA_RANDOM, AA_JITTERED = 0, 1, 2
PATTERNS = {"GRID": AA_GRID, "RANDOM": AA_RANDOM, "JITTERED": AA_JITTERED}

ADAPTIVE_THRESHOLD = 0.05
ADAPTIVE_DEPTH = 3
ADAPTIVE_MAX_DEPTH = 8
# Adaptive stack entry: x, y, size, level, 4 corner colours (12), centre (3).
AD_X, AD_Y, AD_SIZE, AD_LEVEL, AD_C, AD_CC, AD_SIZEOF = 0, 1, 2, 3, 4, 16, 19


def pattern_id(name):
    try:
        return PATTERNS[str(name).upper()]
    except KeyError:
        raise ValueError(f"aa_pattern {name!r}: expected GRID, RANDOM or JITTERED") from None


def samples_for(pattern, n):
    """Samples per pixel a pattern takes for ``n`` asked: GRID rounds up to a square."""
    n = max(1, int(n))
    if pattern_id(pattern) == AA_GRID:
        m = int(math.ceil(math.sqrt(n) - 1e-9))
        return m * m
    return n


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _isqrt_ceil(n):
    m = int(math.sqrt(n))
    while m * m < n:
        m += 1
    while m > 1 and (m - 1) * (m - 1) >= n:
        m -= 1
    return m


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _gcd(a, b):
    while b:
        a, b = b, a % b
    return a


@nb.njit(cache=True, error_model="numpy")
def aa_sample(pattern, n, s, key):
    """Position (ux, uy) in [0,1)² of sample s of n in the pixel with stream ``key``."""
    if pattern == AA_GRID:
        m = _isqrt_ceil(n)
        i = s % m
        j = (s // m) % m
        return (i + 0.5) / m, (j + 0.5) / m
    r1 = rand(key, s, DIM_AA_X)
    r2 = rand(key, s, DIM_AA_Y)
    if pattern == AA_RANDOM or n == 1:
        return r1, r2
    m = _isqrt_ceil(n)
    if m * m == n:
        i = s % m
        j = s // m
        return (i + r1) / m, (j + r2) / m
    # N-rooks with a per-pixel affine permutation of the y strata.
    h = mix32(key ^ np.uint32(0x5bd1e995))
    a = int(h % np.uint32(n))
    if a == 0:
        a = 1
    while _gcd(a, n) != 1:
        a += 1
    b = int(mix32(h + np.uint32(0x68e31da4)) % np.uint32(n))
    sy = (a * s + b) % n
    return (s + r1) / n, (sy + r2) / n


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def differs(r0, g0, b0, r1, g1, b1, threshold):
    """Whitted's subdivision criterion: max channel |difference| > threshold."""
    d = max(abs(r0 - r1), max(abs(g0 - g1), abs(b0 - b1)))
    return d > threshold or not (d == d)


@nb.njit(cache=True, error_model="numpy")
def pattern_points(pattern, n, seed, pixel):
    """(n, 2) sample positions of one pixel (tests, plots)."""
    key = pixel_key(seed, pixel)
    out = np.empty((n, 2))
    for s in range(n):
        out[s, 0], out[s, 1] = aa_sample(pattern, n, s, key)
    return out
