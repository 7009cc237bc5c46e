"""WHITTED against analytic answers: reflection in a mirror sphere, the lateral
shift of a glass slab, total internal reflection, shadow rays at grazing
angles, the depth / contribution cut-offs on a hall of mirrors, adaptive AA."""
import math

import numpy as np
import pytest

from engine import Camera, Lights, Materials, Scene
from engine.demo import look_at, quad, uv_sphere
from engine.integrators.raytree import fresnel_dielectric, refract
from engine.render import RenderSettings, render
from engine.scene import CAMERA_ORTHO


def build(parts, materials, lights=None, camera=None, world=(0, 0, 0)):
    """parts: [(vertices, triangles, vertex normals or None, material)]."""
    V, T, N, S, M = [], [], [], [], []
    nv = 0
    for v, t, n, m in parts:
        v = np.asarray(v, np.float64)
        V.append(v)
        T.append(t + nv)
        fn = np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]])
        fn /= np.linalg.norm(fn, axis=1, keepdims=True)
        N.append(n[t] if n is not None else np.repeat(fn[:, None], 3, axis=1))
        S.append(np.full(len(t), n is not None))
        M.append(np.full(len(t), m, np.int32))
        nv += len(v)
    return Scene(vertices=np.concatenate(V), triangles=np.concatenate(T), normals=np.concatenate(N),
                 smooth=np.concatenate(S), material=np.concatenate(M), materials=materials,
                 lights=lights if lights is not None else Lights.empty(), camera=camera,
                 world=np.asarray(world, np.float32))


def sphere(center, radius, seg=32, rings=16):
    """engine.demo.uv_sphere with every triangle wound counter-clockwise from outside."""
    v, t, n = uv_sphere(center, radius, seg, rings)
    fn = np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]])
    inward = (fn * n[t].sum(axis=1)).sum(axis=1) < 0
    return v, np.ascontiguousarray(np.where(inward[:, None], t[:, ::-1], t)), n


def ortho(eye, target, up, width, height, scale):
    return Camera(width=width, height=height, kind=CAMERA_ORTHO, ortho_scale=scale,
                  matrix=look_at(eye, target, up=up), clip_start=0.0, clip_end=100.0)


def grid_plane(n, size, z=0.0):
    """An n × n grid of quads (2n² triangles) over [-size/2, size/2]² at height z, facing +Z."""
    s = np.linspace(-size / 2, size / 2, n + 1)
    X, Y = np.meshgrid(s, s)
    v = np.stack([X.ravel(), Y.ravel(), np.full(X.size, z)], axis=1)
    t = []
    for j in range(n):
        for i in range(n):
            a = j * (n + 1) + i
            t += [[a, a + 1, a + n + 2], [a, a + n + 2, a + n + 1]]
    return v, np.array(t, np.int32)


def whitted(scene, **kw):
    kw.setdefault("mode", "WHITTED")
    kw.setdefault("samples", 1)
    kw.setdefault("filter", "GAUSSIAN")
    kw.setdefault("filter_width", 0.01)
    return render(scene, RenderSettings(**kw))


