"""Two-level instancing (engine/accel/instance.py, Scene.instances).

The oracle is always the same scene flattened (Scene.flattened(): every
instance expanded to world-space triangles, the exporter's rule).  Hits are
computed in the instance's frame (the ray through the inverse matrix, in
float32), so they are not bit-identical to the flattened ones; deterministic
images must agree per pixel to float rounding, except where a ray passes
within rounding of a triangle edge or silhouette and lands on the other side
(a handful of pixels, bounded below).
"""
import numpy as np
import pytest

from engine import Camera, Lights, Materials, RenderSettings, Scene, render
from engine.accel.instance import SceneAccel, closest_batch, occluded_batch
from engine.demo import box, look_at, quad, uv_sphere
from engine.scene import Instances
from engine.stattest import block_test


def rot(axis, ang):
    a = np.asarray(axis, np.float64)
    a = a / np.linalg.norm(a)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    m = np.eye(4)
    m[:3, :3] = np.eye(3) + np.sin(ang) * K + (1 - np.cos(ang)) * K @ K
    return m


def trs(t=(0, 0, 0), r=None, s=(1, 1, 1)):
    m = np.eye(4)
    m[:3, 3] = t
    if r is not None:
        m = m @ rot(*r)
    return m @ np.diag(list(s) + [1.0])


# instance transforms: translation, rotation, non-uniform scale, mirroring (det < 0)
TRANSFORMS = [
    trs((-1.2, 0.3, 0.45)),
    trs((0.0, 0.6, 0.5), r=((0.3, 1.0, 0.2), 0.9)),
    trs((1.2, 0.2, 0.35), r=((0, 0, 1), 0.5), s=(1.4, 0.6, 0.8)),
    trs((0.4, -0.8, 0.35), r=((1, 0, 0), 0.3), s=(-0.7, 0.9, 0.7)),       # mirrored
    trs((-0.6, -0.6, 0.3), s=(0.5, 0.5, -0.6)),                           # mirrored
]


def instanced_scene(w=48, h=36, transforms=TRANSFORMS, emissive_floor=False, lights=None):
    """Floor (object 0, not instanced), a smooth sphere prototype (object 1)
    and a flat box prototype (object 2), each instanced with every transform;
    the prototypes' stored geometry sits away from the origin so a wrong
    transform cannot look right."""
    fv, ft = quad([-3, -3, 0], [3, -3, 0], [3, 3, 0], [-3, 3, 0])
    sv, st, sn = uv_sphere([0.1, -0.2, 0.05], 0.4, 24, 12)
    bv, bt = box([-0.25, -0.2, -0.3], [0.3, 0.25, 0.2])
    v = np.concatenate([fv, sv, bv]).astype(np.float32)
    t = np.concatenate([ft, st + len(fv), bt + len(fv) + len(sv)]).astype(np.int32)
    nf = np.repeat(np.array([[[0, 0, 1]] * 3], np.float32), len(ft), axis=0)
    sb = Scene(vertices=bv, triangles=bt, materials=Materials.make(1), lights=Lights.empty(),
               camera=Camera(width=2, height=2))
    nb_ = np.repeat(sb.face_normals()[:, None, :], 3, axis=1)
    normals = np.concatenate([nf, sn[st].astype(np.float32), nb_])
    smooth = np.concatenate([np.zeros(len(ft), bool), np.ones(len(st), bool), np.zeros(len(bt), bool)])
    obj = np.concatenate([np.zeros(len(ft)), np.ones(len(st)), np.full(len(bt), 2)]).astype(np.int32)
    mat = obj.copy()
    n = len(transforms)
    ins = Instances.make(object=[1] * n + [2] * n,
                         matrix=list(transforms) + [m @ trs((0.0, 0.0, 0.1)) @ rot((0, 0, 1), 0.7)
                                                    for m in transforms])
    if lights is None:
        lights = Lights.make(["POINT", "SUN"], power=[400.0, 1.5], position=[[1.5, -2.0, 3.0], [0, 0, 0]],
                             matrix=[trs((1.5, -2.0, 3.0)), rot((1, 0.3, 0), 0.6)])
    mats = Materials.make(3, kd=[[0.6, 0.6, 0.6], [0.8, 0.3, 0.2], [0.2, 0.5, 0.8]],
                          ks=[[0, 0, 0], [0.3, 0.3, 0.3], [0, 0, 0]], n=[1, 40, 1],
                          specular=[0.0, 0.5, 0.0], roughness=[1.0, 0.4, 1.0],
                          emission=[[0.5, 0.5, 0.5] if emissive_floor else [0, 0, 0], [0, 0, 0], [0, 0, 0]])
    cam = Camera(width=w, height=h, matrix=look_at([0.3, -4.0, 2.6], [0, 0, 0.35]), lens_mm=38,
                 clip_start=0.05, clip_end=100)
    return Scene(vertices=v, triangles=t, normals=normals, smooth=smooth, material=mat,
                 object_index=obj, object_names=["floor", "sphere", "box"], materials=mats,
                 lights=lights, camera=cam, world=np.array([0.05, 0.05, 0.06], np.float32),
                 instances=ins, name="instances")


