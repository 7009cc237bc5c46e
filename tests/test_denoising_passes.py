"""PATH's Denoising Albedo / Denoising Normal passes (Cycles' definitions,
kernel/film/denoising_passes.h): written only when asked for
(options["denoising_passes"]); the albedo of the first diffuse-enough hit,
carried through perfect mirrors and glass; the normal there, in Cycles'
camera space (x right, y up, z forward)."""
import numpy as np

from engine.demo import box, look_at, quad
from engine.integrators.path import camera_space
from engine.render import RenderSettings, render
from engine.scene import Camera, Lights, Materials, Scene

LIGHT = dict(position=[(0.0, -1.0, 4.0)], power=[500.0])


def _scene(parts, cam_eye, target, w=12, h=12):
    verts, tris, mat, off = [], [], [], 0
    for (v, t), m in parts:
        verts.append(v)
        tris.append(t + off)
        mat.append(np.full(len(t), m, np.int32))
        off += len(v)
    return verts, tris, mat, Camera(width=w, height=h, matrix=look_at(cam_eye, target, (0, 0, 1)))


def _render(scene, spp=8, **opts):
    return render(scene, RenderSettings(mode="PATH", samples=spp, max_depth=8,
                                        options=dict(denoising_passes=True, **opts)))


def _make(parts, mats, cam_eye, target):
    v, t, m, cam = _scene(parts, cam_eye, target)
    return Scene(vertices=np.concatenate(v), triangles=np.concatenate(t), material=np.concatenate(m),
                 materials=mats, lights=Lights.make(["POINT"], **LIGHT), camera=cam)


FLOOR = quad([-50, -50, 0], [50, -50, 0], [50, 50, 0], [-50, 50, 0])
WALL = quad([-50, 5, -50], [-50, 5, 50], [50, 5, 50], [50, 5, -50])      # faces -y


def test_diffuse_plane_albedo_and_normal():
    c = (0.2, 0.5, 0.8)
    sc = _make([(FLOOR, 0)], Materials.make(1, base_color=[c], specular=[0.0]), (0, -3, 3), (0, 0, 0))
    out = _render(sc)
    alb, nrm = out.passes["Denoising Albedo"], out.passes["Denoising Normal"]
    assert alb.shape == (12, 12, 3) and nrm.shape == (12, 12, 3)
    np.testing.assert_allclose(alb, np.broadcast_to(c, alb.shape), atol=1e-6)
    want = camera_space(sc.camera) @ np.array([0.0, 0.0, 1.0])
    np.testing.assert_allclose(nrm, np.broadcast_to(want, nrm.shape), atol=1e-5)
    # Cycles' camera space: the floor seen from above-front faces the camera (z < 0) and up (y > 0)
    assert want[2] < -0.5 and want[1] > 0.5


def test_through_a_perfect_mirror_the_seen_surface():
    c = (0.7, 0.3, 0.1)
    mats = Materials.make(2, base_color=[(1.0, 1.0, 1.0), c], metallic=[1.0, 0.0],
                          roughness=[0.0, 0.5], specular=[0.5, 0.0])
    sc = _make([(FLOOR, 0), (WALL, 1)], mats, (0, -3, 3), (0, 0, 0))
    out = _render(sc)
    first = out.passes["Albedo"]                     # first-hit base colour: the mirror (white) somewhere
    mirror_px = np.all(np.abs(first - 1.0) < 1e-6, axis=2)
    assert mirror_px.mean() > 0.3
    alb, nrm = out.passes["Denoising Albedo"], out.passes["Denoising Normal"]
    np.testing.assert_allclose(alb, np.broadcast_to(c, alb.shape), atol=1e-5)
    want = camera_space(sc.camera) @ np.array([0.0, -1.0, 0.0])
    np.testing.assert_allclose(nrm, np.broadcast_to(want, nrm.shape), atol=1e-5)


def test_through_clear_glass_the_seen_surface():
    """A clear glass slab (roughness 0, white: its closure albedo is 1) inside a
    closed diffuse box of colour c: wherever the path goes through or off the
    glass it ends on a wall, so the albedo is c (less the rare path cut by the
    bounce limit inside the glass), never the glass."""
    c = (0.3, 0.6, 0.4)
    room = box([-4, -4, -4], [4, 4, 4])
    room = (room[0], room[1][:, ::-1].copy())          # faces inward
    slab = box([-1, -1, -0.2], [1, 1, 0.2])
    mats = Materials.make(2, base_color=[c, (1.0, 1.0, 1.0)], specular=[0.0, 0.5],
                          transmission=[0.0, 1.0], roughness=[0.5, 0.0], ior=[1.5, 1.5])
    sc = _make([(room, 0), (slab, 1)], mats, (0, -0.5, 3), (0, 0, 0))
    sc.lights = Lights.make(["POINT"], position=[(0.0, 0.0, 3.5)], power=[500.0])
    out = _render(sc, spp=16)
    assert np.all(np.abs(out.passes["Albedo"] - 1.0) < 1e-6, axis=2).mean() > 0.5   # glass seen first
    alb = out.passes["Denoising Albedo"]
    ratio = alb / np.asarray(c)
    assert np.all(ratio <= 1.0 + 1e-5)
    assert ratio.mean() > 0.98
    assert np.all(np.isfinite(out.passes["Denoising Normal"]))


def test_not_written_unless_asked():
    sc = _make([(FLOOR, 0)], Materials.make(1, specular=[0.0]), (0, -3, 3), (0, 0, 0))
    out = render(sc, RenderSettings(mode="PATH", samples=2))
    assert "Denoising Albedo" not in out.passes and "Denoising Normal" not in out.passes


def test_other_modes_say_they_do_not_write_them():
    sc = _make([(FLOOR, 0)], Materials.make(1, specular=[0.0]), (0, -3, 3), (0, 0, 0))
    out = render(sc, RenderSettings(mode="PREVIEW", samples=1, options={"denoising_passes": True}))
    assert "Denoising Albedo" not in out.passes
    assert any(s.startswith("denoising passes: PREVIEW does not write them") for s in out.stats["left_out"])