# ------------------------------------------------------------------ reflection
def test_mirror_sphere_shows_a_point_where_the_law_of_reflection_says():
    # Unit mirror sphere at the origin seen from +Z by an orthographic camera;
    # a small emitter at Q.  The reflection is where o + t d hits the sphere at p
    # with r = d - 2 (d.n) n pointing at Q.
    Q = np.array([1.6, 0.9, 1.2])
    sv, st, sn = sphere([0, 0, 0], 1.0, 128, 64)
    e = 0.04
    ev, et = quad(Q + [-e, -e, 0], Q + [e, -e, 0], Q + [e, e, 0], Q + [-e, e, 0])
    # Face the emitter towards the sphere (emission is two-sided anyway).
    mats = Materials.make(2, kd=[[0, 0, 0], [0, 0, 0]], mirror=[[1, 1, 1], [0, 0, 0]],
                          emission=[[0, 0, 0], [1000, 1000, 1000]])
    W = 200
    cam = ortho([0, 0, 5], [0, 0, 0], (0, 1, 0), W, W, 2.2)
    sc = build([(sv, st, sn, 0), (ev, et, None, 1)], mats, camera=cam)
    img = whitted(sc).image[..., 0]
    ys, xs = np.nonzero(img > 0)
    assert len(xs) > 0
    wts = img[ys, xs]
    px = 2.2 / W
    cx = ((xs + 0.5) * wts).sum() / wts.sum() * px - 1.1
    cy = 1.1 - ((ys + 0.5) * wts).sum() / wts.sum() * px
    # Analytic: search the sphere's visible disk for the ray reflected closest to Q.
    g = np.linspace(-0.999, 0.999, 1201)
    X, Y = np.meshgrid(g, g)
    ok = X ** 2 + Y ** 2 < 1
    X, Y = X[ok], Y[ok]
    P = np.stack([X, Y, np.sqrt(1 - X ** 2 - Y ** 2)], 1)
    d = np.array([0, 0, -1.0])
    r = d - 2 * (P @ d)[:, None] * P
    w = Q - P
    miss = np.linalg.norm(np.cross(w, r), axis=1)            # distance of Q from the ray
    miss[(w * r).sum(1) < 0] = np.inf
    k = np.argmin(miss)
    assert math.hypot(cx - X[k], cy - Y[k]) < 1.5 * px, (cx, cy, X[k], Y[k])


# ------------------------------------------------------------------ refraction
def test_glass_slab_shifts_an_edge_by_t_sin_theta_minus_theta_prime_over_cos_theta_prime():
    theta, ior, thick = math.radians(40.0), 1.5, 1.0
    theta_t = math.asin(math.sin(theta) / ior)
    d_expect = thick * math.sin(theta - theta_t) / math.cos(theta_t)
    S = 10
    top = quad([-S, -S, 0], [S, -S, 0], [S, S, 0], [-S, S, 0])                      # faces +Z
    bottom = quad([-S, -S, -thick], [-S, S, -thick], [S, S, -thick], [S, -S, -thick])  # faces -Z
    em = quad([0, -S, -thick - 1], [S, -S, -thick - 1], [S, S, -thick - 1], [0, S, -thick - 1])
    mats = Materials.make(2, kd=[[0, 0, 0], [0, 0, 0]], transmittance=[[1, 1, 1], [0, 0, 0]],
                          ior=[ior, 1.5], emission=[[0, 0, 0], [1, 1, 1]])
    view = np.array([math.sin(theta), 0, -math.cos(theta)])
    W, H, scale = 64, 8, 4.0
    target = np.array([0, 0, -thick - 1.0])
    cam = ortho(target - 5 * view, target, (0, 1, 0), W, H, scale)

    def lit_width(with_slab):
        parts = [(em[0], em[1], None, 1)]
        if with_slab:
            parts += [(top[0], top[1], None, 0), (bottom[0], bottom[1], None, 0)]
        sc = build(parts, mats, camera=cam)
        img = whitted(sc, samples=64, aa_pattern="GRID", filter="BOX").image[..., 0]
        return img.sum(axis=1).mean() * scale / W          # metres of lit image width

    shift = abs(lit_width(False) - lit_width(True))
    assert shift == pytest.approx(d_expect, abs=0.01), (shift, d_expect)


