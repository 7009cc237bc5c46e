"""Per-pixel adaptive sampling (RenderSettings.noise_threshold in PATH).

What is checked: a pixel's samples are the first n of its own deterministic
stream whatever the others do (bit-identical to a plain n-sample render); the
stop rule (every pixel that stopped early has an error estimate below the
threshold); noiseless pixels stop at the minimum; the render halts on noise
when every pixel has converged; the image agrees with a long render within
its noise; and bad settings are refused.
"""
import math

import numpy as np
import pytest

from engine import Camera, Lights, RenderSettings, render
from engine.demo import look_at, sphere_on_plane
from engine.render import adaptive_min_samples
from engine.stattest import block_test


def sphere_under_sky(w=40, h=30):
    """A Lambert sphere on a floor under a uniform sky and a point light; the
    upper part of the frame sees only the sky (noiseless)."""
    cam = Camera(width=w, height=h, matrix=look_at([0, -4.5, 1.2], [0, 0, 1.0]), lens_mm=35,
                 clip_start=0.05, clip_end=100)
    lights = Lights.make(["POINT"], power=[300.0], position=[(1.5, -1.0, 3.0)], radius=[0.3])
    return sphere_on_plane({"kd": [0.8, 0.4, 0.2], "base_color": [0.8, 0.4, 0.2], "specular": 0.0,
                            "roughness": 1.0}, lights=lights, world=(0.5, 0.6, 0.7), camera=cam)


@pytest.fixture(scope="module")
def scene():
    return sphere_under_sky()


@pytest.fixture(scope="module")
def adaptive(scene):
    return render(scene, RenderSettings(mode="PATH", samples=256, noise_threshold=0.02, seed=3))


def test_pixels_keep_their_own_sample_stream(scene, adaptive):
    n = adaptive.passes["Sample Count"][..., 0].astype(int)
    counts = np.unique(n)
    assert counts.size >= 3, "the scene should stop pixels at several different counts"
    for k in (counts[0], counts[counts.size // 2]):
        plain = render(scene, RenderSettings(mode="PATH", samples=int(k), seed=3))
        m = n == k
        assert np.array_equal(adaptive.image[m], plain.image[m])


def test_every_early_stop_is_below_the_threshold(adaptive):
    st = adaptive.stats["adaptive"]
    n = adaptive.passes["Sample Count"][..., 0]
    early = n < 256
    assert early.mean() > 0.2 and st["mean_samples"] < 256
    # The film holds exactly the samples each pixel had when it stopped.
    var = adaptive.passes["Variance"]
    mean = adaptive.image[..., :3]
    err = math.sqrt(2 / math.pi) * np.sqrt(var).sum(axis=2) / (1e-4 + np.sqrt(mean.sum(axis=2)))
    assert np.all(err[early] < 0.02 * (1 + 1e-5))   # 1e-5: float32 rounding of the recomputation
    assert np.all((n[early] - st["min_samples"]) % 16 == 0)   # checks every ADAPTIVE_STEP samples


def test_noiseless_sky_stops_at_the_minimum(adaptive):
    n = adaptive.passes["Sample Count"][..., 0]
    sky = adaptive.passes["Depth"][..., 0] >= 1e9
    # away from anything but sky by more than the filter's reach and the 3×3 dilation
    pure = sky.copy()
    for _ in range(4):
        pure[1:, :] &= pure[:-1, :].copy()
        pure[:-1, :] &= pure[1:, :].copy()
        pure[:, 1:] &= pure[:, :-1].copy()
        pure[:, :-1] &= pure[:, 1:].copy()
    assert pure.sum() > 20
    assert np.all(n[pure] == adaptive.stats["adaptive"]["min_samples"])


def test_halts_on_noise_when_every_pixel_converges(scene):
    out = render(scene, RenderSettings(mode="PATH", samples=100000, noise_threshold=0.2,
                                       adaptive_min_samples=8))
    assert out.stats["halt"] == "noise"
    assert out.stats["samples"] < 100000 and out.log[-1]["active_pixels"] == 0.0
    assert out.stats["adaptive"]["converged_pixels"] == 1.0


def test_adaptive_image_agrees_with_a_long_render(scene, adaptive):
    ref = render(scene, RenderSettings(mode="PATH", samples=1024, seed=11))
    r = block_test(adaptive.image, adaptive.passes["Variance"], ref.image, ref.passes["Variance"], k=4)
    assert r.passed, str(r)


def test_min_samples_rule_and_validation():
    assert adaptive_min_samples(RenderSettings(noise_threshold=0.01).validate()) == 64
    assert adaptive_min_samples(RenderSettings(noise_threshold=0.01, adaptive_min_samples=5).validate()) == 5
    assert adaptive_min_samples(RenderSettings(noise_threshold=0.9).validate()) == 17
    with pytest.raises(ValueError, match="adaptive_min_samples"):
        RenderSettings(adaptive_min_samples=-1).validate()
    with pytest.raises(ValueError, match="noise_threshold"):
        RenderSettings(noise_threshold=float("nan")).validate()


def test_modes_without_per_pixel_adaptivity_keep_the_global_halt():
    sc = sphere_under_sky(16, 12)
    out = render(sc, RenderSettings(mode="DISTRIBUTED", samples=4096, noise_threshold=0.05))
    assert "adaptive" not in out.stats
    assert out.stats["halt"] == "noise" and out.stats["samples"] < 4096
    assert np.all(out.passes["Sample Count"] == out.stats["samples"])