# ------------------------------------------------------------------ scene
def test_flattened_expands_every_instance_once():
    sc = instanced_scene()
    fl = sc.flattened()
    per = np.bincount(sc.object_index)
    n = len(TRANSFORMS)
    assert fl.instances is None
    assert fl.triangle_count == per[0] + n * (per[1] + per[2]) == sc.flattened_triangle_count
    assert sc.flattened() is not sc and fl.flattened() is fl
    lo, hi = sc.bounds()
    flo, fhi = fl.bounds()
    assert np.all(lo <= flo + 1e-6) and np.all(hi >= fhi - 1e-6)


@pytest.mark.parametrize("field, value, msg", [
    ("object", [5], r"instances.object\[0\] = 5"),
    ("matrix", [np.diag([1.0, 0.0, 1.0, 1.0])], r"instances.matrix\[0\] is singular"),
    ("matrix", [np.full((4, 4), np.nan)], r"instances.matrix\[0, 0, 0\] is not finite"),
    ("matrix", [np.ones((4, 4))], r"instances.matrix\[0\]: bottom row"),
])
def test_bad_instances_name_field_and_index(field, value, msg):
    sc = instanced_scene()
    kw = {"object": [1], "matrix": [np.eye(4)]}
    kw[field] = value
    with pytest.raises(ValueError, match=msg):
        Scene(vertices=sc.vertices, triangles=sc.triangles, object_index=sc.object_index,
              materials=sc.materials, lights=sc.lights, camera=sc.camera,
              instances=Instances.make(**kw))


# ------------------------------------------------------------------ traversal
def _rays(sc, n, seed):
    rng = np.random.default_rng(seed)
    lo, hi = sc.bounds()
    c = 0.5 * (lo + hi)
    o = c + rng.normal(size=(n, 3)) * 3.0
    target = lo + rng.random((n, 3)) * (hi - lo)
    d = target - o
    d *= rng.uniform(0.3, 3.0, size=(n, 1))               # non-unit directions: t in units of |d|
    return np.ascontiguousarray(o), np.ascontiguousarray(d)


def test_closest_and_any_hit_match_brute_force_over_flattened_triangles():
    sc = instanced_scene()
    fl = sc.flattened()
    acc = SceneAccel.build(sc)
    assert acc.instance_count == 2 * len(TRANSFORMS)
    o, d = _rays(sc, 4000, 1)
    n = len(o)
    tmax = np.full(n, np.inf, np.float32)
    t, prim, u, v, inst = (np.empty(n, np.float32), np.empty(n, np.int32), np.empty(n, np.float32),
                           np.empty(n, np.float32), np.empty(n, np.int32))
    closest_batch(acc.data, o, d, tmax, t, prim, u, v, inst)
    # brute force in float64 over the flattened world triangles
    V = fl.vertices.astype(np.float64)[fl.triangles]                      # (T,3,3)
    e1, e2 = V[:, 1] - V[:, 0], V[:, 2] - V[:, 0]
    pv = np.cross(d[:, None, :], e2[None])                                # (N,T,3)
    det = np.einsum("tk,ntk->nt", e1, pv)
    with np.errstate(divide="ignore", invalid="ignore"):
        s = o[:, None, :] - V[None, :, 0]
        bu = np.einsum("ntk,ntk->nt", s, pv) / det
        q = np.cross(s, e1[None])
        bv = np.einsum("nk,ntk->nt", d, q) / det
        bt = np.einsum("tk,ntk->nt", e2, q) / det
    ok = (bu >= 0) & (bv >= 0) & (bu + bv <= 1) & (bt > 0) & np.isfinite(bt)
    tb = np.where(ok, bt, np.inf).min(axis=1)
    hit = np.isfinite(tb)
    assert hit.mean() > 0.3
    # misses agree except for rays that graze an edge (t within rounding of a neighbour's edge)
    agree = (prim >= 0) == hit
    assert agree.mean() > 0.998, agree.mean()
    both = hit & (prim >= 0)
    np.testing.assert_allclose(t[both], tb[both], rtol=2e-5, atol=1e-5)
    # the instance id is right: the hit point lies on that instance's world triangle
    on = both & (inst >= 0)
    assert on.sum() > 100
    p_obj = ((1 - u - v)[:, None] * sc.vertices[sc.triangles[prim, 0]] + u[:, None] *
             sc.vertices[sc.triangles[prim, 1]] + v[:, None] * sc.vertices[sc.triangles[prim, 2]])
    M = sc.instances.matrix[np.maximum(inst, 0)]
    p_world = np.einsum("nij,nj->ni", M[:, :3, :3], p_obj) + M[:, :3, 3]
    np.testing.assert_allclose(p_world[on], (o + t[:, None] * d)[on], atol=2e-4)
    assert np.all(sc.object_index[prim[both & (inst < 0)]] == 0)      # base hits are the floor
    # any hit with tmax just below / above the brute-force distance
    for scale, expect in ((0.999, False), (1.001, True)):
        tm = np.where(hit, tb * scale, np.inf).astype(np.float32)
        occ = np.empty(n, np.bool_)
        occluded_batch(acc.data, o, d, tm, occ)
        sel = hit & agree
        assert (occ[sel] == expect).mean() > 0.998
    occ = np.empty(n, np.bool_)
    occluded_batch(acc.data, o, d, tmax, occ)
    assert np.all(occ[hit & agree] == hit[hit & agree]) and not occ[~hit & agree].any()


