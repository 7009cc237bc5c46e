"""Light sampling for next-event estimation, in Cycles' units (shared/CYCLES.md).

``pack_light_set(scene, mt) -> LightSet`` builds the tables the kernels read:

* ``ltab`` (L, LT_SIZE) float64, one row per analytic light (AMBIENT rows are
  left out: Cycles has no ambient light);
* a power-weighted emitter table over every light, every emissive triangle
  and the world: ``ekind`` (0 light, 1 triangle, 2 world), ``eidx``, ``ecdf``;
  ``tri_sel`` / ``tri_area`` per triangle and ``world`` = (r, g, b, selection
  probability) so that a BSDF-sampled ray that finds an emitter knows the
  probability NEE had of producing it (MIS, Veach 1997).

Selection weights ("power"): point / spot / area P · lum(colour); sun
S · lum · π R² (R the radius of the scene's bounding sphere); emissive
triangle 2 π A · lum(Le) (two-sided); the world a fixed share WORLD_SHARE
beside local emitters (lamps other than suns, emissive triangles: Cycles
weighs those against it per shading point, by 1/d², which one global cdf
cannot); beside suns alone the world is a distant emitter as a sun is,
E · π R² with E the irradiance it gives a surface that faces it:
π · lum(mean radiance of its map) plus the luminance of a Sky Texture sun
disc's irradiance at normal incidence (Cycles' light tree weighs a background
as π × its average radiance, scene/light_tree.cpp, and puts suns and the
background in one distant leaf; its average radiance counts a sky's sun by an
empirical 0.8 / 0.2 mix, scene/light.cpp, which gives the same proportions
to within that 0.8).  A sky whose sun outshines a lamp is then chosen in
proportion to the light it gives (measured on bench/wild.py's sky scene, a
3 W/m² sun lamp beside Blender's default sky: the sunlit ground's MSE at equal
samples went from 30x Cycles' to 1.5-2x with a fixed world share of 0.25
replaced by this weight).

Units (radiance L, intensity I, irradiance S):

=====================  ======================================================
POINT / SPOT r = 0      delta, I = colour · P / (4π) (spot × smoothstep cone)
POINT / SPOT r > 0      L = colour · P / (4π² r²): a sphere, or with soft
                        falloff a disk of radius r facing the shading point;
                        sampled uniformly in the cone (sphere) / on the disk
SUN angle 0             delta, irradiance colour · S
SUN angle a             L = colour · S / (π sin²(a/2)) over the cone a/2,
                        sampled uniformly in the cone
AREA                    L = colour · P / (π A), one-sided along local −Z,
                        × spread factor; sampled uniformly on the shape
emissive triangle       L = material emission, two-sided; uniform on the triangle, or
                        uniform in its solid angle where it is near and large
                        (engine/sphtri.py; triangle_pdf gives MIS the same pdf)
world                   uniform radiance, uniform sphere sampling; a world program:
                        its importance map (engine/world.py), radiance re-evaluated
=====================  ======================================================

Many lights (engine/lighttree.py): where ``pack_light_set`` finds TREE_MIN (16)
or more local emitters (point / spot / area lights, emissive triangles) and
``light_tree`` is on (Cycles' ``use_light_tree``, the add-on's default), they
leave the cdf for one E_TREE entry holding their summed power: the cdf picks
the tree (or a sun, or the world, each with its share as above) and the tree
picks an emitter with a pmf that depends on the shading point and normal
(Conty & Kulla 2018).  ``LT_SEL`` / ``tri_sel`` of a tree emitter then hold the
tree's share only; MIS multiplies in ``light_tree_pmf`` / ``triangle_tree_pmf``
at the vertex the BSDF ray left.  Below TREE_MIN the power cdf stays: a
Cornell box's one or two lamps gain nothing from a pmf per point, and the
traversal (two importances per level) costs more than a short binary search.
``LightSet.sampler`` says which ("tree" / "power"; PATH's stats["path"]).

``sample_light`` returns the incident direction, distance, radiance
(for delta lights: I/d² or the irradiance) and the solid-angle pdf including
the selection probability (delta lights: the selection probability).
"""
import math
from dataclasses import dataclass

import numba as nb
import numpy as np

from .bsdf.frame import make_frame
from .sampling import concentric_disk
from .bsdf.layout import MT_EMIT
from .scene import (AREA_DISK, AREA_ELLIPSE, LIGHT_AREA, LIGHT_POINT, LIGHT_SPOT,
                    LIGHT_SUN)
from ._jit import INLINE
from .world import W_MW, W_SUN, world_sample
from .sphtri import sample as sph_sample, solid_angle, use_solid_angle
from .lighttree import NODE_SIZE, TREE_MIN, build_tree, leaves, tree_pmf, tree_sample

