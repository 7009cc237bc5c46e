"""What the radiosity system starts from: the emitted radiosity E of every
patch, in W/m² (radiosity units, B = π L for a Lambert surface).

* Emissive materials: radiance Le (two-sided, Cycles' mesh emission) →
  E = π Le on the patch's front side.
* Area lights (``area_lights="patches"``, the default) are patches
  (patches.light_geometry): emission E = π L = colour · P / A, reflectance 0,
  one-sided along the light's −Z.  Their form factors to every patch come
  from ``light_patch_factors`` (exact unoccluded point-to-polygon factor ×
  a cosine-weighted visibility ratio from ``light_samples`` shadow rays), the
  accuracy of the old direct shot at the same ray count.  A spread below
  180° cannot be emitted by a diffuse patch: such lights are shot once.
* The other Blender lights are not geometry, so they are *shot once*: each patch's
  direct irradiance H from every light (shadow rays through the BVH at the
  patch's sample points) enters as the reflected term ρ H of E:
    - AREA: radiance L = P / (π A) (A = size_x size_y × object scale, × π/4
      for disk/ellipse), one-sided along local −Z; ``light_samples`` stratified
      points on the light, H += L cosθ cosθ_l A / (r² n) (the point-to-area
      estimator).
    - POINT / SPOT: E = P cosθ / (4π d²) (× Cycles' spot smoothstep); the
      radius is ignored (a point at the centre).
    - SUN: E = S cosθ, angle ignored.
* Mesh emission is two-sided (Cycles): a patch emits from its front; the back
  faces of emissive triangles are shot once (back_emission_irradiance).
* The world background (uniform radiance Lw) reaches a patch through the
  directions that escape the scene: H_env = π Lw × (fraction of cosine-
  distributed rays that miss everything).

``light_irradiance`` is also the HYBRID display's direct-light estimator at a
shading point.
"""
import math

import numba as nb
import numpy as np

from ..accel.offset import spawn
from ..accel.traverse import any_hit
from ..lights import LP_INV, LP_SIZE, pack_lights, spot_factor
from ..scene import AREA_DISK, AREA_ELLIPSE, LIGHT_AREA, LIGHT_POINT, LIGHT_SPOT, LIGHT_SUN
from ..sampling import concentric_disk, mix32, rand
from .formfactors import point_polygon_ff
from .._jit import INLINE
from ..shader.closure import CL_SIZE
from ..shader.hit import RAY_BAKE, RAY_DIFFUSE, RAY_REFLECT, SD_SIZE
from ..world import W_DATA, W_PROG, W_SUN, background

# Extra columns after pack_lights' layout (area light frame).
LR_U = LP_SIZE          # 3: world half-extent axis x (size_x / 2 along local X)
LR_V = LP_SIZE + 3      # 3: world half-extent axis y
LR_RAD = LP_SIZE + 6    # 3: area radiance L = colour · P / (π A)
LR_DISK = LP_SIZE + 9   # 1 for disk / ellipse shapes
LR_SIZE = LP_SIZE + 10


def pack_radiosity_lights(lights):
    """(L, LR_SIZE) float64: ``pack_lights`` plus the area-light frame."""
    base = pack_lights(lights)
    L = lights.count
    out = np.zeros((max(L, 1), LR_SIZE))
    out[:L, :LP_SIZE] = base
    out[:L, LR_SIZE - 1] = 0
    for i in range(L):
        if lights.kind[i] != LIGHT_AREA:
            continue
        m = lights.matrix[i, :3, :3]
        sx = lights.size_x[i]
        sy = sx if lights.shape[i] in (0, AREA_DISK) else lights.size_y[i]
        u = m[:, 0] * sx * 0.5
        v = m[:, 1] * sy * 0.5
        area = 4.0 * np.linalg.norm(np.cross(u, v))
        disk = lights.shape[i] in (AREA_DISK, AREA_ELLIPSE)
        if disk:
            area *= math.pi / 4.0
        out[i, LR_U:LR_U + 3] = u
        out[i, LR_V:LR_V + 3] = v
        if area > 0:
            out[i, LR_RAD:LR_RAD + 3] = lights.color[i] * lights.power[i] / (math.pi * area)
        out[i, LR_DISK] = 1.0 if disk else 0.0
    if L == 0:
        out[0, 0] = -1.0
        return out[:0]
    return np.ascontiguousarray(out)


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _visible(bvh, vis, ox, oy, oz, dx, dy, dz, tmax, gx, gy, gz):
    """The segment o + t d, 0 < t < tmax, meets nothing (vis as light_irradiance).
    The side test proves it when d leaves g's plane outwards (o lies on that side
    too, offset along a normal facing g, and the body lies behind it); any other
    segment is traced: behind the plane, where a smooth shading normal may still
    face the light, the ray's own answer stands, as without the plan."""
    if vis == 0 or (vis == 2 and dx * gx + dy * gy + dz * gz > 0.0):
        return True
    return not any_hit(bvh, ox, oy, oz, dx, dy, dz, tmax)


