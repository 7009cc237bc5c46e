"""Film: importance-sampled pixel filters follow their profiles; the variance
estimate is the variance of the pixel mean; non-finite samples never land."""
import numpy as np
import pytest

from engine.film import Film, film_add, filter_function, filter_sample, filter_support, filter_table


@pytest.mark.parametrize("kind, width", [("BOX", 1.0), ("BOX", 3.0), ("GAUSSIAN", 1.5), ("BLACKMAN_HARRIS", 1.5)])
def test_sampled_offsets_follow_the_filter(kind, width):
    table = filter_table(kind, width)
    u = (np.arange(200000) + 0.5) / 200000
    x = np.array([filter_sample(table, ui) for ui in u[::10]])
    w = filter_support(kind, width)          # Cycles' spans: BH 2 x width, Gaussian 3 x width
    assert x.min() >= -w / 2 - 1e-9 and x.max() <= w / 2 + 1e-9
    hist, edges = np.histogram(x, bins=30, range=(-w / 2, w / 2), density=True)
    c = 0.5 * (edges[1:] + edges[:-1])
    f = filter_function(kind, width)(c)
    f = f / (f.sum() * (edges[1] - edges[0]))
    assert np.max(np.abs(hist - f)) < 0.03 * f.max() + 0.02


def test_unknown_filter_and_bad_width():
    with pytest.raises(ValueError, match="filter 'MITCHELL'"):
        filter_table("MITCHELL", 1.5)
    with pytest.raises(ValueError, match="filter width"):
        filter_table("GAUSSIAN", 0.0)


def test_variance_is_of_the_mean_and_nonfinite_are_dropped():
    film = Film(2, 1, "BOX")
    rng = np.random.default_rng(0)
    xs = rng.normal(2.0, 0.5, 400)
    for v in xs:
        film_add(film.sum, film.sum_sq, film.count, film.nonfinite, 0, 0, v, v, v, 1.0)
    film_add(film.sum, film.sum_sq, film.count, film.nonfinite, 0, 1, np.nan, 0.0, 0.0, 1.0)
    film_add(film.sum, film.sum_sq, film.count, film.nonfinite, 0, 1, np.inf, 0.0, 0.0, 1.0)
    img = film.image()
    assert img[0, 0, 0] == pytest.approx(xs.mean(), rel=1e-5)
    assert film.variance()[0, 0, 0] == pytest.approx(xs.var(ddof=1) / len(xs), rel=1e-3)
    assert np.all(np.isfinite(img)) and np.all(np.isfinite(film.variance()))
    assert film.nonfinite[:, 0].sum() == 2 and img[0, 1, 0] == 0.0


def test_film_never_overflows():
    film = Film(1, 1, "BOX")
    for _ in range(1000):
        film_add(film.sum, film.sum_sq, film.count, film.nonfinite, 0, 0, 3e38, 1e20, 1.0, 1.0)
    assert np.all(np.isfinite(film.image())) and np.all(np.isfinite(film.variance()))
    assert film.nonfinite[0, 1] == 1000 and film.image()[0, 0, 0] > 1e14