LT_KIND = 0
LT_RGB = 1          # 3: intensity (delta point/spot), radiance (sized lights), irradiance (delta sun)
LT_POS = 4          # 3
LT_N = 7            # 3: area emission direction; sun: unit direction TOWARDS the sun
LT_U = 10           # 3: area full extent along local X (world)
LT_V = 13           # 3: area full extent along local Y
LT_AREA = 16
LT_ELLIPSE = 17     # 1: disk / ellipse shape
LT_RADIUS = 18
LT_SOFT = 19        # 1: soft falloff disk (point / spot with radius)
LT_COS = 20         # spot cos(size/2); sun cos(angle/2)
LT_SMOOTH = 21      # spot smoothstep width (1 − cos_half) · blend
LT_INV = 22         # 9: inverse 3x3 of the light matrix (spot cone frame)
LT_TAN_SPREAD = 31  # tan(spread/2) (inf: no spread)
LT_SPREAD_NORM = 32  # tan(spread/2) − spread/2
LT_SEL = 33         # selection probability
LT_DELTA = 34       # 1: delta light
LT_TREE = 35        # leaf node + 1 in the light tree (0: selected by the power cdf alone)
LT_SIZE = 36

E_LIGHT, E_TRIANGLE, E_WORLD, E_TREE = 0, 1, 2, 3
INF = 1e30
WORLD_SHARE = 0.25   # selection probability of the world beside local emitters


@dataclass
class LightSet:
    ltab: np.ndarray
    ekind: np.ndarray
    eidx: np.ndarray
    ecdf: np.ndarray
    tri_sel: np.ndarray
    tri_area: np.ndarray
    world: np.ndarray
    tree: np.ndarray           # (N, NODE_SIZE) light tree nodes (engine/lighttree.py); N = 0: none
    tri_leaf: np.ndarray       # (T,) int32 leaf node of each emissive triangle in the tree (−1: none)
    count: int                 # emitters in the table (0: nothing to sample)
    skipped: list
    sampler: str = "power"     # "power": one power cdf; "tree": the light tree for local emitters

    def arrays(self):
        return (self.ltab, self.ekind, self.eidx, self.ecdf, self.tri_sel, self.tri_area, self.world,
                self.tree, self.tri_leaf)


def _lum(c):
    c = np.asarray(c, np.float64)
    return float(0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2])


def world_irradiance(scene):
    """Luminance of the irradiance the world gives a surface that faces it: π ·
    the mean radiance of its map (the sun disc left out) + a Sky Texture sun
    disc's irradiance at normal incidence (module doc: the world's selection weight)."""
    w = scene.world_light()[0]
    sun = _lum(w[W_SUN + 5:W_SUN + 8]) if w.shape[0] >= W_SUN + 8 else 0.0
    dome = max(_lum(scene.world) - sun / (4 * math.pi), 0.0)
    return math.pi * dome + max(sun, 0.0)


