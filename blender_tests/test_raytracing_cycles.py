"""WHITTED and DISTRIBUTED against Cycles with diffuse_bounces = 0 (the
"converges to" contracts of shared/DESIGN.md, "Modes").

Tiny scenes (≤ 32 px), both renders, and a statistical comparison
(engine.stattest.block_test: Z-tests on 2×2 block means with both images'
variance of the mean, Šidák-corrected): illum's variance from its film
(out.passes["Variance"]), Cycles' from the spread of 3 seeds.

Material columns are set consistently for both renderers (Cycles reads
base_color / metallic / roughness / transmission / specular, illum the
classic columns): Lambert = kd = base colour, ks = ka = 0, specular 0
(Diffuse BSDF); mirror = mirror 1 ↔ Principled metallic 1, base 1,
roughness 0; smooth glass = transmittance 1 + options["fresnel"] ↔
Principled transmission 1, roughness 0, IOR 1.5.  The world is black: with
diffuse_bounces = 0 Cycles still lights diffuse surfaces by the world with
occlusion, which the classic ambient term does not model.
"""
import math

import numpy as np
import pytest

bpy = pytest.importorskip("bpy", reason="needs Blender's bpy module (pip install -e '.[blender]')")

from reference.cycles import configure_cycles, render_bpy, render_cycles, scene_to_bpy  # noqa: E402
from engine import Camera, Lights, Materials, Scene  # noqa: E402
from engine.demo import look_at, quad, uv_sphere  # noqa: E402
from engine.render import RenderSettings, render  # noqa: E402
from engine.stattest import block_test  # noqa: E402

SEEDS = (0, 1, 2)


def _assemble(parts, materials, lights, camera, motion=None, times=None):
    """parts: [(vertices, triangles, corner normals or None, material id)] → Scene."""
    V, T, N, S, M, O = [], [], [], [], [], []
    nv = 0
    for o, (v, t, n, m) in enumerate(parts):
        V.append(v)
        T.append(t + nv)
        fn = np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]])
        fn /= np.linalg.norm(fn, axis=1, keepdims=True)
        N.append(n[t] if n is not None else np.repeat(fn[:, None], 3, axis=1))
        S.append(np.full(len(t), n is not None))
        M.append(np.full(len(t), m, np.int32))
        O.append(np.full(len(t), o, np.int32))
        nv += len(v)
    return Scene(vertices=np.concatenate(V), triangles=np.concatenate(T), normals=np.concatenate(N),
                 smooth=np.concatenate(S), material=np.concatenate(M), object_index=np.concatenate(O),
                 materials=materials, lights=lights, camera=camera, world=np.zeros(3, np.float32),
                 object_motion=motion, motion_times=times)


def sphere(center, radius, seg=32, rings=16):
    """engine.demo.uv_sphere with every triangle wound counter-clockwise from OUTSIDE
    (Cycles needs the geometric normal on the side of the corner normals)."""
    v, t, n = uv_sphere(center, radius, seg, rings)
    fn = np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]])
    inward = (fn * n[t].sum(axis=1)).sum(axis=1) < 0
    return v, np.ascontiguousarray(np.where(inward[:, None], t[:, ::-1], t)), n


def floor(size=3.0, z=0.0):
    return quad([-size, -size, z], [size, -size, z], [size, size, z], [-size, size, z])


MATS = Materials.make(
    4, kd=[[0.8, 0.8, 0.8], [0, 0, 0], [0, 0, 0], [0.2, 0.5, 0.8]],
    base_color=[[0.8, 0.8, 0.8], [1, 1, 1], [1, 1, 1], [0.2, 0.5, 0.8]],
    mirror=[[0, 0, 0], [1, 1, 1], [0, 0, 0], [0, 0, 0]],
    transmittance=[[0, 0, 0], [0, 0, 0], [1, 1, 1], [0, 0, 0]],
    metallic=[0, 1, 0, 0], roughness=[0.5, 0.0, 0.0, 0.5], transmission=[0, 0, 1, 0],
    specular=[0, 0.5, 0.5, 0], ior=[1.5] * 4, names=["lambert", "mirror", "glass", "blue"])
LAMBERT, MIRROR, GLASS, BLUE = range(4)


def compare(out, ref, var_ref, keep=None, k=2):
    var = out.passes["Variance"]
    res = block_test(out.image, var, ref, var_ref, k=k)
    return res


def cycles(scene, samples, depth, **kw):
    return render_cycles(scene, samples=samples, seeds=SEEDS, max_bounces=depth, diffuse_bounces=0,
                         glossy_bounces=depth, transmission_bounces=depth, **kw)


# ----------------------------------------------------------------- WHITTED
def whitted_scene(res=32):
    fv, ft = floor()
    sv, st, sn = sphere([-0.7, 0.0, 0.6], 0.6)
    gv, gt, gn = sphere([0.75, -0.4, 0.55], 0.55)
    lights = Lights.make(["POINT", "POINT"], power=[400.0, 150.0],
                         position=[[1.5, -2.0, 3.0], [-2.5, -1.0, 2.0]], radius=[0.0, 0.0])
    cam = Camera(width=res, height=res * 3 // 4, matrix=look_at([0, -4.5, 1.8], [0, 0, 0.45]),
                 lens_mm=35.0)
    return _assemble([(fv, ft, None, LAMBERT), (sv, st, sn, MIRROR), (gv, gt, gn, GLASS)],
                     MATS, lights, cam)