@nb.njit(cache=True)
def light_irradiance(bvh, lr, px, py, pz, nx, ny, nz, key, sample, nsamp, vis, gx, gy, gz):
    """Direct irradiance (W/m², RGB) at p with unit normal n from every light,
    with shadow rays.  Area lights take ``nsamp`` stratified points (an
    m x m jittered grid, m = ceil(sqrt(nsamp))) drawn from stream ``key`` at
    ``sample``.

    vis is the render plan's visibility test (integrators/common.py
    plan_flags): 1 shadow rays; 0 nothing can block a light (no ray); 2 one
    closed convex body lit from outside, p on its outer side with g its
    outward geometric normal: a light point in front of g's plane is visible
    (no ray), any other is traced.  g is read only when vis == 2."""
    hr = 0.0
    hg = 0.0
    hb = 0.0
    ox, oy, oz = spawn(bvh, px, py, pz, nx, ny, nz)
    for li in range(lr.shape[0]):
        kind = int(lr[li, 0])
        if kind == LIGHT_SUN:
            lx, ly, lz = -lr[li, 7], -lr[li, 8], -lr[li, 9]
            c = lx * nx + ly * ny + lz * nz
            if c > 0.0 and _visible(bvh, vis, ox, oy, oz, lx, ly, lz, math.inf, gx, gy, gz):
                hr += lr[li, 1] * c
                hg += lr[li, 2] * c
                hb += lr[li, 3] * c
        elif kind == LIGHT_POINT or kind == LIGHT_SPOT:
            wx, wy, wz = lr[li, 4] - px, lr[li, 5] - py, lr[li, 6] - pz
            d2 = wx * wx + wy * wy + wz * wz
            if d2 <= 0.0:
                continue
            d = math.sqrt(d2)
            c = (wx * nx + wy * ny + wz * nz) / d
            if c <= 0.0:
                continue
            f = c / (4.0 * math.pi * d2)
            if kind == LIGHT_SPOT:
                f *= spot_factor(lr, li, -wx, -wy, -wz)
            if f > 0.0 and _visible(bvh, vis, ox, oy, oz, lr[li, 4] - ox, lr[li, 5] - oy,
                                    lr[li, 6] - oz, 1.0 - 1e-6, gx, gy, gz):
                hr += lr[li, 1] * f
                hg += lr[li, 2] * f
                hb += lr[li, 3] * f
        elif kind == LIGHT_AREA:
            m = int(math.ceil(math.sqrt(nsamp)))
            ns = m * m
            acc = 0.0
            dzx, dzy, dzz = lr[li, 7], lr[li, 8], lr[li, 9]      # emission direction
            ux, uy, uz = lr[li, LR_U], lr[li, LR_U + 1], lr[li, LR_U + 2]
            vx, vy, vz = lr[li, LR_V], lr[li, LR_V + 1], lr[li, LR_V + 2]
            cr = uy * vz - uz * vy
            cg = uz * vx - ux * vz
            cb = ux * vy - uy * vx
            area = 4.0 * math.sqrt(cr * cr + cg * cg + cb * cb)
            if lr[li, LR_DISK] > 0.0:
                area *= 0.25 * math.pi
            for s in range(ns):
                a = (s % m + rand(key, sample, 64 + 2 * li)) / m
                b = (s // m + rand(key, sample, 65 + 2 * li)) / m
                if lr[li, LR_DISK] > 0.0:
                    a, b = concentric_disk(a, b)
                else:
                    a, b = 2.0 * a - 1.0, 2.0 * b - 1.0
                qx = lr[li, 4] + a * ux + b * vx
                qy = lr[li, 5] + a * uy + b * vy
                qz = lr[li, 6] + a * uz + b * vz
                wx, wy, wz = qx - px, qy - py, qz - pz
                d2 = wx * wx + wy * wy + wz * wz
                if d2 <= 0.0:
                    continue
                d = math.sqrt(d2)
                c = (wx * nx + wy * ny + wz * nz) / d
                cl = -(wx * dzx + wy * dzy + wz * dzz) / d   # light faces p: emission dir · (p − q) > 0
                if c <= 0.0 or cl <= 0.0:
                    continue
                if not _visible(bvh, vis, ox, oy, oz, qx - ox, qy - oy, qz - oz, 1.0 - 1e-6, gx, gy, gz):
                    continue
                acc += c * cl / d2
            acc *= area / ns
            hr += lr[li, LR_RAD] * acc
            hg += lr[li, LR_RAD + 1] * acc
            hb += lr[li, LR_RAD + 2] * acc
    return hr, hg, hb


@nb.njit(cache=True, parallel=True)
def _patch_direct(bvh, lr, pts, nrm, nsamp, seed, out):
    P = pts.shape[0]
    k = pts.shape[1]
    for i in nb.prange(P):
        r = 0.0
        g = 0.0
        b = 0.0
        key = mix32(np.uint32(i) ^ np.uint32(seed * 0x9E3779B9 & 0xFFFFFFFF))
        for s in range(k):
            hr, hg, hb = light_irradiance(bvh, lr, pts[i, s, 0], pts[i, s, 1], pts[i, s, 2],
                                          nrm[i, 0], nrm[i, 1], nrm[i, 2], key, s, nsamp,
                                          1, 0.0, 0.0, 0.0)
            r += hr
            g += hg
            b += hb
        out[i, 0] = r / k
        out[i, 1] = g / k
        out[i, 2] = b / k


def direct_irradiance(scene, bvh, patches, pts, light_samples=16, seed=0, mask=None):
    """(P, 3) float64 direct irradiance from the scene's lights (``mask`` (L,)
    bool: only those), averaged over each patch's sample points ``pts`` (P, k, 3)."""
    lr = pack_radiosity_lights(scene.lights)
    if mask is not None and lr.shape[0]:
        lr = np.ascontiguousarray(lr[np.asarray(mask, bool)])
    out = np.zeros((patches.count, 3))
    if lr.shape[0] and patches.count:
        _patch_direct(bvh.data, lr, pts, patches.normal, int(light_samples), int(seed), out)
    return out


@nb.njit(cache=True, parallel=True)
def _escape(bvh, pts, nrm, nrays, seed, shd, world, nregs, out):
    """Cosine-weighted rays from each patch's sample points: without a world program
    (world[W_PROG] < 0) out[i] = the fraction that meets nothing; with one,
    out[i] = π / n Σ L(ω) over the escaping directions (the irradiance)."""
    P = pts.shape[0]
    k = pts.shape[1]
    program = world[W_PROG] >= 0.0
    # a Sky Texture's sun disc (engine/world.py W_SUN): left out of the escape rays' radiance,
    # added by a shadow ray towards it from each sample point
    sun = program and world.shape[0] >= W_DATA and world[W_SUN + 4] > 0.0
    h0, h1, h2, h3, h4, h5, h6, h7, h8, h9 = shd
    for i in nb.prange(P):
        shd = (h0, h1, h2, h3, h4, h5, h6, h7, h8, h9)
        sd, regs, cl = np.zeros(SD_SIZE), np.zeros(nregs), np.zeros(CL_SIZE)
        key = mix32(np.uint32(i) ^ np.uint32((seed + 7) * 0x85EBCA77 & 0xFFFFFFFF))
        nx, ny, nz = nrm[i, 0], nrm[i, 1], nrm[i, 2]
        sign = 1.0 if nz >= 0.0 else -1.0
        a = -1.0 / (sign + nz)
        b = nx * ny * a
        tx, ty, tz = 1.0 + sign * nx * nx * a, sign * b, -sign * nx
        sx, sy, sz = b, sign + ny * ny * a, -ny
        miss = 0
        er = eg = eb = 0.0
        es = 0.0
        ray = RAY_DIFFUSE | RAY_REFLECT | (RAY_BAKE if sun else 0)
        for s in range(nrays):
            p = pts[i, s % k]
            ox, oy, oz = spawn(bvh, p[0], p[1], p[2], nx, ny, nz)
            dx, dy = concentric_disk(rand(key, s, 0), rand(key, s, 1))      # Malley: cosine-weighted
            dz = math.sqrt(max(0.0, 1.0 - dx * dx - dy * dy))
            wx = dx * tx + dy * sx + dz * nx
            wy = dx * ty + dy * sy + dz * ny
            wz = dx * tz + dy * sz + dz * nz
            if not any_hit(bvh, ox, oy, oz, wx, wy, wz, math.inf):
                miss += 1
                if program:
                    lr, lg, lb = background(shd, world, sd, regs, cl, wx, wy, wz, ray)
                    er += lr
                    eg += lg
                    eb += lb
            if sun:
                c = nx * world[W_SUN] + ny * world[W_SUN + 1] + nz * world[W_SUN + 2]
                if c > 0.0 and not any_hit(bvh, ox, oy, oz, world[W_SUN], world[W_SUN + 1],
                                           world[W_SUN + 2], math.inf):
                    es += c
        if program:
            out[i, 0] = (math.pi * er + es * world[W_SUN + 5]) / nrays
            out[i, 1] = (math.pi * eg + es * world[W_SUN + 6]) / nrays
            out[i, 2] = (math.pi * eb + es * world[W_SUN + 7]) / nrays
        else:
            out[i, 0] = out[i, 1] = out[i, 2] = miss / nrays


def environment_irradiance(scene, bvh, patches, pts, rays=64, seed=0):
    """(P, 3) irradiance from the world background: π Lw × escape fraction for a
    uniform world; for a world program π × the mean radiance along the escaping
    cosine-weighted rays (the same rays: the sky as an emitter at infinity with
    per-patch visibility)."""
    world = np.asarray(scene.world, np.float64)
    if not np.any(world > 0) or patches.count == 0:
        return np.zeros((patches.count, 3))
    shade = scene.shader_table()
    out = np.zeros((patches.count, 3))
    _escape(bvh.data, pts, patches.normal, int(rays), int(seed), shade.data, scene.world_light()[0],
            shade.max_regs + 1, out)
    if scene.world_varies:
        return out
    return math.pi * out[:, :1] * world[None, :]


def sky_complement(scene, F, patches):
    """(P, 3) irradiance from a uniform world Lw through what the stored form
    factors leave: π Lw · max(0, 1 − Σ_j F_ij) over scene patches (area-light
    patches neither block the world nor receive it)."""
    scene_cols = patches.light < 0 if patches.light is not None else np.ones(patches.count, bool)
    free = np.clip(1.0 - F[:, scene_cols].sum(axis=1, dtype=np.float64), 0.0, 1.0)
    free[~scene_cols] = 0.0
    return math.pi * free[:, None] * np.asarray(scene.world, np.float64)[None, :]


# barycentric weights (of the patch's corners) of the points a textured patch is averaged over:
# the centroid and the centres of the four sub-triangles of its midpoint subdivision
PATCH_POINTS = np.array([[1, 1, 1], [4, 1, 1], [1, 4, 1], [1, 1, 4], [2, 2, 2]], np.float64)
PATCH_POINTS /= PATCH_POINTS.sum(axis=1, keepdims=True)


def textured_patches(scene, patches):
    """(patch ids, (n, MT_SIZE) BSDF rows averaged over PATCH_POINTS) of the
    scene patches whose node material varies over the surface (texture averaged
    over each patch); memoised on ``patches``."""
    memo = getattr(patches, "_textured", None)
    if memo is not None:
        return memo
    table = scene.shader_table()
    sel = np.zeros(0, np.int64)
    rows = np.zeros((0, 0))
    if table.any_varying and patches.count:
        scene_patch = patches.tri < scene.triangle_count
        if patches.light is not None:
            scene_patch &= patches.light < 0
        sel = np.flatnonzero(scene_patch & table.varying[np.minimum(patches.material, len(table.varying) - 1)])
    if sel.size:
        from ..shader import eval_rows
        tri = patches.tri[sel]
        v = scene.vertices.astype(np.float64)[scene.triangles[tri]]          # (n,3,3)
        pts = np.einsum("kc,ncx->nkx", PATCH_POINTS, patches.corners[sel])    # (n,K,3)
        e1, e2 = v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]
        d = pts - v[:, None, 0]
        g11, g12, g22 = (e1 * e1).sum(1), (e1 * e2).sum(1), (e2 * e2).sum(1)
        b1, b2 = (d * e1[:, None]).sum(2), (d * e2[:, None]).sum(2)
        det = np.where(g11 * g22 - g12 * g12 != 0, g11 * g22 - g12 * g12, 1.0)
        uu = (g22[:, None] * b1 - g12[:, None] * b2) / det[:, None]
        vv = (g11[:, None] * b2 - g12[:, None] * b1) / det[:, None]
        K = PATCH_POINTS.shape[0]
        r = eval_rows(table, scene, np.repeat(tri, K), uu.reshape(-1), vv.reshape(-1))
        rows = r.reshape(sel.size, K, -1).mean(axis=1)
    patches._textured = (sel, rows)
    return patches._textured