def test_mirrored_instance_normals_face_outwards():
    """det < 0: the object-frame winding normal through the inverse transpose is the
    outward normal of the flattened (winding-flipped) triangle."""
    from engine.integrators.common import hit_frame
    from engine.accel.xform import pack_affine
    sc = instanced_scene()
    fl = sc.flattened()
    fn = fl.face_normals()
    shn = sc.shading_normals()
    m = sc.instances.matrix[3]
    row = pack_affine(m[None])[0]
    sel = np.flatnonzero(sc.object_index == 2)
    first = sc.triangle_count - len(sc.triangles[sc.object_index > 0]) + 0
    # the flattened box of instance 3 + n: its triangles in the same order
    n = len(TRANSFORMS)
    off = int((sc.object_index == 0).sum()) + n * int((sc.object_index == 1).sum()) + 3 * len(sel)
    for j, p in enumerate(sel):
        *_, gx, gy, gz, nx, ny, nz = hit_frame(sc.vertices, sc.triangles, shn, sc.smooth, p, 0.2, 0.3,
                                               pack_affine(sc.instances.matrix[n + 3][None])[0], 1)
        np.testing.assert_allclose([gx, gy, gz], fn[off + j], atol=1e-5)
    assert first >= 0 and row.shape == (24,)


# ------------------------------------------------------------------ renders
# Deterministic modes: the same camera rays hit the same surfaces; values differ
# by float rounding of the object-frame intersection (relative ~1e-6, shading
# amplifies it through N·L and highlight exponents to ~1e-4 at most) — except
# where a ray passes within rounding of an edge or silhouette and lands on the
# other side, a few pixels of the image (bounded by EDGE_PIXELS).
TOL = 2e-4
EDGE_PIXELS = 3


def _agree(a, b, tol=TOL, edge=EDGE_PIXELS):
    d = np.abs(a.image[..., :3] - b.image[..., :3]).max(axis=2)
    scale = np.maximum(np.abs(b.image[..., :3]).max(axis=2), 1e-3)
    bad = d > tol * np.maximum(scale, 1.0)
    assert bad.sum() <= edge, (bad.sum(), d.max())
    return bad


@pytest.mark.parametrize("mode, kw", [
    ("PREVIEW", {}),
    ("LOCAL", {"shadows": True, "shading": "PHONG"}),
    ("WHITTED", {}),
])
def test_deterministic_modes_render_instances_like_the_flattened_scene(mode, kw):
    sc = instanced_scene()
    st = RenderSettings(mode=mode, samples=1, filter="BOX", filter_width=1.0, **kw)
    a = render(sc, st)
    b = render(sc.flattened(), st)
    assert a.stats["instances"]["flattened"] is False
    assert a.stats["triangles"] == sc.triangle_count < b.stats["triangles"]
    _agree(a, b)
    assert np.abs(a.image[..., :3] - b.image[..., :3]).mean() < 1e-5