def test_whitted_mirror_glass_point_lights_match_cycles(keep_images=None):
    sc = whitted_scene()
    depth = 8
    ref, var_ref, _ = cycles(sc, 256, depth, filter="BOX", filter_width=1.0)
    out = render(sc, RenderSettings(mode="WHITTED", samples=64, max_depth=depth, cutoff=0.0,
                                    filter="BOX", aa_pattern="RANDOM", options={"fresnel": True}))
    res = compare(out, ref, var_ref)
    assert res.passed, str(res)
    # The scene really has mirror and glass paths.
    assert out.stats["reflection_rays"] > 0 and out.stats["refraction_rays"] > 0


def test_whitted_without_fresnel_differs_from_cycles_glass():
    # The test has power: constant weights (no Fresnel) on the glass sphere are detected.
    sc = whitted_scene()
    depth = 8
    ref, var_ref, _ = cycles(sc, 256, depth, filter="BOX", filter_width=1.0)
    out = render(sc, RenderSettings(mode="WHITTED", samples=64, max_depth=depth, cutoff=0.0,
                                    filter="BOX", aa_pattern="RANDOM", options={"fresnel": False}))
    assert not compare(out, ref, var_ref).passed


WORLD = (0.3, 0.35, 0.45)


def world_mats():
    """MATS with ka = kd: the classic ambient term is then Lambert's response to the world."""
    import copy
    m = copy.deepcopy(MATS)
    m.ka = np.ascontiguousarray(m.kd.copy())
    return m


@pytest.mark.parametrize("mode", ["WHITTED", "DISTRIBUTED"])
def test_world_shadow_rays_match_cycles(mode):
    # A uniform world lights the floor around the mirror and glass spheres: with
    # world_shadows the floor is darker where the spheres hide the sky, as in Cycles
    # (diffuse_bounces = 0: the world's direct light, occluded); off, it is not.
    sc = whitted_scene()
    sc = Scene(vertices=sc.vertices, triangles=sc.triangles, normals=sc.normals, smooth=sc.smooth,
               material=sc.material, object_index=sc.object_index, materials=world_mats(),
               lights=sc.lights, camera=sc.camera, world=np.asarray(WORLD, np.float32))
    depth = 8
    ref, var_ref, _ = cycles(sc, 256, depth, filter="BOX", filter_width=1.0)
    st = dict(mode=mode, samples=64, max_depth=depth, cutoff=0.0, filter="BOX", aa_pattern="RANDOM")
    out = render(sc, RenderSettings(**st, options={"fresnel": True, "shadow_samples": 1}))
    res = compare(out, ref, var_ref)
    assert res.passed, str(res)
    assert out.stats["raytree"]["world_samples"] == 16
    off = render(sc, RenderSettings(**st, options={"fresnel": True, "shadow_samples": 1,
                                                   "world_shadows": False}))
    assert not compare(off, ref, var_ref).passed


# ----------------------------------------------------------------- DISTRIBUTED
def box(lo, hi):
    """Closed box, faces wound counter-clockwise from outside."""
    x0, y0, z0 = lo
    x1, y1, z1 = hi
    v = np.array([[x0, y0, z0], [x1, y0, z0], [x1, y1, z0], [x0, y1, z0],
                  [x0, y0, z1], [x1, y0, z1], [x1, y1, z1], [x0, y1, z1]], np.float64)
    t = np.array([[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4],
                  [1, 2, 6], [1, 6, 5], [2, 3, 7], [2, 7, 6], [3, 0, 4], [3, 4, 7]], np.int32)
    return v, t


def area_light_matrix(pos, target):
    return look_at(pos, target)          # emits along local -Z, i.e. towards target


def soft_scene(res=32, aperture=0.0, focus=4.0):
    fv, ft = floor()
    bv, bt = box([-0.9, -0.4, 0.0], [-0.2, 0.3, 0.8])
    sv, st, sn = sphere([0.6, -0.2, 0.45], 0.45)
    lights = Lights.make(["AREA", "AREA", "POINT"], power=[300.0, 150.0, 80.0],
                         matrix=[area_light_matrix([1.0, -1.0, 2.5], [0, 0, 0]),
                                 area_light_matrix([-2.0, -0.5, 1.8], [0, 0, 0.3]),
                                 np.eye(4)],
                         shape=["RECTANGLE", "DISK", "SQUARE"], size_x=[1.2, 0.8, 1.0],
                         size_y=[0.5, 0.8, 1.0], radius=[0.0, 0.0, 0.3])
    lights.matrix[2, :3, 3] = (0.3, 1.5, 2.0)
    cam = Camera(width=res, height=res * 3 // 4, matrix=look_at([0, -4.0, 2.0], [0, 0, 0.4]),
                 lens_mm=35.0, aperture_radius=aperture, focus_distance=focus)
    return _assemble([(fv, ft, None, LAMBERT), (bv, bt, None, BLUE), (sv, st, sn, LAMBERT)],
                     MATS, lights, cam)


