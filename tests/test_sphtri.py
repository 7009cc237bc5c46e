"""Spherical-triangle sampling (engine/sphtri.py, Arvo 1995): the solid angle against
an independent quadrature, samples inside the triangle and uniform in solid angle
(chi-square over sub-triangles), the strategy rule, degenerate input."""
import math

import numpy as np
import pytest
from scipy import stats

from engine import sphtri as S


def _ray_hits(p, tri, d):
    """Möller–Trumbore: does the ray p + t d (t > 0) cross the triangle?"""
    a, b, c = tri
    e1, e2 = b - a, c - a
    h = np.cross(d, e2)
    det = e1 @ h
    if abs(det) < 1e-14:
        return False
    s = p - a
    u = (s @ h) / det
    q = np.cross(s, e1)
    v = (d @ q) / det
    t = (e2 @ q) / det
    return u >= -1e-9 and v >= -1e-9 and u + v <= 1 + 1e-9 and t > 0


TRIS = [np.array([[0.0, 0, 1], [1, 0, 1], [0, 1, 1]]),               # near, above
        np.array([[-3.0, -1, 0.05], [3, -1, 0.05], [0, 4, 0.05]]),      # huge and grazing
        np.array([[10.0, 10, 10], [10.1, 10, 10], [10, 10.1, 10.05]])]  # small and far


@pytest.mark.parametrize("k", range(len(TRIS)))
def test_solid_angle_matches_a_quadrature(k):
    tri = TRIS[k]
    p = np.zeros(3)
    # independent: integrate over the triangle's area, dA cos / r²
    n = np.cross(tri[1] - tri[0], tri[2] - tri[0])
    A = np.linalg.norm(n) / 2
    n /= np.linalg.norm(n)
    m = 600
    u, v = np.meshgrid((np.arange(m) + 0.5) / m, (np.arange(m) + 0.5) / m)
    keep = u + v < 1
    pts = tri[0] + u[keep, None] * (tri[1] - tri[0]) + v[keep, None] * (tri[2] - tri[0])
    r = pts - p
    d2 = (r * r).sum(1)
    om = np.sum(np.abs(r @ n) / d2 ** 1.5) * A / keep.sum()
    got = S.solid_angle(*p, *tri.ravel())
    assert got == pytest.approx(om, rel=2e-3)


@pytest.mark.parametrize("k", range(len(TRIS)))
def test_samples_are_inside_and_uniform_in_solid_angle(k):
    tri = TRIS[k]
    p = np.zeros(3)
    rng = np.random.default_rng(k)
    om = S.solid_angle(*p, *tri.ravel())
    # split the triangle at its centroid into three: each sub-triangle's share is its solid angle
    g = tri.mean(0)
    subs = [np.array([tri[0], tri[1], g]), np.array([tri[1], tri[2], g]), np.array([tri[2], tri[0], g])]
    share = np.array([S.solid_angle(*p, *s.ravel()) for s in subs]) / om
    assert share.sum() == pytest.approx(1.0, rel=1e-6)
    counts = np.zeros(3)
    N = 6000
    for u1, u2 in rng.random((N, 2)):
        x, y, z, a = S.sample(*p, *tri.ravel(), u1, u2)
        assert a == pytest.approx(om, rel=1e-6)
        d = np.array([x, y, z])
        assert abs(np.linalg.norm(d) - 1) < 1e-9
        assert _ray_hits(p, tri, d)
        hit = [j for j, s in enumerate(subs) if _ray_hits(p, s, d)]
        counts[hit[0]] += 1
    chi = stats.chisquare(counts, share * N)
    assert chi.pvalue > 1e-4, (counts, share * N)


def test_strategy_rule_and_degenerate_triangles():
    p = (0.0, 0.0, 0.0)
    assert S.use_solid_angle(*p, *TRIS[0].ravel())             # 1 m edges, plane 1 m away: close call
    assert S.use_solid_angle(*p, *TRIS[1].ravel())             # 6 m edge 5 cm above p
    assert not S.use_solid_angle(*p, *TRIS[2].ravel())         # small and far: area sampling
    line = np.array([[0.0, 0, 1], [1, 0, 1], [2, 0, 1]])
    assert not S.use_solid_angle(*p, *line.ravel())
    assert S.sample(*p, *line.ravel(), 0.3, 0.6)[3] == 0.0
    at_vertex = TRIS[0].copy()
    assert S.sample(*at_vertex[0], *at_vertex.ravel(), 0.3, 0.6)[3] == 0.0
    for u in (0.0, 1.0 - 1e-12):
        x, y, z, a = S.sample(*p, *TRIS[1].ravel(), u, u)
        assert np.isfinite([x, y, z, a]).all() and a > 0