def test_path_renders_instances_like_the_flattened_scene():
    """Monte Carlo: per-block Z-test of the two means with both variances."""
    sc = instanced_scene(40, 30)
    st = RenderSettings(mode="PATH", samples=64, max_depth=4, seed=3)
    a = render(sc, st)
    b = render(sc.flattened(), RenderSettings(mode="PATH", samples=64, max_depth=4, seed=4))
    assert a.stats["instances"]["flattened"] is False
    r = block_test(a.image, a.passes["Variance"], b.image, b.passes["Variance"], k=2)
    assert r.passed, str(r)


@pytest.mark.parametrize("mode, settings, why", [
    ("PATH", {}, "emissive instanced triangles"),
    ("RADIOSITY", {}, "patches"),
    ("LOCAL", {"shading": "GOURAUD"}, "GOURAUD"),
])
def test_modes_needing_per_instance_data_flatten_and_say_so(mode, settings, why):
    from engine.plan import flatten_reason
    sc = instanced_scene(8, 6, emissive_floor=False)
    if mode == "PATH":       # make the sphere prototype emissive
        m = sc.materials
        sc = Scene(vertices=sc.vertices, triangles=sc.triangles, normals=sc.normals, smooth=sc.smooth,
                   material=sc.material, object_index=sc.object_index,
                   materials=Materials.make(3, kd=m.kd, emission=[[0, 0, 0], [2, 2, 2], [0, 0, 0]]),
                   lights=sc.lights, camera=sc.camera, instances=sc.instances)
    st = RenderSettings(mode=mode, **settings)
    assert why in flatten_reason(sc, st, mode)
    assert flatten_reason(sc.flattened(), st, mode) is None
    assert flatten_reason(instanced_scene(8, 6), RenderSettings(mode="WHITTED"), "WHITTED") is None


def _field_scene(n_side=100, segments=142, rings=72, w=32, h=24):
    """n_side² instances of a ~20k-triangle smooth sphere on a ground quad."""
    fv, ft = quad([-30, -30, 0], [30, -30, 0], [30, 30, 0], [-30, 30, 0])
    sv, st, sn = uv_sphere([0, 0, 0], 0.2, segments, rings)
    v = np.concatenate([fv, sv]).astype(np.float32)
    t = np.concatenate([ft, st + len(fv)]).astype(np.int32)
    normals = np.concatenate([np.repeat(np.array([[[0, 0, 1]] * 3], np.float32), 2, axis=0),
                              sn[st].astype(np.float32)])
    rng = np.random.default_rng(0)
    c = (np.arange(n_side) - (n_side - 1) / 2) * 0.5
    X, Y = np.meshgrid(c, c)
    mats = np.tile(np.eye(4), (n_side * n_side, 1, 1))
    s = rng.uniform(0.6, 1.4, size=(n_side * n_side, 3))
    mats[:, 0, 0], mats[:, 1, 1], mats[:, 2, 2] = s[:, 0], s[:, 1], s[:, 2]
    mats[:, 0, 3], mats[:, 1, 3], mats[:, 2, 3] = X.ravel(), Y.ravel(), 0.2 * s[:, 2]
    obj = np.concatenate([np.zeros(2, np.int32), np.ones(len(st), np.int32)])
    cam = Camera(width=w, height=h, matrix=look_at([0, -32, 14], [0, 0, 0]), lens_mm=35, clip_end=500)
    return Scene(vertices=v, triangles=t, normals=normals, smooth=obj == 1, material=obj, object_index=obj,
                 materials=Materials.make(2), lights=Lights.empty(), camera=cam,
                 instances=Instances.make(object=np.ones(n_side * n_side, np.int32), matrix=mats))


def test_ten_thousand_instances_of_a_20k_triangle_mesh_render_in_little_memory():
    """200M triangles flattened (≥ 16 GB as BVH triangles + indices + normals);
    the instanced scene stores one sphere: BVHs and render stay within ~100 MB."""
    import tracemalloc
    sc = _field_scene()
    assert sc.instances.count == 10_000 and 19_000 < sc.triangle_count - 2 < 21_000
    flat_bytes = sc.flattened_triangle_count * (36 + 12 + 36)       # BVH triangle, indices, normals
    assert flat_bytes > 16e9
    render(_field_scene(2, 8, 4, 4, 3), RenderSettings(mode="PREVIEW", samples=1))  # compile untraced
    tracemalloc.start()
    out = render(sc, RenderSettings(mode="PREVIEW", samples=1, options={"film_transparent": True}))
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert out.stats["instances"] == {"count": 10_000, "flattened": False,
                                      "flattened_triangles": sc.flattened_triangle_count}
    assert peak < 100e6, peak
    assert peak < flat_bytes / 100
    hit = out.image[..., 3] > 0
    assert hit.mean() > 0.5 and np.isfinite(out.image).all()


