"""LOCAL: Phong (1975) / Blinn–Phong (1977) local illumination at the first hit,
with flat, Gouraud or Phong shading.

    I = emission + ka·Ia + Σ_lights Ii · ( kd·(L·N) + ks·(R·V)^n  or  ks·(N·H)^n )

per RGB channel (engine.materials.models), with the incident intensities of
engine.lights (a Lambert-only material equals Cycles' direct light).  No
shadows unless ``settings.shadows`` (then one shadow ray per light and
evaluation point: ``any_hit`` from an offset origin towards the light, up to
the light's distance × (1 − 1e-6)).  Own emission is added (Cycles shows an
emitter's radiance to the camera); emitters do not light other surfaces.

Shading (``settings.shading``):

* FLAT — the model is evaluated ONCE per face, at the centroid with the face
  normal (``options["flat_at"]`` = 0, 1 or 2 evaluates at that vertex
  instead), in a numba pass over the triangles before the pixels; every pixel
  of the face shows that colour.
* GOURAUD — the model is evaluated at the three corners with the corner
  normals and V from each vertex to the camera position (per view), then the
  intensities are interpolated with the hit's barycentrics.  Linear inside a
  face; misses highlights and spots that fall inside a face.
* PHONG — the corner normals are interpolated, renormalised and the model is
  evaluated per pixel (V = −ray direction).
* AUTO — follow the mesh like Blender: smooth faces Phong-shaded with the
  scene's corner (split) normals, flat faces shaded per pixel with the face
  normal.  (Blender's "flat" means the face normal, not one colour per face;
  this is what makes LOCAL converge to Cycles' direct light.)

Corner normals: the scene's (Blender's) on smooth faces, the face normal on
flat faces; ``options["smooth_flat"] = True`` smooths flat faces too under
forced GOURAUD/PHONG (angle-weighted vertex normals per object,
``options["normal_weighting"]`` = "angle" or "area"; engine.shading).
``options["normalize_coefficients"] = True`` enforces ka + kd + ks = 1 per
channel.  Back faces are shaded from the side the camera sees (the normals
are flipped, as Cycles does).

Area lights are points at their centre with a cosine lobe (engine.lights);
light radius and sun angle are ignored; all of this is listed in
``stats["left_out"]``.

Passes: Combined, Depth, Normal (the mesh's normal as Cycles' Normal pass),
and "Shading Normal" (the normal the chosen technique used: the face normal
for FLAT, the renormalised interpolated corner normal for GOURAUD / PHONG).
Stats: ``stats["local"]`` = lights evaluated, shadow rays, technique.
"""
import math

import numba as nb
import numpy as np

from ..modespec import value
from ..accel.offset import spawn
from ..accel.instance import occluded
from ..camera import C_KIND, C_MAT, camera_forward
from ..film import film_add
from ..lights import LP_KIND, ambient, light_incident, mesh_lights, pack_lights
from ..materials.models import classic_factors, model_id, normalize_coefficients
from ..render import register_mode
from ..sampling import pixel_key
from ..scene import LIGHT_AMBIENT, LIGHT_AREA, LIGHT_POINT, LIGHT_SPOT, LIGHT_SUN
from ..shading import shading_corner_normals
from .common import camera_hit, geometric_normal, hit_frame, instance_row, interp_corners
from ..bsdf.layout import MT_SIZE as BSDF_SIZE
from ..camera import pixel_spread
from ..shader.closure import CL_SIZE, CT_EMIT, CT_KA, CT_KD, CT_KS, CT_N, CT_SIZE, classic_row
from ..shader.hit import RAY_CAMERA, SD_SIZE
from ..shader.svm import shade_hit
from ..world import ambient_at, background, classic_ambient

FACE_FLAT, FACE_GOURAUD, FACE_PHONG = 0, 1, 2
SHADOW_EPS = 1e-6


