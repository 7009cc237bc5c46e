"""LOCAL mode: exact pixel values against analytic answers, the shading
techniques' defining properties, extremes, and Cycles' direct light."""
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from engine import render
from engine.render import RenderSettings
from engine.scene import Camera, Lights, Materials, Scene, CAMERA_ORTHO, CAMERA_PERSP

RES = 16
HALF = 2.0            # ortho_scale / 2: pixel centres span [-2, 2]
KA = np.array([0.2, 0.1, 0.05])
KD = np.array([0.5, 0.6, 0.7])
KS = np.array([0.3, 0.25, 0.2])
NEXP = 20.0
WORLD = np.array([0.1, 0.2, 0.3])


def cam_matrix(z=5.0):
    m = np.eye(4)
    m[2, 3] = z
    return m


def triangle_scene(lights, *, kd=KD, ka=KA, ks=KS, n=NEXP, world=WORLD, res=RES, kind=CAMERA_ORTHO,
                   verts=None, lens=50.0):
    """One large CCW triangle in z = 0 seen from above (camera at z = 5)."""
    v = np.array([[-20, -20, 0], [20, -20, 0], [0, 20, 0]], np.float32) if verts is None else verts
    mats = Materials.make(kd=[kd], ka=[ka], ks=[ks], n=[n])
    cam = Camera(width=res, height=res, kind=kind, matrix=cam_matrix(), ortho_scale=2 * HALF,
                 lens_mm=lens, clip_start=0.01, clip_end=100)
    return Scene(vertices=v, triangles=np.array([[0, 1, 2]], np.int32), materials=mats,
                 lights=lights, camera=cam, world=np.asarray(world, np.float32))


def settings(**kw):
    base = dict(mode="LOCAL", samples=1, filter="GAUSSIAN", filter_width=0.01)
    base.update(kw)
    return RenderSettings(**base)


def sample_positions(res=RES, seed=0, width=0.01):
    """Raster positions (fx, fy) (res, res) of sample 0 of every pixel, exactly as
    the kernels draw them (engine.sampling streams through the GAUSSIAN filter table)."""
    from engine.film import filter_table
    from engine.sampling import DIM_FILTER_X, DIM_FILTER_Y, rand_block
    table = filter_table("GAUSSIAN", width)
    pix = np.arange(res * res, dtype=np.int64)
    off = [np.interp(rand_block(seed, pix, 0, dim) * (len(table) - 1), np.arange(len(table)), table)
           for dim in (DIM_FILTER_X, DIM_FILTER_Y)]
    ys, xs = np.divmod(pix, res)
    return (xs + 0.5 + off[0]).reshape(res, res), (ys + 0.5 + off[1]).reshape(res, res)


def pixel_points(res=RES):
    """World points (res, res, 3) that sample 0 of each pixel hits on z = 0 with
    the ortho camera (rows top first): pixel centres up to the 0.01 px filter jitter."""
    fx, fy = sample_positions(res)
    X = -HALF + 2 * HALF * fx / res
    Y = HALF - 2 * HALF * fy / res
    return np.stack([X, Y, np.zeros_like(X)], -1)


def expected(P, Ii, L, N=np.array([0, 0, 1.0]), V=np.array([0, 0, 1.0]), model="PHONG",
             ka=KA, kd=KD, ks=KS, n=NEXP, ia=np.zeros(3)):
    """The seed's formulas in plain numpy: P, Ii (..., 3), L unit (..., 3)."""
    V = np.broadcast_to(V, P.shape)
    ln = np.sum(L * N, -1)
    lit = ln > 0
    if model == "PHONG":
        R = 2 * ln[..., None] * N - L
        c = np.sum(R * V, -1)
    else:
        H = L + V
        H = H / np.linalg.norm(H, axis=-1, keepdims=True)
        c = np.sum(H * N, -1)
    spec = np.where(lit, np.clip(c, 0, 1) ** n, 0)
    diff = np.where(lit, ln, 0)
    return ka * ia + Ii * (kd * diff[..., None] + ks * spec[..., None])


def point_incident(P, pos, power, color):
    w = pos - P
    d2 = np.sum(w * w, -1)
    return color * power / (4 * np.pi ** 2 * d2)[..., None], w / np.sqrt(d2)[..., None]