def distributed(sc, samples=32, **options):
    options.setdefault("shadow_samples", 16)
    return render(sc, RenderSettings(mode="DISTRIBUTED", samples=samples, max_depth=4,
                                     filter="BOX", aa_pattern="JITTERED", options=options))


def test_distributed_area_and_soft_point_lights_match_cycles():
    sc = soft_scene()
    ref, var_ref, _ = cycles(sc, 256, 4, filter="BOX", filter_width=1.0)
    out = distributed(sc)
    res = compare(out, ref, var_ref)
    assert res.passed, str(res)
    assert out.stats["shadow_rays"] > out.stats["camera_rays"] * 16


def test_distributed_without_soft_shadows_differs_from_cycles():
    # Power check: WHITTED's point approximation of the same lights is detected.
    sc = soft_scene()
    ref, var_ref, _ = cycles(sc, 256, 4, filter="BOX", filter_width=1.0)
    out = render(sc, RenderSettings(mode="WHITTED", samples=32, max_depth=4, filter="BOX"))
    assert not compare(out, ref, var_ref).passed


def test_distributed_depth_of_field_matches_cycles():
    sc = soft_scene(aperture=0.12, focus=3.0)
    ref, var_ref, _ = cycles(sc, 256, 4, filter="BOX", filter_width=1.0)
    out = distributed(sc, samples=64, shadow_samples=4)
    res = compare(out, ref, var_ref)
    assert res.passed, str(res)


def _cycles_with_moving_box(static, box_v, box_t, velocity, samples, depth):
    """Cycles' image of ``static`` plus a box moving along +x at ``velocity`` m/frame,
    shutter 0.5 frames centred on frame 10 (cycles_reference converts no motion, so
    the moving object is added in bpy: two LINEAR keyframes one frame either side)."""
    import os
    import sys
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    if root not in sys.path:
        sys.path.insert(0, root)
    from scenes._common import linear_keys
    bscene = scene_to_bpy(static)
    me = bpy.data.meshes.new("moving")
    me.from_pydata(box_v.tolist(), [], box_t.tolist())
    me.update(calc_edges=True)
    me.materials.append(bpy.data.materials[MATS.names[BLUE]])
    ob = bpy.data.objects.new("moving", me)
    bscene.collection.objects.link(ob)
    f = 10
    for frame, dx in ((f - 1, -velocity), (f + 1, velocity)):
        ob.location = (dx, 0.0, 0.0)
        ob.keyframe_insert("location", index=0, frame=frame)
    linear_keys(ob)
    bscene.frame_set(f)
    bscene.render.use_motion_blur = True
    bscene.render.motion_blur_shutter = 0.5
    images = []
    for s in SEEDS:
        configure_cycles(bscene, samples, seed=s, max_bounces=depth, diffuse_bounces=0,
                         glossy_bounces=depth, transmission_bounces=depth, filter="BOX",
                         filter_width=1.0)
        bscene.render.use_motion_blur = True
        images.append(render_bpy(bscene))
    st = np.stack(images)
    return st.mean(0), st[..., :3].var(0, ddof=1) / len(SEEDS)


def test_distributed_motion_blur_matches_cycles():
    sc = soft_scene()
    v = 1.2                                              # m per frame: 0.6 m streak in the shutter
    keep = sc.object_index != 1
    bv, bt = box([-0.9, -0.4, 0.0], [-0.2, 0.3, 0.8])
    static = Scene(vertices=sc.vertices, triangles=sc.triangles[keep], normals=sc.normals[keep],
                   smooth=sc.smooth[keep], material=sc.material[keep], materials=sc.materials,
                   lights=sc.lights, camera=sc.camera, world=sc.world)
    ref, var_ref = _cycles_with_moving_box(static, bv, bt, v, 128, 4)
    times = np.array([-0.25, 0.0, 0.25])
    motion = np.broadcast_to(np.eye(4), (3, 3, 4, 4)).copy()
    motion[1, :, 0, 3] = v * times
    cam = sc.camera
    cam.shutter = (-0.25, 0.25)
    moving = Scene(vertices=sc.vertices, triangles=sc.triangles, normals=sc.normals, smooth=sc.smooth,
                   material=sc.material, object_index=sc.object_index, materials=sc.materials,
                   lights=sc.lights, camera=cam, world=sc.world, object_motion=motion,
                   motion_times=times)
    out = distributed(moving, samples=64, shadow_samples=4)
    assert out.stats["raytree"]["moving_objects"] == 1
    res = compare(out, ref, var_ref)
    assert res.passed, str(res)
    # Power: the same box at rest is detected.
    still = distributed(static.__class__(vertices=sc.vertices, triangles=sc.triangles,
                                         normals=sc.normals, smooth=sc.smooth, material=sc.material,
                                         materials=sc.materials, lights=sc.lights,
                                         camera=sc.camera, world=sc.world), samples=64, shadow_samples=4)
    assert not compare(still, ref, var_ref).passed