def _coat_under(rows):
    """(n, 3): a Principled Coat's factor on the diffuse albedo of BSDF rows (closure.coat_under:
    (1 − c F0(η_c)) (1 − c + c tint) at normal incidence; 1 without a coat)."""
    from ..bsdf import layout as L
    c = np.clip(rows[:, L.MT_COAT], 0.0, 1.0)[:, None]
    eta = np.maximum(rows[:, L.MT_COAT_ETA], 1.0)[:, None]
    f0 = ((eta - 1.0) / (eta + 1.0)) ** 2
    return np.where(c > 0.0, (1.0 - c * f0) * (1.0 - c + c * rows[:, L.MT_COAT_TINT:L.MT_COAT_TINT + 3]), 1.0)


def patch_albedo(scene, patches):
    """(P, 3) diffuse reflectance ρ: base colour × (1 − metallic) × (1 − transmission);
    a node material that varies over the surface: its diffuse albedo (layer
    weight × base + bare diffuse) averaged over each patch; 0 on area-light
    patches."""
    from ..bsdf import layout as L
    m = scene.materials
    rho = m.base_color.astype(np.float64) * ((1.0 - m.metallic) * (1.0 - m.transmission))[:, None]
    out = np.clip(rho, 0.0, 1.0)[patches.material]
    sel, rows = textured_patches(scene, patches)
    if sel.size:
        lam = rows[:, L.MT_TYPE] == L.BSDF_LAMBERT
        diff = np.where(lam[:, None], rows[:, L.MT_BASE:L.MT_BASE + 3],
                        rows[:, L.MT_WLAYER, None] * rows[:, L.MT_BASE:L.MT_BASE + 3]
                        + rows[:, L.MT_DIFF:L.MT_DIFF + 3] + rows[:, L.MT_TRANSL:L.MT_TRANSL + 3])
        out[sel] = np.clip(diff * _coat_under(rows), 0.0, 1.0)
    if patches.light is not None:
        out[patches.light >= 0] = 0.0
    return np.ascontiguousarray(out)


