"""``illum sheet`` (engine/sheet.py) compares Phong and Blinn-Phong with the
exponent correspondence n_Blinn = 4 n_Phong, so its two columns show
highlights of about the same size (docs/chapter.md, section 2)."""
import dataclasses

import numpy as np

from engine.figures.local import ksn_scene
from engine.sheet import BLINN_EXPONENT_RATIO, blinn_scene, render_grid


def _highlight_area(img):
    """Pixels above half the peak of a specular-only image's luminance."""
    lum = img[..., :3] @ np.array([0.2126, 0.7152, 0.0722])
    return int((lum > 0.5 * lum.max()).sum())


def test_blinn_column_renders_with_four_times_the_exponent():
    sc = ksn_scene(px=64, ks=(0.6,), ns=(20.0,))
    before = sc.materials.n.copy()
    b = blinn_scene(sc)
    assert BLINN_EXPONENT_RATIO == 4.0
    np.testing.assert_array_equal(b.materials.n, 4.0 * before)
    np.testing.assert_array_equal(sc.materials.n, before)          # the scene itself is left alone
    assert b.materials.kd is sc.materials.kd and b.vertices is sc.vertices


def test_phong_and_blinn_columns_show_highlights_of_about_the_same_size():
    """One sphere, specular only (kd = ka = 0), sun and orthographic camera:
    the half-maximum highlight of (N·H)^(4n) covers about the pixels of
    (R·V)^n (here θi ≈ 21°: Blinn's lobe narrows across the plane of
    incidence by about cos θi), where (N·H)^n would cover about 4 times as many."""
    sc = ksn_scene(px=64, ks=(0.6,), ns=(20.0,))
    zero = np.zeros_like(sc.materials.kd)
    sc.materials = dataclasses.replace(sc.materials, kd=zero, ka=zero)
    res = render_grid(sc, samples=1)
    phong = _highlight_area(res["PHONG", "PHONG"].image)
    blinn = _highlight_area(res["PHONG", "BLINN_PHONG"].image)
    assert phong > 30                                                 # a highlight worth comparing
    assert 0.6 < blinn / phong < 1.4, (phong, blinn)