def test_total_internal_reflection_at_the_critical_angle():
    ior = 1.5
    crit = math.asin(1.0 / ior)
    n = (0.0, 0.0, 1.0)                       # normal on the incident (inside) side
    for th, tir in ((crit - 1e-4, False), (crit + 1e-4, True)):
        d = (math.sin(th), 0.0, -math.cos(th))
        tx, ty, tz, ci, ct, ok = refract(*d, *n, ior)   # leaving glass: eta = ior / 1
        assert ok == (not tir)
        if ok:
            # Snell: sin t = ior sin i, and the refracted ray grazes the surface.
            assert math.hypot(tx, ty) == pytest.approx(ior * math.sin(th), rel=1e-9)
            assert fresnel_dielectric(ci, ct, ior, 1.0) > 0.9
    # Normal incidence: F0 = ((n-1)/(n+1))^2.
    assert fresnel_dielectric(1.0, 1.0, 1.0, ior) == pytest.approx(0.04)


def test_prism_reflects_totally_inside():
    # A ray entering a 45° right-angle prism through a leg meets the hypotenuse at
    # 45° > 41.8°: it is totally reflected (counted) and leaves through the other leg.
    a = 1.0
    v = np.array([[0, -2, 0], [a, -2, 0], [0, -2, a], [0, 2, 0], [a, 2, 0], [0, 2, a]], np.float64)
    t = np.array([[0, 2, 1], [3, 4, 5],                   # end caps
                  [0, 1, 4], [0, 4, 3],                   # leg z = 0
                  [0, 3, 5], [0, 5, 2],                   # leg x = 0
                  [1, 2, 5], [1, 5, 4]], np.int32)        # hypotenuse
    # Wind every face counter-clockwise from outside (the prism is convex).
    fn = np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]])
    out_side = ((v[t].mean(1) - v.mean(0)) * fn).sum(1) > 0
    t = np.where(out_side[:, None], t, t[:, ::-1])
    mats = Materials.make(1, kd=[[0, 0, 0]], transmittance=[[1, 1, 1]], ior=[1.5])
    cam = ortho([0.3, 0, -3], [0.3, 0, 0], (0, 1, 0), 8, 8, 0.4)
    sc = build([(v, t, None, 0)], mats, camera=cam, world=(1, 1, 1))
    out = whitted(sc, cutoff=0.0)
    assert out.stats["total_internal_reflections"] >= 64
    np.testing.assert_allclose(out.image[..., :3], 1.0, rtol=1e-5)   # all light gets out


# ------------------------------------------------------------------ shadows
def test_shadow_rays_at_grazing_angles_leave_no_acne():
    # Point light 2 cm over a tessellated plane: lit points up to 80x farther than
    # the height, shadow rays skimming many triangles, must all see the light.
    h, P, kd = 0.02, 100.0, 0.5
    v, t = grid_plane(24, 4.0)
    mats = Materials.make(1, kd=[[kd] * 3])
    lights = Lights.make(["POINT"], power=[P], position=[[0.0, 0.0, h]])
    W = 48
    cam = ortho([0, 0, 3], [0, 0, 0], (0, 1, 0), W, W, 3.2)
    sc = build([(v, t, None, 0)], mats, lights, cam)
    img = whitted(sc).image[..., 0]
    c = (np.arange(W) + 0.5) / W * 3.2 - 1.6
    X, Y = np.meshgrid(c, -c)
    d2 = X ** 2 + Y ** 2 + h * h
    expect = kd * P / (4 * math.pi ** 2 * d2) * (h / np.sqrt(d2))
    assert np.all(img > 0)                                   # no shadow acne anywhere
    # Near the light the Gaussian filter's tiny jitter (0.03 px span) alone moves 1/d^3.
    far = d2 > 0.15 ** 2
    np.testing.assert_allclose(img[far], expect[far], rtol=6e-3)
    np.testing.assert_allclose(np.median(img[far] / expect[far]), 1.0, rtol=1e-4)