def pack_light_set(scene, mt=None, light_tree=True):
    """Tables for NEE and MIS of ``scene`` (see the module doc); ``light_tree``:
    local emitters go into a light tree when there are at least TREE_MIN of them."""
    lt = scene.lights
    lo, hi = scene.bounds()
    R = max(0.5 * float(np.linalg.norm(hi - lo)), 1e-3)
    rows, weights, kinds, idx, skipped = [], [], [], [], []
    local = {}                  # entry -> (lo, hi, cone axis, θo) of lights that can go into a tree
    for i in range(lt.count):
        k = int(lt.kind[i])
        if k not in (LIGHT_POINT, LIGHT_SPOT, LIGHT_SUN, LIGHT_AREA):
            skipped.append(f"light '{lt.names[i]}': AMBIENT has no Cycles counterpart (ignored by PATH)")
            continue
        r = np.zeros(LT_SIZE)
        r[LT_KIND] = k
        col = lt.color[i].astype(np.float64)
        P = float(lt.power[i])
        m = lt.matrix[i]
        r[LT_POS:LT_POS + 3] = m[:3, 3]
        r[LT_TAN_SPREAD] = INF
        try:
            r[LT_INV:LT_INV + 9] = np.linalg.inv(m[:3, :3]).reshape(-1)
        except np.linalg.LinAlgError:
            r[LT_INV:LT_INV + 9] = np.eye(3).reshape(-1)
        w = P * _lum(col)
        if k in (LIGHT_POINT, LIGHT_SPOT):
            rad = float(lt.radius[i])
            r[LT_RADIUS] = rad
            r[LT_SOFT] = bool(lt.soft_falloff[i])
            if rad > 0:
                r[LT_RGB:LT_RGB + 3] = col * P / (4 * math.pi ** 2 * rad * rad)
            else:
                r[LT_RGB:LT_RGB + 3] = col * P / (4 * math.pi)
                r[LT_DELTA] = 1
            if k == LIGHT_SPOT:
                half = 0.5 * float(lt.spot_size[i])
                ch = math.cos(half)
                if half >= 0.5 * math.pi:
                    ch = min(ch, 0.0)
                r[LT_COS] = ch
                r[LT_SMOOTH] = (1 - ch) * float(lt.spot_blend[i])
        elif k == LIGHT_SUN:
            d = -m[:3, 2]
            d = d / np.linalg.norm(d)
            r[LT_N:LT_N + 3] = -d
            h = 0.5 * float(lt.angle[i])
            if h < 1e-6:
                r[LT_DELTA] = 1
                r[LT_RGB:LT_RGB + 3] = col * P
                r[LT_COS] = 1.0
            else:
                r[LT_RGB:LT_RGB + 3] = col * P / (math.pi * math.sin(h) ** 2)
                r[LT_COS] = math.cos(h)
            w = P * _lum(col) * math.pi * R * R
        else:
            shape = int(lt.shape[i])
            sx = float(lt.size_x[i])
            sy = float(lt.size_y[i]) if shape in (1, 3) else sx
            U = m[:3, 0] * sx
            V = m[:3, 1] * sy
            n = np.cross(m[:3, 0], m[:3, 1])
            if np.dot(n, m[:3, 2]) < 0:
                n = -n
            n = -n / np.linalg.norm(n)                # emits along local -Z
            A = float(np.linalg.norm(np.cross(U, V)))
            ell = shape in (AREA_DISK, AREA_ELLIPSE)
            if ell:
                A *= math.pi / 4
            if A <= 0:
                skipped.append(f"light '{lt.names[i]}': zero area")
                continue
            r[LT_N:LT_N + 3] = n
            r[LT_U:LT_U + 3] = U
            r[LT_V:LT_V + 3] = V
            r[LT_AREA] = A
            r[LT_ELLIPSE] = ell
            r[LT_RGB:LT_RGB + 3] = col * P / (math.pi * A)
            s = float(lt.spread[i])
            if s < math.pi - 1e-6:
                r[LT_TAN_SPREAD] = math.tan(0.5 * s)
                r[LT_SPREAD_NORM] = math.tan(0.5 * s) - 0.5 * s
        if w <= 0:
            continue
        if k != LIGHT_SUN:
            ext = np.full(3, float(r[LT_RADIUS])) if k != LIGHT_AREA else 0.5 * (np.abs(r[LT_U:LT_U + 3])
                                                                                 + np.abs(r[LT_V:LT_V + 3]))
            local[len(kinds)] = (r[LT_POS:LT_POS + 3] - ext, r[LT_POS:LT_POS + 3] + ext,
                                 r[LT_N:LT_N + 3] if k == LIGHT_AREA else np.array([0.0, 0.0, 1.0]),
                                 0.0 if k == LIGHT_AREA else math.pi)
        kinds.append(E_LIGHT)
        idx.append(len(rows))
        rows.append(r)
        weights.append(w)
    ltab = np.array(rows, np.float64).reshape(-1, LT_SIZE)

    T = scene.triangle_count
    tri_sel = np.zeros(max(T, 1), np.float64)
    tri_area = np.zeros(max(T, 1), np.float64)
    if T:
        v = scene.vertices.astype(np.float64)
        t = scene.triangles
        tri_area[:T] = 0.5 * np.linalg.norm(np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]]), axis=1)
        emis = scene.materials.emission.astype(np.float64)[scene.material]
        emis = _textured_emission(scene, emis)
        le = emis @ np.array([0.2126, 0.7152, 0.0722])
        tw = 2 * math.pi * tri_area[:T] * le
        em = np.nonzero(tw > 0)[0]
        kinds.extend([E_TRIANGLE] * len(em))
        idx.extend(em.tolist())
        weights.extend(tw[em].tolist())
    wl = world_irradiance(scene)
    if wl > 0:
        kinds.append(E_WORLD)
        idx.append(0)
        if local or (T and em.size):
            # beside local emitters (whose importance Cycles weighs per shading point) a
            # fixed share: the global cdf cannot follow their 1/d², and Cycles 5.0's
            # coated-emitter NEE (bug #158969) makes the image depend on that balance
            rest = float(np.sum(weights))
            weights.append(rest * WORLD_SHARE / (1 - WORLD_SHARE))
        else:
            weights.append(wl * math.pi * R * R)
    weights = np.asarray(weights, np.float64)
    count = len(kinds)
    kinds = np.asarray(kinds, np.int32)
    idx = np.asarray(idx, np.int32)
    in_tree = np.zeros(count, bool)
    in_tree[list(local)] = True
    if T and kinds.size:
        in_tree[kinds == E_TRIANGLE] = True
    tree = np.zeros((0, NODE_SIZE))
    tri_leaf = np.full(0, -1, np.int32)
    sampler = "power"
    if light_tree and int(in_tree.sum()) >= TREE_MIN:
        tree, tri_leaf = _build_tree(scene, kinds, idx, weights, in_tree, local, T)
        tw_sum = float(weights[in_tree].sum())
        keep = ~in_tree
        kinds = np.append(kinds[keep], np.int32(E_TREE))
        idx = np.append(idx[keep], np.int32(0))
        weights = np.append(weights[keep], tw_sum)
        sampler = "tree"
    total = weights.sum()
    ecdf = np.zeros(len(weights) + 1)
    if total > 0:
        ecdf[1:] = np.cumsum(weights) / total
        ecdf[-1] = 1.0
    sel = weights / total if total > 0 else weights
    world = scene.world_light()[0].copy()        # engine/world.py: (r, g, b, sel, program, map...)
    world[:3] = scene.world
    for j, (k, ix) in enumerate(zip(kinds, idx)):
        if k == E_LIGHT:
            ltab[ix, LT_SEL] = sel[j]
        elif k == E_TRIANGLE:
            tri_sel[ix] = sel[j]
        elif k == E_WORLD:
            world[3] = sel[j]
        else:                                     # the tree's share; its pmf is per point
            lk, li, lf = leaves(tree)
            ltab[li[lk == E_LIGHT], LT_SEL] = sel[j]
            ltab[li[lk == E_LIGHT], LT_TREE] = lf[lk == E_LIGHT] + 1
            tri_sel[li[lk == E_TRIANGLE]] = sel[j]
    return LightSet(ltab=np.ascontiguousarray(ltab), ekind=kinds, eidx=idx, ecdf=ecdf, tri_sel=tri_sel,
                    tri_area=tri_area, world=world, tree=tree, tri_leaf=tri_leaf, count=count,
                    skipped=skipped, sampler=sampler)


