"""Instanced and moving geometry (engine/accel/instance.py, engine/motion.py)
against brute force through the same float path.

The oracle transforms each ray into every instance's / moving slot's frame
with the same ``object_ray`` the traversal uses and runs the watertight test
(Woop 2013) on every triangle there: the two-level walk may only skip work,
so it must find the same hits (t a few ulps of the geometry above the
brute-force minimum at most, never a miss), at any scale, for rays starting
on the surfaces and one ulp off them.
"""
import types

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from numba import njit
from numba.typed import List

from engine.accel.instance import SceneAccel, closest_batch, object_ray, occluded_batch
from engine.accel.triangle import intersect_triangle, ray_setup
from engine.motion import MotionSet, scene_any, scene_closest
from engine.scene import Instances

from test_accel import SCALES, _scene, on_triangles

SETTINGS = settings(max_examples=12, deadline=None, database=None,
                    suppress_health_check=[HealthCheck.too_slow])


@njit(cache=True, error_model="numpy")
def _woop_all(tri, ox, oy, oz, dx, dy, dz, tmax):
    """(t, leaf index) of the nearest of all triangles of ``tri`` (float32 ray)."""
    ox, oy, oz = np.float32(ox), np.float32(oy), np.float32(oz)
    kx, ky, kz, sx, sy, sz, ok = ray_setup(np.float32(dx), np.float32(dy), np.float32(dz))
    best = np.float32(tmax)
    idx = -1
    if not ok:
        return best, idx
    ov = (ox, oy, oz)
    okx, oky, okz = ov[kx], ov[ky], ov[kz]
    for j in range(tri.shape[0] // 9):
        t, _, _ = intersect_triangle(tri, j, okx, oky, okz, kx, ky, kz, sx, sy, sz, best)
        if t < best:
            best = t
            idx = j
    return best, idx


@njit(cache=True, error_model="numpy")
def _brute_levels(base, blist, rows, slot_of, o, d, tmax):
    """Nearest hit over the base triangles and every slot k (triangles blist[slot_of[k]]
    seen through rows[k]): t (N,) (inf: no hit below tmax), global prim (N,), slot (N,)
    (-1: base)."""
    n = o.shape[0]
    tout = np.empty(n, np.float32)
    pout = np.full(n, -1, np.int32)
    kout = np.full(n, -1, np.int32)
    for i in range(n):
        best, j = _woop_all(base[2], o[i, 0], o[i, 1], o[i, 2], d[i, 0], d[i, 1], d[i, 2], tmax[i])
        if j >= 0:
            pout[i] = base[3][j]
        for k in range(slot_of.shape[0]):
            lox, loy, loz, ldx, ldy, ldz = object_ray(rows[k], o[i, 0], o[i, 1], o[i, 2],
                                                      d[i, 0], d[i, 1], d[i, 2])
            b = blist[slot_of[k]]
            t, j = _woop_all(b[2], lox, loy, loz, ldx, ldy, ldz, best)
            if j >= 0 and t < best:
                best = t
                pout[i] = b[3][j]
                kout[i] = k
        tout[i] = best if pout[i] >= 0 else np.inf
    return tout, pout, kout


def random_matrices(rng, n, scale):
    """(n, 4, 4): rotation, non-uniform scale (some mirrored), translation of ~scale."""
    m = np.tile(np.eye(4), (n, 1, 1))
    for i in range(n):
        q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        s = rng.uniform(0.3, 2.0, 3) * np.where(rng.random(3) < 0.2, -1, 1)
        m[i, :3, :3] = q * s
        m[i, :3, 3] = rng.uniform(-1, 1, 3) * scale
    return m


def levels_scene(rng, scale, motion=False):
    """Base soup (object 0) + a coplanar-sheet prototype (1) and a soup prototype
    (2), each instanced 3 times; with motion, object 0 and instance 0 move."""
    parts = [_scene("soup", rng), _scene("coplanar", rng), _scene("soup", rng)]
    vs, ts, obj = [], [], []
    off = 0
    for k, (v, t) in enumerate(parts):
        vs.append(((v.astype(np.float64) - 0.5) * scale).astype(np.float32))
        ts.append(t + off)
        obj.append(np.full(len(t), k, np.int32))
        off += len(v)
    n_ins = 6
    mats = random_matrices(rng, n_ins, scale)
    times = np.array([-0.5, 0.0, 0.5])
    ins_motion = om = None
    if motion:
        ins_motion = np.tile(np.eye(4), (n_ins, 3, 1, 1))
        om = np.tile(np.eye(4), (3, 3, 1, 1))
        for k, tk in enumerate(times):
            ins_motion[0, k, :3, 3] = np.float64([0.4, -0.2, 0.3]) * tk * scale
            om[0, k, :3, 3] = np.float64([-0.3, 0.1, 0.2]) * tk * scale
    ins = Instances.make(object=np.int32([1, 1, 1, 2, 2, 2]), matrix=mats, motion=ins_motion)
    ins.validate()
    v = np.concatenate(vs)
    t = np.concatenate(ts).astype(np.int32)
    return types.SimpleNamespace(vertices=v, triangles=t, object_index=np.concatenate(obj),
                                 instances=ins, object_motion=om, motion_times=times,
                                 triangle_count=len(t))


def world_triangles(sc, rows_for):
    """(T', 3, 3) float64 world triangles: base ones and each instance's (rows_for(i): 4x4)."""
    v = sc.vertices.astype(np.float64)
    out = [v[sc.triangles[sc.object_index == 0]]]
    for i, o in enumerate(sc.instances.object):
        m = rows_for(i)
        tv = v[sc.triangles[sc.object_index == o]]
        out.append(tv @ m[:3, :3].T + m[:3, 3])
    return np.concatenate(out)


def level_rays(rng, world, n=300):
    """Rays from the scene box and from points on (and one ulp off) world triangles."""
    pts = world.reshape(-1, 3)
    lo, hi = pts.min(0), pts.max(0)
    o = lo + (hi - lo) * rng.random((n, 3))
    on = rng.random(n) < 0.4
    flat = world.reshape(-1, 3).astype(np.float32)
    p, _ = on_triangles(rng, flat, np.arange(len(flat)).reshape(-1, 3), on.sum())
    step = rng.integers(-1, 2, (len(p), 1))
    p = np.where(step > 0, np.nextafter(p, np.float32(np.inf)),
                 np.where(step < 0, np.nextafter(p, np.float32(-np.inf)), p))
    o[on] = p
    d = rng.normal(size=(n, 3))
    graze = rng.random(n) < 0.3
    d[graze, 2] *= 10.0 ** rng.uniform(-6, -2, graze.sum())
    return np.ascontiguousarray(o, np.float32), np.ascontiguousarray(d, np.float32)


def check_against_brute(t, prim, tb, pb, scale, kb=None, k=None):
    np.testing.assert_array_equal(prim >= 0, pb >= 0)
    h = pb >= 0
    assert h.mean() > 0.2
    np.testing.assert_allclose(t[h], tb[h], rtol=1e-3, atol=1e-6 * scale)
    assert np.all(t[h] >= tb[h])
    if k is not None:  # where the walk finds the brute-force t itself, it names its slot
        same = h & (t == tb)
        assert same.mean() > 0.9 * h.mean()
        np.testing.assert_array_equal(k[same], kb[same])


@SETTINGS
@given(seed=st.integers(0, 2**32 - 1), scale=st.sampled_from(SCALES))
def test_instanced_closest_and_any_hit_match_brute_force(seed, scale):
    rng = np.random.default_rng(seed)
    sc = levels_scene(rng, scale)
    acc = SceneAccel.build(sc)
    world = world_triangles(sc, lambda i: sc.instances.matrix[i])
    o, d = level_rays(rng, world)
    n = len(o)
    inf = np.full(n, np.inf, np.float32)
    t, prim, u, v, inst = (np.empty(n, np.float32), np.empty(n, np.int32), np.empty(n, np.float32),
                           np.empty(n, np.float32), np.empty(n, np.int32))
    closest_batch(acc.data, o, d, inf, t, prim, u, v, inst)
    tb, pb, kb = _brute_levels(acc.base.data, acc.protos, acc.imats, acc.iproto, o, d, inf)
    check_against_brute(t, prim, tb, pb, scale, kb, inst)
    # any hit: tmax around the brute-force distance, clear of rounding
    tmax = np.where(np.isfinite(tb), tb * rng.uniform(0.5, 1.5, n), 1.0 * scale).astype(np.float32)
    tl, _, _ = _brute_levels(acc.base.data, acc.protos, acc.imats, acc.iproto, o, d, tmax)
    lo, _, _ = _brute_levels(acc.base.data, acc.protos, acc.imats, acc.iproto, o, d,
                             (tmax * (1 - 1e-3)).astype(np.float32))
    hi, _, _ = _brute_levels(acc.base.data, acc.protos, acc.imats, acc.iproto, o, d,
                             (tmax * (1 + 1e-3)).astype(np.float32))
    clear = np.isfinite(lo) == np.isfinite(hi)
    occ = np.empty(n, np.bool_)
    occluded_batch(acc.data, o, d, tmax, occ)
    np.testing.assert_array_equal(occ[clear], np.isfinite(tl)[clear])
    occluded_batch(acc.data, o, d, inf, occ)
    np.testing.assert_array_equal(occ, pb >= 0)


@njit(cache=True, error_model="numpy")
def _motion_batch(acc, mo, mats, nmov, o, d, tmax):
    n = o.shape[0]
    t = np.empty(n, np.float32)
    p = np.empty(n, np.int32)
    occ = np.empty(n, np.bool_)
    for i in range(n):
        ti, pi, _, _, _ = scene_closest(acc, mo, mats, nmov, o[i, 0], o[i, 1], o[i, 2],
                                        d[i, 0], d[i, 1], d[i, 2], np.inf)
        t[i] = ti
        p[i] = pi
        occ[i] = scene_any(acc, mo, mats, nmov, o[i, 0], o[i, 1], o[i, 2],
                           d[i, 0], d[i, 1], d[i, 2], tmax[i])
    return t, p, occ


@SETTINGS
@given(seed=st.integers(0, 2**32 - 1), scale=st.sampled_from(SCALES),
       time=st.floats(-0.5, 0.5))
def test_moving_closest_and_any_hit_match_brute_force(seed, scale, time):
    """A moving object and a moving instance at a shutter time, beside static
    instances: the static accel, the slots' top tree and their BVHs together
    find what brute force over every frame finds."""
    rng = np.random.default_rng(seed)
    sc = levels_scene(rng, scale, motion=True)
    ms = MotionSet.build(sc)
    assert ms.moving_objects == [0] and ms.moving_instances == [0]
    mats = ms.matrices(time)
    acc = ms.bvh
    # brute force: static base (object 0 excluded: the moving slot holds it) + static
    # instances through their matrices + each moving slot through its row at `time`
    n_static = acc.instance_count
    rows = np.concatenate([acc.imats[1:n_static], mats[:ms.count, :24]])
    blist = List(list(acc.protos) + list(ms.blist))
    slot_of = np.concatenate([acc.iproto[1:n_static], len(acc.protos) + np.arange(ms.count)]).astype(np.int32)
    # world triangles for the rays: moved object 0 and instance 0 at `time`
    v64 = sc.vertices.astype(np.float64)
    m0 = np.vstack([mats[0, :12].reshape(3, 4), [0, 0, 0, 1]])
    m1 = np.vstack([mats[1, :12].reshape(3, 4), [0, 0, 0, 1]])
    base_w = v64[sc.triangles[sc.object_index == 0]] @ m0[:3, :3].T + m0[:3, 3]
    world = [base_w]
    for i, ob in enumerate(sc.instances.object):
        m = m1 if i == 0 else sc.instances.matrix[i]
        world.append(v64[sc.triangles[sc.object_index == ob]] @ m[:3, :3].T + m[:3, 3])
    o, d = level_rays(rng, np.concatenate(world))
    n = len(o)
    inf = np.full(n, np.inf, np.float32)
    tb, pb, _ = _brute_levels(acc.base.data, blist, rows, slot_of, o, d, inf)
    tmax = np.where(np.isfinite(tb), tb * rng.uniform(0.5, 1.5, n), 1.0 * scale).astype(np.float32)
    t, prim, occ = _motion_batch(acc.data, ms.data, mats, ms.count, o, d, tmax)
    check_against_brute(t, prim, tb, pb, scale)
    tl, _, _ = _brute_levels(acc.base.data, blist, rows, slot_of, o, d, tmax)
    lo, _, _ = _brute_levels(acc.base.data, blist, rows, slot_of, o, d, (tmax * (1 - 1e-3)).astype(np.float32))
    hi, _, _ = _brute_levels(acc.base.data, blist, rows, slot_of, o, d, (tmax * (1 + 1e-3)).astype(np.float32))
    clear = np.isfinite(lo) == np.isfinite(hi)
    np.testing.assert_array_equal(occ[clear], np.isfinite(tl)[clear])
