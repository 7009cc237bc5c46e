"""RADIOSITY and HYBRID against a converged Cycles render of the Cornell box
(diffuse only, area lamp, 128 bounces, 1024 spp, no denoising, pixel-centre
filter).  The reference and the scene arrays are cached in
tests/data/cycles/cornell_radiosity.npz (made by tests/test_radiosity_reference.py
with bpy), so this runs without bpy.

Measured (2 cores, 64 x 64): relative mean error |illum − Cycles| / mean(Cycles)
falls with the patch size — 0.1 m: 11 %, 0.05 m: 4.8 %, 0.025 m: 2.5 % — with
the mean brightness within 1 %.  HYBRID (ray-traced direct light) reaches
4.5 % at 0.1 m and 2.4 % at 0.025 m: about 2.4 % is the floor this reference
and 64 px allow (Cycles noise at 1024 spp, and pixels straddling edges).
Tolerances below are those numbers plus a margin.
"""
import numpy as np
import pytest

import engine
from engine.render import RenderSettings

from test_radiosity_reference import OUT, engine_scene

pytestmark = pytest.mark.skipif(not OUT.exists(), reason=f"no cached Cycles reference {OUT}")


@pytest.fixture(scope="module")
def ref():
    return dict(np.load(OUT))


def _err(im, refimg):
    return float(np.abs(im - refimg).mean() / refimg.mean()), float(im.mean() / refimg.mean())


def _render(scene, mode, patch, spp):
    return engine.render(scene, RenderSettings(mode=mode, samples=spp, filter="GAUSSIAN",
                                               filter_width=0.01,
                                               options={"patch_size": patch}))


def test_radiosity_cornell_box_matches_cycles(ref, keep_images, record_property):
    s = engine_scene(ref)
    errs = {}
    for patch in (0.1, 0.05):
        out = _render(s, "RADIOSITY", patch, 1)
        im = out.image[..., :3]
        errs[patch] = _err(im, ref["image"])
        keep_images(f"radiosity_{patch}", out.image, ref["image"])
    record_property("relative_mean_error", errs)
    print("RADIOSITY vs Cycles (rel. mean error, mean ratio):", errs)
    assert errs[0.05][0] < 0.08
    assert abs(errs[0.05][1] - 1) < 0.03
    assert errs[0.05][0] < errs[0.1][0]             # discretisation error shrinks


def test_hybrid_cornell_box_matches_cycles(ref, keep_images):
    s = engine_scene(ref)
    out = _render(s, "HYBRID", 0.1, 16)
    e, ratio = _err(out.image[..., :3], ref["image"])
    keep_images("hybrid", out.image, ref["image"])
    print("HYBRID vs Cycles:", e, ratio)
    assert e < 0.07 and abs(ratio - 1) < 0.03


def test_area_light_patches_and_substructuring_match_cycles(ref, record_property):
    """The lamp as emitting patches (default), the lamp shot once ("direct"), and
    substructured progressive refinement (k = 2, rows on the fly) all against
    the same converged Cycles render, 0.05 m patches.  Measured: patches 4.7 %,
    direct 4.8 %, substructured 4.9 % relative mean error, mean within 1 %."""
    s = engine_scene(ref)
    errs = {}
    for name, opt in (("patches", {"area_lights": "patches"}), ("direct", {"area_lights": "direct"}),
                      ("substructured", {"shoot_from": "patches", "substructure": 2, "tol": 1e-3})):
        out = engine.render(s, RenderSettings(mode="RADIOSITY", samples=1, filter="GAUSSIAN",
                                              filter_width=0.01,
                                              options=dict({"patch_size": 0.05, "cache": False}, **opt)))
        errs[name] = _err(out.image[..., :3], ref["image"])
    record_property("relative_mean_error", errs)
    print("RADIOSITY vs Cycles by lamp handling / solver (rel. mean error, mean ratio):", errs)
    for name, (e, ratio) in errs.items():
        assert e < 0.07 and abs(ratio - 1) < 0.03, name
    assert abs(errs["patches"][0] - errs["direct"][0]) < 0.01