def _build_tree(scene, kinds, idx, weights, in_tree, local, T):
    """The light tree over the entries ``in_tree`` (lighttree.build_tree): (tree, tri_leaf)."""
    sel = np.flatnonzero(in_tree)
    M = sel.size
    lo, hi, axis = np.zeros((M, 3)), np.zeros((M, 3)), np.zeros((M, 3))
    tho = np.full(M, math.pi)
    the = np.full(M, 0.5 * math.pi)
    axis[:, 2] = 1.0
    for m, j in enumerate(sel):
        if j in local:
            lo[m], hi[m], axis[m], tho[m] = local[j]
    tm = kinds[sel] == E_TRIANGLE
    if tm.any():                          # two-sided emitters: θo = π (no orientation bound)
        t = scene.triangles[idx[sel[tm]]]
        v = scene.vertices.astype(np.float64)
        p = v[t]                          # (n, 3, 3)
        lo[tm], hi[tm] = p.min(axis=1), p.max(axis=1)
    tree = build_tree(lo, hi, weights[sel], axis, tho, the, kinds[sel], idx[sel])
    tri_leaf = np.full(max(T, 1), -1, np.int32)
    lk, li, lf = leaves(tree)
    tri_leaf[li[lk == E_TRIANGLE]] = lf[lk == E_TRIANGLE]
    return tree, tri_leaf


# ---------------------------------------------------------------- kernels
@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _smoothstep(f):
    if f <= 0.0:
        return 0.0
    if f >= 1.0:
        return 1.0
    return f * f * (3.0 - 2.0 * f)


@nb.njit(cache=True)
def spot_attenuation(ltab, i, wx, wy, wz):
    """Cycles' spot cone factor for the world vector w from the light to the point
    (in the light's local frame, so object scale squashes the cone)."""
    b = LT_INV
    lx = ltab[i, b + 0] * wx + ltab[i, b + 1] * wy + ltab[i, b + 2] * wz
    ly = ltab[i, b + 3] * wx + ltab[i, b + 4] * wy + ltab[i, b + 5] * wz
    lz = ltab[i, b + 6] * wx + ltab[i, b + 7] * wy + ltab[i, b + 8] * wz
    ln = math.sqrt(lx * lx + ly * ly + lz * lz)
    if ln == 0.0:
        return 0.0
    cos_a = -lz / ln
    smooth = ltab[i, LT_SMOOTH]
    if smooth > 0.0:
        return _smoothstep((cos_a - ltab[i, LT_COS]) / smooth)
    return 1.0 if cos_a > ltab[i, LT_COS] else 0.0


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def spread_factor(ltab, i, cos_l):
    """Cycles' area-light spread: max((tan(s/2) − tan θ) / (tan(s/2) − s/2), 0)."""
    ts = ltab[i, LT_TAN_SPREAD]
    if ts >= INF:
        return 1.0
    if cos_l <= 0.0:
        return 0.0
    tan_t = math.sqrt(max(0.0, 1.0 - cos_l * cos_l)) / cos_l
    return max((ts - tan_t) / ltab[i, LT_SPREAD_NORM], 0.0)


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _one_minus_cos_cone(r2, d2):
    """1 − cosθmax of a sphere of radius² r2 seen from distance² d2, stably."""
    s2 = r2 / d2
    return s2 / (1.0 + math.sqrt(max(0.0, 1.0 - s2)))


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _cone_dir(ax, ay, az, one_minus_cos, u1, u2):
    """Uniform direction in the cone about unit a with 1 − cosθmax given."""
    omc = u1 * one_minus_cos
    cos_t = 1.0 - omc
    sin_t = math.sqrt(max(0.0, omc * (2.0 - omc)))
    phi = 2.0 * math.pi * u2
    tx, ty, tz, bx, by, bz = make_frame(ax, ay, az)
    x = sin_t * math.cos(phi)
    y = sin_t * math.sin(phi)
    return x * tx + y * bx + cos_t * ax, x * ty + y * by + cos_t * ay, x * tz + y * bz + cos_t * az, cos_t