@nb.njit(cache=True, error_model="numpy")
def shade_point(px, py, pz, nx, ny, nz, gx, gy, gz, vx, vy, vz, m,
                ka, kd, ks, nexp, emission, lp, ia, model, shadows, acc):
    """The classic model at one point.  N (shading) and Ng (geometric) must
    already face the viewer.  Returns (r, g, b, lights evaluated, shadow rays)."""
    iar, iag, iab = ambient_at(ia, nx, ny, nz)      # the world's SH irradiance when it varies
    r = emission[m, 0] + ka[m, 0] * iar
    g = emission[m, 1] + ka[m, 1] * iag
    b = emission[m, 2] + ka[m, 2] * iab
    n = np.float64(nexp[m])
    nl = 0
    ns = 0
    for i in range(lp.shape[0]):
        ir, ig, ib, lx, ly, lz, dist = light_incident(lp, i, px, py, pz)
        nl += 1
        if ir == 0.0 and ig == 0.0 and ib == 0.0:
            continue
        dfac, sfac = classic_factors(model, n, lx, ly, lz, nx, ny, nz, vx, vy, vz)
        if dfac == 0.0 and sfac == 0.0:
            continue
        if shadows == 2:
            # closed convex geometry (the plan proved it): the light is blocked
            # exactly when it lies behind the geometric plane, no ray needed
            if gx * lx + gy * ly + gz * lz < 0.0:
                continue
        elif shadows == 1:
            side = 1.0 if (gx * lx + gy * ly + gz * lz) >= 0.0 else -1.0
            ox, oy, oz = spawn(acc, px, py, pz, side * gx, side * gy, side * gz)
            ns += 1
            tmax = dist * (1.0 - SHADOW_EPS) if dist < math.inf else math.inf
            if occluded(acc, ox, oy, oz, lx, ly, lz, tmax):
                continue
        r += ir * (kd[m, 0] * dfac + ks[m, 0] * sfac)
        g += ig * (kd[m, 1] * dfac + ks[m, 1] * sfac)
        b += ib * (kd[m, 2] * dfac + ks[m, 2] * sfac)
    return r, g, b, nl, ns


@nb.njit(cache=True, error_model="numpy")
def _node_classic(shd, scr, m, verts, tris, prim, u, v, px, py, pz, gx, gy, gz, nx, ny, nz,
                  dx, dy, dz, inst, t, spread, one):
    """Node material m at a hit -> its Phong coefficients in the one-row tables
    one = (ka, kd, ks, n, emission) (index 0); returns the closure's normal."""
    sd, regs, cl, row, crow = scr
    _t, _i, nx, ny, nz = shade_hit(shd, row, m, sd, regs, cl, row, verts, tris, prim, u, v,
                                   px, py, pz, gx, gy, gz, nx, ny, nz, dx, dy, dz, True, inst,
                                   RAY_CAMERA, t, t, spread)
    classic_row(row, 0, crow, 0)
    ka1, kd1, ks1, n1, em1 = one
    for k in range(3):
        ka1[0, k] = crow[0, CT_KA + k]
        kd1[0, k] = crow[0, CT_KD + k]
        ks1[0, k] = crow[0, CT_KS + k]
        em1[0, k] = crow[0, CT_EMIT + k]
    n1[0] = crow[0, CT_N]
    return nx, ny, nz