def spot_incident(P, pos, power, color, size, blend):
    Ii, L = point_incident(P, pos, power, color)
    cos_a = -L[..., 2]            # the spot points down -Z (identity matrix): alpha vs -Z of (P - pos)
    cos_a = np.sum(-L * np.array([0, 0, -1.0]), -1)
    ch = np.cos(size / 2)
    f = np.clip((cos_a - ch) / ((1 - ch) * blend), 0, 1)
    return Ii * (3 * f * f - 2 * f ** 3)[..., None], L


def sun_matrix(direction):
    """A rotation whose local -Z is ``direction``."""
    d = np.asarray(direction, float)
    d /= np.linalg.norm(d)
    z = -d
    x = np.cross([0, 1, 0], z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2] = x, y, z
    return m


PROBES = [(0, 0), (3, 12), (8, 8), (7, 9), (15, 15), (12, 2), (5, 6)]


def check(img, exp, probes=PROBES, rtol=2e-5, atol=1e-6):
    """Values at the probed pixels (float32 film and hit points: rtol ~ 1e-5)."""
    for y, x in probes:
        np.testing.assert_allclose(img[y, x, :3], exp[y, x], rtol=rtol, atol=atol,
                                   err_msg=f"pixel (row {y}, col {x})")


@pytest.mark.parametrize("model", ["PHONG", "BLINN_PHONG"])
@pytest.mark.parametrize("shading", ["PHONG", "AUTO"])
def test_point_light_exact(model, shading):
    pos = np.array([0.3, -0.2, 2.0])
    col = np.array([1.0, 0.5, 0.25])
    sc = triangle_scene(Lights.make(["POINT"], power=[1000.0], position=[pos], color=[col]))
    out = render(sc, settings(model=model, shading=shading))
    P = pixel_points()
    Ii, L = point_incident(P, pos, 1000.0, col)
    check(out.image, expected(P, Ii, L, model=model, ia=WORLD))
    assert out.stats["local"]["lights_evaluated"] == RES * RES
    assert out.stats["local"]["shadow_rays"] == 0


@pytest.mark.parametrize("model", ["PHONG", "BLINN_PHONG"])
def test_point_light_perspective_view_vector(model):
    """Perspective camera: V is the direction to the eye, different per pixel."""
    pos = np.array([0.5, 0.4, 1.5])
    sc = triangle_scene(Lights.make(["POINT"], power=[500.0], position=[pos]), kind=CAMERA_PERSP,
                        lens=30.0)
    out = render(sc, settings(model=model, shading="PHONG"))
    from engine.camera import generate_rays, pack_camera
    fx, fy = sample_positions()
    n = RES * RES
    o, d, _, _ = generate_rays(pack_camera(sc.camera), fx.ravel(), fy.ravel(), np.zeros(n), np.zeros(n))
    P = (o - d * (o[:, 2:3] / d[:, 2:3])).reshape(RES, RES, 3)
    V = -d.reshape(RES, RES, 3)
    Ii, L = point_incident(P, pos, 500.0, np.ones(3))
    check(out.image, expected(P, Ii, L, V=V, model=model, ia=WORLD))


@pytest.mark.parametrize("model", ["PHONG", "BLINN_PHONG"])
def test_spot_light_exact(model):
    pos = np.array([0.2, 0.1, 3.0])
    size, blend = np.radians(50.0), 0.4
    sc = triangle_scene(Lights.make(["SPOT"], power=[2000.0], position=[pos], spot_size=[size],
                                    spot_blend=[blend]), world=(0, 0, 0))
    out = render(sc, settings(model=model, shading="PHONG"))
    P = pixel_points()
    Ii, L = spot_incident(P, pos, 2000.0, np.ones(3), size, blend)
    exp = expected(P, Ii, L, model=model)
    # probes inside the cone, on the smooth edge and outside it
    assert exp[8, 8].min() > 0 and exp[0, 0].max() == 0
    edge = [(y, x) for y in range(RES) for x in range(RES) if 0 < exp[y, x, 0] < 0.5 * exp[8, 8, 0]]
    assert edge, "no probe on the smooth edge"
    check(out.image, exp, [p for p in PROBES if p not in edge])
    # on the steep smooth edge float32 hit points (~1e-6 m on this 40 m face) matter
    check(out.image, exp, edge[:5], rtol=1e-3)