@nb.njit(cache=True)
def _sample_analytic(ltab, i, px, py, pz, u1, u2):
    """(wx, wy, wz, dist, Lr, Lg, Lb, pdf_geometric, delta) for light row i."""
    k = int(ltab[i, LT_KIND])
    z = (0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, False)
    if k == LIGHT_SUN:
        nx, ny, nz = ltab[i, LT_N], ltab[i, LT_N + 1], ltab[i, LT_N + 2]
        if ltab[i, LT_DELTA] > 0.0:
            return nx, ny, nz, INF, ltab[i, LT_RGB], ltab[i, LT_RGB + 1], ltab[i, LT_RGB + 2], 1.0, True
        omc = 1.0 - ltab[i, LT_COS]
        wx, wy, wz, _c = _cone_dir(nx, ny, nz, omc, u1, u2)
        return (wx, wy, wz, INF, ltab[i, LT_RGB], ltab[i, LT_RGB + 1], ltab[i, LT_RGB + 2],
                1.0 / (2.0 * math.pi * omc), False)
    cx, cy, cz = ltab[i, LT_POS], ltab[i, LT_POS + 1], ltab[i, LT_POS + 2]
    if k == LIGHT_AREA:
        if ltab[i, LT_ELLIPSE] > 0.0:
            a, b = concentric_disk(u1, u2)
            a *= 0.5
            b *= 0.5
        else:
            a, b = u1 - 0.5, u2 - 0.5
        qx = cx + a * ltab[i, LT_U] + b * ltab[i, LT_V]
        qy = cy + a * ltab[i, LT_U + 1] + b * ltab[i, LT_V + 1]
        qz = cz + a * ltab[i, LT_U + 2] + b * ltab[i, LT_V + 2]
        dx, dy, dz = qx - px, qy - py, qz - pz
        d2 = dx * dx + dy * dy + dz * dz
        if d2 <= 0.0:
            return z
        d = math.sqrt(d2)
        wx, wy, wz = dx / d, dy / d, dz / d
        cos_l = -(wx * ltab[i, LT_N] + wy * ltab[i, LT_N + 1] + wz * ltab[i, LT_N + 2])
        if cos_l <= 0.0:
            return z
        s = spread_factor(ltab, i, cos_l)
        return (wx, wy, wz, d, s * ltab[i, LT_RGB], s * ltab[i, LT_RGB + 1], s * ltab[i, LT_RGB + 2],
                d2 / (cos_l * ltab[i, LT_AREA]), False)
    # point / spot
    dx, dy, dz = cx - px, cy - py, cz - pz
    d2 = dx * dx + dy * dy + dz * dz
    if d2 <= 0.0:
        return z
    d = math.sqrt(d2)
    ax, ay, az = dx / d, dy / d, dz / d
    att = 1.0
    if k == LIGHT_SPOT:
        att = spot_attenuation(ltab, i, -dx, -dy, -dz)
        if att <= 0.0:
            return z
    Lr, Lg, Lb = att * ltab[i, LT_RGB], att * ltab[i, LT_RGB + 1], att * ltab[i, LT_RGB + 2]
    if ltab[i, LT_DELTA] > 0.0:
        return ax, ay, az, d, Lr / d2, Lg / d2, Lb / d2, 1.0, True
    r = ltab[i, LT_RADIUS]
    if ltab[i, LT_SOFT] > 0.0:
        # disk of radius r through the centre, facing the shading point
        tx, ty, tz, bx, by, bz = make_frame(ax, ay, az)
        a, b = concentric_disk(u1, u2)
        qx = cx + r * (a * tx + b * bx)
        qy = cy + r * (a * ty + b * by)
        qz = cz + r * (a * tz + b * bz)
        ex, ey, ez = qx - px, qy - py, qz - pz
        e2 = ex * ex + ey * ey + ez * ez
        e = math.sqrt(e2)
        wx, wy, wz = ex / e, ey / e, ez / e
        cos_l = wx * ax + wy * ay + wz * az
        if cos_l <= 0.0:
            return z
        return wx, wy, wz, e, Lr, Lg, Lb, e2 / (cos_l * math.pi * r * r), False
    if d2 <= r * r:
        return z
    omc = _one_minus_cos_cone(r * r, d2)
    wx, wy, wz, cos_t = _cone_dir(ax, ay, az, omc, u1, u2)
    sin2 = max(0.0, 1.0 - cos_t * cos_t)
    t = d * cos_t - math.sqrt(max(0.0, r * r - d2 * sin2))
    return wx, wy, wz, t, Lr, Lg, Lb, 1.0 / (2.0 * math.pi * omc), False


