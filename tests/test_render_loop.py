"""The render loop: deterministic whatever the thread count, cancellable with
a partial image, halts on time, honours the render border, rejects bad
settings, never returns a non-finite pixel."""
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import engine
from engine import RenderSettings, render
from engine.demo import demo_scene


@pytest.fixture(scope="module")
def small():
    return demo_scene(48, 36)


def test_preview_renders_demo(small):
    out = render(small, RenderSettings(mode="PREVIEW", samples=2))
    assert out.image.shape == (36, 48, 4) and out.image.dtype == np.float32
    assert np.all(np.isfinite(out.image))
    assert out.image[..., 3].mean() > 0.9          # the box fills the frame
    assert set(out.passes) >= {"Depth", "Normal"}
    assert out.stats["samples"] == 2 and out.stats["rays"] == 48 * 36 * 2
    assert out.stats["timings"]["render"] > 0 and out.stats["left_out"]
    assert len(out.log) >= 1 and "rmse_estimate" in out.log[-1]


def test_same_image_with_one_and_two_threads(small):
    code = textwrap.dedent("""
        import sys, numpy as np, numba
        from engine import render, RenderSettings
        from engine.demo import demo_scene
        out = render(demo_scene(40, 30), RenderSettings(mode="PREVIEW", samples=3, threads=int(sys.argv[1])))
        np.save(sys.argv[2], out.image)
    """)
    imgs = []
    for t in (1, 2):
        path = f"/tmp/illum_thread_{t}.npy"
        subprocess.run([sys.executable, "-c", code, str(t), path], check=True, timeout=600)
        imgs.append(np.load(path))
    assert np.array_equal(imgs[0], imgs[1])


def test_seed_changes_samples_not_the_mean(small):
    a = render(small, RenderSettings(mode="PREVIEW", samples=2, seed=0)).image
    b = render(small, RenderSettings(mode="PREVIEW", samples=2, seed=1)).image
    c = render(small, RenderSettings(mode="PREVIEW", samples=2, seed=0)).image
    assert np.array_equal(a, c) and not np.array_equal(a, b)
    assert abs(a[..., :3].mean() - b[..., :3].mean()) < 0.01


def test_cancel_returns_partial_image(small):
    calls = {"n": 0}

    def cancel():
        calls["n"] += 1
        return calls["n"] > 1
    out = render(small, RenderSettings(mode="PREVIEW", samples=64), cancel=cancel)
    assert out.cancelled and out.stats["halt"] == "cancel"
    assert out.stats["samples"] < 64
    assert np.all(np.isfinite(out.image))


def test_progress_events_are_monotone_and_end_at_one(small):
    seen = []
    render(small, RenderSettings(mode="PREVIEW", samples=4), progress=lambda ev: seen.append(ev.fraction))
    assert seen[-1] == 1.0 and all(b >= a for a, b in zip(seen, seen[1:]))


def test_render_border_leaves_outside_empty():
    sc = demo_scene(40, 40)
    sc.camera.border = (0.25, 0.5, 0.75, 1.0)      # Blender: from the bottom left
    sc.camera.validate()
    out = render(sc, RenderSettings(mode="PREVIEW", samples=1))
    inside = out.image[0:20, 10:30]
    assert inside[..., 3].min() > 0 and np.all(out.image[20:, :, 3] == 0)
    assert np.all(out.image[:, :10, 3] == 0) and np.all(out.image[:, 30:, 3] == 0)


@pytest.mark.parametrize("kw, message", [
    (dict(mode="FANCY"), "settings.mode"), (dict(samples=0), "settings.samples"),
    (dict(time_limit=-1), "settings.time_limit"), (dict(filter="SINC"), "settings.filter"),
    (dict(shading="TOON"), "settings.shading"), (dict(max_depth=-2), "settings.max_depth")])
def test_bad_settings(small, kw, message):
    with pytest.raises(ValueError, match=message):
        render(small, RenderSettings(**kw))


def test_unbuilt_mode_is_refused_clearly(small):
    missing = [m for m in engine.render.__module__ and __import__("engine.render", fromlist=["MODES"]).MODES
               if m not in __import__("engine.render", fromlist=["available_modes"]).available_modes()]
    if not missing:
        pytest.skip("every mode is built")
    with pytest.raises(ValueError, match="not built yet"):
        render(small, RenderSettings(mode=missing[0]))


def test_clamped_and_dropped_samples_are_warnings():
    """Samples the film clamps (above SAMPLE_MAX) or drops (NaN / Inf) are counted and said
    (issue 23: they were counted silently)."""
    from engine.demo import demo_scene
    from engine.film import SAMPLE_MAX
    sc = demo_scene(8, 6)
    quiet = render(sc, RenderSettings(mode="PATH", samples=2))
    assert quiet.stats["clamped_samples"] == 0 and not [w for w in quiet.stats["warnings"] if "clamped" in w]
    sc.materials.emission[:] = 1e20                    # every surface far brighter than SAMPLE_MAX
    out = render(sc, RenderSettings(mode="PATH", samples=2))
    n = out.stats["clamped_samples"]
    assert n > 0 and np.all(out.image[..., :3] <= SAMPLE_MAX * 1.0001)
    assert [w for w in out.stats["warnings"] if f"{n} samples exceeded" in w]