@pytest.mark.parametrize("model", ["PHONG", "BLINN_PHONG"])
def test_sun_exact(model):
    d = np.array([-0.3, 0.2, -1.0])
    sc = triangle_scene(Lights.make(["SUN"], power=[3.0], matrix=[sun_matrix(d)], color=[(1, 0.9, 0.8)]))
    out = render(sc, settings(model=model, shading="PHONG"))
    P = pixel_points()
    L = np.broadcast_to(-d / np.linalg.norm(d), P.shape)
    Ii = np.broadcast_to(np.array([1, 0.9, 0.8]) * 3.0 / np.pi, P.shape)
    check(out.image, expected(P, Ii, L, model=model, ia=WORLD))


def test_ambient_only_exact():
    """AMBIENT lights add to the world: Ia = world + colour x power."""
    sc = triangle_scene(Lights.make(["AMBIENT"], power=[0.5], color=[(1, 0.5, 2)]))
    out = render(sc, settings(shading="PHONG"))
    ia = WORLD + 0.5 * np.array([1, 0.5, 2])
    np.testing.assert_allclose(out.image[..., :3], np.broadcast_to(KA * ia, (RES, RES, 3)), rtol=1e-6)
    assert out.stats["local"]["lights"] == 0


def test_flat_constant_and_at_centroid():
    pos = np.array([0.3, -0.2, 2.0])
    sc = triangle_scene(Lights.make(["POINT"], power=[1000.0], position=[pos]))
    out = render(sc, settings(shading="FLAT"))
    img = out.image[..., :3]
    assert np.ptp(img.reshape(-1, 3), axis=0).max() == 0.0
    c = np.array([[0.0, -20.0 / 3.0, 0.0]])
    Ii, L = point_incident(c, pos, 1000.0, np.ones(3))
    V = np.array([0, 0, 1.0])          # ortho: V is the view axis
    np.testing.assert_allclose(img[0, 0], expected(c, Ii, L, V=V, ia=WORLD)[0], rtol=1e-5)
    # at a chosen vertex instead
    out = render(sc, settings(shading="FLAT", options={"flat_at": 2}))
    c = np.array([[0.0, 20.0, 0.0]])
    Ii, L = point_incident(c, pos, 1000.0, np.ones(3))
    np.testing.assert_allclose(out.image[5, 5, :3], expected(c, Ii, L, ia=WORLD)[0], rtol=1e-5)


def test_gouraud_exact_and_linear():
    """Gouraud = the model at the vertices, interpolated linearly by barycentrics."""
    pos = np.array([0.3, -0.2, 2.0])
    verts = np.array([[-2.5, -2.5, 0], [3, -2, 0], [-1, 3, 0]], np.float32)
    sc = triangle_scene(Lights.make(["POINT"], power=[1000.0], position=[pos]), verts=verts,
                        world=(0, 0, 0))
    out = render(sc, settings(shading="GOURAUD"))
    vc = expected(verts.astype(float), *point_incident(verts.astype(float), pos, 1000.0, np.ones(3)))
    from engine.shading import barycentric
    P = pixel_points()
    w, u, v = barycentric(P, *verts.astype(float))
    inside = (w > 0.02) & (u > 0.02) & (v > 0.02)
    exp = w[..., None] * vc[0] + u[..., None] * vc[1] + v[..., None] * vc[2]
    img = out.image[..., :3]
    np.testing.assert_allclose(img[inside], exp[inside], rtol=1e-4, atol=1e-6)
    # along a line inside the face: second differences vanish
    row = img[8, 4:12, 0].astype(np.float64)
    assert inside[8, 4:12].all()
    assert np.abs(np.diff(row, 2)).max() < 1e-4 * np.abs(row).max()
    # while Phong shading of the same face is not linear (the point light's falloff)
    rowp = render(sc, settings(shading="PHONG")).image[8, 4:12, 0].astype(np.float64)
    assert np.abs(np.diff(rowp, 2)).max() > 1e-2 * np.abs(rowp).max()


