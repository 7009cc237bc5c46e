"""Film: per-pixel accumulation (sum, sum of squares, sample count), pixel
filters, and the passes.

Pixel filters are importance sampled, as Cycles does: a sample's offset from
the pixel centre is drawn from the filter's (separable) 1-D distribution, so
every sample has weight 1 and stays in its own pixel — the variance per pixel
is then the plain sample variance.  Filters (widths in pixels):

* BOX — 1 px (Cycles forces box to 1 px);
* GAUSSIAN — Cycles' exp(-2 (6 v / s)^2) over a span s = 3 x width;
* BLACKMAN_HARRIS — the 4-term Blackman–Harris window over a span
  s = 2 x width: Cycles' default "1.5 px" covers 3 px (scene/film.cpp).

The film never stores a non-finite value: such samples are counted in
``nonfinite[:, 0]`` and dropped.  Nor does it overflow: a sample channel above
``SAMPLE_MAX`` (1e15 W/(sr m²), eight orders of magnitude above the sun's
radiance) is clamped to it and counted in ``nonfinite[:, 1]``, so that the
float32 sums of values and of squares stay finite for up to 2^24 samples.
"""
import math

import numba as nb
import numpy as np
from ._jit import INLINE

FILTERS = ("BOX", "GAUSSIAN", "BLACKMAN_HARRIS")
SAMPLE_MAX = 1e15
TABLE_SIZE = 1024


def filter_support(kind: str, width: float) -> float:
    """Total span in pixels of the filter of nominal ``width``, as Cycles
    builds its table (scene/film.cpp): box 1 px, Gaussian 3 x width,
    Blackman-Harris 2 x width (Cycles' default "1.5 px" spans 3 px)."""
    if kind == "BOX":
        return 1.0
    if kind == "GAUSSIAN":
        return 3.0 * width
    if kind == "BLACKMAN_HARRIS":
        return 2.0 * width
    raise ValueError(f"filter {kind!r}: expected one of {FILTERS}")


def filter_function(kind: str, width: float):
    """The 1-D filter profile f(v) on [-support/2, support/2] (vectorised),
    Cycles' functions evaluated with its widened width."""
    span = filter_support(kind, width)
    if kind == "BOX":
        return lambda v: np.ones_like(v)
    if kind == "GAUSSIAN":
        return lambda v: np.exp(-2.0 * (v * 6.0 / span) ** 2)

    def bh(v):
        x = 2.0 * np.pi * (v / span + 0.5)
        return 0.35875 - 0.48829 * np.cos(x) + 0.14128 * np.cos(2 * x) - 0.01168 * np.cos(3 * x)
    return bh


def filter_table(kind: str, width: float) -> np.ndarray:
    """Inverse CDF of the filter, TABLE_SIZE entries mapping u in [0,1] to an
    offset in pixels (the sampling ``filter_sample`` does)."""
    if kind not in FILTERS:
        raise ValueError(f"filter {kind!r}: expected one of {FILTERS}")
    if not (np.isfinite(width) and width > 0):
        raise ValueError(f"filter width {width}: must be a positive number of pixels")
    span = filter_support(kind, width)
    n = 4096
    v = (np.arange(n) + 0.5) / n * span - span / 2
    f = np.maximum(filter_function(kind, width)(v), 0.0)
    cdf = np.concatenate([[0.0], np.cumsum(f)])
    cdf /= cdf[-1]
    edges = np.linspace(-span / 2, span / 2, n + 1)
    u = np.linspace(0.0, 1.0, TABLE_SIZE)
    return np.interp(u, cdf, edges).astype(np.float64)


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def filter_sample(table, u):
    """Offset in pixels for a uniform u, by linear interpolation in the table."""
    x = u * (table.shape[0] - 1)
    i = int(x)
    if i >= table.shape[0] - 1:
        return table[table.shape[0] - 1]
    f = x - i
    return table[i] * (1.0 - f) + table[i + 1] * f