def patch_emission(scene, patches):
    """(P, 3) emitted radiosity: π Le of emissive materials; colour · P / A
    (= π L) on area-light patches."""
    E = math.pi * scene.materials.emission.astype(np.float64)[patches.material]
    sel, rows = textured_patches(scene, patches)
    if sel.size:
        from ..bsdf import layout as L
        E[sel] = math.pi * rows[:, L.MT_EMIT:L.MT_EMIT + 3]
    if patches.light is not None and np.any(patches.light >= 0):
        lt = scene.lights
        sel = patches.light >= 0
        li = patches.light[sel]
        A = np.bincount(patches.light[sel], weights=patches.area[sel], minlength=lt.count)
        E[sel] = lt.color[li].astype(np.float64) * (lt.power[li] / A[li])[:, None]
    return E


def patch_lights(scene, mode="patches"):
    """(L,) bool: the area lights that become patches for ``mode`` ("patches" |
    "direct"), and a list of notes for the lights kept as direct light."""
    lt = scene.lights
    mask = np.zeros(lt.count, bool)
    notes = []
    if mode not in ("patches", "direct"):
        raise ValueError(f"options.area_lights = {mode!r}: expected 'patches' or 'direct'")
    if mode == "direct":
        return mask, notes
    for i in range(lt.count):
        if lt.kind[i] != LIGHT_AREA or lt.power[i] <= 0:
            continue
        if lt.spread[i] < math.pi - 1e-6:
            notes.append(f"area light {lt.names[i]!r}: spread {math.degrees(lt.spread[i]):.0f}° < 180° "
                         "cannot be a diffuse patch; shot once as direct light (spread treated as 180°)")
            continue
        mask[i] = True
    return mask, notes


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _vis_weight(bvh, ox, oy, oz, px, py, pz, qx, qy, qz, nx, ny, nz, fx, fy, fz, stop):
    """(w, w · V): the point-to-area weight w = cos θ cos θ_l / r⁴ of the light point q
    seen from p (normal n; the light emits along f) and w times q's visibility from the
    offset origin o (the ray stops at the fraction ``stop`` of o → q)."""
    wx, wy, wz = qx - px, qy - py, qz - pz
    d2 = wx * wx + wy * wy + wz * wz
    if d2 <= 0.0:
        return 0.0, 0.0
    c = wx * nx + wy * ny + wz * nz
    cl = -(wx * fx + wy * fy + wz * fz)
    if c <= 0.0 or cl <= 0.0:
        return 0.0, 0.0
    w = c * cl / (d2 * d2)
    if any_hit(bvh, ox, oy, oz, qx - ox, qy - oy, qz - oz, stop):
        return w, 0.0
    return w, w