# barycentric points (corners 1, 2) a textured emitter's triangle is averaged over for its
# selection weight: the centroid and six points towards the corners and edges
_EMIT_POINTS = np.array([[1 / 3, 1 / 3], [0.1, 0.1], [0.8, 0.1], [0.1, 0.8], [0.45, 0.1],
                         [0.45, 0.45], [0.1, 0.45]])
TEXTURED_FLOOR = 1e-3      # share of the mean weight kept by a textured triangle that looked dark


def _textured_emission(scene, emis):
    """(T,3) emission per triangle: node materials that vary over the surface and
    can emit are averaged over _EMIT_POINTS of each triangle.  A triangle whose
    points all read black keeps a small weight: NEE must be able to pick every
    triangle that may emit somewhere (unbiased; only the variance depends on
    the weights)."""
    table = scene.shader_table()
    if not table.any_varying:
        return emis
    can = np.array([p is not None and table.varying[i] and "emission" in p.uses
                    for i, p in enumerate(table.programs)] + [False])
    tris = np.flatnonzero(can[np.minimum(scene.material, len(can) - 1)])
    if tris.size == 0:
        return emis
    from .bsdf.layout import MT_EMIT
    from .shader import eval_rows
    K = len(_EMIT_POINTS)
    rows = eval_rows(table, scene, np.repeat(tris, K), np.tile(_EMIT_POINTS[:, 0], tris.size),
                     np.tile(_EMIT_POINTS[:, 1], tris.size))
    e = rows[:, MT_EMIT:MT_EMIT + 3].reshape(tris.size, K, 3).mean(axis=1)
    emis = emis.copy()
    emis[tris] = e
    dark = e.max(axis=1) <= 0
    if dark.any():
        floor = TEXTURED_FLOOR * max(float(e.max(axis=1).mean()), 1e-6)
        emis[tris[dark]] = floor
    return emis


@nb.njit(cache=True)
def sample_light(ltab, ekind, eidx, ecdf, tri_sel, tri_area, world, tree, tri_leaf, verts, tris, mat, mt,
                 px, py, pz, nx, ny, nz, u_sel, u1, u2):
    """One NEE sample from the point p: (wx, wy, wz, dist, Lr, Lg, Lb, pdf, delta,
    tri, b1, b2).

    pdf is per solid angle and includes the selection probability (delta
    lights: the selection probability alone); pdf 0 means no sample.  tri >= 0:
    the emissive triangle sampled, at barycentrics (b1, b2) of its corners 1, 2
    (a node material that varies re-evaluates its emission there); -2 the world (a world
    program re-evaluates its radiance along w; the radiance returned is the world's mean);
    -1 otherwise.  n: the shading normal for the light tree's cos bound (0: none)."""
    n = ekind.shape[0]
    if n == 0:
        return 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, False, -1, 0.0, 0.0
    lo, hi = 0, n
    while lo + 1 < hi:                   # largest j with ecdf[j] <= u_sel
        mid = (lo + hi) // 2
        if ecdf[mid] <= u_sel:
            lo = mid
        else:
            hi = mid
    j = lo
    sel = ecdf[j + 1] - ecdf[j]
    if sel <= 0.0:
        return 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, False, -1, 0.0, 0.0
    k = ekind[j]
    i = eidx[j]
    if k == E_TREE:                      # the light tree's share: its pmf seen from p
        k, i, _leaf, pmf = tree_sample(tree, px, py, pz, nx, ny, nz,
                                       min((u_sel - ecdf[j]) / sel, 0.9999999999999999))
        sel *= pmf
        if sel <= 0.0:
            return 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, False, -1, 0.0, 0.0
    if k == E_LIGHT:
        wx, wy, wz, d, Lr, Lg, Lb, pdf, delta = _sample_analytic(ltab, i, px, py, pz, u1, u2)
        return wx, wy, wz, d, Lr, Lg, Lb, pdf * sel, delta, -1, 0.0, 0.0
    if k == E_WORLD:
        if world[W_MW] > 0.0:                       # the world's importance map
            wx, wy, wz, pdf = world_sample(world, u1, u2)
            return wx, wy, wz, INF, world[0], world[1], world[2], pdf * sel, False, -2, 0.0, 0.0
        z = 1.0 - 2.0 * u1
        s = math.sqrt(max(0.0, 1.0 - z * z))
        phi = 2.0 * math.pi * u2
        return (s * math.cos(phi), s * math.sin(phi), z, INF, world[0], world[1], world[2],
                sel / (4.0 * math.pi), False, -2, 0.0, 0.0)
    t = i
    i0, i1, i2 = tris[t, 0], tris[t, 1], tris[t, 2]
    ax, ay, az = verts[i1, 0] - verts[i0, 0], verts[i1, 1] - verts[i0, 1], verts[i1, 2] - verts[i0, 2]
    bx, by, bz = verts[i2, 0] - verts[i0, 0], verts[i2, 1] - verts[i0, 1], verts[i2, 2] - verts[i0, 2]
    nx, ny, nz = ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx
    ln = math.sqrt(nx * nx + ny * ny + nz * nz)
    v0x, v0y, v0z = verts[i0, 0], verts[i0, 1], verts[i0, 2]
    if use_solid_angle(px, py, pz, v0x, v0y, v0z, v0x + ax, v0y + ay, v0z + az, v0x + bx, v0y + by, v0z + bz):
        # near and large: uniform in the solid angle (engine/sphtri.py), pdf 1 / Ω
        wx, wy, wz, om = sph_sample(px, py, pz, v0x, v0y, v0z, v0x + ax, v0y + ay, v0z + az,
                                    v0x + bx, v0y + by, v0z + bz, u1, u2)
        den = wx * nx + wy * ny + wz * nz
        if not (om > 0.0) or den == 0.0:
            return 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, False, -1, 0.0, 0.0
        d = ((v0x - px) * nx + (v0y - py) * ny + (v0z - pz) * nz) / den
        if not (d > 0.0):
            return 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, False, -1, 0.0, 0.0
        # the point's barycentrics (a varying emission is evaluated there)
        ex, ey, ez = px + d * wx - v0x, py + d * wy - v0y, pz + d * wz - v0z
        g11, g12, g22 = ax * ax + ay * ay + az * az, ax * bx + ay * by + az * bz, bx * bx + by * by + bz * bz
        e1, e2 = ex * ax + ey * ay + ez * az, ex * bx + ey * by + ez * bz
        det = g11 * g22 - g12 * g12
        b1 = min(max((g22 * e1 - g12 * e2) / det, 0.0), 1.0) if det > 0.0 else 1.0 / 3.0
        b2 = min(max((g11 * e2 - g12 * e1) / det, 0.0), 1.0 - b1) if det > 0.0 else 1.0 / 3.0
        m = mat[t]
        return (wx, wy, wz, d, mt[m, MT_EMIT], mt[m, MT_EMIT + 1], mt[m, MT_EMIT + 2],
                sel / om, False, t, b1, b2)
    su = math.sqrt(u1)
    b0 = 1.0 - su
    b1 = u2 * su
    b2 = 1.0 - b0 - b1
    qx = b0 * verts[i0, 0] + b1 * verts[i1, 0] + b2 * verts[i2, 0]
    qy = b0 * verts[i0, 1] + b1 * verts[i1, 1] + b2 * verts[i2, 1]
    qz = b0 * verts[i0, 2] + b1 * verts[i1, 2] + b2 * verts[i2, 2]
    dx, dy, dz = qx - px, qy - py, qz - pz
    d2 = dx * dx + dy * dy + dz * dz
    if d2 <= 0.0 or ln == 0.0:
        return 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, False, -1, 0.0, 0.0
    d = math.sqrt(d2)
    wx, wy, wz = dx / d, dy / d, dz / d
    cos_l = abs(wx * nx + wy * ny + wz * nz) / ln
    if cos_l <= 1e-12:
        return 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, False, -1, 0.0, 0.0
    m = mat[t]
    return (wx, wy, wz, d, mt[m, MT_EMIT], mt[m, MT_EMIT + 1], mt[m, MT_EMIT + 2],
            sel * d2 / (cos_l * tri_area[t]), False, t, b1, b2)


