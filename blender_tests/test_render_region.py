"""Render Region (scene.render.use_border), with and without Crop to Render Region, in every
mode: the region's pixels are the same pixels of a full render.

Blender's render result covers only the border, crop or not (begin_result takes coordinates
inside it); before that was understood three of four regions failed ("'NoneType' object has
no attribute 'layers'", "expected sequence size 120, got 440") and only a region touching the
left edge rendered.  Every mode computes a pixel from its own per-pixel streams (the film
filter is importance sampled, not splatted), and RADIOSITY solves the whole scene before it
displays any pixel, so a region equals the full render's pixels exactly."""
import math

import numpy as np
import pytest

bpy = pytest.importorskip("bpy", reason="bpy (Blender as a Python module) is not installed")
import addon_helpers as H  # noqa: E402

W, H_ = 40, 30
REGIONS = [  # (min_x, max_x, min_y, max_y): the four corners, an inner one, a one-pixel one
    (0.0, 0.5, 0.0, 0.5), (0.5, 1.0, 0.0, 0.5), (0.0, 0.5, 0.5, 1.0), (0.5, 1.0, 0.5, 1.0),
    (0.23, 0.61, 0.31, 0.77), (0.5, 0.6, 0.5, 0.64),   # the last 4 x 4 px (Blender refuses smaller)
]


def _scene(sc, mode):
    sc.render.resolution_x, sc.render.resolution_y = W, H_
    H.camera(location=(0, -5, 1.2), rotation=(math.radians(78), 0, math.radians(4)))
    H.cube(location=(0.4, 0, 0))
    H.plane(size=8, location=(0, 0, -0.5))
    H.light("POINT", location=(2.5, -1.5, 2.5), energy=400.0)
    H.world((0.15, 0.18, 0.22))
    sc.illum.mode, sc.illum.samples, sc.illum.max_depth = mode, 2, 3
    sc.illum.patch_size = 1.0                   # RADIOSITY / HYBRID: a quick solve
    return sc


def _render(sc, path, border=None, crop=False):
    r = sc.render
    r.use_border = border is not None
    r.use_crop_to_border = crop
    if border is not None:
        r.border_min_x, r.border_max_x, r.border_min_y, r.border_max_y = border
    H.exr_output(sc, path)
    bpy.ops.render.render(write_still=True)
    return H.load_pixels(path)          # bottom row first


def _box(border):
    """(x0, y0, w, h) of a border in pixels from the bottom left (Blender's rounding)."""
    x0 = int(math.floor(border[0] * W + 0.5))
    x1 = max(int(math.floor(border[1] * W + 0.5)), x0 + 1)
    y0 = int(math.floor(border[2] * H_ + 0.5))
    y1 = max(int(math.floor(border[3] * H_ + 0.5)), y0 + 1)
    return x0, y0, x1 - x0, y1 - y0


@pytest.mark.parametrize("mode", ["PREVIEW", "LOCAL", "WHITTED", "DISTRIBUTED", "RADIOSITY", "HYBRID",
                                  "PATH", "AUTO"])
def test_a_region_is_the_same_pixels_as_the_full_render(empty_scene, mode, tmp_path):
    from addon import _vendor
    if mode not in _vendor.available_modes():
        pytest.skip(f"{mode} is not built")
    sc = _scene(empty_scene, mode)
    full = _render(sc, tmp_path / "full.exr")
    assert full.shape == (H_, W, 4) and np.isfinite(full).all() and full[..., :3].max() > 0.01
    for i, border in enumerate(REGIONS):
        x0, y0, w, h = _box(border)
        want = full[y0:y0 + h, x0:x0 + w]
        crop = _render(sc, tmp_path / f"crop{i}.exr", border, crop=True)
        assert crop.shape == (h, w, 4), (border, crop.shape)
        np.testing.assert_array_equal(crop, want, err_msg=f"{mode} {border} cropped")
        if i in (1, 4):                 # without Crop: the frame, the region filled, the rest empty
            whole = _render(sc, tmp_path / f"nocrop{i}.exr", border, crop=False)
            assert whole.shape == (H_, W, 4)
            np.testing.assert_array_equal(whole[y0:y0 + h, x0:x0 + w], want, err_msg=f"{mode} {border}")
            rest = np.ones((H_, W), bool)
            rest[y0:y0 + h, x0:x0 + w] = False
            assert np.all(whole[rest] == 0.0), f"{mode} {border}: pixels outside the region"