# ---------------------------------------------------------------- PATH's NEE
def _near_lamp_scene(h=0.05, half=1.0, le=5.0):
    """A Lambert floor (0.5) with a 2 m emissive square h above it; an orthographic camera
    between them looks down at a 0.2 m patch under the lamp's centre."""
    from engine.demo import look_at, quad
    from engine.scene import CAMERA_ORTHO, Camera, Lights, Materials, Scene
    fv, ft = quad([-5, -5, 0], [5, -5, 0], [5, 5, 0], [-5, 5, 0])
    lv, lt = quad([-half, -half, h], [-half, half, h], [half, half, h], [half, -half, h])   # faces down
    v = np.concatenate([fv, lv]).astype(np.float32)
    t = np.concatenate([ft, lt + 4]).astype(np.int32)
    mats = Materials.make(2, kd=[[.5, .5, .5], [0, 0, 0]], specular=[0, 0], roughness=[1, 1],
                          emission=[[0, 0, 0], [le] * 3])
    cam = Camera(width=6, height=6, kind=CAMERA_ORTHO, ortho_scale=0.2,
                 matrix=look_at([0, 0, h / 2], [0, 0, 0], up=(0, 1, 0)), clip_start=0.0, clip_end=10.0)
    return Scene(vertices=v, triangles=t, material=np.array([0, 0, 1, 1], np.int32), materials=mats,
                 lights=Lights.empty(), camera=cam)


def _corner_ff(a, b, h):
    """Form factor from a point to a parallel a x b rectangle at height h with a corner straight
    above it (Howell B-3); odd in a and b, so signed extents superpose for any point."""
    A, B = a / h, b / h
    return (A / math.sqrt(1 + A * A) * math.atan(B / math.sqrt(1 + A * A))
            + B / math.sqrt(1 + B * B) * math.atan(A / math.sqrt(1 + B * B))) / (2 * math.pi)


def _square_ff(half, h, x=0.0, y=0.0):
    """Form factor from floor point (x, y) to the 2half x 2half square centred above the origin."""
    return sum(_corner_ff(half + sx * x, half + sy * y, h) for sx in (-1, 1) for sy in (-1, 1))


def _patch_ff(half, h, n=6, scale=0.2):
    """The form factor averaged over the camera's n x n pixel centres."""
    c = (np.arange(n) + 0.5) / n * scale - scale / 2
    return float(np.mean([_square_ff(half, h, x, y) for x in c for y in c]))


def _area_sampling_std(h, half, n=400_000):
    """Relative std of one area-sampled NEE estimate (q uniform on the square) at the floor
    point under the centre: Y = cos θ_f cos θ_l A / (π d²), numpy, for comparison."""
    rng = np.random.default_rng(0)
    q = rng.uniform(-half, half, (n, 2))
    d2 = (q ** 2).sum(axis=1) + h * h
    y = (h * h / d2) * (2 * half) ** 2 / (math.pi * d2)
    return y.std() / y.mean()


@pytest.mark.parametrize("mis", ["mis", "light", "bsdf"])
def test_path_direct_light_of_a_near_large_emitter_is_the_form_factor(mis):
    from engine.render import RenderSettings, render
    h, half, le, spp = 0.05, 1.0, 5.0, 128
    sc = _near_lamp_scene(h, half, le)
    out = render(sc, RenderSettings(mode="PATH", samples=spp, max_depth=0, seed=7, options={"mis": mis}))
    img, var = out.image[..., 0], out.passes["Variance"][..., 0]
    want = 0.5 * le * _patch_ff(half, h)           # ρ/π · π Le F over the pixel centres
    z = (img.mean() - want) / math.sqrt(var.mean() / img.size)
    assert abs(z) < 4.0, (mis, img.mean() / want, z)
    assert img.mean() == pytest.approx(want, rel=0.02)
    if mis == "light":
        # NEE alone, uniform in the solid angle: one sample's relative std is that of the
        # floor's cosine (measured 0.85); by area it would be ~13 (1/d² spikes under the lamp)
        rel = math.sqrt(var.mean() * spp) / want
        assert rel < 1.0 and rel < 0.1 * _area_sampling_std(h, half), rel