def test_a_flattening_mode_says_so_in_left_out_and_renders_the_flattened_scene():
    sc = instanced_scene(12, 9)
    st = RenderSettings(mode="LOCAL", shading="GOURAUD", samples=1, filter="BOX", filter_width=1.0)
    a = render(sc, st)
    b = render(sc.flattened(), st)
    assert a.stats["instances"]["flattened"] is True
    assert any(s.startswith("instancing: LOCAL GOURAUD") for s in a.stats["left_out"])
    np.testing.assert_array_equal(a.image, b.image)


def test_distributed_with_a_moving_object_maps_instance_and_motion_slots_apart():
    """Moving objects and instances share scene_closest's slots (k < nmov: motion,
    k >= nmov: instance k - nmov); a moving floor beside instances must render
    like the flattened scene with the same streams (same seed)."""
    base = instanced_scene(24, 18)
    times = np.array([-0.5, 0.0, 0.5])
    om = np.tile(np.eye(4), (3, 3, 1, 1))
    om[0, :, 2, 3] = [-0.05, 0.0, 0.05]            # the floor moves up through the shutter
    cam = base.camera
    cam.shutter = (-0.5, 0.5)
    sc = Scene(vertices=base.vertices, triangles=base.triangles, normals=base.normals, smooth=base.smooth,
               material=base.material, object_index=base.object_index, object_names=base.object_names,
               materials=base.materials, lights=base.lights, camera=cam, world=base.world,
               object_motion=om, motion_times=times, instances=base.instances)
    st = RenderSettings(mode="DISTRIBUTED", samples=4, filter="BOX", filter_width=1.0, seed=1)
    a = render(sc, st)
    b = render(sc.flattened(), st)
    assert a.stats["raytree"]["moving_objects"] == 1 == b.stats["raytree"]["moving_objects"]
    assert a.stats["instances"]["flattened"] is False
    _agree(a, b, edge=6)


MOTION_TIMES = np.array([-0.5, 0.0, 0.5])


def moving_instances_scene(w=24, h=18):
    """instanced_scene with three of its ten instances moving over the shutter:
    sphere 0 slides along x, sphere 1 turns 0.8 rad about its own vertical
    axis, box 5 rises (deltas per Instances.motion)."""
    sc = instanced_scene(w, h)
    ins = sc.instances
    mo = np.tile(np.eye(4), (ins.count, 3, 1, 1))
    for k, t in enumerate(MOTION_TIMES):
        mo[0, k] = trs((0.6 * t, 0.0, 0.0))
        c = ins.matrix[1][:3, 3]
        mo[1, k] = trs(c) @ rot((0, 0, 1), 0.8 * t) @ trs(-c)
        mo[5, k] = trs((0.0, 0.0, 0.3 * t))
    sc.instances = Instances.make(object=ins.object, matrix=ins.matrix, motion=mo)
    sc.camera.shutter = (-0.5, 0.5)
    return Scene(vertices=sc.vertices, triangles=sc.triangles, normals=sc.normals, smooth=sc.smooth,
                 material=sc.material, object_index=sc.object_index, object_names=sc.object_names,
                 materials=sc.materials, lights=sc.lights, camera=sc.camera, world=sc.world,
                 motion_times=MOTION_TIMES, instances=sc.instances)


def test_moving_instances_share_their_prototypes_bvh():
    """A moving instance is a motion slot over its prototype's BVH arrays (no
    copy of the mesh); the static tree keeps the other instances."""
    from engine.motion import MotionSet
    sc = moving_instances_scene()
    ms = MotionSet.build(sc)
    assert ms.moving_instances == [0, 1, 5] and ms.moving_objects == [] and ms.moving_triangles == 0
    acc = ms.bvh
    for k, i in enumerate(ms.moving_instances):
        proto = acc.protos[acc.proto_objects.index(int(sc.instances.object[i]))]
        assert all(np.shares_memory(a, b) for a, b in zip(ms.blist[k], proto))
    static = sorted(int(i) for i in acc.top_data[3])
    assert static == [i for i in range(sc.instances.count) if i not in (0, 1, 5)]