@nb.njit(cache=True, error_model="numpy")
def triangle_pdf(verts, tris, tri_area, t, px, py, pz, dist, cos_l):
    """Solid-angle pdf (selection not included) with which sample_light draws the
    direction from p to emissive triangle t, met at distance dist with |cos θ_l| =
    cos_l: 1 / Ω where it samples the solid angle (engine/sphtri.py's rule), else
    dist² / (cos_l A)."""
    i0, i1, i2 = tris[t, 0], tris[t, 1], tris[t, 2]
    if use_solid_angle(px, py, pz, verts[i0, 0], verts[i0, 1], verts[i0, 2], verts[i1, 0], verts[i1, 1],
                       verts[i1, 2], verts[i2, 0], verts[i2, 1], verts[i2, 2]):
        om = solid_angle(px, py, pz, verts[i0, 0], verts[i0, 1], verts[i0, 2], verts[i1, 0], verts[i1, 1],
                         verts[i1, 2], verts[i2, 0], verts[i2, 1], verts[i2, 2])
        return 1.0 / om if om > 0.0 else 0.0
    return dist * dist / (max(cos_l, 1e-12) * tri_area[t])


# The two tree pmfs are called, not inlined, and only behind a cheap test in PATH
# (LT_TREE > 0, tri_leaf non-empty): inlined into _trace_sample they made the
# few-lights Cornell box 1.5x slower (64 spp 128²: 1.9 s -> 2.9 s) with no tree in use.
@nb.njit(cache=True, error_model="numpy")
def light_tree_pmf(ltab, tree, i, px, py, pz, nx, ny, nz):
    """The light tree's probability of choosing analytic light i from p (normal n);
    1 for a light the power cdf selects alone.  Multiplies light_hit's pdf for MIS."""
    leaf = int(ltab[i, LT_TREE]) - 1
    if leaf < 0:
        return 1.0
    return tree_pmf(tree, leaf, px, py, pz, nx, ny, nz)