@nb.njit(cache=True, parallel=True, error_model="numpy")
def _face_pass(verts, tris, gsign, cn, fmode, flat_at, cam, mat, ka, kd, ks, nexp, emission,
               lp, ia, model, shadows, acc, facecol, cornercol, cornerspec, shd, nregs, spread,
               zero3, one3, counts):
    """Per-view evaluations before the pixels: one per FLAT face (facecol) and
    one per corner of each GOURAUD face (cornercol, V towards the camera).

    Node materials that vary over the surface: FLAT evaluates the material at
    the face's evaluation point; GOURAUD stores the corners' white diffuse
    (cornercol) and white specular (cornerspec) intensities, which the pixels
    modulate by the material evaluated there — interpolated intensities,
    texture applied per pixel (the classic textured Gouraud)."""
    ortho = cam[C_KIND] == 1.0
    cx, cy, cz = cam[C_MAT + 3], cam[C_MAT + 7], cam[C_MAT + 11]
    fx, fy, fz = camera_forward(cam)
    T = tris.shape[0]
    base, top, protos, imats, iproto = acc       # parfors cannot pass nested tuples: unpack
    h0, h1, h2, h3, h4, h5, h6, h7, h8, h9 = shd
    for t in nb.prange(T):
        acc = (base, top, protos, imats, iproto)
        fm = fmode[t]
        if fm == FACE_PHONG:
            continue
        m = mat[t]
        varying = h2[m, 1] > 0
        gx, gy, gz = geometric_normal(verts, tris, t)
        if gsign[t] < 0:
            gx, gy, gz = -gx, -gy, -gz
        nl = 0
        ns = 0
        if fm == FACE_FLAT:
            if flat_at < 0:
                px = (verts[tris[t, 0], 0] + verts[tris[t, 1], 0] + verts[tris[t, 2], 0]) / 3.0
                py = (verts[tris[t, 0], 1] + verts[tris[t, 1], 1] + verts[tris[t, 2], 1]) / 3.0
                pz = (verts[tris[t, 0], 2] + verts[tris[t, 1], 2] + verts[tris[t, 2], 2]) / 3.0
            else:
                k = tris[t, flat_at]
                px, py, pz = np.float64(verts[k, 0]), np.float64(verts[k, 1]), np.float64(verts[k, 2])
            if ortho:
                vx, vy, vz = -fx, -fy, -fz
            else:
                vx, vy, vz = cx - px, cy - py, cz - pz
                vl = math.sqrt(vx * vx + vy * vy + vz * vz)
                if vl > 0.0:
                    vx, vy, vz = vx / vl, vy / vl, vz / vl
            sg = 1.0 if gx * vx + gy * vy + gz * vz >= 0.0 else -1.0
            if varying:
                scr = (np.zeros(SD_SIZE), np.zeros(nregs), np.zeros(CL_SIZE), np.zeros((1, BSDF_SIZE)),
                       np.zeros((1, CT_SIZE)))
                one = (np.zeros((1, 3)), np.zeros((1, 3)), np.zeros((1, 3)), np.zeros(1), np.zeros((1, 3)))
                fu, fv = (1.0 / 3.0, 1.0 / 3.0) if flat_at < 0 else (
                    (0.0, 0.0) if flat_at == 0 else ((1.0, 0.0) if flat_at == 1 else (0.0, 1.0)))
                _node_classic((h0, h1, h2, h3, h4, h5, h6, h7, h8, h9), scr, m, verts, tris, t, fu, fv,
                              px, py, pz, sg * gx, sg * gy, sg * gz, sg * gx, sg * gy, sg * gz,
                              -vx, -vy, -vz, -1, 1.0, spread, one)
                r, g, b, a1, a2 = shade_point(px, py, pz, sg * gx, sg * gy, sg * gz,
                                              sg * gx, sg * gy, sg * gz, vx, vy, vz, 0,
                                              one[0], one[1], one[2], one[3], one[4], lp, ia, model,
                                              shadows, acc)
            else:
                r, g, b, a1, a2 = shade_point(px, py, pz, sg * gx, sg * gy, sg * gz,
                                              sg * gx, sg * gy, sg * gz, vx, vy, vz, m,
                                              ka, kd, ks, nexp, emission, lp, ia, model, shadows, acc)
            facecol[t, 0], facecol[t, 1], facecol[t, 2] = r, g, b
            nl += a1
            ns += a2
        else:
            for k in range(3):
                vi = tris[t, k]
                px, py, pz = np.float64(verts[vi, 0]), np.float64(verts[vi, 1]), np.float64(verts[vi, 2])
                if ortho:
                    vx, vy, vz = -fx, -fy, -fz
                else:
                    vx, vy, vz = cx - px, cy - py, cz - pz
                    vl = math.sqrt(vx * vx + vy * vy + vz * vz)
                    if vl > 0.0:
                        vx, vy, vz = vx / vl, vy / vl, vz / vl
                sg = 1.0 if gx * vx + gy * vy + gz * vz >= 0.0 else -1.0
                if varying:       # white diffuse and white specular intensities
                    r, g, b, a1, a2 = shade_point(px, py, pz, sg * cn[t, k, 0], sg * cn[t, k, 1],
                                                  sg * cn[t, k, 2], sg * gx, sg * gy, sg * gz,
                                                  vx, vy, vz, m, zero3, one3, zero3, nexp, zero3, lp,
                                                  ia, model, shadows, acc)
                    sr, sgg, sb, s1, s2 = shade_point(px, py, pz, sg * cn[t, k, 0], sg * cn[t, k, 1],
                                                      sg * cn[t, k, 2], sg * gx, sg * gy, sg * gz,
                                                      vx, vy, vz, m, zero3, zero3, one3, nexp, zero3,
                                                      lp, ia, model, shadows, acc)
                    cornerspec[t, k, 0], cornerspec[t, k, 1], cornerspec[t, k, 2] = sr, sgg, sb
                    a1 += s1
                    a2 += s2
                else:
                    r, g, b, a1, a2 = shade_point(px, py, pz, sg * cn[t, k, 0], sg * cn[t, k, 1],
                                                  sg * cn[t, k, 2], sg * gx, sg * gy, sg * gz,
                                                  vx, vy, vz, m, ka, kd, ks, nexp, emission, lp, ia,
                                                  model, shadows, acc)
                cornercol[t, k, 0], cornercol[t, k, 1], cornercol[t, k, 2] = r, g, b
                nl += a1
                ns += a2
        counts[t, 0] = nl
        counts[t, 1] = ns


