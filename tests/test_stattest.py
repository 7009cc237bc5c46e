"""The statistical comparison has the power and the size it claims: images
drawn from the same distribution pass, a 10 % brighter light fails."""
import numpy as np

from engine.metrics import flip, relmse, rmse, time_to_error
from engine.stattest import block_test, z_test


def noisy(mean, spp, rng):
    # per-pixel mean of spp exponential samples: the noise of a MC estimator
    s = rng.exponential(mean[..., None, :], size=mean.shape[:2] + (spp, 3))
    m = s.mean(axis=2)
    v = s.var(axis=2, ddof=1) / spp
    return m, v


def test_same_distribution_passes_and_bias_fails():
    rng = np.random.default_rng(5)
    truth = rng.uniform(0.2, 2.0, (32, 32, 3))
    a, va = noisy(truth, 64, rng)
    b, vb = noisy(truth, 256, rng)
    assert z_test(a, va, b, vb).passed
    assert block_test(a, va, b, vb).passed
    c, vc = noisy(truth * 1.1, 64, rng)              # "a light scaled by 1.1"
    assert not block_test(c, vc, b, vb).passed


def test_noiseless_images_need_exact_agreement():
    x = np.ones((8, 8, 3))
    assert z_test(x, None, x, None).passed
    assert not z_test(x * (1 + 1e-3), None, x, None).passed


def test_metrics():
    x = np.zeros((10, 10, 4))
    y = np.zeros((10, 10, 4))
    y[..., :3] = 0.5
    assert rmse(x, y) == 0.5
    assert relmse(y, y) == 0.0
    f = flip(x, y)
    assert f is None or f > 0
    assert time_to_error([1, 2, 4, 8], [0.4, 0.2, 0.1, 0.05], 0.1) == 4
    assert abs(time_to_error([1, 4], [0.4, 0.1], 0.2) - 2.0) < 1e-9
    assert time_to_error([1, 2], [0.4, 0.3], 0.1) is None