@nb.njit(cache=True, error_model="numpy")
def triangle_tree_pmf(tri_leaf, tree, t, px, py, pz, nx, ny, nz):
    """The light tree's probability of choosing emissive triangle t from p (normal n);
    1 without a tree.  Multiplies tri_sel[t] for MIS."""
    if tri_leaf.shape[0] == 0 or tri_leaf[t] < 0:
        return 1.0
    return tree_pmf(tree, tri_leaf[t], px, py, pz, nx, ny, nz)


@nb.njit(cache=True)
def light_hit(ltab, i, ox, oy, oz, dx, dy, dz, tmax):
    """Does the ray (unit d) meet analytic light i before tmax?  Returns
    (t, Lr, Lg, Lb, pdf) with pdf the solid-angle pdf NEE has for this
    direction (including selection); t < 0 for a miss.  Delta lights are
    never hit."""
    miss = (-1.0, 0.0, 0.0, 0.0, 0.0)
    if ltab[i, LT_DELTA] > 0.0:
        return miss
    k = int(ltab[i, LT_KIND])
    sel = ltab[i, LT_SEL]
    if k == LIGHT_SUN:
        if tmax < INF:
            return miss
        c = dx * ltab[i, LT_N] + dy * ltab[i, LT_N + 1] + dz * ltab[i, LT_N + 2]
        if c < ltab[i, LT_COS]:
            return miss
        omc = 1.0 - ltab[i, LT_COS]
        return INF, ltab[i, LT_RGB], ltab[i, LT_RGB + 1], ltab[i, LT_RGB + 2], sel / (2.0 * math.pi * omc)
    cx, cy, cz = ltab[i, LT_POS], ltab[i, LT_POS + 1], ltab[i, LT_POS + 2]
    if k == LIGHT_AREA:
        nx, ny, nz = ltab[i, LT_N], ltab[i, LT_N + 1], ltab[i, LT_N + 2]
        den = dx * nx + dy * ny + dz * nz
        if den >= 0.0:
            return miss
        t = ((cx - ox) * nx + (cy - oy) * ny + (cz - oz) * nz) / den
        if t <= 0.0 or t >= tmax:
            return miss
        qx, qy, qz = ox + t * dx - cx, oy + t * dy - cy, oz + t * dz - cz
        ux, uy, uz = ltab[i, LT_U], ltab[i, LT_U + 1], ltab[i, LT_U + 2]
        vx, vy, vz = ltab[i, LT_V], ltab[i, LT_V + 1], ltab[i, LT_V + 2]
        a = (qx * ux + qy * uy + qz * uz) / (ux * ux + uy * uy + uz * uz)
        b = (qx * vx + qy * vy + qz * vz) / (vx * vx + vy * vy + vz * vz)
        if ltab[i, LT_ELLIPSE] > 0.0:
            if 4.0 * (a * a + b * b) > 1.0:
                return miss
        elif abs(a) > 0.5 or abs(b) > 0.5:
            return miss
        cos_l = -den
        s = spread_factor(ltab, i, cos_l)
        return (t, s * ltab[i, LT_RGB], s * ltab[i, LT_RGB + 1], s * ltab[i, LT_RGB + 2],
                sel * t * t / (cos_l * ltab[i, LT_AREA]))
    # point / spot with radius
    r = ltab[i, LT_RADIUS]
    ex, ey, ez = cx - ox, cy - oy, cz - oz
    e2 = ex * ex + ey * ey + ez * ez
    if e2 <= 0.0:
        return miss
    att = 1.0
    if k == LIGHT_SPOT:
        att = spot_attenuation(ltab, i, -ex, -ey, -ez)
        if att <= 0.0:
            return miss
    if ltab[i, LT_SOFT] > 0.0:
        e = math.sqrt(e2)
        ax, ay, az = ex / e, ey / e, ez / e           # disk normal points back at o
        den = dx * ax + dy * ay + dz * az
        if den <= 0.0:
            return miss
        t = e / den
        if t >= tmax:
            return miss
        qx, qy, qz = ox + t * dx - cx, oy + t * dy - cy, oz + t * dz - cz
        if qx * qx + qy * qy + qz * qz > r * r:
            return miss
        return (t, att * ltab[i, LT_RGB], att * ltab[i, LT_RGB + 1], att * ltab[i, LT_RGB + 2],
                sel * t * t / (den * math.pi * r * r))
    if e2 <= r * r:
        return miss
    b = ex * dx + ey * dy + ez * dz
    disc = b * b - (e2 - r * r)
    if disc < 0.0 or b <= 0.0:
        return miss
    t = b - math.sqrt(disc)
    if t <= 0.0 or t >= tmax:
        return miss
    omc = _one_minus_cos_cone(r * r, e2)
    return (t, att * ltab[i, LT_RGB], att * ltab[i, LT_RGB + 1], att * ltab[i, LT_RGB + 2],
            sel / (2.0 * math.pi * omc))
