"""Supersampling patterns (engine/aa.py): where the samples of a pixel fall."""
import numpy as np
import pytest
from scipy import stats

from engine.aa import AA_GRID, AA_JITTERED, AA_RANDOM, pattern_points, samples_for


def test_grid_takes_the_nearest_square_and_cell_centres():
    assert samples_for("GRID", 10) == 16
    assert samples_for("GRID", 9) == 9
    assert samples_for("JITTERED", 10) == 10
    p = pattern_points(AA_GRID, 9, 0, 5)
    expect = sorted((i + 0.5) / 3 for i in range(3))
    assert sorted(set(np.round(p[:, 0], 12))) == pytest.approx(expect)
    assert len({tuple(x) for x in np.round(p, 12)}) == 9


@pytest.mark.parametrize("n", [16, 12])
def test_jittered_puts_one_sample_in_every_stratum(n):
    for pixel in range(20):
        p = pattern_points(AA_JITTERED, n, 3, pixel)
        assert np.all((p >= 0) & (p < 1))
        if n == 16:
            cells = (np.floor(p[:, 0] * 4) + 4 * np.floor(p[:, 1] * 4)).astype(int)
            assert sorted(cells) == list(range(16))
        else:                      # N-rooks: one sample per column and per row stratum
            assert sorted(np.floor(p[:, 0] * n).astype(int)) == list(range(n))
            assert sorted(np.floor(p[:, 1] * n).astype(int)) == list(range(n))


@pytest.mark.parametrize("pattern", [AA_RANDOM, AA_JITTERED])
def test_stochastic_patterns_are_uniform_over_the_pixel(pattern):
    # Pooled over pixels every coordinate is U(0,1) (Kolmogorov-Smirnov).
    n = 12
    pts = np.concatenate([pattern_points(pattern, n, 1, k) for k in range(400)])
    for c in range(2):
        assert stats.kstest(pts[:, c], "uniform").pvalue > 1e-3


def test_jittered_estimates_an_edge_better_than_random():
    # Coverage of the half-plane x + 0.3 y < 0.6 (area 0.45): stratified error is smaller.
    def err(pattern):
        e = []
        for k in range(300):
            p = pattern_points(pattern, 16, 7, k)
            e.append(np.mean(p[:, 0] + 0.3 * p[:, 1] < 0.6) - 0.45)
        return np.sqrt(np.mean(np.square(e)))
    assert err(AA_JITTERED) < 0.5 * err(AA_RANDOM)
