"""DISTRIBUTED against analytic answers: irradiance from soft lights, the
penumbra of a rectangle light, the thin-lens circle of confusion, glossy lobes."""
import math

import numpy as np
import pytest

from engine import Camera, Lights, Materials
from engine.demo import look_at, quad
from engine.render import RenderSettings, render
from engine.scene import AREA_DISK, AREA_RECTANGLE

from test_whitted import build, grid_plane, ortho


def distributed(scene, **kw):
    kw.setdefault("mode", "DISTRIBUTED")
    kw.setdefault("samples", 4)
    kw.setdefault("filter", "GAUSSIAN")
    kw.setdefault("filter_width", 0.01)
    return render(scene, RenderSettings(**kw))


def lambert_plane(lights, kd=0.5, W=9, scale=0.02):
    v, t = quad([-5, -5, 0], [5, -5, 0], [5, 5, 0], [-5, 5, 0])
    cam = ortho([0, 0, 1], [0, 0, 0], (0, 1, 0), W, W, scale)
    return build([(v, t, None, 0)], Materials.make(1, kd=[[kd] * 3]), lights, cam)


@pytest.mark.parametrize("case", ["disk", "point_soft", "sun"])
def test_soft_lights_give_the_analytic_irradiance(case):
    kd, P, h, r = 0.5, 100.0, 1.5, 0.6
    if case == "disk":        # on axis of a disk of radius r: E = P / (pi (h^2 + r^2))
        m = np.eye(4)
        m[2, 3] = h
        lights = Lights.make(["AREA"], power=[P], matrix=[m], shape=[AREA_DISK], size_x=[2 * r])
        E = P / (math.pi * (h * h + r * r))
    elif case == "point_soft":  # Cycles' soft falloff disk: E = P / (4 pi (d^2 + r^2))
        lights = Lights.make(["POINT"], power=[P], position=[[0, 0, h]], radius=[r])
        E = P / (4 * math.pi * (h * h + r * r))
    else:                       # sun 10 deg wide at 30 deg from the zenith: E = S cos(30 deg)
        th = math.radians(30)
        m = look_at([0, 0, 0], [-math.sin(th), 0, -math.cos(th)])
        lights = Lights.make(["SUN"], power=[3.0], matrix=[m], angle=[math.radians(10)])
        E = 3.0 * math.cos(th)
    out = distributed(lambert_plane(lights), samples=64, options={"shadow_samples": 64})
    c = out.image[4, 4, 0]
    sd = math.sqrt(out.passes["Variance"][4, 4, 0])
    assert c == pytest.approx(kd / math.pi * E, abs=4 * sd + 1e-6), (c, kd / math.pi * E, sd)


def test_penumbra_of_a_rectangle_light_has_the_similar_triangles_width():
    # Wall x = 0 up to h_o = 1; light 1 m wide in x centred at x = -1, height H = 3:
    # the penumbra of the wall's top edge spans a h_o / (H - h_o) = 0.5 m around x = 0.5.
    a, h_o, H = 1.0, 1.0, 3.0
    fv, ft = grid_plane(4, 6.0)
    wv, wt = quad([0, -4, 0], [0, 4, 0], [0, 4, h_o], [0, -4, h_o])
    m = np.eye(4)
    m[:3, 3] = (-1.0, 0.0, H)
    lights = Lights.make(["AREA"], power=[200.0], matrix=[m], shape=[AREA_RECTANGLE],
                         size_x=[a], size_y=[0.05])
    mats = Materials.make(1, kd=[[0.8] * 3])
    W = 80
    cam = ortho([0.5, 0, 4], [0.5, 0, 0], (0, 1, 0), W, 8, 1.0)     # x in [0, 1]
    opts = {"shadow_samples": 64}
    lit = distributed(build([(fv, ft, None, 0)], mats, lights, cam), samples=8, options=opts)
    shad = distributed(build([(fv, ft, None, 0), (wv, wt, None, 0)], mats, lights, cam),
                       samples=8, options=opts)
    vis = shad.image[..., 0].mean(0) / lit.image[..., 0].mean(0)       # visible fraction
    x = (np.arange(W) + 0.5) / W
    x25 = np.interp(0.25, vis, x)        # vis rises (nearly linearly) from 0 at 0.25 to 1 at 0.75
    x75 = np.interp(0.75, vis, x)
    assert vis[:int(0.2 * W)].max() < 0.02 and vis[int(0.8 * W):].min() > 0.98
    width = 2 * (x75 - x25)
    assert width == pytest.approx(a * h_o / (H - h_o), rel=0.08), width