def _scene_at(sc, t):
    """The static scene of ``sc`` at shutter time t: every instance matrix
    moved by its delta interpolated linearly (numpy) — the test's oracle."""
    ins = sc.instances
    k = int(np.clip(np.searchsorted(MOTION_TIMES, t, side="right") - 1, 0, len(MOTION_TIMES) - 2))
    f = (t - MOTION_TIMES[k]) / (MOTION_TIMES[k + 1] - MOTION_TIMES[k])
    m = ((1 - f) * ins.motion[:, k] + f * ins.motion[:, k + 1]) @ ins.matrix
    return Scene(vertices=sc.vertices, triangles=sc.triangles, object_index=sc.object_index,
                 materials=sc.materials, lights=sc.lights, camera=sc.camera,
                 instances=Instances.make(object=ins.object, matrix=m))


def test_moving_instances_are_hit_where_they_are_at_the_ray_time():
    """scene_closest / scene_any at shutter times against the static scene
    with every instance moved to that time (plain instancing, no motion code):
    same hit distances.  Rays aim at the moving instances; the slots'
    top-level boxes must hold them over the whole shutter (the rotating
    sphere and the sliding one leave their frame-time boxes)."""
    from engine.motion import MotionSet, scene_any, scene_closest
    sc = moving_instances_scene()
    ms = MotionSet.build(sc)
    rng = np.random.default_rng(3)
    n_t, n = 9, 300
    agree = moved = 0
    for t in np.linspace(-0.5, 0.5, n_t):
        ref = SceneAccel.build(_scene_at(sc, t))
        m = _scene_at(sc, t).instances.matrix
        i = rng.choice([0, 1, 5], n)
        target = np.einsum("nij,nj->ni", m[i, :3, :3], rng.uniform(-0.4, 0.4, (n, 3))) + m[i, :3, 3]
        o = rng.uniform([-2, -2, 0.2], [2, 2, 1.5], (n, 3))
        d = target - o
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        tr, pr, ur, vr, kr = (np.zeros(n, np.float32), np.zeros(n, np.int32), np.zeros(n, np.float32),
                              np.zeros(n, np.float32), np.zeros(n, np.int32))
        closest_batch(ref.data, o, d, np.full(n, np.inf), tr, pr, ur, vr, kr)
        occ = np.zeros(n, np.bool_)
        occluded_batch(ref.data, o, d, np.full(n, 2.0), occ)
        mats = ms.matrices(t)
        for j in range(n):
            th = scene_closest(ms.bvh.data, ms.data, mats, ms.count, *o[j], *d[j], np.inf)
            oa = scene_any(ms.bvh.data, ms.data, mats, ms.count, *o[j], *d[j], 2.0)
            moved += 0 <= th[4] < ms.count
            agree += ((th[1] >= 0) == (pr[j] >= 0) and oa == occ[j]
                      and (pr[j] < 0 or abs(th[0] - tr[j]) <= 1e-4 * max(1.0, tr[j])))
    assert moved > n_t * n // 2, moved
    assert agree >= n_t * n - 3, (agree, n_t * n)


def test_distributed_renders_moving_instances_like_the_flattened_scene():
    sc = moving_instances_scene()
    st = RenderSettings(mode="DISTRIBUTED", samples=4, filter="BOX", filter_width=1.0, seed=2)
    a = render(sc, st)
    b = render(sc.flattened(), st)
    ra, rb = a.stats["raytree"], b.stats["raytree"]
    assert (ra["moving_instances"], ra["moving_objects"]) == (3, 0)
    assert (rb["moving_instances"], rb["moving_objects"]) == (0, 3)
    assert a.stats["instances"]["flattened"] is False
    _agree(a, b, edge=4)
    still = render(instanced_scene(24, 18), st)
    assert np.abs(a.image - still.image).max() > 0.05          # the motion shows