@nb.njit(cache=True, error_model="numpy")
def _local_row(acc, cam, table, verts, tris, gsign, cn, shn, smooth, fmode, facecol, cornercol,
               cornerspec, shd, scr, one, spread, mat, ka, kd, ks, nexp, emission, lp, ia, world,
               model, shadows, W, x0, x1, y, s0, s1, seed, fwx, fwy, fwz,
               fsum, fsq, fcount, nonfinite, depth, nsum, snsum, row_counts):
    nl = 0
    ns = 0
    prog = shd[2]
    for x in range(x0, x1):
        key = pixel_key(seed, y * W + x)
        for s in range(s0, s1):
            dx, dy, dz, tmin, t, prim, u, v, inst = camera_hit(acc, cam, table, key, x, y, s)
            if prim < 0:
                wr, wg, wb = background(shd, world, scr[0], scr[1], scr[2], dx, dy, dz, RAY_CAMERA)
                film_add(fsum, fsq, fcount, nonfinite, y, x, wr, wg, wb, 0.0)
                continue
            row = instance_row(acc, inst)
            px, py, pz, gx, gy, gz, mx, my, mz = hit_frame(verts, tris, shn, smooth, prim, u, v,
                                                           row, inst)
            if gsign[prim] < 0:
                gx, gy, gz = -gx, -gy, -gz
            sg = 1.0 if gx * dx + gy * dy + gz * dz <= 0.0 else -1.0
            gx, gy, gz = sg * gx, sg * gy, sg * gz
            fm = fmode[prim]
            if fm == FACE_FLAT:
                r, g, b = facecol[prim, 0], facecol[prim, 1], facecol[prim, 2]
                snx, sny, snz = gx, gy, gz
            else:
                w = 1.0 - u - v
                snx, sny, snz = interp_corners(cn, prim, u, v, row, inst)
                ln = math.sqrt(snx * snx + sny * sny + snz * snz)
                if ln < 1e-20:
                    snx, sny, snz = gx, gy, gz
                else:
                    snx, sny, snz = sg * snx / ln, sg * sny / ln, sg * snz / ln
                m = mat[prim]
                if fm == FACE_GOURAUD:
                    r = w * cornercol[prim, 0, 0] + u * cornercol[prim, 1, 0] + v * cornercol[prim, 2, 0]
                    g = w * cornercol[prim, 0, 1] + u * cornercol[prim, 1, 1] + v * cornercol[prim, 2, 1]
                    b = w * cornercol[prim, 0, 2] + u * cornercol[prim, 1, 2] + v * cornercol[prim, 2, 2]
                    if prog[m, 1] > 0:     # textured Gouraud: intensities x the material here
                        _node_classic(shd, scr, m, verts, tris, prim, u, v, px, py, pz, gx, gy, gz,
                                      snx, sny, snz, dx, dy, dz, inst, t + tmin, spread, one)
                        sr = w * cornerspec[prim, 0, 0] + u * cornerspec[prim, 1, 0] + v * cornerspec[prim, 2, 0]
                        sgg = w * cornerspec[prim, 0, 1] + u * cornerspec[prim, 1, 1] + v * cornerspec[prim, 2, 1]
                        sb = w * cornerspec[prim, 0, 2] + u * cornerspec[prim, 1, 2] + v * cornerspec[prim, 2, 2]
                        ka1, kd1, ks1, _n1, em1 = one
                        iar, iag, iab = ambient_at(ia, snx, sny, snz)
                        r = em1[0, 0] + ka1[0, 0] * iar + kd1[0, 0] * r + ks1[0, 0] * sr
                        g = em1[0, 1] + ka1[0, 1] * iag + kd1[0, 1] * g + ks1[0, 1] * sgg
                        b = em1[0, 2] + ka1[0, 2] * iab + kd1[0, 2] * b + ks1[0, 2] * sb
                elif prog[m, 1] > 0:
                    snx, sny, snz = _node_classic(shd, scr, m, verts, tris, prim, u, v, px, py, pz,
                                                  gx, gy, gz, snx, sny, snz, dx, dy, dz, inst,
                                                  t + tmin, spread, one)
                    r, g, b, a1, a2 = shade_point(px, py, pz, snx, sny, snz, gx, gy, gz,
                                                  -dx, -dy, -dz, np.int32(0), one[0], one[1], one[2], one[3],
                                                  one[4], lp, ia, model, shadows, acc)
                    nl += a1
                    ns += a2
                else:
                    r, g, b, a1, a2 = shade_point(px, py, pz, snx, sny, snz, gx, gy, gz,
                                                  -dx, -dy, -dz, m, ka, kd, ks, nexp,
                                                  emission, lp, ia, model, shadows, acc)
                    nl += a1
                    ns += a2
            film_add(fsum, fsq, fcount, nonfinite, y, x, r, g, b, 1.0)
            nsum[y, x, 0] += sg * mx
            nsum[y, x, 1] += sg * my
            nsum[y, x, 2] += sg * mz
            snsum[y, x, 0] += snx
            snsum[y, x, 1] += sny
            snsum[y, x, 2] += snz
            if s == 0:
                depth[y, x] = (t + tmin) * (dx * fwx + dy * fwy + dz * fwz)
    row_counts[y, 0] += nl
    row_counts[y, 1] += ns