class Film:
    """Accumulation buffers for an image of ``height`` x ``width`` pixels.

    sum (H,W,4) float32: sum of RGBA samples; sum_sq (H,W,3) float32: sum of
    squared RGB samples; count (H,W) int32: samples taken per pixel;
    depth (H,W) float32 (the first sample's camera z-depth, 1e10 for a miss,
    like Cycles); normal_sum (H,W,3) float32; nonfinite (H,2): per row, dropped
    non-finite samples and clamped over-range samples.
    """

    def __init__(self, width, height, filter="BLACKMAN_HARRIS", filter_width=1.5):
        self.width, self.height = int(width), int(height)
        self.filter = filter
        self.filter_width = float(filter_width)
        self.table = filter_table(filter, filter_width)
        H, W = self.height, self.width
        self.sum = np.zeros((H, W, 4), np.float32)
        self.sum_sq = np.zeros((H, W, 3), np.float32)
        self.count = np.zeros((H, W), np.int32)
        self.depth = np.full((H, W), 1e10, np.float32)
        self.normal_sum = np.zeros((H, W, 3), np.float32)
        self.extra = {}          # mode-specific passes: name -> (H,W,C) float32 sums
        self.pass_transforms = {}    # name -> (C,C) matrix applied to the resolved pass (e.g. to camera space)
        # per row (rows are written by one thread each): [non-finite samples, clamped samples]
        self.nonfinite = np.zeros((H, 2), np.int64)
        # per-pixel adaptive sampling: 1 = still sampling, 0 = converged (see
        # adaptive_error); integrators that honour it skip converged pixels
        self.active = np.ones((H, W), np.uint8)

    def add_pass(self, name, channels):
        self.extra[name] = np.zeros((self.height, self.width, channels), np.float32)
        return self.extra[name]

    # -- resolved values ------------------------------------------------------
    def _n(self):
        return np.maximum(self.count, 1).astype(np.float32)[..., None]

    #: Film > Transparent off: the image is opaque where it was sampled (Cycles writes alpha 1
    #: for every camera ray then; only a transparent film lets the world and holdouts through)
    opaque = False

    def image(self):
        """(H,W,4) float32 mean RGBA (alpha 1 where sampled when ``opaque``)."""
        img = self.sum / self._n()
        if self.opaque:
            img[..., 3] = np.where(self.count > 0, 1.0, img[..., 3])
        return img

    def variance(self):
        """(H,W,3) float32 variance of the pixel MEAN (sample variance / n)."""
        n = self._n()
        mean = self.sum[..., :3] / n
        var = np.maximum(self.sum_sq / n - mean * mean, 0.0)
        return var * n / np.maximum(n - 1, 1) / n

    def adaptive_error(self):
        """(H,W) float32 per-pixel error estimate for adaptive sampling, in the
        form of Cycles' convergence test (kernel/film/adaptive_sampling.h):
        e = Σ_c |Î_c − Â_c| / (1e-4 + sqrt(Σ_c Î_c)), with Î the pixel mean.
        Cycles measures |Î − Â| against a second buffer holding half the
        samples; here its expectation comes from the variance estimate
        instead: Î − Â has standard deviation σ/√n per channel, and
        E|N(0, s²)| = s·sqrt(2/π), so e = sqrt(2/π) Σ_c σ̂_c/√n / (1e-4 +
        sqrt(Σ_c Î_c)) — the same threshold means the same noise level."""
        n = self._n()[..., 0]
        mean = self.sum[..., :3] / n[..., None]
        se = np.sqrt(self.variance()).sum(axis=2)
        norm = np.sqrt(np.maximum(mean.sum(axis=2), 0.0))
        return (math.sqrt(2.0 / math.pi) * se / (1e-4 + norm)).astype(np.float32)

    def passes(self):
        out = {"Depth": self.depth[..., None].copy(),
               "Normal": self.normal_sum / self._n(),
               "Variance": self.variance(),
               "Sample Count": self.count[..., None].astype(np.float32)}
        for name, buf in self.extra.items():
            out[name] = buf / self._n()
            if name in self.pass_transforms:
                out[name] = (out[name] @ self.pass_transforms[name].T).astype(np.float32)
        return out


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def film_add(fsum, fsq, fcount, nonfinite, y, x, r, g, b, a):
    """Add one sample to pixel (y, x); non-finite samples are counted, not
    stored; channels beyond +-SAMPLE_MAX are clamped and counted."""
    if not (math.isfinite(r) and math.isfinite(g) and math.isfinite(b) and math.isfinite(a)):
        nonfinite[y, 0] += 1
        fcount[y, x] += 1     # counted as a black sample: the estimate stays finite
        return
    if abs(r) > SAMPLE_MAX or abs(g) > SAMPLE_MAX or abs(b) > SAMPLE_MAX:
        nonfinite[y, 1] += 1
        r = min(max(r, -SAMPLE_MAX), SAMPLE_MAX)
        g = min(max(g, -SAMPLE_MAX), SAMPLE_MAX)
        b = min(max(b, -SAMPLE_MAX), SAMPLE_MAX)
    fsum[y, x, 0] += r
    fsum[y, x, 1] += g
    fsum[y, x, 2] += b
    fsum[y, x, 3] += a
    fsq[y, x, 0] += r * r
    fsq[y, x, 1] += g * g
    fsq[y, x, 2] += b * b
    fcount[y, x] += 1
