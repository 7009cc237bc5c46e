"""RADIOSITY / HYBRID under a uniform sky against closed forms (issue 16).

* A spherical cavity (radius 1, the cap above z0 cut away) with Lambert walls
  of albedo ρ under a uniform sky Lw: from any point inside a sphere every
  area element has the form factor dA / 4πR², so the radiosity is uniform and
  the opening (area fraction f of the whole sphere) is seen with form factor f:
  B = ρ (π Lw f + (1 − f) B), the walls' radiance ρ Lw f / (1 − ρ (1 − f)).
* The furnace: an open box of white (ρ = 1) walls in a uniform sky is at the
  sky's radiance everywhere.

The sky reaches a patch through what its stored form factors leave
(emission.sky_complement: 1 − Σ_j F_ij), so the patches' sky and their
exchange agree; PATH is checked against the same closed form by a Z-test.
"""
import math

import numpy as np
import pytest

from engine.demo import look_at, quad, uv_sphere
from engine.render import RenderSettings, render
from engine.scene import Camera, Lights, Materials, Scene

LW = 0.5


def cavity(rho, k=9, seg=64, rings=32):
    """(scene, f): the sphere with the triangles above ring k removed, wound inward; f the
    removed share of the faceted sphere's area; a camera inside looks down."""
    v, t, _ = uv_sphere([0, 0, 0], 1.0, seg, rings)
    v = np.asarray(v, np.float64)
    c = v[t].mean(axis=1)
    fn = np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]])
    area = 0.5 * np.linalg.norm(fn, axis=1)
    keep = c[:, 2] < math.cos(k * math.pi / rings)
    t = np.where(((fn * c).sum(axis=1) > 0)[:, None], t[:, ::-1], t)
    f = area[~keep].sum() / area.sum()
    t = t[keep]
    mats = Materials.make(1, kd=[[rho] * 3], specular=[0.0], roughness=[1.0])
    cam = Camera(width=16, height=16, matrix=look_at([0, 0.01, 0.2], [0, 0, -1]), lens_mm=35,
                 clip_start=0.01, clip_end=100)
    sc = Scene(vertices=v.astype(np.float32), triangles=t.astype(np.int32),
               material=np.zeros(len(t), np.int32), materials=mats, lights=Lights.empty(), camera=cam,
               world=np.full(3, LW, np.float32))
    return sc, f


def closed_form(rho, f):
    return rho * LW * f / (1 - rho * (1 - f))


def open_box():
    """A unit box without its lid, white walls wound inward; a camera above looks in."""
    a, h = 0.5, 1.0
    parts = [quad([-a, -a, 0], [a, -a, 0], [a, a, 0], [-a, a, 0]),
             quad([-a, -a, 0], [-a, a, 0], [-a, a, h], [-a, -a, h]),
             quad([a, -a, 0], [a, -a, h], [a, a, h], [a, a, 0]),
             quad([-a, -a, 0], [-a, -a, h], [a, -a, h], [a, -a, 0]),
             quad([-a, a, 0], [a, a, 0], [a, a, h], [-a, a, h])]
    V, T, nv = [], [], 0
    for v, t in parts:
        v = np.asarray(v, np.float64)
        n = np.cross(v[t[0, 1]] - v[t[0, 0]], v[t[0, 2]] - v[t[0, 0]])
        inward = np.dot(n, np.array([0, 0, h / 2]) - v.mean(axis=0)) > 0
        V.append(v)
        T.append((t if inward else t[:, ::-1]) + nv)
        nv += len(v)
    t = np.concatenate(T).astype(np.int32)
    mats = Materials.make(1, kd=[[1.0] * 3], specular=[0.0], roughness=[1.0])
    cam = Camera(width=16, height=16, matrix=look_at([0, -0.01, 2.2], [0, 0, 0]), lens_mm=50,
                 clip_start=0.05, clip_end=100)
    return Scene(vertices=np.concatenate(V).astype(np.float32), triangles=t,
                 material=np.zeros(len(t), np.int32), materials=mats, lights=Lights.empty(),
                 camera=cam, world=np.full(3, LW, np.float32))


@pytest.mark.parametrize("mode", ["RADIOSITY", "HYBRID"])
@pytest.mark.parametrize("rho", [0.6, 0.95])
def test_sphere_cavity_under_a_uniform_sky_is_the_closed_form(mode, rho):
    sc, f = cavity(rho)
    assert 0.17 < f < 0.2
    out = render(sc, RenderSettings(mode=mode, samples=4, max_depth=64, options={"patch_size": 0.1}))
    img = out.image[..., :3] / closed_form(rho, f)
    assert img.mean() == pytest.approx(1.0, abs=0.01)
    assert np.abs(img - 1).max() < 0.01, (img.min(), img.max())
    assert out.stats["radiosity"]["sky"].startswith("1 - form-factor row sum")


def test_sphere_cavity_path_agrees_with_the_closed_form():
    sc, f = cavity(0.6)
    out = render(sc, RenderSettings(mode="PATH", samples=64, max_depth=64, seed=2))
    img, var = out.image[..., 0], out.passes["Variance"][..., 0]
    z = (img.mean() - closed_form(0.6, f)) / math.sqrt(var.mean() / img.size)
    assert abs(z) < 4.0, (img.mean() / closed_form(0.6, f), z)


@pytest.mark.parametrize("mode", ["RADIOSITY", "HYBRID"])
def test_white_open_box_is_at_the_sky_radiance(mode):
    # the furnace: with rho = 1 every wall is at Lw (the escape rays alone gave 0.972 Lw
    # on average here, 0.918 at worst, before the sky was the row sums' complement)
    out = render(open_box(), RenderSettings(mode=mode, samples=4, max_depth=64, options={"patch_size": 0.1}))
    np.testing.assert_allclose(out.image[..., :3], LW, rtol=0.01)