@nb.njit(cache=True, parallel=True, error_model="numpy")
def _local_rows(acc, cam, table, verts, tris, gsign, cn, shn, smooth, fmode, facecol, cornercol,
                cornerspec, shd, nregs, spread, mat, ka, kd, ks, nexp, emission, lp, ia, world,
                model, shadows, W, x0, x1, y0, y1, s0, s1, seed,
                fsum, fsq, fcount, nonfinite, depth, nsum, snsum, row_counts):
    fwx, fwy, fwz = camera_forward(cam)
    base, top, protos, imats, iproto = acc       # parfors cannot pass nested tuples: unpack
    h0, h1, h2, h3, h4, h5, h6, h7, h8, h9 = shd
    for y in nb.prange(y0, y1):
        # a row per (non-parallel) call: the parfor pass never sees the inlined
        # traversal (engine/integrators/preview.py)
        scr = (np.zeros(SD_SIZE), np.zeros(nregs), np.zeros(CL_SIZE), np.zeros((1, BSDF_SIZE)),
               np.zeros((1, CT_SIZE)))
        one = (np.zeros((1, 3)), np.zeros((1, 3)), np.zeros((1, 3)), np.zeros(1), np.zeros((1, 3)))
        _local_row((base, top, protos, imats, iproto), cam, table, verts, tris, gsign, cn, shn,
                   smooth, fmode, facecol, cornercol, cornerspec,
                   (h0, h1, h2, h3, h4, h5, h6, h7, h8, h9), scr, one, spread, mat, ka, kd, ks,
                   nexp, emission, lp, ia, world, model, shadows, W, x0, x1, y, s0, s1, seed,
                   fwx, fwy, fwz, fsum, fsq, fcount, nonfinite, depth, nsum, snsum, row_counts)


def _flat_at(options):
    v = value(options, "flat_at")
    if v in (None, "centroid", "CENTROID", -1):
        return -1
    try:
        k = int(v)
    except (TypeError, ValueError):
        raise ValueError(f"settings.options['flat_at'] = {v!r}: expected 'centroid', 0, 1 or 2") from None
    if k not in (0, 1, 2):
        raise ValueError(f"settings.options['flat_at'] = {v!r}: expected 'centroid', 0, 1 or 2")
    return k