@pytest.mark.parametrize("motion, times, msg", [
    (np.tile(np.eye(4), (3, 3, 1, 1)), MOTION_TIMES, r"instances.motion: expected shape \(10, K, 4, 4\)"),
    (np.tile(np.eye(4), (10, 3, 1, 1)), None, r"motion_times: required with instances.motion"),
    (np.tile(np.eye(4), (10, 3, 1, 1)), np.array([0.0, 1.0]), r"motion_times: has 2 entries for 3"),
    (np.tile(np.diag([1.0, 0.0, 1.0, 1.0]), (10, 3, 1, 1)), MOTION_TIMES,
     r"instances.motion\[0, 0\] @ instances.matrix\[0\] is singular"),
    (np.tile(np.full((4, 4), np.inf), (10, 3, 1, 1)), MOTION_TIMES, r"instances.motion\[0, 0, 0, 0\] is not finite"),
])
def test_bad_instance_motion_names_field_and_index(motion, times, msg):
    sc = instanced_scene()
    with pytest.raises(ValueError, match=msg):
        Scene(vertices=sc.vertices, triangles=sc.triangles, object_index=sc.object_index,
              materials=sc.materials, lights=sc.lights, camera=sc.camera, motion_times=times,
              instances=Instances.make(object=sc.instances.object, matrix=sc.instances.matrix,
                                       motion=motion))


@pytest.mark.parametrize("mode", ["PREVIEW", "LOCAL", "WHITTED", "PATH"])
def test_axis_parallel_rays_render(mode):
    """An orthographic camera looking straight down −Z: every camera ray has
    d = (0, 0, −1) exactly, so the slab test divides by zero.  The traversal
    is inlined into the integrators, which therefore use numba's numpy error
    model (1/0 = inf); under the Python model this raised ZeroDivisionError."""
    from engine import Camera, Lights, Materials, RenderSettings, Scene, render
    from engine.demo import look_at, quad
    v, t = quad([-5, -5, 0], [5, -5, 0], [5, 5, 0], [-5, 5, 0])
    cam = Camera(width=8, height=8, kind=1, ortho_scale=4.0, matrix=look_at([0, 0, 5], [0, 0, 0], (0, 1, 0)))
    assert abs(cam.matrix[0, 2]) == 0.0 and abs(cam.matrix[1, 2]) == 0.0
    sc = Scene(vertices=v.astype(np.float32), triangles=t, materials=Materials.make(1, specular=[0.0]),
               lights=Lights.make(["POINT"], position=[[0, 0, 3]], power=[100.0]), camera=cam)
    out = render(sc, RenderSettings(mode=mode, samples=2, filter="BOX", shadows=True))
    assert np.isfinite(out.image).all() and out.image[..., :3].mean() > 0



# ------------------------------------------------- per-instance shading data
def _emission(node_type, output):
    return {"nodes": {"src": {"type": node_type, "params": {}, "inputs": {}},
                      "em": {"type": "EMISSION", "params": {}, "inputs": {"Color": ["src", output]}}},
            "output": {"Surface": ["em", "Emission"]}}


def _rows(matrix, random=None):
    """(N, 21) Object Info rows for objects / instances at ``matrix`` (N, 4, 4)."""
    n = len(matrix)
    rows = np.zeros((n, 21), np.float32)
    rows[:, 0:3] = matrix[:, :3, 3]
    rows[:, 3:7] = 1.0
    if random is not None:
        rows[:, 8] = random
    rows[:, 9:21] = np.linalg.inv(matrix)[:, :3, :4].reshape(n, 12)
    return rows


def _with(base, **kw):
    """``base`` rebuilt with some fields replaced (instances, shaders, ...)."""
    f = dict(vertices=base.vertices, triangles=base.triangles, normals=base.normals,
             smooth=base.smooth, material=base.material, object_index=base.object_index,
             object_names=base.object_names, materials=base.materials, lights=base.lights,
             camera=base.camera, world=base.world, instances=base.instances)
    f.update(kw)
    return Scene(**f)


RANDOMS = (np.arange(10) + 1) / 11.0
WHITTED_1 = RenderSettings(mode="WHITTED", samples=1, filter="BOX", filter_width=1.0, max_depth=1)