@nb.njit(cache=True, parallel=True)
def _light_patch_ff(bvh, lr, tri_c, tri0, pts, nrm, plight, lid, nvis, seed, out):
    P = pts.shape[0]
    k = pts.shape[1]
    nL = lr.shape[0]
    m = int(math.ceil(math.sqrt(nvis)))
    ns = m * m
    for j in nb.prange(P):
        key = mix32(np.uint32(j) ^ np.uint32((seed + 3) * 0x27D4EB2F & 0xFFFFFFFF))
        nx, ny, nz = nrm[j, 0], nrm[j, 1], nrm[j, 2]
        for L in range(nL):
            out[j, L] = 0.0
            if plight[j] >= 0:
                continue                         # light patches receive nothing
            cxl, cyl, czl = lr[L, 4], lr[L, 5], lr[L, 6]
            dzx, dzy, dzz = lr[L, 7], lr[L, 8], lr[L, 9]
            ux, uy, uz = lr[L, LR_U], lr[L, LR_U + 1], lr[L, LR_U + 2]
            vx, vy, vz = lr[L, LR_V], lr[L, LR_V + 1], lr[L, LR_V + 2]
            acc = 0.0
            for s in range(k):
                px, py, pz = pts[j, s, 0], pts[j, s, 1], pts[j, s, 2]
                if (px - cxl) * dzx + (py - cyl) * dzy + (pz - czl) * dzz <= 0.0:
                    continue                     # behind the one-sided light
                f = 0.0
                for t in range(tri0[L], tri0[L + 1]):
                    f += point_polygon_ff(tri_c, t, px, py, pz, nx, ny, nz)
                if f <= 0.0:
                    continue
                ox, oy, oz = spawn(bvh, px, py, pz, nx, ny, nz)
                wsum = 0.0
                wvis = 0.0
                for q in range(ns):
                    a = (q % m + rand(key, s * ns + q, 2 * L)) / m
                    b = (q // m + rand(key, s * ns + q, 2 * L + 1)) / m
                    if lr[L, LR_DISK] > 0.0:
                        a, b = concentric_disk(a, b)
                    else:
                        a, b = 2.0 * a - 1.0, 2.0 * b - 1.0
                    qx = cxl + a * ux + b * vx
                    qy = cyl + a * uy + b * vy
                    qz = czl + a * uz + b * vz
                    w, wv = _vis_weight(bvh, ox, oy, oz, px, py, pz, qx, qy, qz, nx, ny, nz,
                                        dzx, dzy, dzz, 1.0 - 1e-6)
                    wsum += w
                    wvis += wv
                if wsum > 0.0:
                    acc += f * wvis / wsum
            out[j, L] = acc / k


@nb.njit(cache=True, parallel=True)
def _back_emission(bvh, tri_c, tri_n, tri_le, pts, nrm, plight, nvis, seed, out):
    P = pts.shape[0]
    k = pts.shape[1]
    nE = tri_c.shape[0]
    m = int(math.ceil(math.sqrt(nvis)))
    ns = m * m
    for j in nb.prange(P):
        key = mix32(np.uint32(j) ^ np.uint32((seed + 11) * 0x165667B1 & 0xFFFFFFFF))
        nx, ny, nz = nrm[j, 0], nrm[j, 1], nrm[j, 2]
        out[j, 0] = out[j, 1] = out[j, 2] = 0.0
        if plight[j] >= 0:
            continue                             # light patches receive nothing
        for e in range(nE):
            ex, ey, ez = tri_n[e, 0], tri_n[e, 1], tri_n[e, 2]
            acc = 0.0
            for s in range(k):
                px, py, pz = pts[j, s, 0], pts[j, s, 1], pts[j, s, 2]
                if (px - tri_c[e, 0, 0]) * ex + (py - tri_c[e, 0, 1]) * ey + (pz - tri_c[e, 0, 2]) * ez >= 0.0:
                    continue                     # in front: the emitter's own patches shoot there
                f = point_polygon_ff(tri_c, e, px, py, pz, nx, ny, nz)
                if f <= 0.0:
                    continue
                ox, oy, oz = spawn(bvh, px, py, pz, nx, ny, nz)
                wsum = 0.0
                wvis = 0.0
                for q in range(ns):
                    a = (q % m + rand(key, s * ns + q, 2 * e)) / m
                    b = (q // m + rand(key, s * ns + q, 2 * e + 1)) / m
                    sa = math.sqrt(a)                # uniform on the triangle
                    b0, b1 = 1.0 - sa, b * sa
                    b2 = 1.0 - b0 - b1
                    qx = b0 * tri_c[e, 0, 0] + b1 * tri_c[e, 1, 0] + b2 * tri_c[e, 2, 0]
                    qy = b0 * tri_c[e, 0, 1] + b1 * tri_c[e, 1, 1] + b2 * tri_c[e, 2, 1]
                    qz = b0 * tri_c[e, 0, 2] + b1 * tri_c[e, 1, 2] + b2 * tri_c[e, 2, 2]
                    # p sees the back face (it emits along -e); the emitter itself is in the
                    # BVH: the ray stops just short of it
                    w, wv = _vis_weight(bvh, ox, oy, oz, px, py, pz, qx, qy, qz, nx, ny, nz,
                                        -ex, -ey, -ez, 1.0 - 1e-4)
                    wsum += w
                    wvis += wv
                if wsum > 0.0:
                    acc += f * wvis / wsum
            acc /= k
            out[j, 0] += math.pi * tri_le[e, 0] * acc
            out[j, 1] += math.pi * tri_le[e, 1] * acc
            out[j, 2] += math.pi * tri_le[e, 2] * acc


MAX_BACK_EMITTERS = 512
BACK_RAY_BUDGET = 200_000_000     # (emitter, patch point) pairs x rays before the rays thin out


def back_emission_irradiance(scene, bvh, patches, pts, light_samples=16, seed=0):
    """((P, 3) irradiance, note or None) from the BACK faces of emissive scene
    triangles.  Cycles' mesh emission is two-sided; a patch emits from its front
    only, so the back side is shot once, like a lamp: at each of a patch's sample
    points the exact unoccluded point-to-triangle factor of the emitter seen from
    behind (its patches' orientation) times a cosine-weighted visibility ratio over
    ``light_samples`` stratified shadow rays (light_patch_factors' estimator),
    × π Le (fewer rays per pair beyond BACK_RAY_BUDGET).  More than MAX_BACK_EMITTERS
    emissive triangles: the brightest ones (by power) and a note."""
    P = patches.count
    out = np.zeros((P, 3))
    if P == 0 or patches.scene_triangles == 0:
        return out, None
    T = patches.scene_triangles
    le = scene.materials.emission.astype(np.float64)[scene.material[:T]]
    sel, rows = textured_patches(scene, patches)
    if sel.size:                                  # a textured emitter: its patches' mean
        from ..bsdf import layout as L
        tri = patches.tri[sel]
        acc = np.zeros((T, 3))
        cnt = np.zeros(T)
        np.add.at(acc, tri, rows[:, L.MT_EMIT:L.MT_EMIT + 3])
        np.add.at(cnt, tri, 1)
        have = cnt > 0
        le[have] = acc[have] / cnt[have, None]
    lum = le @ np.array([0.2126, 0.7152, 0.0722])
    em = np.flatnonzero(lum > 0)
    if em.size == 0:
        return out, None
    v = scene.vertices.astype(np.float64)
    corners = v[scene.triangles[em]]
    area = 0.5 * np.linalg.norm(np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]), axis=1)
    note = None
    if em.size > MAX_BACK_EMITTERS:
        keep = np.argsort(-(area * lum[em]), kind="stable")[:MAX_BACK_EMITTERS]
        note = (f"the back faces of {em.size - MAX_BACK_EMITTERS} of {em.size} emissive triangles "
                f"(two-sided mesh emission: only the {MAX_BACK_EMITTERS} brightest are shot from behind)")
        em, corners = em[keep], corners[keep]
    n = patches.normal[patches.tri_patch0[em]]          # the orientation the patches took
    # a work budget: many emitters x many patches get fewer visibility rays per pair
    # (the factor stays exact; the visibility ratio gets noisier), never fewer than one
    nvis = int(max(1, min(int(light_samples), BACK_RAY_BUDGET // max(1, em.size * P * pts.shape[1]))))
    _back_emission(bvh.data, np.ascontiguousarray(corners), np.ascontiguousarray(n),
                   np.ascontiguousarray(le[em]), pts, patches.normal,
                   (patches.light if patches.light is not None else np.full(P, -1, np.int32)).astype(np.int64),
                   nvis, int(seed), out)
    return out, note


def light_patch_factors(scene, bvh, patches, pts, light_ids, light_samples=16, seed=0):
    """(P, n) float64 form factors F_{j,L} from every scene patch j to the whole
    of each area light L in ``light_ids`` (n,) (0 for light patches: they
    emit and receive nothing, being transparent like Cycles' lamps): at each of j's sample points the
    exact unoccluded point-to-polygon factor of the light's triangles (only
    in front of the one-sided light) times a cosine-weighted visibility ratio
    Σ w V / Σ w over ``light_samples`` stratified shadow rays,
    w = cosθ cosθ_l / r².  Lights are not occluders (not in the BVH)."""
    from .patches import light_geometry
    light_ids = np.asarray(light_ids, np.int64)
    out = np.zeros((patches.count, light_ids.shape[0]))
    if light_ids.shape[0] == 0 or patches.count == 0:
        return out
    mask = np.zeros(scene.lights.count, bool)
    mask[light_ids] = True
    lv, lt, lof, _ = light_geometry(scene.lights, mask)
    order = np.argsort(lof, kind="stable")
    lt, lof = lt[order], lof[order]
    tri_c = np.ascontiguousarray(lv[lt])
    tri0 = np.searchsorted(lof, light_ids, side="left")
    tri0 = np.append(tri0, lof.shape[0]).astype(np.int64)
    # every light's triangles are contiguous: light_ids ascending
    if np.any(np.diff(light_ids) <= 0):
        raise ValueError("light_patch_factors: light_ids must be ascending")
    tri0[:-1] = np.searchsorted(lof, light_ids)
    lr = np.ascontiguousarray(pack_radiosity_lights(scene.lights)[light_ids])
    plight = patches.light if patches.light is not None else np.full(patches.count, -1, np.int32)
    _light_patch_ff(bvh.data, lr, tri_c, tri0, pts, patches.normal, plight.astype(np.int64),
                    light_ids, int(light_samples), int(seed), out)
    return out
