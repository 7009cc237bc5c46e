"""Statistical image comparison: is a Monte Carlo render consistent with a
reference, given both images' noise?

Per-pixel, per-channel Z-tests with the variance of both means, p-values
from the normal distribution, and a Šidák correction for the number of tests
— the habit of Mitsuba 3's render regression tests: the comparison passes
when at least ``min_pass`` (99.75 %) of the pixels pass.  A block-mean
variant (``block_test``) averages k×k blocks first, which has far more power
against a small bias (a light 10 % too bright) than single pixels do.

A variance floor keeps noiseless pixels honest: where both variances are ~0
(background, fully deterministic modes) the difference must be within
``rel_floor`` of the value (float rounding), not merely "within noise".
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass
class TestResult:
    passed: bool
    pass_fraction: float       # fraction of pixels (or blocks) whose tests pass
    alpha: float               # per-test significance after Šidák
    tests: int
    worst_z: float
    pvalues: np.ndarray        # (H,W) min p-value over channels

    def __str__(self):
        return (f"{'PASS' if self.passed else 'FAIL'}: {100 * self.pass_fraction:.3f} % pass "
                f"(alpha per test {self.alpha:.2e} over {self.tests} tests, worst |z| {self.worst_z:.2f})")


def _pvalues(z):
    from math import erfc, sqrt
    f = np.vectorize(lambda x: erfc(abs(x) / sqrt(2.0)))     # two-sided normal p-value
    return f(z)


def z_test(img, var_img, ref, var_ref, significance=0.01, min_pass=0.9975, rel_floor=1e-5):
    """Per-pixel Z-test.  img/ref (H,W,≥3); var_* (H,W,3) variance of each MEAN
    (None = noiseless).  Returns TestResult."""
    a = np.asarray(img, np.float64)[..., :3]
    b = np.asarray(ref, np.float64)[..., :3]
    if a.shape != b.shape:
        raise ValueError(f"z_test: image shapes differ: {a.shape} vs {b.shape}")
    va = np.zeros_like(a) if var_img is None else np.asarray(var_img, np.float64)[..., :3]
    vb = np.zeros_like(b) if var_ref is None else np.asarray(var_ref, np.float64)[..., :3]
    floor = (rel_floor * np.maximum(np.abs(a), np.abs(b))) ** 2 + 1e-20
    z = (a - b) / np.sqrt(va + vb + floor)
    n = z.size
    alpha = 1.0 - (1.0 - significance) ** (1.0 / n)          # Šidák
    p = _pvalues(z).min(axis=2)
    # a pixel fails when any of its channels is significant at the per-test level
    ok = p >= alpha
    frac = float(ok.mean())
    return TestResult(frac >= min_pass, frac, alpha, n, float(np.abs(z).max()), p)


def blocks(a, k):
    """(H//k, W//k, C) block means of (H,W,C)."""
    a = np.asarray(a, np.float64)
    H, W = (a.shape[0] // k) * k, (a.shape[1] // k) * k
    a = a[:H, :W]
    return a.reshape(H // k, k, W // k, k, -1).mean(axis=(1, 3))


def block_test(img, var_img, ref, var_ref, k=4, significance=0.01, min_pass=0.9975, rel_floor=1e-5):
    """Z-test on k×k block means; the variance of a block mean of independent
    pixels is the mean of their variances / k²."""
    A = blocks(np.asarray(img)[..., :3], k)
    B = blocks(np.asarray(ref)[..., :3], k)
    VA = None if var_img is None else blocks(var_img, k) / (k * k)
    VB = None if var_ref is None else blocks(var_ref, k) / (k * k)
    return z_test(A, VA, B, VB, significance, min_pass, rel_floor)