def test_hard_shadow_edge_is_where_the_ray_to_the_light_meets_the_occluder():
    # A wall x = 0, z in [0, 1] and a point light at (-1, 0, 3): the shadow of the
    # wall's top edge falls at x = 1 * 1 / (3 - 1) = 0.5 on the floor.
    fv, ft = grid_plane(8, 4.0)
    wv, wt = quad([0, -3, 0], [0, 3, 0], [0, 3, 1], [0, -3, 1])
    mats = Materials.make(1, kd=[[0.8] * 3])
    lights = Lights.make(["POINT"], power=[1000.0], position=[[-1.0, 0.0, 3.0]])
    W = 64
    cam = ortho([1, 0, 4], [1, 0, 0], (0, 1, 0), W, 4, 2.0)   # x in [0, 2]
    sc = build([(fv, ft, None, 0), (wv, wt, None, 0)], mats, lights, cam)
    img = whitted(sc, samples=16, aa_pattern="GRID", filter="BOX").image[..., 0]
    dark = (img.mean(axis=0) < 1e-6)
    edge = np.argmin(dark) * 2.0 / W                   # first lit column's left side
    assert edge == pytest.approx(0.5, abs=2.0 / W)


# ------------------------------------------------------------------ cut-offs
def hall_of_mirrors(reflectance, W=8):
    a = quad([-5, 1, -5], [5, 1, -5], [5, 1, 5], [-5, 1, 5])
    b = quad([-5, -1, -5], [-5, -1, 5], [5, -1, 5], [5, -1, -5])
    mats = Materials.make(1, kd=[[0, 0, 0]], mirror=[[reflectance] * 3])
    cam = ortho([0, 0, 0], [0, 1, 0], (0, 0, 1), W, W, 1.0)
    return build([(a[0], a[1], None, 0), (b[0], b[1], None, 0)], mats, camera=cam, world=(1, 1, 1))


def test_hall_of_mirrors_counts_rays_cut_at_max_depth():
    depth = 5
    out = whitted(hall_of_mirrors(1.0), max_depth=depth, cutoff=0.0)
    cam_rays = out.stats["camera_rays"]
    assert cam_rays == 64
    assert out.stats["reflection_rays"] == depth * cam_rays
    assert out.stats["rays_cut_depth"] == cam_rays
    assert out.stats["rays_cut_contribution"] == 0
    np.testing.assert_array_equal(out.image[..., :3], 0.0)   # the world is never reached


def test_hall_of_mirrors_cut_by_contribution():
    # Reflectance 0.5: after k bounces the weight is 0.5^k; cut-off 0.01 stops at k = 7.
    out = whitted(hall_of_mirrors(0.5), max_depth=30, cutoff=0.01)
    cam_rays = out.stats["camera_rays"]
    assert out.stats["reflection_rays"] == 6 * cam_rays
    assert out.stats["rays_cut_contribution"] == cam_rays
    assert out.stats["rays_cut_depth"] == 0


# ------------------------------------------------------------------ adaptive AA
def test_adaptive_supersampling_spends_rays_on_edges():
    v, t = quad([-0.5, -0.5, 0], [0.5, -0.5, 0], [0.5, 0.5, 0], [-0.5, 0.5, 0])
    mats = Materials.make(1, kd=[[0, 0, 0]], emission=[[1, 1, 1]])
    W = 16
    cam = ortho([0.13, 0.07, 3], [0.13, 0.07, 0], (0, 1, 0), W, W, 2.0)
    sc = build([(v, t, None, 0)], mats, camera=cam)
    out = whitted(sc, options={"adaptive": True, "adaptive_threshold": 0.1, "adaptive_depth": 3})
    rays = out.passes["AA Rays"][..., 0]
    img = out.image[..., 0]
    edge = (img > 0.02) & (img < 0.98)
    flat = (img == 0.0) | (img == 1.0)
    assert edge.sum() > 0 and flat.sum() > 0
    assert np.all(rays[flat] == 5)
    assert rays[edge].mean() > 3 * rays[flat].mean()
    # Edge pixels estimate the covered fraction: the emitter's total area is 1 m².
    px = 2.0 / W
    assert img.sum() * px * px == pytest.approx(1.0, abs=0.02)
