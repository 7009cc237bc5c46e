"""Deterministic streams: uniform, independent across dimensions and pixels,
and a pure function of (seed, pixel, sample, dimension)."""
import numpy as np
from scipy import stats

from engine.sampling import pixel_key, rand, rand_block


def test_uniform_chi_square():
    u = rand_block(7, np.arange(200000, dtype=np.int64), 3, 5)
    assert u.min() >= 0.0 and u.max() < 1.0
    counts, _ = np.histogram(u, bins=64, range=(0, 1))
    assert stats.chisquare(counts).pvalue > 1e-4


def test_dimensions_and_samples_are_uncorrelated():
    px = np.arange(50000, dtype=np.int64)
    a = rand_block(1, px, 0, 0)
    b = rand_block(1, px, 0, 1)
    c = rand_block(1, px, 1, 0)
    d = rand_block(2, px, 0, 0)
    for x in (b, c, d):
        assert abs(np.corrcoef(a, x)[0, 1]) < 0.02
    # 2-D uniformity of (dim 0, dim 1) pairs
    h, _, _ = np.histogram2d(a, b, bins=16, range=[[0, 1], [0, 1]])
    assert stats.chisquare(h.ravel()).pvalue > 1e-4


def test_pure_function():
    k = pixel_key(3, 12345)
    assert rand(k, 17, 4) == rand(pixel_key(3, 12345), 17, 4)
    assert rand(k, 17, 4) != rand(k, 18, 4)
