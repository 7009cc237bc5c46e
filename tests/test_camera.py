"""Camera rays against Blender/Cycles' conventions (shared/CYCLES.md)."""
import math

import numpy as np
import pytest

from engine import Camera
from engine.camera import fov, generate_rays, pack_camera
from engine.demo import look_at
from engine.scene import CAMERA_ORTHO


def rays(cam, fx, fy, lu=None, lv=None):
    fx = np.asarray(fx, np.float64)
    fy = np.asarray(fy, np.float64)
    lu = np.full_like(fx, 0.5) if lu is None else np.asarray(lu, np.float64)
    lv = np.full_like(fx, 0.5) if lv is None else np.asarray(lv, np.float64)
    return generate_rays(pack_camera(cam), fx, fy, lu, lv)


@pytest.mark.parametrize("w, h, fit, sensor_w, sensor_h", [
    (640, 480, "AUTO", 36, 24), (480, 640, "AUTO", 36, 24),
    (640, 480, "HORIZONTAL", 36, 24), (640, 480, "VERTICAL", 36, 24), (300, 600, "VERTICAL", 36, 20)])
def test_fov_matches_cycles(w, h, fit, sensor_w, sensor_h):
    cam = Camera(width=w, height=h, sensor_fit=fit, sensor_width=sensor_w, sensor_height=sensor_h, lens_mm=50)
    cam.validate()
    o, d, _, _ = rays(cam, [0.0, w, w / 2, w / 2], [h / 2, h / 2, 0.0, h])
    half_x = math.atan2(d[1, 0], -d[1, 2])
    half_y = math.atan2(d[2, 1], -d[2, 2])
    if fit == "AUTO":
        horizontal, sensor = w >= h, sensor_w
    else:
        horizontal, sensor = fit == "HORIZONTAL", (sensor_w if fit == "HORIZONTAL" else sensor_h)
    expect = math.atan(0.5 * sensor / 50)          # the fitted side spans the sensor
    got = half_x if horizontal else half_y
    assert got == pytest.approx(expect, rel=1e-9)
    # the other side follows the aspect ratio (square pixels)
    other = half_y if horizontal else half_x
    ratio = (h / w) if horizontal else (w / h)
    assert math.tan(other) == pytest.approx(math.tan(expect) * ratio, rel=1e-9)
    # Cycles' own number: fov = 2 atan(0.5 sensor / lens / aspectratio)
    xr, yr = w, h
    aspectratio = xr / yr if horizontal else yr / xr
    assert fov(cam) == pytest.approx(2 * math.atan(0.5 * sensor / 50 / aspectratio), rel=1e-12)


def test_centre_ray_is_view_axis_and_starts_at_clip():
    m = look_at([1, -5, 2], [1, 0, 2])
    cam = Camera(width=101, height=51, matrix=m, clip_start=0.25, clip_end=50)
    o, d, t0, t1 = rays(cam, [50.5], [25.5])
    np.testing.assert_allclose(d[0], [0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(o[0], [1, -5, 2])
    assert t0[0] == pytest.approx(0.25) and t1[0] == pytest.approx(50)


def test_image_top_row_is_up():
    cam = Camera(width=10, height=10)
    _, d, _, _ = rays(cam, [5.0, 5.0], [0.0, 10.0])
    assert d[0, 1] > 0 > d[1, 1]        # row 0 looks up (+Y in camera space)


def test_shift_moves_view_plane_by_fitted_extent():
    a = Camera(width=200, height=100, lens_mm=35, sensor_width=32)
    b = Camera(width=200, height=100, lens_mm=35, sensor_width=32, shift_x=0.25)
    _, da, _, _ = rays(a, [100.0], [50.0])
    _, db, _, _ = rays(b, [100.0], [50.0])
    # Cycles: offset 2*aspect*shift in screen units = shift * sensor/lens at z = -1
    assert db[0, 0] / -db[0, 2] == pytest.approx(0.25 * 32 / 35, rel=1e-9)
    assert da[0, 0] == pytest.approx(0.0, abs=1e-12)


def test_orthographic_rays_are_parallel_and_span_ortho_scale():
    cam = Camera(width=200, height=100, kind=CAMERA_ORTHO, ortho_scale=4.0)
    o, d, _, _ = rays(cam, [0.0, 200.0, 100.0], [50.0, 50.0, 0.0])
    np.testing.assert_allclose(d, [[0, 0, -1]] * 3, atol=1e-12)
    assert o[1, 0] - o[0, 0] == pytest.approx(4.0)
    assert o[2, 1] == pytest.approx(1.0)        # height spans 4 * 100/200 = 2


def test_thin_lens_rays_meet_on_the_focus_plane():
    cam = Camera(width=64, height=48, aperture_radius=0.05, focus_distance=3.0)
    rng = np.random.default_rng(1)
    n = 200
    lu, lv = rng.random(n), rng.random(n)
    o, d, _, _ = rays(cam, np.full(n, 10.3), np.full(n, 40.2), lu, lv)
    t = 3.0 / -d[:, 2]
    p = o + d * t[:, None]
    assert np.ptp(p, axis=0).max() < 1e-9                 # all through one point at z = -3
    r = np.hypot(o[:, 0], o[:, 1])
    assert r.max() <= 0.05 + 1e-12 and r.max() > 0.04     # inside the aperture, filling it


def test_blades_make_a_polygon_aperture():
    cam = Camera(width=8, height=8, aperture_radius=1.0, focus_distance=1.0, aperture_blades=6)
    rng = np.random.default_rng(2)
    n = 4000
    o, _, _, _ = rays(cam, np.full(n, 4.0), np.full(n, 4.0), rng.random(n), rng.random(n))
    ang = np.arctan2(o[:, 1], o[:, 0])
    r = np.hypot(o[:, 0], o[:, 1])
    # inside the hexagon: r * cos(angle to the nearest edge normal) <= apothem cos(pi/6)
    k = np.pi / 3
    rel = np.mod(ang, k) - k / 2
    assert np.all(r * np.cos(rel) <= np.cos(np.pi / 6) + 1e-9)
    assert (r > 0.95).sum() > 0                          # reaches the corners
