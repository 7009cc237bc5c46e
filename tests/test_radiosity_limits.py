"""RADIOSITY / HYBRID settings that used to be ignored or reused wrongly (issue 23):
the render's time limit bounds the solve, and a normals-only change is a new solution."""
import dataclasses

import numpy as np

from engine import RenderSettings, render
from engine.demo import demo_scene
from engine.radiosity import cache as rcache

# a solve of about 0.6 s on 2 cores (3020 patches, Jacobi to 1e-12): six times the 0.1 s limits below
SLOW = {"patch_size": 0.25, "solver": "jacobi", "tol": 1e-12, "max_iter": 100000, "cache": False}


def test_the_render_time_limit_bounds_the_solve():
    sc = demo_scene(8, 6)
    out = render(sc, RenderSettings(mode="RADIOSITY", samples=1, time_limit=0.1, options=SLOW))
    rad = out.stats["radiosity"]
    assert rad["halt"] == "time", rad["halt"]
    assert any("stopped (time)" in w for w in out.stats["warnings"])
    assert np.isfinite(out.image).all()


def test_the_solve_time_limit_wins_when_shorter():
    sc = demo_scene(8, 6)
    out = render(sc, RenderSettings(mode="RADIOSITY", samples=1, time_limit=60.0,
                                    options=dict(SLOW, solve_time_limit=0.1)))
    assert out.stats["radiosity"]["halt"] == "time"


def test_a_normals_only_change_is_a_new_solution():
    sc = demo_scene(8, 6)
    n = sc.shading_normals() if sc.normals is None else sc.normals
    a = dataclasses.replace(sc, normals=np.ascontiguousarray(n, np.float32))
    flipped = dataclasses.replace(sc, normals=np.ascontiguousarray(-n, np.float32))
    opt = {"patch_size": 1.0}
    assert rcache.scene_key(a, opt) == rcache.scene_key(dataclasses.replace(a), opt)
    assert rcache.scene_key(a, opt) != rcache.scene_key(flipped, opt)
    none = dataclasses.replace(sc, normals=None)
    assert rcache.scene_key(a, opt) != rcache.scene_key(none, opt)      # given normals vs none


def test_a_tiny_patch_size_is_refused_before_meshing_with_a_suggestion():
    import re

    import pytest
    from engine.radiosity.patches import MAX_PATCHES, triangle_levels
    sc = demo_scene(8, 6)
    with pytest.raises(ValueError, match="MAX_PATCHES") as e:
        render(sc, RenderSettings(mode="RADIOSITY", samples=1, options={"patch_size": 1e-4}))
    msg = str(e.value)
    assert "patch_size 0.0001" in msg
    suggested = float(re.search(r"use a patch size of ([0-9.e+-]+) m", msg).group(1))
    # the suggestion is where the count falls to the limit (the levels are whole numbers)
    assert (triangle_levels(sc, suggested).astype(np.int64) ** 2).sum() <= MAX_PATCHES
    assert (triangle_levels(sc, suggested * 0.9).astype(np.int64) ** 2).sum() > MAX_PATCHES   # and not far above
