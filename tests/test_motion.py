"""Motion blur (engine/motion.py): interpolated deltas, the split of static and
moving geometry, and the streak a moving emitter leaves: velocity × shutter."""
import math

import numpy as np
import pytest

from engine import Lights, Materials, Scene
from engine.demo import quad
from engine.motion import MotionSet, scene_closest
from engine.render import RenderSettings, render

from test_whitted import ortho


def translation(x, y=0.0, z=0.0):
    m = np.eye(4)
    m[:3, 3] = (x, y, z)
    return m


def moving_square_scene(v, shutter, s=0.2, W=96):
    """Emitter square of side s (object 0) moving along +x at v m/frame, a black
    static floor (object 1), orthographic view from +Z over x in [-1.5, 1.5]."""
    ev, et = quad([-s / 2, -s / 2, 0.5], [s / 2, -s / 2, 0.5], [s / 2, s / 2, 0.5], [-s / 2, s / 2, 0.5])
    fv, ft = quad([-5, -5, 0], [5, -5, 0], [5, 5, 0], [-5, 5, 0])
    times = np.array([-1.0, 0.0, 1.0])
    motion = np.stack([np.stack([translation(v * t) for t in times]),
                       np.stack([np.eye(4)] * 3)])
    cam = ortho([0, 0, 3], [0, 0, 0], (0, 1, 0), W, 8, 3.0)
    cam.shutter = shutter
    return Scene(vertices=np.concatenate([ev, fv]), triangles=np.concatenate([et, ft + 4]),
                 material=np.array([0, 0, 1, 1], np.int32), object_index=np.array([0, 0, 1, 1], np.int32),
                 materials=Materials.make(2, kd=[[0, 0, 0], [0, 0, 0]], emission=[[1, 1, 1], [0, 0, 0]]),
                 lights=Lights.empty(), camera=cam, object_motion=motion, motion_times=times)


def test_deltas_interpolate_linearly_and_invert():
    sc = moving_square_scene(2.0, (-0.5, 0.5))
    ms = MotionSet.build(sc)
    assert ms.moving_objects == [0] and ms.moving_triangles == 2
    m = ms.matrices(0.25)
    np.testing.assert_allclose(m[0, :12].reshape(3, 4), translation(0.5)[:3])
    np.testing.assert_allclose(m[0, 12:24].reshape(3, 4), translation(-0.5)[:3])
    np.testing.assert_allclose(ms.matrices(5.0)[0, 3], 2.0)         # clamped at the last sample


def test_moving_object_is_hit_where_it_is_at_the_ray_time():
    sc = moving_square_scene(2.0, (-0.5, 0.5))
    ms = MotionSet.build(sc)
    for t, x, hit in ((0.0, 0.0, True), (0.25, 0.5, True), (0.25, 0.0, False)):
        mats = ms.matrices(t)
        tt, prim, u, v, k = scene_closest(ms.bvh.data, ms.data, mats, ms.count,
                                          x, 0.0, 2.0, 0.0, 0.0, -1.0, np.inf)
        assert (prim in (0, 1)) == hit, (t, x, prim)
        if hit:
            assert k == 0 and tt == pytest.approx(1.5)


@pytest.mark.parametrize("v, shutter", [(2.0, (-0.25, 0.25)), (1.0, (0.0, 0.5))])
def test_streak_length_is_velocity_times_shutter(v, shutter):
    s = 0.2
    sc = moving_square_scene(v, shutter, s=s)
    out = render(sc, RenderSettings(mode="DISTRIBUTED", samples=64, filter="BOX"))
    prof = out.image[..., 0].mean(axis=0)
    W, px = prof.size, 3.0 / prof.size
    x = (np.arange(W) + 0.5) * px - 1.5
    w = prof / prof.sum()
    mean = (w * x).sum()
    var = (w * (x - mean) ** 2).sum()
    # Box(s) convolved with box(L = v * shutter): variance (s^2 + L^2) / 12 (+ px^2 / 12 for the pixel).
    L = math.sqrt(max(12 * var - s * s - px * px, 0.0))
    assert L == pytest.approx(v * (shutter[1] - shutter[0]), rel=0.05)
    assert mean == pytest.approx(v * 0.5 * (shutter[0] + shutter[1]), abs=px)
    assert out.image[..., 0].sum() * px * px == pytest.approx(s * s, rel=0.03)   # area is kept
    assert out.stats["raytree"]["moving_objects"] == 1


def test_whitted_ignores_motion_and_says_so():
    sc = moving_square_scene(2.0, (-0.25, 0.25))
    out = render(sc, RenderSettings(mode="WHITTED", samples=4, filter="BOX"))
    assert any("motion blur" in s for s in out.stats["left_out"])
    px = 3.0 / out.image.shape[1]
    assert out.image[..., 0].sum() * px * px == pytest.approx(0.04, rel=0.05)
    assert out.image[..., 0].max() == pytest.approx(1.0)           # sharp: fully covered pixels