def test_spot_missed_by_gouraud_caught_by_phong():
    """The classic failure: a spot falling inside one large triangle."""
    lt = Lights.make(["SPOT"], power=[1000.0], position=[(0.0, 0.0, 2.0)],
                     spot_size=[np.radians(30.0)], spot_blend=[0.1])
    sc = triangle_scene(lt, world=(0, 0, 0), ka=(0, 0, 0))
    centre = (RES // 2, RES // 2)
    g = render(sc, settings(shading="GOURAUD")).image[centre][:3]
    p = render(sc, settings(shading="PHONG")).image[centre][:3]
    assert g.max() < 1e-6                     # the vertices lie outside the cone: no light at all
    assert p.min() > 1.0                      # ~ kd * 1000 / (4 pi^2 4) ~ 3 in the spot
    assert p.min() > 1e5 * max(g.max(), 1e-12)


def test_shading_normal_pass_unit_and_flat_normals():
    """Phong-shaded normals (interpolated, renormalised) have unit length."""
    from engine.demo import uv_sphere
    v, t, n = uv_sphere((0, 0, 0), 1.5, 24, 12)
    mats = Materials.make(kd=[(0.8, 0.8, 0.8)])
    cam = Camera(width=24, height=24, kind=CAMERA_ORTHO, matrix=cam_matrix(), ortho_scale=4.0)
    sc = Scene(vertices=v.astype(np.float32), triangles=t, normals=n[t].astype(np.float32),
               smooth=np.ones(len(t), bool), materials=mats,
               lights=Lights.make(["POINT"], position=[(1, 1, 3)]), camera=cam)
    out = render(sc, settings(shading="PHONG", options={"film_transparent": True}))  # alpha: coverage
    sn = out.passes["Shading Normal"]
    hit = out.image[..., 3] > 0
    assert hit.sum() > 100
    np.testing.assert_allclose(np.linalg.norm(sn[hit], axis=-1), 1.0, atol=1e-5)
    assert (sn[hit][:, 2] > 0).all()          # facing the camera
    # smooth normals really vary within faces: compare with the flat technique
    fl = render(sc, settings(shading="FLAT")).passes["Shading Normal"]
    assert np.abs(fl[hit] - sn[hit]).max() > 1e-3
    assert not out.stats.get("warnings") or all("wound" not in w for w in out.stats["warnings"])


def test_back_face_is_shaded_from_the_viewer_side():
    """A clockwise (seen from the camera) triangle still shows the lit side."""
    pos = np.array([0.3, -0.2, 2.0])
    verts = np.array([[-20, -20, 0], [0, 20, 0], [20, -20, 0]], np.float32)
    sc = triangle_scene(Lights.make(["POINT"], power=[1000.0], position=[pos]), verts=verts)
    out = render(sc, settings(shading="PHONG"))
    P = pixel_points()
    check(out.image, expected(P, *point_incident(P, pos, 1000.0, np.ones(3)), ia=WORLD))


# ------------------------------------------------------------------ extremes
@pytest.mark.parametrize("model", ["PHONG", "BLINN_PHONG"])
def test_extreme_exponents(model):
    pos = np.array([0.0, 0.0, 2.0])
    lt = Lights.make(["POINT"], power=[1000.0], position=[pos])
    P = pixel_points()
    Ii, L = point_incident(P, pos, 1000.0, np.ones(3))
    for n in (0.0, 1e6):
        sc = triangle_scene(lt, n=n, world=(0, 0, 0))
        img = render(sc, settings(model=model)).image[..., :3]
        assert np.isfinite(img).all() and img.min() >= 0
        check(img, expected(P, Ii, L, model=model, n=n), rtol=1e-4)
    # n = 0: the specular term is ks * Ii everywhere the light is in front
    sc = triangle_scene(lt, n=0.0, world=(0, 0, 0), kd=(0, 0, 0))
    img = render(sc, settings(model=model)).image[..., :3]
    np.testing.assert_allclose(img, KS * Ii, rtol=2e-5)
    # n = 1e6: the highlight shrinks to the mirror direction (beneath the light,
    # between pixel centres here) -> no pixel centre keeps any specular light
    sc = triangle_scene(lt, n=1e6, world=(0, 0, 0), kd=(0, 0, 0))
    img = render(sc, settings(model=model)).image[..., :3]
    assert img.max() < 1e-12
    sc = triangle_scene(lt, n=1e3, world=(0, 0, 0), kd=(0, 0, 0))
    img3 = render(sc, settings(model=model)).image[..., 0]
    sc = triangle_scene(lt, n=10.0, world=(0, 0, 0), kd=(0, 0, 0))
    img1 = render(sc, settings(model=model)).image[..., 0]
    lit = lambda im: (im > 0.01 * im.max()).sum()
    assert lit(img3) < lit(img1)


def test_light_behind_surface_contributes_nothing():
    lt = Lights.make(["POINT", "SUN"], power=[1000.0, 5.0], position=[(0.3, 0.1, -1.0), (0, 0, 0)])
    lt.matrix[1] = sun_matrix([0.2, 0.1, 1.0])       # shining upwards, from below the plane
    sc = triangle_scene(lt, world=(0, 0, 0))
    for sh in ("PHONG", "GOURAUD", "FLAT"):
        for model in ("PHONG", "BLINN_PHONG"):
            img = render(sc, settings(shading=sh, model=model)).image[..., :3]
            assert img.min() == 0.0 and img.max() == 0.0, (sh, model)


def test_spot_cutoff_extremes():
    P = pixel_points()
    pos = np.array([0.0, 0.0, 1.0])
    for size, lit_everywhere in ((0.0, False), (np.pi, True)):
        lt = Lights.make(["SPOT"], power=[1000.0], position=[pos], spot_size=[size], spot_blend=[0.0])
        img = render(triangle_scene(lt, world=(0, 0, 0)), settings()).image[..., :3]
        assert np.isfinite(img).all() and img.min() >= 0
        if lit_everywhere:      # 180 deg: the whole half space below the light, like a point light
            Ii, L = point_incident(P, pos, 1000.0, np.ones(3))
            check(img, expected(P, Ii, L))
        else:
            assert img.max() == 0.0
    # blend 1 with size 180 deg is a smooth fall-off to zero at the horizon
    lt = Lights.make(["SPOT"], power=[1000.0], position=[pos], spot_size=[np.pi], spot_blend=[1.0])
    img = render(triangle_scene(lt, world=(0, 0, 0)), settings()).image[..., :3]
    assert np.isfinite(img).all() and img[8, 8, 0] > img[0, 0, 0] > 0


def test_zero_ambient_and_zero_power():
    lt = Lights.make(["POINT", "SPOT", "SUN", "AMBIENT"], power=[0.0, 0.0, 0.0, 0.0],
                     position=[(0, 0, 2)] * 4)
    img = render(triangle_scene(lt, world=(0, 0, 0)), settings()).image
    assert img[..., :3].max() == 0.0 and (img[..., 3] == 1).all()
    img = render(triangle_scene(Lights.empty(), world=(0, 0, 0)), settings()).image
    assert img[..., :3].max() == 0.0


def test_shadows_option_and_left_out():
    """settings.shadows casts shadows from an occluder; without it LOCAL says it left them out."""
    pos = np.array([0.0, 0.0, 3.0])
    verts = np.array([[-20, -20, 0], [20, -20, 0], [0, 20, 0],
                      [-0.5, -0.5, 1.5], [0.5, -0.5, 1.5], [0, 0.5, 1.5]], np.float32)
    mats = Materials.make(kd=[(0.8, 0.8, 0.8)])
    # the camera looks at the floor from the side so the occluder does not hide the shadow
    from engine.demo import look_at
    cam = Camera(width=32, height=32, matrix=look_at([0, -6, 6], [0, 0, 0]), lens_mm=35)
    sc = Scene(vertices=verts, triangles=np.array([[0, 1, 2], [3, 5, 4]], np.int32), materials=mats,
               lights=Lights.make(["POINT"], position=[pos]), camera=cam)
    a = render(sc, settings())
    b = render(sc, settings(shadows=True))
    assert any(s.startswith("shadows") for s in a.stats["left_out"])
    assert not any(s.startswith("shadows") for s in b.stats["left_out"])
    assert b.stats["local"]["shadow_rays"] > 0
    assert (b.image[..., :3] <= a.image[..., :3] + 1e-6).all()
    darker = (a.image[..., 0] - b.image[..., 0]) > 0.5 * a.image[..., 0]
    assert darker.sum() > 5        # the occluder's shadow on the floor


def test_normalize_coefficients_option():
    sc = triangle_scene(Lights.make(["AMBIENT"], power=[1.0]), world=(0, 0, 0),
                        ka=(0.5, 0.5, 0.0), kd=(0.5, 1.5, 0.0), ks=(1.0, 0.0, 0.0))
    img = render(sc, settings(options={"normalize_coefficients": True})).image[..., :3]
    np.testing.assert_allclose(img[0, 0], [0.25, 0.25, 0.0], rtol=1e-6)


# ------------------------------------------------------------ versus Cycles
def test_lambert_point_light_analytic_cycles_value():
    """CYCLES.md's check: P = 1000 W at height 2 over albedo 0.8 -> 5.066 directly below."""
    lt = Lights.make(["POINT"], power=[1000.0], position=[(0.0, 0.0, 2.0)])
    sc = triangle_scene(lt, kd=(0.8, 0.8, 0.8), ka=(0, 0, 0), ks=(0, 0, 0), world=(0, 0, 0), res=15)
    img = render(sc, settings(shading="AUTO", shadows=True)).image
    np.testing.assert_allclose(img[7, 7, :3], 0.8 / np.pi * 1000 / (4 * np.pi * 4), rtol=1e-5)
    np.testing.assert_allclose(img[7, 7, 0], 5.066, atol=5e-4)


CYCLES_SCRIPT = textwrap.dedent("""
    import sys, numpy as np, bpy
    out, W = sys.argv[1], int(sys.argv[2])
    bpy.ops.wm.read_factory_settings(use_empty=True)
    sc = bpy.context.scene
    me = bpy.data.meshes.new("plane")
    me.from_pydata([(-20, -20, 0), (20, -20, 0), (0, 20, 0)], [], [(0, 1, 2)])
    ob = bpy.data.objects.new("plane", me); sc.collection.objects.link(ob)
    mat = bpy.data.materials.new("m")
    mat.use_nodes = True
    nt = mat.node_tree; nt.nodes.clear()
    d = nt.nodes.new("ShaderNodeBsdfDiffuse")
    d.inputs["Color"].default_value = (0.8, 0.6, 0.4, 1); d.inputs["Roughness"].default_value = 0
    o = nt.nodes.new("ShaderNodeOutputMaterial"); nt.links.new(d.outputs[0], o.inputs[0])
    me.materials.append(mat)
    ld = bpy.data.lights.new("pt", "POINT"); ld.energy = 1000.0; ld.shadow_soft_size = 0.0
    lo = bpy.data.objects.new("pt", ld); lo.location = (0.3, -0.2, 2.0); sc.collection.objects.link(lo)
    sd = bpy.data.lights.new("spot", "SPOT"); sd.energy = 800.0; sd.shadow_soft_size = 0.0
    sd.spot_size = 0.8; sd.spot_blend = 0.3
    so = bpy.data.objects.new("spot", sd); so.location = (-1.0, 0.5, 1.5); sc.collection.objects.link(so)
    cd = bpy.data.cameras.new("cam"); cd.type = "ORTHO"; cd.ortho_scale = 4.0
    co = bpy.data.objects.new("cam", cd); co.location = (0, 0, 5); sc.collection.objects.link(co)
    sc.camera = co
    r = sc.render; r.engine = "CYCLES"; r.resolution_x = r.resolution_y = W
    r.resolution_percentage = 100
    c = sc.cycles; c.device = "CPU"; c.samples = 64; c.max_bounces = 0; c.use_denoising = False
    c.use_adaptive_sampling = False; c.pixel_filter_type = "GAUSSIAN"; c.filter_width = 0.01
    r.image_settings.file_format = "OPEN_EXR"; r.image_settings.color_depth = "32"
    r.filepath = out + ".exr"
    bpy.ops.render.render(write_still=True)
    img = bpy.data.images.load(out + ".exr")
    px = np.array(img.pixels[:], np.float32).reshape(W, W, -1)[::-1]
    np.save(out, px)
""")


def test_lambert_equals_cycles_direct_light(tmp_path):
    """A real Cycles render (bpy, in a subprocess so this process never imports
    bpy): Lambert-only LOCAL with shadows = Cycles with max_bounces 0."""
    pytest.importorskip("bpy")
    script = tmp_path / "cycles_ref.py"
    script.write_text(CYCLES_SCRIPT)
    out = tmp_path / "cycles.npy"
    r = subprocess.run([sys.executable, str(script), str(out), str(RES)], capture_output=True,
                       text=True, timeout=240)
    assert r.returncode == 0, r.stderr[-2000:]
    ref = np.load(out)[..., :3]
    spot_m = np.eye(4)
    spot_m[:3, 3] = (-1.0, 0.5, 1.5)
    lt = Lights.make(["POINT", "SPOT"], power=[1000.0, 800.0], matrix=[cam_matrix(0) @ np.eye(4), spot_m],
                     spot_size=[np.radians(45), 0.8], spot_blend=[0.15, 0.3])
    lt.matrix[0, :3, 3] = (0.3, -0.2, 2.0)
    sc = triangle_scene(lt, kd=(0.8, 0.6, 0.4), ka=(0, 0, 0), ks=(0, 0, 0), world=(0, 0, 0))
    # 64 filter samples like the Cycles render: both average the same 0.03 px Gaussian footprint
    out = render(sc, settings(shading="AUTO", shadows=True, samples=64))
    ours = out.image[..., :3]
    # Where the spot's edge is steep, the 64 sub-pixel positions of each
    # renderer differ: allow 4 standard errors of that footprint sampling
    # (both renders have about the same) on top of the 0.5 % agreement.
    sigma = np.sqrt(2.0 * out.passes["Variance"])
    rel = np.maximum(np.abs(ours - ref) - 4.0 * sigma, 0.0) / np.maximum(ref, 1e-3)
    if rel.max() > 5e-3:
        np.save(tmp_path / "ours.npy", ours)
        keep = os.environ.get("ILLUM_KEEP", "/tmp/illum_test_local")
        os.makedirs(keep, exist_ok=True)
        np.save(os.path.join(keep, "cycles.npy"), ref)
        np.save(os.path.join(keep, "ours.npy"), ours)
    assert rel.max() < 5e-3, f"max relative difference {rel.max():.4g}"
    np.testing.assert_allclose(ours.mean(), ref.mean(), rtol=1e-3)


def test_sheet_command(tmp_path):
    """`illum sheet demo` writes one PNG grid with the Mach-band profile."""
    from engine import sheet
    out = tmp_path / "sheet.png"
    assert sheet.main(["demo", "-o", str(out), "--width", "64", "--height", "48", "--samples", "1"]) == 0
    from PIL import Image
    im = Image.open(out)
    assert im.size[0] > 300 and im.size[1] > 400
    # the flat image really has steps along the chosen scanline
    from engine.demo import demo_scene
    res = sheet.render_grid(demo_scene(64, 48), samples=1)
    flat = res["FLAT", "PHONG"].image
    row = sheet.steps_row(flat)
    assert (np.abs(np.diff(flat[row, :, 0])) > 1e-3).sum() >= 3


def test_left_out_names_the_world_missing_from_the_specular_lobes():
    """A glossy material under a bright world: LOCAL's ambient lights kd only, and says that the
    world's reflection in the specular lobes is left out (found on a third-party scene: the coat
    and specular reflections of the world were 0.33x Cycles there, unnamed)."""
    from engine.demo import look_at, quad
    from engine.render import RenderSettings, render
    from engine.scene import Camera, Lights, Materials, Scene
    v, t = quad([-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0])
    cam = Camera(width=4, height=4, matrix=look_at([0, -2, 2], [0, 0, 0], (0, 0, 1)))
    for world, named in ((1.0, True), (0.0, False)):
        sc = Scene(vertices=v, triangles=t, materials=Materials.make(1, ks=[(0.3, 0.3, 0.3)], n=[40.0]),
                   lights=Lights.empty(), camera=cam, world=np.full(3, world, np.float32))
        out = render(sc, RenderSettings(mode="LOCAL", samples=1))
        assert any("world's reflection in the specular lobes" in m for m in out.stats["left_out"]) == named