def test_depth_of_field_blur_is_the_thin_lens_circle_of_confusion():
    # A tiny emitter at depth z, focus at f: on the focus plane its rays spread over a
    # disk of radius A |z - f| / z; second moment of a uniform disk: <r^2> = R^2 / 2.
    A, f, z = 0.05, 2.0, 4.0
    e = 0.005
    ev, et = quad([-e, -e, -z], [e, -e, -z], [e, e, -z], [-e, e, -z])
    mats = Materials.make(1, kd=[[0, 0, 0]], emission=[[1, 1, 1]])
    W = 48
    cam = Camera(width=W, height=W, matrix=np.eye(4), lens_mm=50.0, sensor_width=36.0,
                 aperture_radius=A, focus_distance=f, clip_start=0.01)
    out = distributed(build([(ev, et, None, 0)], mats, camera=cam), samples=256, aa_pattern="RANDOM",
                      filter="BOX")
    img = out.image[..., 0]
    Y, X = np.mgrid[0:W, 0:W] + 0.5
    w = img / img.sum()
    cx, cy = (w * X).sum(), (w * Y).sum()
    r2 = (w * ((X - cx) ** 2 + (Y - cy) ** 2)).sum()
    R_px = math.sqrt(2 * r2)
    half_width_at_focus = f * 0.5 * 36.0 / 50.0       # tan(fov/2) = 0.5 sensor / lens
    R_expect = A * abs(z - f) / z / (2 * half_width_at_focus / W)
    # The box pixel adds 1/12 px^2 per axis to <r^2>.
    R_expect = math.sqrt(R_expect ** 2 + 2 * 2 / 12.0)
    assert R_px == pytest.approx(R_expect, rel=0.05), (R_px, R_expect)


def test_glossy_reflection_blurs_and_keeps_energy():
    # A rough mirror (roughness 0.5, Phong n) over an emitter half-plane: the lobe
    # average of the emitter's radiance; far from the edge it is r_r * L exactly
    # (the lobe has no part below the surface at normal view).
    v, t = quad([-5, -5, 0], [5, -5, 0], [5, 5, 0], [-5, 5, 0])
    ev, et = quad([0, -50, 10], [0, 50, 10], [50, 50, 10], [50, -50, 10])
    mats = Materials.make(2, kd=[[0, 0, 0], [0, 0, 0]], mirror=[[0.7] * 3, [0, 0, 0]],
                          n=[200.0, 1.0], roughness=[0.5, 0.5], emission=[[0, 0, 0], [1, 1, 1]])
    W = 32
    cam = ortho([0, 0, 5], [0, 0, 0], (0, 1, 0), W, 4, 8.0)
    sc = build([(v, t, None, 0), (ev, et, None, 1)], mats, camera=cam)
    prof = distributed(sc, samples=64).image[..., 0].mean(0)
    assert prof[-1] == pytest.approx(0.7, abs=0.01) and prof[0] == pytest.approx(0.0, abs=0.01)
    # The edge is blurred (WHITTED's ideal mirror gives a step).
    n_mid = np.sum((prof > 0.05) & (prof < 0.65))
    ideal = render(sc, RenderSettings(mode="WHITTED", samples=1, filter="GAUSSIAN",
                                      filter_width=0.01)).image[..., 0].mean(0)
    assert np.sum((ideal > 0.05) & (ideal < 0.65)) == 0 and n_mid >= 2