class Local:
    """Integrator object for the render loop (see engine.render)."""

    def __init__(self, ctx):
        self.ctx = ctx
        sc, st = ctx.scene, ctx.settings
        opts = st.options or {}
        self.model = model_id(st.model)
        # The plan knows when no light can be blocked (one convex surface): then
        # shadow rays are skipped and the image is unchanged, bit for bit.
        # 0: no shadows, 1: shadow rays, 2: the plan's exact replacement for
        # shadow rays on closed convex geometry (light behind the face plane)
        self.shadows = ctx.shadow_mode() if st.shadows else 0
        T = sc.triangle_count
        shading = st.shading
        self.shading = shading
        if shading == "FLAT":
            fmode = np.full(T, FACE_FLAT, np.int8)
        elif shading == "GOURAUD":
            fmode = np.full(T, FACE_GOURAUD, np.int8)
        else:                                   # PHONG, and AUTO (flat faces: face normals)
            fmode = np.full(T, FACE_PHONG, np.int8)
        self.fmode = fmode
        fn = sc.face_normals()
        shn = np.repeat(fn[:, None, :], 3, axis=1)        # = Scene.shading_normals(), fn reused
        if sc.normals is not None:
            shn[sc.smooth] = sc.normals[sc.smooth]
        self.shn = np.ascontiguousarray(shn)
        if shading in ("AUTO", "FLAT") and sc.normals is not None:
            self.cn = self.shn
        else:
            self.cn = shading_corner_normals(sc, shading, bool(value(opts, "smooth_flat")),
                                             value(opts, "normal_weighting"))
        # Faces whose corner normals point against their winding (an exporter
        # or builder that winds clockwise): their front is the normals' side.
        if T:
            agree = np.einsum("tj,tkj->t", fn, self.cn)
            self.gsign = np.where(agree < 0, -1, 1).astype(np.int8)
        else:
            self.gsign = np.ones(0, np.int8)
        flipped = int((self.gsign < 0).sum())
        if flipped:
            ctx.stats.setdefault("warnings", []).append(
                f"LOCAL: {flipped} face(s) wound against their normals; front taken from the normals")
        m = sc.materials
        ka, kd, ks = m.ka, m.kd, m.ks
        if value(opts, "normalize_coefficients"):
            ka, kd, ks = normalize_coefficients(ka, kd, ks)
        self.ka, self.kd, self.ks = (np.ascontiguousarray(a, np.float64) for a in (ka, kd, ks))
        self.nexp = np.ascontiguousarray(m.n, np.float64)
        self.emission = np.ascontiguousarray(m.emission, np.float64)
        lp = pack_lights(sc.lights)
        lp = lp[lp[:, LP_KIND] != LIGHT_AMBIENT] if len(lp) else lp
        mlp, _corners, notes = mesh_lights(sc)          # emissive triangles: points at centroids
        if len(mlp):
            lp = np.concatenate([lp, mlp])
            ctx.left_out.append(f"{len(mlp)} emissive triangles light LOCAL as points at their "
                                "centroids (two-sided cosine lobes; no extent)")
        ctx.left_out.extend(notes)
        self.lp = np.ascontiguousarray(lp)
        self.ia = classic_ambient(sc, ambient(sc))
        self.world = np.ascontiguousarray(sc.world_light()[0], np.float64)
        self.row_counts = np.zeros((sc.camera.height, 2), np.int64)
        self.snsum = ctx.film.add_pass("Shading Normal", 3)

        need_faces = shading in ("FLAT", "GOURAUD") and T > 0
        self.facecol = np.zeros((T if shading == "FLAT" else 1, 3), np.float32)
        self.cornercol = np.zeros((T if shading == "GOURAUD" else 1, 3, 3), np.float32)
        self.shade = sc.shader_table()
        self.spread = pixel_spread(sc.camera)
        self.cornerspec = np.zeros((T if shading == "GOURAUD" and self.shade.any_varying else 1, 3, 3),
                                   np.float32)
        M = max(m.count, 1)
        self.zero3, self.one3 = np.zeros((M, 3)), np.ones((M, 3))
        face_counts = np.zeros((0, 2), np.int64)
        if need_faces:
            face_counts = np.zeros((T, 2), np.int64)
            _face_pass(sc.vertices, sc.triangles, self.gsign, self.cn, fmode, _flat_at(opts), ctx.cam,
                       sc.material, self.ka, self.kd, self.ks, self.nexp, self.emission,
                       self.lp, self.ia, self.model, self.shadows, ctx.scene_accel().data,
                       self.facecol, self.cornercol, self.cornerspec, self.shade.data,
                       self.shade.max_regs + 1, self.spread, self.zero3, self.one3, face_counts)
        self.face_lights = int(face_counts[:, 0].sum())
        self.face_shadow_rays = int(face_counts[:, 1].sum())
        self._left_out()
        self._update_stats()

    def _left_out(self):
        sc, lo = self.ctx.scene, self.ctx.left_out
        lt, m = sc.lights, sc.materials
        if self.shadows == 0:
            lo.append("shadows (LOCAL models no shadow casting; enable settings.shadows)")
        used = np.unique(sc.material) if sc.triangle_count else np.zeros(0, np.int64)
        if used.size and (m.mirror[used].max() > 0 or m.transmittance[used].max() > 0
                          or m.transmission[used].max() > 0):
            lo.append("mirror/transmission (WHITTED)")
        if used.size and m.emission[used].max() > 0:
            lo.append("the extent of emissive meshes (each triangle lights as a point; DISTRIBUTED "
                      "samples them)")
        if np.any(lt.kind == LIGHT_AREA):
            lo.append("area light size (LOCAL: a point at the centre with a cosine lobe; DISTRIBUTED)")
        if np.any(((lt.kind == LIGHT_POINT) | (lt.kind == LIGHT_SPOT)) & (lt.radius > 0)):
            lo.append("light radius (LOCAL lights are points; soft lights: DISTRIBUTED)")
        if self.shadows and np.any((lt.kind == LIGHT_SUN) & (lt.angle > 0)):
            lo.append("sun angular diameter (hard sun shadows; DISTRIBUTED)")
        if sc.has_motion:
            lo.append("motion blur (DISTRIBUTED)")
        lo.append("indirect light (RADIOSITY / PATH; LOCAL's ambient term ka·Ia stands in)")
        if used.size and np.any(np.asarray(self.world, np.float64)[:3] > 0) and \
                (np.any(self.ks[used] > 0) or (m.mirror[used].max() > 0)):
            lo.append("the world's reflection in the specular lobes (LOCAL's ambient lights kd only; "
                      "Cycles' direct world light reaches the glossy and coat lobes too: WHITTED / "
                      "DISTRIBUTED / PATH)")

    def _update_stats(self):
        rc = self.row_counts.sum(axis=0)
        self.ctx.stats["local"] = {
            "shading": self.shading, "model": self.ctx.settings.model, "shadows": bool(self.shadows), "shadow_mode": int(self.shadows),
            "lights": int(self.lp.shape[0]),
            "lights_evaluated": int(rc[0]) + self.face_lights,
            "shadow_rays": int(rc[1]) + self.face_shadow_rays,
            "face_pass_evaluations": self.face_lights,
        }

    def render_rows(self, y0, y1, s0, s1):
        c = self.ctx
        sc, f = c.scene, c.film
        x0, _, x1, _ = c.region
        before = int(self.row_counts[y0:y1, 1].sum())
        _local_rows(c.scene_accel().data, c.cam, f.table, sc.vertices, sc.triangles, self.gsign, self.cn, self.shn,
                    sc.smooth, self.fmode, self.facecol, self.cornercol, self.cornerspec,
                    self.shade.data, self.shade.max_regs + 1, self.spread, sc.material,
                    self.ka, self.kd, self.ks, self.nexp, self.emission, self.lp, self.ia,
                    self.world, self.model, self.shadows, f.width, x0, x1, y0, y1, s0, s1,
                    c.settings.seed, f.sum, f.sum_sq, f.count, f.nonfinite, f.depth,
                    f.normal_sum, self.snsum, self.row_counts)
        shadow = int(self.row_counts[y0:y1, 1].sum()) - before
        self._update_stats()
        return (x1 - x0) * (y1 - y0) * (s1 - s0) + shadow

    def finish(self):
        self._update_stats()


register_mode("LOCAL", Local)