@pytest.mark.parametrize("info", [True, False])
def test_instances_read_their_own_object_info_and_object_coordinates(info):
    """Cycles gives every instance its own Object Info (random, location) and
    Object coordinates through its own matrix: the traced instances shade as
    the flattened scene (whose instance objects carry those rows); with rows
    given, the spheres show one Random per instance, never their prototype's
    (0.99).  Without rows an instance keeps its prototype's random (documented)
    but still gets its own matrix for Object coordinates."""
    base = instanced_scene(40, 30)
    ins = base.instances
    mats = Materials.make(3, kd=[[0, 0, 0]] * 3)     # a black floor: only emission is seen
    sc = _with(base, materials=mats,
               instances=Instances.make(object=ins.object, matrix=ins.matrix,
                                        object_info=_rows(ins.matrix, RANDOMS) if info else None),
               shaders=[None, _emission("OBJECT_INFO", "Random"), _emission("TEX_COORD", "Object")],
               object_info=_rows(np.repeat(np.eye(4)[None], 3, axis=0), 0.99))
    a = render(sc, WHITTED_1)
    b = render(sc.flattened(), WHITTED_1)
    assert a.stats["instances"]["flattened"] is False
    _agree(a, b)
    assert np.abs(a.image[..., :3] - b.image[..., :3]).mean() < 1e-5
    img = a.image[..., :3]
    grey = (img[..., 0] > 0.01) & (np.ptp(img, axis=2) < 1e-6)       # the spheres' pixels
    levels = np.unique(np.round(img[..., 0][grey], 4))
    if info:
        seen = [np.any(np.isclose(levels, r, atol=1e-4)) for r in RANDOMS[:5]]
        assert all(seen) and len(levels) == 5, levels      # the five sphere instances' own values
        assert not np.any(np.isclose(levels, 0.99, atol=1e-3)), levels
    else:
        assert np.all(np.isclose(levels, 0.99, atol=1e-3)), levels
    # Object coordinates: the boxes' (coloured) pixels agree with the flattened render above;
    # a prototype-frame lookup would differ (the stored box sits away from every instance)
    assert np.sum(~grey & (img.max(axis=2) > 0.01)) > 50


def _sphere_tangents(sc):
    """(T, 3, 4) azimuthal tangents of the sphere prototype's corners (sign +1),
    (1, 0, 0, 1) elsewhere."""
    p = sc.vertices[sc.triangles].astype(np.float64) - np.array([0.1, -0.2, 0.05])
    t = np.cross(np.array([0.0, 0.0, 1.0]), p)
    ln = np.linalg.norm(t, axis=2, keepdims=True)
    t = np.where(ln > 1e-6, t / np.maximum(ln, 1e-300), np.array([1.0, 0.0, 0.0]))
    out = np.zeros(sc.triangles.shape + (4,), np.float32)
    out[..., :3] = t
    out[..., 3] = 1.0
    out[sc.object_index != 1] = (1.0, 0.0, 0.0, 1.0)
    return out


def test_instanced_normal_maps_use_the_instances_tangents():
    """A tangent-space normal map on instanced spheres (rotated, non-uniformly
    scaled and mirrored instances): tangents stored in the prototype's object
    space go through each instance's matrix (the bitangent flipped by a mirror),
    as the exporter does for a world-space copy — the traced instances shade as
    the flattened scene.  The map visibly changes the image."""
    base = instanced_scene(40, 30)
    ins = base.instances
    nmap = {"nodes": {"nm": {"type": "NORMAL_MAP", "params": {"space": "TANGENT", "uv_map": "UVMap"},
                             "inputs": {"Color": [0.85, 0.6, 0.75]}},
                      "bsdf": {"type": "BSDF_DIFFUSE", "params": {},
                               "inputs": {"Color": [0.8, 0.3, 0.2], "Normal": ["nm", "Normal"]}}},
            "output": {"Surface": ["bsdf", "BSDF"]}}
    sc = _with(base, instances=Instances.make(object=ins.object, matrix=ins.matrix,
                                              object_info=_rows(ins.matrix)),
               shaders=[None, nmap, None], object_info=_rows(np.repeat(np.eye(4)[None], 3, axis=0)),
               attributes={"tangent:UVMap": _sphere_tangents(base),
                           "normal": np.asarray(base.normals, np.float32)})
    a = render(sc, WHITTED_1)
    b = render(sc.flattened(), WHITTED_1)
    _agree(a, b)
    assert np.abs(a.image[..., :3] - b.image[..., :3]).mean() < 1e-5
    c = render(base, WHITTED_1)
    assert np.abs(a.image[..., :3] - c.image[..., :3]).mean() > 1e-3


def test_bad_instance_object_info_names_the_field():
    sc = instanced_scene(8, 6)
    ins = sc.instances
    with pytest.raises(ValueError, match="instances.object_info: has 3 rows"):
        _with(sc, instances=Instances.make(object=ins.object, matrix=ins.matrix,
                                           object_info=np.zeros((3, 21), np.float32)))
    bad = np.zeros((ins.count, 21), np.float32)
    bad[2, 8] = np.nan
    with pytest.raises(ValueError, match="instances.object_info"):
        _with(sc, instances=Instances.make(object=ins.object, matrix=ins.matrix, object_info=bad))
    with pytest.raises(ValueError, match="object_info: has 2 rows for 3 objects"):
        _with(sc, object_info=np.zeros((2, 21), np.float32))
