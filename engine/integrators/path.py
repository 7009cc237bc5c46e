"""PATH: unidirectional path tracing of the rendering equation (Kajiya 1986).

Per camera sample, an explicit loop (no recursion, no allocation):
closest hit → analytic lights met on the way (lights are transparent to rays,
as in Cycles) → emission of the surface hit → next-event estimation (one
light sample, power heuristic MIS with the BSDF, Veach 1997) → BSDF sample
→ bounce limits → Russian roulette.

Conventions that match Cycles 5.0 (shared/CYCLES.md):

* lights are invisible to camera rays (``options["lights_visible_camera"]``
  turns that on, for lamps with ``visible_camera``), seen by every other ray;
* mesh emission is two-sided; the world (a uniform radiance, or a world program
  evaluated per ray and importance sampled from its map, engine/world.py) is seen by
  camera rays; alpha is 1 for every sample (Cycles without a transparent film;
  ``options["film_transparent"]`` writes alpha 0 where camera rays miss);
* bounce limits as Cycles' path_state_next: ``settings.max_depth`` is the total
  (max_bounces), ``options`` "diffuse_bounces", "glossy_bounces",
  "transmission_bounces" (default: max_depth) count reflections by lobe
  (glossy includes delta reflection, transmission every refraction).  A path
  past its limit still collects the emission its last ray finds, so
  max_depth 0 is direct light with MIS;
* point lights radius 0 and suns of angle 0 are delta lights: NEE only.

Options (``settings.options``):
  mis: "mis" (default) | "bsdf" (no NEE: delta lights then add nothing) | "light"
    (NEE only; emitters hit by BSDF rays count only after delta bounces);
  sampler: "random" (default, engine.sampling streams) | "sobol" (Owen-scrambled
    Sobol' for filter/lens and (BSDF, light) pairs per bounce, path_sampler.py);
  rr_depth: bounces before Russian roulette (3); survival probability
    min(1, max(throughput)), throughput divided by it (unbiased);
  clamp: 0 = off (default); else each sample's RGB is scaled so that its
    largest component is at most clamp (illum's own whole-sample clamp, applied after
    the two below);
  clamp_direct / clamp_indirect: Cycles' sample_clamp_direct / _indirect (0 = off, the
    default here; Cycles' own defaults are 0 and 10).  As Cycles' film_clamp_light
    (kernel/film/light_passes.h), each contribution — one NEE sample, one emitter / lamp /
    world found by a ray — is scaled on its own so that |R| + |G| + |B| <= 3 x clamp
    (scene/integrator.cpp stores the limit × 3).  Direct: light found by the camera ray
    (emission seen directly — Cycles clamps it too, bounce − 1 < 1) and by the first
    vertex (its NEE, its BSDF ray's hit); indirect: everything after;
  filter_glossy: Cycles' Filter Glossy (0 = off, the default here; Cycles' 1.0).  With
    p the smallest non-singular BSDF pdf along the path so far (Cycles' min_ray_pdf) and
    p < filter_glossy, every GGX lobe at the vertex gets α = max(α, ½ √(1 − p/filter_glossy))
    (surface_shader_prepare_closures → bsdf_microfacet_blur): a delta lobe becomes a rough
    one that NEE can see.  The blur is applied to a per-hit copy of the BSDF row; a lobe
    blurred out of a delta one loses the energy compensation (Cycles set it up for the
    sharp lobe); a rough lobe's compensation and layering albedo follow the blurred α
    (Cycles keeps the unblurred ones: a small difference);
  caustics_reflective / caustics_refractive: True (default) | False — Cycles' caustics
    tricks (svm/closure.h): on a ray that left a diffuse bounce (the last scattering,
    transparent pass-throughs not counted: PATH_RAY_VISIBILITY_DIFFUSE) the glossy
    reflection lobes (metal, specular layer, glass reflection; ks for PHONG rows) or glass
    refraction are dropped, the layers below keeping their weight;
  bsdf: "PRINCIPLED" (default) | "PHONG" | "BLINN_PHONG" (engine.bsdf);
  diffuse_bounces / glossy_bounces / transmission_bounces, lights_visible_camera,
  film_transparent: see above; transparent_bounces: Cycles' transparent_max_bounces (8);
  spectral: False (default) | True — hero-wavelength spectral rendering (a
    separate kernel, _trace_sample_spectral; the RGB kernel is unchanged).  Each
    camera sample carries 4 wavelengths (engine.spectral: hero λ uniform in
    [380, 720] nm plus 3 rotated by Δ/4) with a throughput β_k each.  Every RGB
    quantity (base colour / BSDF weights, emission, light and world colours) is
    upsampled at λ_k by engine.spectral's linear basis, which commutes with the
    BSDFs (affine in the base colour).  At a vertex on a dispersive material the
    companions stop (their refracted directions would differ, so their pdf for
    the hero's direction is 0 for delta lobes): from there on only the hero
    continues, β_0 ×= 4, so the hero alone carries the estimate 4·(1/4)·f(λ_h)/p;
    what the companions collected before that vertex stays.  This happens before
    NEE at that vertex (NEE, BSDF sampling, Fresnel all use η(λ_h)).  The film
    gets RGB = (Δ/4) Σ_k L_k rgb̄(λ_k) (engine.spectral.RGB_BAR: CIE 1931 CMFs,
    Bradford E → D65, XYZ → linear Rec.709; a constant-1 spectrum is (1, 1, 1)),
    so a scene without dispersion renders the RGB image's mean wherever light
    interacts with at most one coloured surface (colour products differ, as they
    should, for inter-reflections between coloured surfaces);
  dispersion: (spectral only) a scalar Abbe number V_d > 0 for every material with
    transmission > 0, or {material_index: V_d}; n(λ) = Cauchy A + B/λ² with
    n(587.56 nm) = the material's ior (engine.spectral.cauchy_coefficients);
    the Principled specular level is applied to n(λ) as to ior.

Passes: Combined, Depth, Normal (first-hit shading normal facing the camera),
Albedo (first-hit base colour), Variance (film).

Which setting wins (issue 16): the Blender add-on's "Use Cycles Light Paths"
(``scene.illum.use_cycles_light_paths``, on by default; addon/export/cycles_settings.py)
makes PATH and AUTO take, where Cycles is registered, ``settings.max_depth`` from
max_bounces, the bounce options above from diffuse / glossy / transmission /
transparent_max_bounces, clamp_direct / clamp_indirect / filter_glossy / caustics_* from
Cycles' sample clamps, Filter Glossy (``blur_glossy``) and caustics, and
``settings.filter`` / ``filter_width`` from Cycles' pixel filter; illum's own Max Depth,
bounce, Clamp and Filter settings are then ignored (options["clamp"] = 0).  Off, illum's
settings are used and the Cycles-only options stay at the defaults here.  What it mapped and
what it could not (light_sampling_threshold, ...) is ``stats["cycles_light_paths"]``.
"""
import math

import numba as nb
import numpy as np

from ..modespec import default, value
from ..accel.offset import spawn
from ..accel.instance import closest, occluded
from ..bsdf import (LOBE_DELTA, LOBE_DIFFUSE, LOBE_TRANSMIT, LOBE_TRANSPARENT, MT_ALPHA, MT_BASE,
                    MT_COAT, MT_COAT_ALPHA, MT_COAT_ETA, MT_DELTA, MT_EMIT, MT_ETA, MT_F0, MT_GRCOL,
                    MT_HOLD, MT_KD, MT_KS, MT_METAL, MT_MS, MT_TCOL, MT_TRANSP, MT_TYPE, MT_WGLASS, BSDF_LAMBERT, BSDF_PHONG,
                    BSDF_PRINCIPLED, DELTA_ALPHA2, bsdf_eval, bsdf_sample, make_frame,
                    pack_materials)
from ..camera import camera_forward, camera_ray, pixel_spread
from ..film import film_add, filter_sample
from ..lightsample import (INF, LT_TREE, light_hit, light_tree_pmf, pack_light_set, sample_light, triangle_pdf,
                           triangle_tree_pmf)
from ..render import register_mode
from ..sampling import DIM_BOUNCE, DIMS_PER_BOUNCE, pixel_key, rand
from ..spectral import (BASIS, LAMBDA_RANGE, N_LAMBDA, RGB_BAR, dispersion_table, eta_at,
                        spectral_options, table_lookup, upsample, wavelength)
from .common import escapes, hit_frame, instance_row, plan_flags
from .path_sampler import SOBOL_V, bounce_dims, dims4
from ..shader.hit import (RAY_CAMERA, RAY_DIFFUSE, RAY_GLOSSY, RAY_REFLECT, RAY_SHADOW, RAY_SINGULAR,
                          RAY_TRANSMIT, SD_SIZE, set_depths)
from ..shader.closure import CL_SIZE
from ..shader.svm import shade_hit, world_radiance
from ..bsdf.frame import tangent_frame
from ..bsdf.layout import (MT_ASPECT, MT_COATN, MT_DIFF, MT_F82B, MT_MCOL, MT_MFRES, MT_N, MT_SIZE, MT_STINT, MT_TANG,
                           MT_TRANSL, MT_WLAYER)
from ..bsdf.principled import coat_albedo, coat_emission_ratio
from .._jit import INLINE
from ..world import W_PROG, world_pdf

MIS_BOTH, MIS_BSDF, MIS_LIGHT = 0, 1, 2
_MIS = {"mis": MIS_BOTH, "bsdf": MIS_BSDF, "light": MIS_LIGHT}
# params (int64) layout
P_MAX_DEPTH, P_DIFFUSE, P_GLOSSY, P_TRANSMIT, P_RR, P_MIS, P_SOBOL, P_VIS_CAM, P_TRANSPARENT, \
    P_SHADOW, P_ESCAPE, P_TRANSP_MAX, P_TSHADOW, P_CAUSTICS, P_DENOISE = range(15)
P_SIZE = 15
# P_CAUSTICS: bits of the caustics Cycles leaves out after a diffuse bounce
C_NO_REFLECT, C_NO_REFRACT = 1, 2
# fparams (float64) layout: the whole-sample clamp (options["clamp"]), the per-contribution
# limits of Cycles' film_clamp_light (3 x sample_clamp_direct / _indirect; inf = off) and
# Filter Glossy (0 = off)
F_CLAMP, F_LIM_DIRECT, F_LIM_INDIRECT, F_FILTER_GLOSSY = range(4)
F_SIZE = 4
# P_TRANSP_MAX: Cycles' transparent_max_bounces (straight-through surfaces: alpha, Transparent
# BSDF); P_TSHADOW: 1 when some material is transparent: shadow rays pass through them.
# P_SHADOW, P_ESCAPE: the render plan's shadow test and escaping bounce rays
# (integrators/common.py: plan_flags).


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _light_visible(bvh, shadow, front, cgl, px, py, pz, gx, gy, gz, wx, wy, wz, dist):
    """(visible, rays traced) for a light sample in direction w at ``dist``
    from the hit point; g is the geometric normal facing the incoming ray
    (``front``: the ray arrived on the winding's side), cgl = w·g."""
    if shadow == 0:
        return True, 0
    if shadow == 2:
        return (cgl > 0.0) == front, 0      # outside the face's own (outward) plane
    if cgl > 0.0:
        sx, sy, sz = spawn(bvh, px, py, pz, gx, gy, gz)
    else:
        sx, sy, sz = spawn(bvh, px, py, pz, -gx, -gy, -gz)
    wx, wy, wz, smax = _shadow_segment(px, py, pz, sx, sy, sz, wx, wy, wz, dist)
    return not occluded(bvh, sx, sy, sz, wx, wy, wz, smax), 1


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _shadow_segment(px, py, pz, sx, sy, sz, wx, wy, wz, dist):
    """(direction, tmax) of a shadow ray from the offset origin s to the light point
    q = p + w·dist, stopping 1e-4 of the way short of q.  Aimed at q from s, not along
    w from s: s lies up to a few hundred ulps off the surface, and along w the ray's end
    would cross the plane of an emitter close by (an emissive triangle the sample lies
    on), which then blocks its own light.  Infinitely far lights keep w."""
    if not dist < INF:
        return wx, wy, wz, INF
    qx, qy, qz = px + wx * dist, py + wy * dist, pz + wz * dist
    dx, dy, dz = qx - sx, qy - sy, qz - sz
    ln = math.sqrt(dx * dx + dy * dy + dz * dz)
    if not ln > 0.0:
        return wx, wy, wz, 0.0
    return dx / ln, dy / ln, dz / ln, ln * (1.0 - 1e-4)


@nb.njit(cache=True, error_model="numpy")
def _transparent_shadow(bvh, shade, mt, mat, sd, regs, cl, row, verts, tris, shn, smooth, maxb,
                        front, cgl, px, py, pz, gx, gy, gz, wx, wy, wz, dist):
    """(transmitted r, g, b, rays) of a shadow ray through transparent surfaces
    (Cycles' transparent shadows): each surface met multiplies by its
    transparent colour; an opaque one, or more than ``maxb`` of them, blocks."""
    if cgl > 0.0:
        ox, oy, oz = spawn(bvh, px, py, pz, gx, gy, gz)
    else:
        ox, oy, oz = spawn(bvh, px, py, pz, -gx, -gy, -gz)
    wx, wy, wz, left = _shadow_segment(px, py, pz, ox, oy, oz, wx, wy, wz, dist)
    tr = tg = tb = 1.0
    rays = 0
    for _b in range(maxb + 1):
        t, prim, hu, hv, inst = closest(bvh, ox, oy, oz, wx, wy, wz, left)
        rays += 1
        if prim < 0:
            return tr, tg, tb, rays
        m = mat[prim]
        qx, qy, qz, hgx, hgy, hgz, hnx, hny, hnz = hit_frame(verts, tris, shn, smooth, prim, hu, hv,
                                                             instance_row(bvh, inst), inst)
        hfront = -(hgx * wx + hgy * wy + hgz * wz) >= 0.0
        if not hfront:
            hgx, hgy, hgz, hnx, hny, hnz = -hgx, -hgy, -hgz, -hnx, -hny, -hnz
        tab, mi, _nx, _ny, _nz = shade_hit(shade, mt, m, sd, regs, cl, row, verts, tris, prim, hu, hv,
                                           qx, qy, qz, hgx, hgy, hgz, hnx, hny, hnz, wx, wy, wz,
                                           hfront, inst, RAY_SHADOW, t, t, 0.0)
        tr *= tab[mi, MT_TRANSP]
        tg *= tab[mi, MT_TRANSP + 1]
        tb *= tab[mi, MT_TRANSP + 2]
        if tr <= 0.0 and tg <= 0.0 and tb <= 0.0:
            return 0.0, 0.0, 0.0, rays
        ox, oy, oz = spawn(bvh, qx, qy, qz, -hgx, -hgy, -hgz)
        if left < INF:
            left -= t
            if left <= 0.0:
                return tr, tg, tb, rays
    return 0.0, 0.0, 0.0, rays


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _coat_emit(tab, mi, mu, layered, er, eg, eb):
    """Emission (er, eg, eb) of row ``tab[mi]`` seen at |cosθ| = mu under its coat
    (``coat_emission_ratio``: layered for a camera ray or a path that goes on, the
    tint alone for next-event estimation and a path that ends here, as Cycles 5.0.1);
    unchanged without one."""
    if tab[mi, MT_COAT] <= 0.0:
        return er, eg, eb
    kr, kg, kb = coat_emission_ratio(tab, mi, mu, layered)
    return er * kr, eg * kg, eb * kb


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _light_coat_emit(mt, m, lrow, varying, verts, tris, t, wx, wy, wz, er, eg, eb):
    """A sampled emissive triangle's emission under its coat, seen along w: the row is
    ``lrow`` (just shaded by ``_emission_at``) for a varying material, else ``mt[m]``;
    the angle is the triangle's geometric one; the tint alone (Cycles 5.0.1 evaluates
    a light's shader without closures: no coat layering)."""
    if varying:
        if lrow[0, MT_COAT] <= 0.0:
            return er, eg, eb
    elif mt[m, MT_COAT] <= 0.0:
        return er, eg, eb
    i0, i1, i2 = tris[t, 0], tris[t, 1], tris[t, 2]
    ax, ay, az = verts[i1, 0] - verts[i0, 0], verts[i1, 1] - verts[i0, 1], verts[i1, 2] - verts[i0, 2]
    bx, by, bz = verts[i2, 0] - verts[i0, 0], verts[i2, 1] - verts[i0, 1], verts[i2, 2] - verts[i0, 2]
    nx, ny, nz = ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx
    ln = math.sqrt(nx * nx + ny * ny + nz * nz)
    mu = abs(nx * wx + ny * wy + nz * wz) / ln if ln > 0.0 else 1.0
    if varying:
        return _coat_emit(lrow, 0, mu, False, er, eg, eb)
    return _coat_emit(mt, m, mu, False, er, eg, eb)


@nb.njit(cache=True, error_model="numpy")
def _emission_at(shade, m, sd, regs, cl, lrow, verts, tris, t, b1, b2, wx, wy, wz, dist):
    """Emitted radiance of node material m at barycentrics (b1, b2) of emissive
    triangle t, seen along w from the shading point (a textured emitter)."""
    i0, i1, i2 = tris[t, 0], tris[t, 1], tris[t, 2]
    b0 = 1.0 - b1 - b2
    px = b0 * verts[i0, 0] + b1 * verts[i1, 0] + b2 * verts[i2, 0]
    py = b0 * verts[i0, 1] + b1 * verts[i1, 1] + b2 * verts[i2, 1]
    pz = b0 * verts[i0, 2] + b1 * verts[i1, 2] + b2 * verts[i2, 2]
    ax, ay, az = verts[i1, 0] - verts[i0, 0], verts[i1, 1] - verts[i0, 1], verts[i1, 2] - verts[i0, 2]
    bx, by, bz = verts[i2, 0] - verts[i0, 0], verts[i2, 1] - verts[i0, 1], verts[i2, 2] - verts[i0, 2]
    nx, ny, nz = ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx
    ln = math.sqrt(nx * nx + ny * ny + nz * nz)
    nx, ny, nz = nx / ln, ny / ln, nz / ln
    front = nx * wx + ny * wy + nz * wz < 0.0
    if not front:
        nx, ny, nz = -nx, -ny, -nz
    shade_hit(shade, lrow, m, sd, regs, cl, lrow, verts, tris, t, b1, b2, px, py, pz, nx, ny, nz,
              nx, ny, nz, wx, wy, wz, front, -1, RAY_SHADOW, dist, dist, 0.0)
    return lrow[0, MT_EMIT], lrow[0, MT_EMIT + 1], lrow[0, MT_EMIT + 2]


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _power(a, b):
    """Power heuristic weight of the strategy with pdf a against pdf b."""
    a2 = a * a
    d = a2 + b * b
    return a2 / d if d > 0.0 else 0.0


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _hit_weight(mode, prev_delta, prev_pdf, light_pdf):
    """MIS weight of emission found by a BSDF-sampled ray."""
    if prev_delta or mode == MIS_BSDF:
        return 1.0
    if mode == MIS_LIGHT:
        return 0.0
    return _power(prev_pdf, light_pdf)


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _clamp_light(r, g, b, limit):
    """Cycles' film_clamp_light: one contribution scaled so that |r| + |g| + |b| <= limit
    (limit = 3 x the clamp the user set; inf = off)."""
    s = abs(r) + abs(g) + abs(b)
    if s > limit:
        k = limit / s
        return r * k, g * k, b * k
    return r, g, b


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _shading_frame(tab, mi, nx, ny, nz):
    """The local frame (t, b) about n: an anisotropic row's x axis follows its tangent
    (MT_TANG, Cycles' make_orthonormals_tangent), any other row's is make_frame's."""
    if tab[mi, MT_ASPECT] != 0.0:
        return tangent_frame(nx, ny, nz, tab[mi, MT_TANG], tab[mi, MT_TANG + 1], tab[mi, MT_TANG + 2])
    return make_frame(nx, ny, nz)


@nb.njit(cache=True, error_model="numpy")
def _coat_frame_row(tab, mi, row, tx, ty, tz, bx, by, bz, nx, ny, nz):
    """(row, 1): a copy of tab[mi] in row[1] with its coat's own normal (MT_COATN, world space)
    written in the local shading frame (t, b, n), which the BSDF reads (principled._coat_normal)."""
    for k in range(row.shape[1]):
        row[1, k] = tab[mi, k]
    x, y, z = tab[mi, MT_COATN], tab[mi, MT_COATN + 1], tab[mi, MT_COATN + 2]
    row[1, MT_COATN] = x * tx + y * ty + z * tz
    row[1, MT_COATN + 1] = x * bx + y * by + z * bz
    row[1, MT_COATN + 2] = x * nx + y * ny + z * nz
    return row, 1


@nb.njit(cache=True, error_model="numpy")
def _light_path_row(tab, mi, row, ray, min_pdf, caustics, filter_glossy):
    """(table, index) of the BSDF at a hit after Cycles' light-path tricks, applied to a
    copy in the scratch ``row`` (the material table is shared by every thread):

    * caustics (svm/closure.h, ``caustics_reflective`` / ``_refractive`` off): on a ray
      that left a diffuse bounce (``ray & RAY_DIFFUSE``, Cycles' PATH_RAY_VISIBILITY_DIFFUSE:
      the last scattering, transparent pass-throughs not counted) the glossy reflection
      closures (metal / Glossy, the specular layer, glass reflection, the Principled
      coat, whose tint still absorbs) or the refraction of glass are not built; the layers below keep their weight (no specular albedo taken off
      the diffuse base), as in Cycles;
    * Filter Glossy (integrator/surface_shader.h, surface_shader_prepare_closures): with
      p = the path's smallest non-singular BSDF pdf so far (min_ray_pdf) below
      filter_glossy, every GGX lobe gets alpha = max(alpha, 0.5 sqrt(1 - p / filter_glossy))
      (bsdf_microfacet_blur); a lobe blurred out of a delta one has no energy compensation,
      as Cycles set it up for the sharp lobe."""
    t = int(tab[mi, MT_TYPE])
    if t == BSDF_LAMBERT:
        return tab, mi
    diffuse_ray = (ray & RAY_DIFFUSE) != 0
    drop_refl = diffuse_ray and (caustics & C_NO_REFLECT) != 0
    drop_refr = diffuse_ray and (caustics & C_NO_REFRACT) != 0
    blur = 0.0
    if filter_glossy > 0.0 and min_pdf < filter_glossy and t == BSDF_PRINCIPLED:
        blur = 0.5 * math.sqrt(1.0 - min_pdf / filter_glossy)
    amin = tab[mi, MT_ALPHA]                   # the smaller of α_x, α_y
    if tab[mi, MT_ASPECT] != 0.0:
        ka = 1.0 + tab[mi, MT_ASPECT]
        amin = amin * min(ka, 1.0 / ka)
    if not (drop_refl or drop_refr or blur > amin
            or (tab[mi, MT_COAT] > 0.0 and blur > tab[mi, MT_COAT_ALPHA])):
        return tab, mi
    for k in range(row.shape[1]):
        row[0, k] = tab[mi, k]
    if t != BSDF_PRINCIPLED:                   # classic Phong / Blinn-Phong: the ks lobe
        if drop_refl:
            row[0, MT_KS] = row[0, MT_KS + 1] = row[0, MT_KS + 2] = 0.0
        return row, 0
    if drop_refl:
        row[0, MT_METAL] = 0.0
        row[0, MT_F0] = 0.0
        row[0, MT_GRCOL] = row[0, MT_GRCOL + 1] = row[0, MT_GRCOL + 2] = 0.0
        if row[0, MT_COAT] > 0.0:      # no coat reflection nor its layering; its tint stays (Cycles)
            k1 = 1.0 - min(row[0, MT_COAT], 1.0) * coat_albedo(row[0, MT_COAT_ALPHA], row[0, MT_COAT_ETA], 1.0)[0]
            if k1 > 0.0:               # closure.py took the coat's albedo off the emission: undo
                row[0, MT_EMIT] /= k1
                row[0, MT_EMIT + 1] /= k1
                row[0, MT_EMIT + 2] /= k1
            row[0, MT_COAT_ETA] = 1.0
    if drop_refr:
        row[0, MT_TCOL] = row[0, MT_TCOL + 1] = row[0, MT_TCOL + 2] = 0.0
    if drop_refl and drop_refr:
        row[0, MT_WGLASS] = 0.0
    if blur > amin:
        if row[0, MT_DELTA] > 0.0:
            row[0, MT_MS] = 0.0
        if row[0, MT_ASPECT] != 0.0:           # each of α_x, α_y raised to the blur (Cycles)
            ka = 1.0 + row[0, MT_ASPECT]
            ax, ay = max(row[0, MT_ALPHA] / ka, blur), max(row[0, MT_ALPHA] * ka, blur)
            row[0, MT_ALPHA] = math.sqrt(ax * ay)
            row[0, MT_ASPECT] = math.sqrt(ay / ax) - 1.0
        else:
            row[0, MT_ALPHA] = blur
        row[0, MT_DELTA] = 1.0 if row[0, MT_ALPHA] * row[0, MT_ALPHA] <= DELTA_ALPHA2 else 0.0
    if blur > row[0, MT_COAT_ALPHA]:
        row[0, MT_COAT_ALPHA] = blur
    return row, 0


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _smoothstep(e0, e1, x):
    t = min(max((x - e0) / (e1 - e0), 0.0), 1.0)
    return t * t * (3.0 - 2.0 * t)


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _denoise_closures(tab, mi, woz):
    """Cycles' denoising-feature split of the closures at a hit
    (kernel/film/denoising_passes.h, film_write_denoising_features_surface):
    (diffuse albedo rgb, specular albedo rgb, transparent rgb, sum of closure
    weights, sum of non-specular weights).  A closure's albedo is split by
    smoothstep(0, 0.15, GGX alpha) into its diffuse and specular parts; its
    weight is the average of its albedo.  Lobe albedos: diffuse = colour;
    the dielectric layer W·F (Schlick at the view angle, MT_F0) over the base
    W·base·(1−F); metal = its colour (Schlick for its Fresnel fraction);
    glass = F·reflection tint + (1−F)·refraction tint; transparent passes."""
    t = int(tab[mi, MT_TYPE])
    c = max(min(woz, 1.0), 0.0)
    c5 = (1.0 - c) ** 5
    if t == BSDF_LAMBERT:
        r, g, b = tab[mi, MT_BASE], tab[mi, MT_BASE + 1], tab[mi, MT_BASE + 2]
        w = (r + g + b) / 3.0
        return r, g, b, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, w, w
    if t >= BSDF_PHONG:
        dr, dg, db = tab[mi, MT_KD], tab[mi, MT_KD + 1], tab[mi, MT_KD + 2]
        wd = (dr + dg + db) / 3.0
        sr, sg, sb = tab[mi, MT_KS], tab[mi, MT_KS + 1], tab[mi, MT_KS + 2]
        ws = (sr + sg + sb) / 3.0
        n = tab[mi, MT_N]
        k = _smoothstep(0.0, 0.15, math.sqrt(2.0 / (n + 2.0)))   # Beckmann-equivalent alpha
        return dr + sr * k, dg + sg * k, db + sb * k, sr * (1.0 - k), sg * (1.0 - k), sb * (1.0 - k), \
            0.0, 0.0, 0.0, wd + ws, wd + ws * k
    k = _smoothstep(0.0, 0.15, tab[mi, MT_ALPHA])
    lay = tab[mi, MT_WLAYER]
    f0 = tab[mi, MT_F0]
    fl = f0 + (1.0 - f0) * c5 if f0 > 0.0 else 0.0
    # Specular Tint: each channel's F0 · tint, white at grazing; the base under the layer is
    # dimmed by the largest channel (Cycles' closure_layering_weight)
    flr = flg = flb = fl
    if f0 > 0.0 and (tab[mi, MT_STINT] != 0.0 or tab[mi, MT_STINT + 1] != 0.0 or tab[mi, MT_STINT + 2] != 0.0):
        t = min(max(f0 * (1.0 + tab[mi, MT_STINT]), 0.0), 1.0)
        flr = t + (1.0 - t) * c5
        t = min(max(f0 * (1.0 + tab[mi, MT_STINT + 1]), 0.0), 1.0)
        flg = t + (1.0 - t) * c5
        t = min(max(f0 * (1.0 + tab[mi, MT_STINT + 2]), 0.0), 1.0)
        flb = t + (1.0 - t) * c5
        fl = max(flr, max(flg, flb))
    # diffuse closures (layered base, bare Diffuse BSDF, Translucent): diffuse_weight 1
    dr = lay * tab[mi, MT_BASE] * (1.0 - fl) + tab[mi, MT_DIFF] + math.pi * tab[mi, MT_TRANSL]
    dg = lay * tab[mi, MT_BASE + 1] * (1.0 - fl) + tab[mi, MT_DIFF + 1] + math.pi * tab[mi, MT_TRANSL + 1]
    db = lay * tab[mi, MT_BASE + 2] * (1.0 - fl) + tab[mi, MT_DIFF + 2] + math.pi * tab[mi, MT_TRANSL + 2]
    wdiff = (dr + dg + db) / 3.0
    # glossy closures: the dielectric layer, the metal lobe (F82 edge tint), the glass lobe
    m = tab[mi, MT_METAL]
    mf = tab[mi, MT_MFRES]
    gr = lay * flr
    gg = lay * flg
    gb = lay * flb
    for j in range(3):
        mc = tab[mi, MT_MCOL + j]
        v = m * (mc * (1.0 - mf) + mf * (mc + (1.0 - mc) * c5 - tab[mi, MT_F82B + j] * c * (1.0 - c) ** 6))
        if j == 0:
            gr += v
        elif j == 1:
            gg += v
        else:
            gb += v
    wg = tab[mi, MT_WGLASS]
    if wg > 0.0:
        eta = tab[mi, MT_ETA]
        fg0 = ((eta - 1.0) / (eta + 1.0)) ** 2
        fgl = fg0 + (1.0 - fg0) * c5
        gr += wg * (fgl * tab[mi, MT_GRCOL] + (1.0 - fgl) * tab[mi, MT_TCOL])
        gg += wg * (fgl * tab[mi, MT_GRCOL + 1] + (1.0 - fgl) * tab[mi, MT_TCOL + 1])
        gb += wg * (fgl * tab[mi, MT_GRCOL + 2] + (1.0 - fgl) * tab[mi, MT_TCOL + 2])
    wglo = (gr + gg + gb) / 3.0
    return dr + gr * k, dg + gg * k, db + gb * k, gr * (1.0 - k), gg * (1.0 - k), gb * (1.0 - k), \
        tab[mi, MT_TRANSP], tab[mi, MT_TRANSP + 1], tab[mi, MT_TRANSP + 2], wdiff + wglo, wdiff + wglo * k


@nb.njit(cache=True, error_model="numpy")
def _trace_sample(bvh, cam, table, verts, tris, shn, smooth, mat, mt, shade, sd, regs, cl, row, lrow,
                  spread,
                  ltab, ekind, eidx, ecdf, tri_sel, tri_area, world, tree, tri_leaf,
                  params, fparams, key, s, x, y,
                  fwx, fwy, fwz):
    """One camera sample of pixel (x, y): (r, g, b, alpha, rays, depth, nx, ny, nz, ar, ag, ab,
    dar, dag, dab, dnx, dny, dnz).  Node materials are evaluated per hit (shade_hit) into the
    scratch ``row``.  The last six are Cycles' Denoising Albedo and (world-space) Denoising
    Normal of the sample, computed only when params[P_DENOISE] (zero otherwise): features are
    written at each hit, weighted by how diffuse its closures are, the specular rest deferred
    through the next bounce (see _denoise_closures); light seen while they are still being
    gathered adds its contribution to the albedo, as Cycles does."""
    V = SOBOL_V
    sob = params[P_SOBOL] != 0
    mode = params[P_MIS]
    max_depth = params[P_MAX_DEPTH]
    u0, u1, u2, u3 = dims4(V, sob, key, s, 0, 0)
    fx = x + 0.5 + filter_sample(table, u0)
    fy = y + 0.5 + filter_sample(table, u1)
    ox, oy, oz, dx, dy, dz, tmin, tmax = camera_ray(cam, fx, fy, u2, u3)
    ox += dx * tmin
    oy += dy * tmin
    oz += dz * tmin
    tlim = tmax - tmin
    br = bg = bb = 1.0
    Lr = Lg = Lb = 0.0
    alpha = 1.0
    depth = 1e10
    pnx = pny = pnz = 0.0
    ar = ag = ab = 0.0
    feat = params[P_DENOISE] != 0            # denoising features still being gathered
    dtr = dtg = dtb = 1.0                    # their throughput (Cycles' denoising_feature_throughput)
    dar = dag = dab = dnx = dny = dnz = 0.0
    rays = 0
    bounce = 0
    nd = ngl = ntr = 0
    prev_pdf = 0.0
    qpx = qpy = qpz = qnx = qny = qnz = 0.0   # last scattering vertex and normal (light tree MIS)
    prev_delta = True
    camera = True
    terminate = False
    nl = ltab.shape[0]
    escaped = False
    ray = RAY_CAMERA
    ntp = 0
    raylen = 0.0
    min_pdf = INF                            # Cycles' min_ray_pdf (Filter Glossy)
    caustics = params[P_CAUSTICS]
    fglossy = fparams[F_FILTER_GLOSSY]
    while True:
        if escaped:                          # the plan proved this ray meets no geometry
            t, prim, hu, hv, inst = np.float32(np.inf), np.int32(-1), np.float32(0.0), np.float32(0.0), \
                np.int32(-1)
        else:
            t, prim, hu, hv, inst = closest(bvh, ox, oy, oz, dx, dy, dz, tlim)
            rays += 1
        L0r, L0g, L0b = Lr, Lg, Lb               # light found by this ray (denoising albedo)
        tsurf = np.float64(t) if prim >= 0 else INF
        # light this ray finds: Cycles clamps it as bounce - 1 (camera and first-bounce rays direct)
        lim = fparams[F_LIM_DIRECT] if bounce <= 1 else fparams[F_LIM_INDIRECT]
        if not camera or params[P_VIS_CAM] != 0:
            for i in range(nl):
                tl, er, eg, eb, lpdf = light_hit(ltab, i, ox, oy, oz, dx, dy, dz, tsurf)
                if tl > 0.0:
                    if ltab[i, LT_TREE] > 0.0 and not camera:
                        lpdf *= light_tree_pmf(ltab, tree, i, qpx, qpy, qpz, qnx, qny, qnz)
                    w = 1.0 if camera else _hit_weight(mode, prev_delta, prev_pdf, lpdf)
                    cr, cg, cb = _clamp_light(br * er * w, bg * eg * w, bb * eb * w, lim)
                    Lr += cr
                    Lg += cg
                    Lb += cb
        if prim < 0:
            if world[W_PROG] >= 0.0:                 # a world program: evaluated, map pdf
                set_depths(sd, bounce, nd, ngl, ntp, ntr)
                er, eg, eb = world_radiance(shade, int(world[W_PROG]), sd, regs, cl, dx, dy, dz, ray)
                w = 1.0 if camera else _hit_weight(mode, prev_delta, prev_pdf,
                                                   world[3] * world_pdf(world, dx, dy, dz))
                cr, cg, cb = _clamp_light(br * er * w, bg * eg * w, bb * eb * w, lim)
                Lr += cr
                Lg += cg
                Lb += cb
            elif world[0] > 0.0 or world[1] > 0.0 or world[2] > 0.0:
                w = 1.0 if camera else _hit_weight(mode, prev_delta, prev_pdf, world[3] / (4.0 * math.pi))
                cr, cg, cb = _clamp_light(br * world[0] * w, bg * world[1] * w, bb * world[2] * w, lim)
                Lr += cr
                Lg += cg
                Lb += cb
            if camera and params[P_TRANSPARENT] != 0:
                alpha = 0.0
            if feat:
                dar += dtr * (Lr - L0r)
                dag += dtg * (Lg - L0g)
                dab += dtb * (Lb - L0b)
            break
        px, py, pz, gx, gy, gz, nx, ny, nz = hit_frame(verts, tris, shn, smooth, prim, hu, hv,
                                                       instance_row(bvh, inst), inst)
        cos_g = -(gx * dx + gy * dy + gz * dz)
        front = cos_g >= 0.0
        if not front:
            gx, gy, gz, nx, ny, nz = -gx, -gy, -gz, -nx, -ny, -nz
        if -(nx * dx + ny * dy + nz * dz) <= 1e-7:
            nx, ny, nz = gx, gy, gz               # shading normal faces away: use the geometric one
        m = mat[prim]
        raylen += t
        set_depths(sd, bounce, nd, ngl, ntp, ntr)
        tab, mi, nx, ny, nz = shade_hit(shade, mt, m, sd, regs, cl, row, verts, tris, prim, hu, hv,
                                        px, py, pz, gx, gy, gz, nx, ny, nz, dx, dy, dz, front, inst,
                                        ray, t, raylen, spread)
        if caustics != 0 or fglossy > 0.0:        # Cycles' light-path tricks: only when asked
            tab, mi = _light_path_row(tab, mi, row, ray, min_pdf, caustics, fglossy)
        if camera:
            if params[P_TRANSPARENT] != 0 and tab[mi, MT_HOLD] > 0.0:   # Holdout (Cycles)
                alpha = max(alpha - tab[mi, MT_HOLD] * (br + bg + bb) / 3.0, 0.0)
            depth = t * (dx * fwx + dy * fwy + dz * fwz) + tmin
            pnx, pny, pnz = nx, ny, nz
            if int(tab[mi, MT_TYPE]) >= BSDF_PHONG:
                ar, ag, ab = tab[mi, MT_KD], tab[mi, MT_KD + 1], tab[mi, MT_KD + 2]
            else:
                ar, ag, ab = tab[mi, MT_BASE], tab[mi, MT_BASE + 1], tab[mi, MT_BASE + 2]
        er, eg, eb = tab[mi, MT_EMIT], tab[mi, MT_EMIT + 1], tab[mi, MT_EMIT + 2]
        if er != 0.0 or eg != 0.0 or eb != 0.0:   # negative emission too (as Cycles)
            er, eg, eb = _coat_emit(tab, mi, nx * dx + ny * dy + nz * dz, not terminate, er, eg, eb)
            if camera:
                w = 1.0
            else:
                # the distance from the last scattering vertex (through transparent surfaces)
                lpdf = tri_sel[prim] * triangle_pdf(verts, tris, tri_area, prim, qpx, qpy, qpz, raylen,
                                                    abs(cos_g))
                if tri_leaf.shape[0] > 0:
                    lpdf *= triangle_tree_pmf(tri_leaf, tree, prim, qpx, qpy, qpz, qnx, qny, qnz)
                w = _hit_weight(mode, prev_delta, prev_pdf, lpdf)
            cr, cg, cb = _clamp_light(br * er * w, bg * eg * w, bb * eb * w, lim)
            Lr += cr
            Lg += cg
            Lb += cb
        if feat:
            dar += dtr * (Lr - L0r)
            dag += dtg * (Lg - L0g)
            dab += dtb * (Lb - L0b)
            cwo = -(nx * dx + ny * dy + nz * dz)
            fdr, fdg, fdb, fsr, fsg, fsb, ftr, ftg, ftb, wsum, wns = _denoise_closures(tab, mi, cwo)
            wtr = (ftr + ftg + ftb) / 3.0
            fw = _smoothstep(0.0, 0.5, wns / wsum) if wsum > 0.0 else 0.0
            if fw > 0.0:
                k = fw * (dtr + dtg + dtb) / 3.0 * (wsum / (wsum + wtr) if wsum + wtr > 0.0 else 1.0)
                dnx += nx * k
                dny += ny * k
                dnz += nz * k
                dar += fdr * fw * dtr
                dag += fdg * fw * dtg
                dab += fdb * fw * dtb
            qr, qg, qb = fsr * (1.0 - fw) + ftr, fsg * (1.0 - fw) + ftg, fsb * (1.0 - fw) + ftb
            if max(abs(qr), max(abs(qg), abs(qb))) > 1e-4:
                dtr *= qr
                dtg *= qg
                dtb *= qb
            else:
                feat = False
        if terminate:
            # a spent bounce budget still passes through transparency (Cycles'
            # PATH_RAY_TERMINATE_AFTER_TRANSPARENT), within the transparent limit
            tpr, tpg, tpb = tab[mi, MT_TRANSP], tab[mi, MT_TRANSP + 1], tab[mi, MT_TRANSP + 2]
            if tpr + tpg + tpb > 0.0 and ntp < params[P_TRANSP_MAX]:
                ntp += 1
                br *= tpr
                bg *= tpg
                bb *= tpb
                ox, oy, oz = spawn(bvh, px, py, pz, -gx, -gy, -gz)
                if tlim < INF:
                    tlim = max(tlim - t, 0.0)
                continue
            break
        # local shading frame (its x axis along the row's tangent when the lobes are anisotropic)
        tx, ty, tz, bx, by, bz = _shading_frame(tab, mi, nx, ny, nz)
        if tab[mi, MT_COAT] > 0.0 and (tab[mi, MT_COATN] != 0.0 or tab[mi, MT_COATN + 1] != 0.0
                                       or tab[mi, MT_COATN + 2] != 0.0):
            tab, mi = _coat_frame_row(tab, mi, row, tx, ty, tz, bx, by, bz, nx, ny, nz)
        wox, woy, woz = -(dx * tx + dy * ty + dz * tz), -(dx * bx + dy * by + dz * bz), \
            -(dx * nx + dy * ny + dz * nz)
        # transparent pass-throughs are not bounces but must not reuse a bounce's numbers
        base = DIM_BOUNCE + DIMS_PER_BOUNCE * (bounce + ntp)
        ua, ub, ulobe, uc, ud, usel = bounce_dims(V, sob, key, s, bounce + ntp + 1, base)
        # ---- next-event estimation (clamped as Cycles' shadow path: direct at the first vertex)
        limn = fparams[F_LIM_DIRECT] if bounce == 0 else fparams[F_LIM_INDIRECT]
        if mode != MIS_BSDF and ekind.shape[0] > 0:
            wx, wy, wz, dist, ler, leg, leb, lpdf, ldelta, ltri, lb1, lb2 = sample_light(
                ltab, ekind, eidx, ecdf, tri_sel, tri_area, world, tree, tri_leaf, verts, tris, mat, mt,
                px, py, pz, nx, ny, nz, usel, uc, ud)
            if ltri >= 0 and shade[2][mat[ltri], 1] > 0:
                ler, leg, leb = _emission_at(shade, mat[ltri], sd, regs, cl, lrow, verts, tris, ltri,
                                            lb1, lb2, wx, wy, wz, dist)
            if ltri >= 0:                 # a Principled's coat over its emission (Cycles)
                ler, leg, leb = _light_coat_emit(mt, mat[ltri], lrow, shade[2][mat[ltri], 1] > 0, verts,
                                                 tris, ltri, wx, wy, wz, ler, leg, leb)
            elif ltri == -2 and world[W_PROG] >= 0.0:
                ler, leg, leb = world_radiance(shade, int(world[W_PROG]), sd, regs, cl, wx, wy, wz,
                                               RAY_SHADOW)
            if lpdf > 0.0 and (ler > 0.0 or leg > 0.0 or leb > 0.0):
                wiz = wx * nx + wy * ny + wz * nz
                cgl = wx * gx + wy * gy + wz * gz
                if (wiz > 0.0) == (cgl > 0.0) and wiz != 0.0:
                    wix = wx * tx + wy * ty + wz * tz
                    wiy = wx * bx + wy * by + wz * bz
                    fr, fg, fb, bpdf = bsdf_eval(tab, mi, front, wox, woy, woz, wix, wiy, wiz)
                    if fr > 0.0 or fg > 0.0 or fb > 0.0:
                        w = 1.0 if (ldelta or mode == MIS_LIGHT) else _power(lpdf, bpdf)
                        k = abs(wiz) * w / lpdf
                        cr, cg, cb = br * fr * ler * k, bg * fg * leg * k, bb * fb * leb * k
                        if cr > 0.0 or cg > 0.0 or cb > 0.0:
                            if params[P_TSHADOW] != 0 and params[P_SHADOW] == 1:
                                kr, kg, kb, nray = _transparent_shadow(
                                    bvh, shade, mt, mat, sd, regs, cl, lrow, verts, tris, shn, smooth,
                                    params[P_TRANSP_MAX], front, cgl, px, py, pz, gx, gy, gz,
                                    wx, wy, wz, dist)
                                rays += nray
                                cr, cg, cb = _clamp_light(cr * kr, cg * kg, cb * kb, limn)
                                Lr += cr
                                Lg += cg
                                Lb += cb
                            else:
                                vis, nray = _light_visible(bvh, params[P_SHADOW], front, cgl, px, py,
                                                           pz, gx, gy, gz, wx, wy, wz, dist)
                                rays += nray
                                if vis:
                                    cr, cg, cb = _clamp_light(cr, cg, cb, limn)
                                    Lr += cr
                                    Lg += cg
                                    Lb += cb
        # ---- BSDF sampling
        wix, wiy, wiz, wr, wg, wb, pdf, flags = bsdf_sample(tab, mi, front, wox, woy, woz, ua, ub,
                                                            ulobe)
        if flags == 0:
            break
        if flags & LOBE_TRANSPARENT:
            # straight through: not a bounce (Cycles: transparent_max_bounces); the ray keeps
            # its type and MIS state, so what it meets next counts as if seen directly
            ntp += 1
            if ntp > params[P_TRANSP_MAX]:
                break
            br *= wr
            bg *= wg
            bb *= wb
            if max(br, max(bg, bb)) <= 0.0:
                break
            ox, oy, oz = spawn(bvh, px, py, pz, -gx, -gy, -gz)
            if tlim < INF:
                tlim = max(tlim - t, 0.0)
            continue
        ndx = wix * tx + wiy * bx + wiz * nx
        ndy = wix * ty + wiy * by + wiz * ny
        ndz = wix * tz + wiy * bz + wiz * nz
        ln = math.sqrt(ndx * ndx + ndy * ndy + ndz * ndz)
        ndx, ndy, ndz = ndx / ln, ndy / ln, ndz / ln
        cgl = ndx * gx + ndy * gy + ndz * gz
        if (wiz > 0.0) != (cgl > 0.0):
            break                                # the sample crosses the geometric surface wrongly
        if bounce >= max_depth:
            terminate = True
        if flags & LOBE_TRANSMIT:
            if ntr >= params[P_TRANSMIT]:
                terminate = True
            ntr += 1
        elif flags & LOBE_DIFFUSE:
            if nd >= params[P_DIFFUSE]:
                terminate = True
            nd += 1
        else:
            if ngl >= params[P_GLOSSY]:
                terminate = True
            ngl += 1
        bounce += 1
        br *= wr
        bg *= wg
        bb *= wb
        prev_pdf = pdf
        qpx, qpy, qpz, qnx, qny, qnz = px, py, pz, nx, ny, nz
        prev_delta = (flags & LOBE_DELTA) != 0
        if not prev_delta:                   # singular pdfs are 1e6 x in Cycles: no blur from them
            min_pdf = min(min_pdf, pdf)
        camera = False
        ray = (RAY_TRANSMIT if flags & LOBE_TRANSMIT else RAY_REFLECT) | \
            (RAY_DIFFUSE if flags & LOBE_DIFFUSE else RAY_GLOSSY) | \
            (RAY_SINGULAR if flags & LOBE_DELTA else 0)
        raylen = 0.0
        q = max(br, max(bg, bb))
        if q <= 0.0:
            break
        if bounce >= params[P_RR] and not terminate and q < 1.0:
            if rand(key, s, base + 6) >= q:
                break
            br /= q
            bg /= q
            bb /= q
        escaped = escapes(params[P_ESCAPE], front, cgl)
        if cgl > 0.0:
            ox, oy, oz = spawn(bvh, px, py, pz, gx, gy, gz)
        else:
            ox, oy, oz = spawn(bvh, px, py, pz, -gx, -gy, -gz)
        dx, dy, dz = ndx, ndy, ndz
        tlim = INF
    clamp = fparams[F_CLAMP]
    if clamp > 0.0:
        c = max(Lr, max(Lg, Lb))
        if c > clamp:
            Lr, Lg, Lb = Lr * clamp / c, Lg * clamp / c, Lb * clamp / c
    return Lr, Lg, Lb, alpha, rays, depth, pnx, pny, pnz, ar, ag, ab, dar, dag, dab, dnx, dny, dnz


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _accumulate(fsum, fsq, fcount, nonfinite, depthbuf, nsum, albedo, y, x, s,
                r, g, b, a, dep, nx, ny, nz, ar, ag, ab):
    """One camera sample into the film and the Normal, Albedo and Depth passes."""
    film_add(fsum, fsq, fcount, nonfinite, y, x, r, g, b, a)
    nsum[y, x, 0] += nx
    nsum[y, x, 1] += ny
    nsum[y, x, 2] += nz
    albedo[y, x, 0] += ar
    albedo[y, x, 1] += ag
    albedo[y, x, 2] += ab
    if s == 0:
        depthbuf[y, x] = dep


@nb.njit(cache=True, parallel=True, error_model="numpy")
def _path_rows(bvh, cam, table, verts, tris, shn, smooth, mat, mt, shade, nregs, spread, ltab, ekind,
               eidx, ecdf, tri_sel, tri_area, world, tree, tri_leaf,
               params, fparams, W, x0, x1, y0, y1, s0, s1, seed,
               fsum, fsq, fcount, nonfinite, depthbuf, nsum, albedo, rays_row, active, dalb, dnrm):
    fwx, fwy, fwz = camera_forward(cam)
    feat = params[P_DENOISE] != 0
    b0, b1, b2, b3, b4 = bvh                 # parfors cannot pass nested tuples: unpack
    s0_, s1_, s2_, s3_, s4_, s5_, s6_, s7_, s8_, s9_ = shade
    for y in nb.prange(y0, y1):
        bvh = (b0, b1, b2, b3, b4)
        shade = (s0_, s1_, s2_, s3_, s4_, s5_, s6_, s7_, s8_, s9_)
        sd = np.zeros(SD_SIZE)                # per-row shading scratch (node materials)
        regs = np.zeros(nregs)
        cl = np.zeros(CL_SIZE)
        row = np.zeros((2, MT_SIZE))          # [1]: the per-hit copy with a local coat normal
        lrow = np.zeros((1, MT_SIZE))         # light / shadow-ray evaluations: row stays the hit's
        nr = 0
        for x in range(x0, x1):
            if active[y, x] == 0:         # converged (adaptive sampling)
                continue
            key = pixel_key(seed, y * W + x)
            for s in range(s0, s1):
                r, g, b, a, rays, dep, nx, ny, nz, ar, ag, ab, dar, dag, dab, dnx, dny, dnz = \
                    _trace_sample(bvh, cam, table, verts, tris, shn, smooth, mat, mt, shade, sd, regs,
                                  cl, row, lrow, spread, ltab, ekind, eidx, ecdf, tri_sel, tri_area,
                                  world, tree, tri_leaf, params, fparams, key,
                                  s, x, y, fwx, fwy, fwz)
                nr += rays
                _accumulate(fsum, fsq, fcount, nonfinite, depthbuf, nsum, albedo, y, x, s,
                            r, g, b, a, dep, nx, ny, nz, ar, ag, ab)
                if feat and math.isfinite(dar + dag + dab + dnx + dny + dnz):
                    dalb[y, x, 0] += dar
                    dalb[y, x, 1] += dag
                    dalb[y, x, 2] += dab
                    dnrm[y, x, 0] += dnx
                    dnrm[y, x, 1] += dny
                    dnrm[y, x, 2] += dnz
        rays_row[y] += nr


# ---------------------------------------------------------------- spectral variant
# A separate kernel (options["spectral"]): the RGB kernel above is untouched.
DIM_WAVELENGTH = 7        # free camera dimension (engine.sampling: 0..6 are named)


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _spectral_clamp(sp, rgbbar, c0, c1, c2, c3, limit):
    """The factor that scales a spectral contribution (c_k at the 4 wavelengths) so that
    its film RGB, (Δ/N) Σ_k c_k rgb̄(λ_k), has |R| + |G| + |B| <= limit (_clamp_light)."""
    if not limit < INF:
        return 1.0
    R = G = B = 0.0
    for k in range(N_LAMBDA):
        c = c0 if k == 0 else (c1 if k == 1 else (c2 if k == 2 else c3))
        v = c * (LAMBDA_RANGE / N_LAMBDA)
        R += v * table_lookup(rgbbar, sp[0, k], 0)
        G += v * table_lookup(rgbbar, sp[0, k], 1)
        B += v * table_lookup(rgbbar, sp[0, k], 2)
    t = abs(R) + abs(G) + abs(B)
    return limit / t if t > limit else 1.0


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _add_spectral(sp, nlam, basis, rgbbar, r, g, b, w, limit):
    """L_k += β_k · S_rgb(λ_k) · w for the live wavelengths, clamped as one contribution."""
    c0 = c1 = c2 = c3 = 0.0
    for k in range(nlam):
        c = sp[1, k] * upsample(basis, sp[0, k], r, g, b) * w
        if k == 0:
            c0 = c
        elif k == 1:
            c1 = c
        elif k == 2:
            c2 = c
        else:
            c3 = c
    f = _spectral_clamp(sp, rgbbar, c0, c1, c2, c3, limit)
    sp[2, 0] += c0 * f
    sp[2, 1] += c1 * f
    sp[2, 2] += c2 * f
    sp[2, 3] += c3 * f


@nb.njit(cache=True, error_model="numpy")
def _trace_sample_spectral(bvh, cam, table, verts, tris, shn, smooth, mat, mt, mtl, disp, basis,
                           rgbbar, sp, shade, sd, regs, cl, row, lrow, spread, ltab, ekind, eidx, ecdf, tri_sel, tri_area, world, tree, tri_leaf, params,
                           fparams, key, s, x, y, fwx, fwy, fwz):
    """_trace_sample with 4 hero wavelengths (see Path's doc); same return tuple."""
    V = SOBOL_V
    sob = params[P_SOBOL] != 0
    mode = params[P_MIS]
    max_depth = params[P_MAX_DEPTH]
    u0, u1, u2, u3 = dims4(V, sob, key, s, 0, 0)
    fx = x + 0.5 + filter_sample(table, u0)
    fy = y + 0.5 + filter_sample(table, u1)
    ox, oy, oz, dx, dy, dz, tmin, tmax = camera_ray(cam, fx, fy, u2, u3)
    ox += dx * tmin
    oy += dy * tmin
    oz += dz * tmin
    tlim = tmax - tmin
    ulam = rand(key, s, DIM_WAVELENGTH)
    for k in range(N_LAMBDA):
        sp[0, k] = wavelength(ulam, k)
        sp[1, k] = 1.0
        sp[2, k] = 0.0
    nlam = N_LAMBDA
    alpha = 1.0
    depth = 1e10
    pnx = pny = pnz = 0.0
    ar = ag = ab = 0.0
    rays = 0
    bounce = 0
    nd = ngl = ntr = ntp = 0
    prev_pdf = 0.0
    qpx = qpy = qpz = qnx = qny = qnz = 0.0   # last scattering vertex and normal (light tree MIS)
    prev_delta = True
    camera = True
    terminate = False
    nl = ltab.shape[0]
    escaped = False
    min_pdf = INF                            # Cycles' min_ray_pdf (Filter Glossy)
    dray = 0                                 # RAY_DIFFUSE when the last bounce was diffuse
    caustics = params[P_CAUSTICS]
    fglossy = fparams[F_FILTER_GLOSSY]
    while True:
        if escaped:                          # the plan proved this ray meets no geometry
            t, prim, hu, hv, inst = np.float32(np.inf), np.int32(-1), np.float32(0.0), np.float32(0.0), \
                np.int32(-1)
        else:
            t, prim, hu, hv, inst = closest(bvh, ox, oy, oz, dx, dy, dz, tlim)
            rays += 1
        tsurf = np.float64(t) if prim >= 0 else INF
        lim = fparams[F_LIM_DIRECT] if bounce <= 1 else fparams[F_LIM_INDIRECT]
        if not camera or params[P_VIS_CAM] != 0:
            for i in range(nl):
                tl, er, eg, eb, lpdf = light_hit(ltab, i, ox, oy, oz, dx, dy, dz, tsurf)
                if tl > 0.0:
                    if ltab[i, LT_TREE] > 0.0 and not camera:
                        lpdf *= light_tree_pmf(ltab, tree, i, qpx, qpy, qpz, qnx, qny, qnz)
                    w = 1.0 if camera else _hit_weight(mode, prev_delta, prev_pdf, lpdf)
                    _add_spectral(sp, nlam, basis, rgbbar, er, eg, eb, w, lim)
        if prim < 0:
            if world[W_PROG] >= 0.0:                 # a world program: evaluated, map pdf
                set_depths(sd, bounce, nd, ngl, ntp, ntr)
                er, eg, eb = world_radiance(shade, int(world[W_PROG]), sd, regs, cl, dx, dy, dz,
                                            RAY_CAMERA if camera else RAY_REFLECT)
                w = 1.0 if camera else _hit_weight(mode, prev_delta, prev_pdf,
                                                   world[3] * world_pdf(world, dx, dy, dz))
                _add_spectral(sp, nlam, basis, rgbbar, er, eg, eb, w, lim)
            elif world[0] > 0.0 or world[1] > 0.0 or world[2] > 0.0:
                w = 1.0 if camera else _hit_weight(mode, prev_delta, prev_pdf, world[3] / (4.0 * math.pi))
                _add_spectral(sp, nlam, basis, rgbbar, world[0], world[1], world[2], w, lim)
            if camera and params[P_TRANSPARENT] != 0:
                alpha = 0.0
            break
        px, py, pz, gx, gy, gz, nx, ny, nz = hit_frame(verts, tris, shn, smooth, prim, hu, hv,
                                                       instance_row(bvh, inst), inst)
        cos_g = -(gx * dx + gy * dy + gz * dz)
        front = cos_g >= 0.0
        if not front:
            gx, gy, gz, nx, ny, nz = -gx, -gy, -gz, -nx, -ny, -nz
        if -(nx * dx + ny * dy + nz * dz) <= 1e-7:
            nx, ny, nz = gx, gy, gz
        m = mat[prim]
        set_depths(sd, bounce, nd, ngl, ntp, ntr)
        tab, mi, nx, ny, nz = shade_hit(shade, mtl, m, sd, regs, cl, row, verts, tris, prim, hu, hv,
                                        px, py, pz, gx, gy, gz, nx, ny, nz, dx, dy, dz, front, inst,
                                        RAY_CAMERA if camera else RAY_REFLECT, t, t, spread)
        if camera:
            if params[P_TRANSPARENT] != 0 and tab[mi, MT_HOLD] > 0.0:   # Holdout (Cycles)
                thr = 0.0
                for k in range(nlam):
                    thr += sp[1, k]
                alpha = max(alpha - tab[mi, MT_HOLD] * thr / max(nlam, 1), 0.0)
            depth = t * (dx * fwx + dy * fwy + dz * fwz) + tmin
            pnx, pny, pnz = nx, ny, nz
            if int(tab[mi, MT_TYPE]) >= BSDF_PHONG:
                ar, ag, ab = tab[mi, MT_KD], tab[mi, MT_KD + 1], tab[mi, MT_KD + 2]
            else:
                ar, ag, ab = tab[mi, MT_BASE], tab[mi, MT_BASE + 1], tab[mi, MT_BASE + 2]
        er, eg, eb = tab[mi, MT_EMIT], tab[mi, MT_EMIT + 1], tab[mi, MT_EMIT + 2]
        if er != 0.0 or eg != 0.0 or eb != 0.0:   # negative emission too (as Cycles)
            er, eg, eb = _coat_emit(tab, mi, nx * dx + ny * dy + nz * dz, not terminate, er, eg, eb)
            if camera:
                w = 1.0
            else:
                lpdf = tri_sel[prim] * triangle_pdf(verts, tris, tri_area, prim, qpx, qpy, qpz, t, abs(cos_g))
                if tri_leaf.shape[0] > 0:
                    lpdf *= triangle_tree_pmf(tri_leaf, tree, prim, qpx, qpy, qpz, qnx, qny, qnz)
                w = _hit_weight(mode, prev_delta, prev_pdf, lpdf)
            _add_spectral(sp, nlam, basis, rgbbar, er, eg, eb, w, lim)
        if terminate:
            # through transparency within the transparent limit, as the RGB kernel (Cycles'
            # PATH_RAY_TERMINATE_AFTER_TRANSPARENT)
            tpr, tpg, tpb = tab[mi, MT_TRANSP], tab[mi, MT_TRANSP + 1], tab[mi, MT_TRANSP + 2]
            if tpr + tpg + tpb > 0.0 and ntp < params[P_TRANSP_MAX]:
                ntp += 1
                for k in range(nlam):
                    sp[1, k] *= upsample(basis, sp[0, k], tpr, tpg, tpb)
                ox, oy, oz = spawn(bvh, px, py, pz, -gx, -gy, -gz)
                if tlim < INF:
                    tlim = max(tlim - t, 0.0)
                continue
            break
        if disp[m, 1] != 0.0:
            # dispersive: the companions' directions would differ -> hero only, ×N_LAMBDA
            if nlam > 1:
                sp[1, 0] *= N_LAMBDA
                nlam = 1
            eta, f0 = eta_at(disp[m, 0], disp[m, 1], disp[m, 2], sp[0, 0])
            tab[mi, MT_ETA] = eta
            tab[mi, MT_F0] = f0
        if caustics != 0 or fglossy > 0.0:        # Cycles' light-path tricks: only when asked
            tab, mi = _light_path_row(tab, mi, row, dray, min_pdf, caustics, fglossy)
        tx, ty, tz, bx, by, bz = _shading_frame(tab, mi, nx, ny, nz)
        if tab[mi, MT_COAT] > 0.0 and (tab[mi, MT_COATN] != 0.0 or tab[mi, MT_COATN + 1] != 0.0
                                       or tab[mi, MT_COATN + 2] != 0.0):
            tab, mi = _coat_frame_row(tab, mi, row, tx, ty, tz, bx, by, bz, nx, ny, nz)
        wox, woy, woz = -(dx * tx + dy * ty + dz * tz), -(dx * bx + dy * by + dz * bz), \
            -(dx * nx + dy * ny + dz * nz)
        base = DIM_BOUNCE + DIMS_PER_BOUNCE * (bounce + ntp)       # as the RGB kernel
        ua, ub, ulobe, uc, ud, usel = bounce_dims(V, sob, key, s, bounce + ntp + 1, base)
        # ---- next-event estimation
        limn = fparams[F_LIM_DIRECT] if bounce == 0 else fparams[F_LIM_INDIRECT]
        if mode != MIS_BSDF and ekind.shape[0] > 0:
            wx, wy, wz, dist, ler, leg, leb, lpdf, ldelta, ltri, lb1, lb2 = sample_light(
                ltab, ekind, eidx, ecdf, tri_sel, tri_area, world, tree, tri_leaf, verts, tris, mat, mt,
                px, py, pz, nx, ny, nz, usel, uc, ud)
            if ltri >= 0 and shade[2][mat[ltri], 1] > 0:
                ler, leg, leb = _emission_at(shade, mat[ltri], sd, regs, cl, lrow, verts, tris, ltri,
                                            lb1, lb2, wx, wy, wz, dist)
            if ltri >= 0:                 # a Principled's coat over its emission (Cycles)
                ler, leg, leb = _light_coat_emit(mt, mat[ltri], lrow, shade[2][mat[ltri], 1] > 0, verts,
                                                 tris, ltri, wx, wy, wz, ler, leg, leb)
            elif ltri == -2 and world[W_PROG] >= 0.0:
                ler, leg, leb = world_radiance(shade, int(world[W_PROG]), sd, regs, cl, wx, wy, wz,
                                               RAY_SHADOW)
            if lpdf > 0.0 and (ler > 0.0 or leg > 0.0 or leb > 0.0):
                wiz = wx * nx + wy * ny + wz * nz
                cgl = wx * gx + wy * gy + wz * gz
                if (wiz > 0.0) == (cgl > 0.0) and wiz != 0.0:
                    wix = wx * tx + wy * ty + wz * tz
                    wiy = wx * bx + wy * by + wz * bz
                    fr, fg, fb, bpdf = bsdf_eval(tab, mi, front, wox, woy, woz, wix, wiy, wiz)
                    if fr != 0.0 or fg != 0.0 or fb != 0.0:
                        w = 1.0 if (ldelta or mode == MIS_LIGHT) else _power(lpdf, bpdf)
                        kf = abs(wiz) * w / lpdf
                        c0 = c1 = c2 = c3 = 0.0
                        for k in range(nlam):
                            lam = sp[0, k]
                            c = sp[1, k] * upsample(basis, lam, fr, fg, fb) \
                                * upsample(basis, lam, ler, leg, leb) * kf
                            if k == 0:
                                c0 = c
                            elif k == 1:
                                c1 = c
                            elif k == 2:
                                c2 = c
                            else:
                                c3 = c
                        if c0 != 0.0 or c1 != 0.0 or c2 != 0.0 or c3 != 0.0:
                            vis, nray = _light_visible(bvh, params[P_SHADOW], front, cgl, px, py, pz,
                                                       gx, gy, gz, wx, wy, wz, dist)
                            rays += nray
                            if vis:
                                f = _spectral_clamp(sp, rgbbar, c0, c1, c2, c3, limn)
                                sp[2, 0] += c0 * f
                                sp[2, 1] += c1 * f
                                sp[2, 2] += c2 * f
                                sp[2, 3] += c3 * f
        # ---- BSDF sampling
        wix, wiy, wiz, wr, wg, wb, pdf, flags = bsdf_sample(tab, mi, front, wox, woy, woz, ua, ub,
                                                            ulobe)
        if flags == 0:
            break
        if flags & LOBE_TRANSPARENT:
            # straight through: not a bounce (Cycles' transparent_max_bounces), as the RGB kernel
            ntp += 1
            if ntp > params[P_TRANSP_MAX]:
                break
            q = 0.0
            for k in range(nlam):
                sp[1, k] *= upsample(basis, sp[0, k], wr, wg, wb)
                q = max(q, abs(sp[1, k]))
            if q <= 0.0:
                break
            ox, oy, oz = spawn(bvh, px, py, pz, -gx, -gy, -gz)
            if tlim < INF:
                tlim = max(tlim - t, 0.0)
            continue
        ndx = wix * tx + wiy * bx + wiz * nx
        ndy = wix * ty + wiy * by + wiz * ny
        ndz = wix * tz + wiy * bz + wiz * nz
        ln = math.sqrt(ndx * ndx + ndy * ndy + ndz * ndz)
        ndx, ndy, ndz = ndx / ln, ndy / ln, ndz / ln
        cgl = ndx * gx + ndy * gy + ndz * gz
        if (wiz > 0.0) != (cgl > 0.0):
            break
        if bounce >= max_depth:
            terminate = True
        if flags & LOBE_TRANSMIT:
            if ntr >= params[P_TRANSMIT]:
                terminate = True
            ntr += 1
        elif flags & LOBE_DIFFUSE:
            if nd >= params[P_DIFFUSE]:
                terminate = True
            nd += 1
        else:
            if ngl >= params[P_GLOSSY]:
                terminate = True
            ngl += 1
        bounce += 1
        q = 0.0
        for k in range(nlam):
            sp[1, k] *= upsample(basis, sp[0, k], wr, wg, wb)
            q = max(q, abs(sp[1, k]))
        prev_pdf = pdf
        qpx, qpy, qpz, qnx, qny, qnz = px, py, pz, nx, ny, nz
        prev_delta = (flags & LOBE_DELTA) != 0
        if not prev_delta:
            min_pdf = min(min_pdf, pdf)
        dray = RAY_DIFFUSE if flags & LOBE_DIFFUSE else 0
        camera = False
        if q <= 0.0:
            break
        if bounce >= params[P_RR] and not terminate and q < 1.0:
            if rand(key, s, base + 6) >= q:
                break
            for k in range(nlam):
                sp[1, k] /= q
        escaped = escapes(params[P_ESCAPE], front, cgl)
        if cgl > 0.0:
            ox, oy, oz = spawn(bvh, px, py, pz, gx, gy, gz)
        else:
            ox, oy, oz = spawn(bvh, px, py, pz, -gx, -gy, -gz)
        dx, dy, dz = ndx, ndy, ndz
        tlim = INF
    # film: RGB = (Δ / N) Σ_k L_k rgb̄(λ_k)  (uniform λ_k, pdf 1/Δ)
    Lr = Lg = Lb = 0.0
    for k in range(N_LAMBDA):
        lam = sp[0, k]
        v = sp[2, k] * (LAMBDA_RANGE / N_LAMBDA)
        Lr += v * table_lookup(rgbbar, lam, 0)
        Lg += v * table_lookup(rgbbar, lam, 1)
        Lb += v * table_lookup(rgbbar, lam, 2)
    clamp = fparams[F_CLAMP]
    if clamp > 0.0:
        c = max(Lr, max(Lg, Lb))
        if c > clamp:
            Lr, Lg, Lb = Lr * clamp / c, Lg * clamp / c, Lb * clamp / c
    return Lr, Lg, Lb, alpha, rays, depth, pnx, pny, pnz, ar, ag, ab


@nb.njit(cache=True, parallel=True, error_model="numpy")
def _path_rows_spectral(bvh, cam, table, verts, tris, shn, smooth, mat, mt, disp, basis, rgbbar,
                        shade, nregs, spread, ltab, ekind, eidx, ecdf, tri_sel, tri_area, world, tree, tri_leaf,
                        params, fparams, W, x0, x1, y0, y1, s0, s1, seed, fsum, fsq, fcount, nonfinite,
                        depthbuf, nsum, albedo, rays_row, active):
    fwx, fwy, fwz = camera_forward(cam)
    b0, b1, b2, b3, b4 = bvh                 # parfors cannot pass nested tuples: unpack
    s0_, s1_, s2_, s3_, s4_, s5_, s6_, s7_, s8_, s9_ = shade
    for y in nb.prange(y0, y1):
        bvh = (b0, b1, b2, b3, b4)
        shade = (s0_, s1_, s2_, s3_, s4_, s5_, s6_, s7_, s8_, s9_)
        sd = np.zeros(SD_SIZE)
        regs = np.zeros(nregs)
        cl = np.zeros(CL_SIZE)
        row = np.zeros((2, MT_SIZE))          # [1]: the per-hit copy with a local coat normal
        lrow = np.zeros((1, MT_SIZE))         # light / shadow-ray evaluations: row stays the hit's
        nr = 0
        mtl = mt.copy()                       # per-row table: η of dispersive glass at λ_hero
        sp = np.zeros((3, N_LAMBDA))          # λ_k, β_k, L_k
        for x in range(x0, x1):
            if active[y, x] == 0:
                continue
            key = pixel_key(seed, y * W + x)
            for s in range(s0, s1):
                r, g, b, a, rays, dep, nx, ny, nz, ar, ag, ab = _trace_sample_spectral(
                    bvh, cam, table, verts, tris, shn, smooth, mat, mt, mtl, disp, basis, rgbbar,
                    sp, shade, sd, regs, cl, row, lrow, spread, ltab, ekind, eidx, ecdf, tri_sel, tri_area, world, tree, tri_leaf, params, fparams, key, s,
                    x, y, fwx, fwy, fwz)
                nr += rays
                _accumulate(fsum, fsq, fcount, nonfinite, depthbuf, nsum, albedo, y, x, s,
                            r, g, b, a, dep, nx, ny, nz, ar, ag, ab)
        rays_row[y] += nr


def _int_option(opts, name, default):
    v = opts.get(name, default)
    if int(v) != v or v < 0:
        raise ValueError(f"settings.options[{name!r}] = {v!r}: must be an integer >= 0")
    return int(v)


def _float_option(opts, name, default=0.0):
    v = float(opts.get(name, default) or 0.0)
    if not math.isfinite(v) or v < 0:
        raise ValueError(f"settings.options[{name!r}] = {v}: must be a finite number >= 0")
    return v


class Path:
    """Integrator object for the render loop (see engine.render and the module doc)."""

    adaptive = True         # honours film.active: per-pixel adaptive sampling (noise_threshold)
    handles_holdout = True  # cuts the alpha for Holdout itself (else engine/integrators/holdout.py)

    def __init__(self, ctx):
        self.ctx = ctx
        sc, st = ctx.scene, ctx.settings
        opts = dict(st.options or {})
        mis = str(value(opts, "mis")).lower()
        if mis not in _MIS:
            raise ValueError(f"settings.options['mis'] = {mis!r}: expected one of {sorted(_MIS)}")
        sampler = str(value(opts, "sampler")).lower()
        if sampler not in ("random", "sobol"):
            raise ValueError(f"settings.options['sampler'] = {sampler!r}: expected 'random' or 'sobol'")
        fp = np.zeros(F_SIZE, np.float64)
        fp[F_CLAMP] = _float_option(opts, "clamp")
        lights = {}
        for name, k in (("clamp_direct", F_LIM_DIRECT), ("clamp_indirect", F_LIM_INDIRECT)):
            lights[name] = _float_option(opts, name)
            fp[k] = 3.0 * lights[name] if lights[name] > 0.0 else math.inf   # Cycles' kernel limit
        lights["filter_glossy"] = fp[F_FILTER_GLOSSY] = _float_option(opts, "filter_glossy")
        lights["caustics_reflective"] = bool(value(opts, "caustics_reflective"))
        lights["caustics_refractive"] = bool(value(opts, "caustics_refractive"))
        self.fparams = fp
        p = np.zeros(P_SIZE, np.int64)
        p[P_CAUSTICS] = (0 if lights["caustics_reflective"] else C_NO_REFLECT) | \
            (0 if lights["caustics_refractive"] else C_NO_REFRACT)
        p[P_MAX_DEPTH] = st.max_depth
        p[P_DIFFUSE] = _int_option(opts, "diffuse_bounces", st.max_depth)
        p[P_GLOSSY] = _int_option(opts, "glossy_bounces", st.max_depth)
        p[P_TRANSMIT] = _int_option(opts, "transmission_bounces", st.max_depth)
        p[P_RR] = _int_option(opts, "rr_depth", default("rr_depth"))
        p[P_MIS] = _MIS[mis]
        p[P_SOBOL] = sampler == "sobol"
        p[P_VIS_CAM] = bool(value(opts, "lights_visible_camera"))
        p[P_TRANSPARENT] = bool(value(opts, "film_transparent"))
        p[P_SHADOW], p[P_ESCAPE] = plan_flags(ctx)
        self.shade = sc.shader_table()
        p[P_TRANSP_MAX] = _int_option(opts, "transparent_bounces", default("transparent_bounces"))
        self.mt = self.shade.bsdf_rows(pack_materials(sc.materials, value(opts, "bsdf")))
        p[P_TSHADOW] = bool(self.shade.uses("transparent")) or bool(np.any(self.mt[:, MT_TRANSP:MT_TRANSP + 3] > 0))
        self.params = p
        self.spread = pixel_spread(sc.camera)
        self.spectral, disp = spectral_options(opts)
        self.disp = dispersion_table(sc.materials, disp) if self.spectral else None
        self.lights = pack_light_set(sc, self.mt, light_tree=bool(value(opts, "light_tree")))
        self.shn = sc.shading_normals()
        self.albedo = ctx.film.add_pass("Albedo", 3)
        # Cycles' Denoising Albedo / Normal: only when asked for (the denoiser's guides)
        want = bool(value(opts, "denoising_passes"))
        if want and self.spectral:
            ctx.left_out.append("denoising passes: not written by the spectral PATH kernel")
            want = False
        p[P_DENOISE] = want
        if want:
            self.dalb = ctx.film.add_pass("Denoising Albedo", 3)
            self.dnrm = ctx.film.add_pass("Denoising Normal", 3)
            ctx.film.pass_transforms["Denoising Normal"] = camera_space(ctx.scene.camera)
        else:
            self.dalb = self.dnrm = np.zeros((1, 1, 3), np.float32)
        self.rays_row = np.zeros(ctx.film.height, np.int64)
        lo = ctx.left_out
        lo.extend(self.lights.skipped)
        ms = getattr(sc.materials, "multiscatter", None)
        if ms is not None and np.any((ms > 0.5) & (sc.materials.transmission > 0) & (sc.materials.roughness > 0)):
            lo.append("GGX multiple scattering of rough glass (Cycles MULTI_GGX): single scatter "
                      "(metal and specular lobes are compensated)")
        if np.any((sc.materials.roughness > 0) & (sc.materials.specular == 0)
                  & (sc.materials.metallic == 0) & (sc.materials.transmission == 0)):
            lo.append("Diffuse BSDF roughness (Oren-Nayar): Lambert is used")
        if sc.has_motion:
            lo.append("motion blur: PATH renders the frame-time geometry")
        bsdf = str(value(opts, "bsdf")).upper()
        if lights["filter_glossy"] > 0.0 and bsdf != "PRINCIPLED":
            lo.append(f"filter glossy: the {bsdf} BSDF has no GGX lobe to blur")
        ctx.stats["path"] = {"mis": mis, "sampler": sampler, "emitters": self.lights.count,
                             "light_sampler": self.lights.sampler,
                             "rr_depth": int(p[P_RR]), "clamp": float(fp[F_CLAMP]), **lights,
                             "bounces": {"max": int(p[P_MAX_DEPTH]), "diffuse": int(p[P_DIFFUSE]),
                                         "glossy": int(p[P_GLOSSY]), "transmission": int(p[P_TRANSMIT]),
                                         "transparent": int(p[P_TRANSP_MAX])}}
        cyc = opts.get("cycles_light_paths")
        if cyc:                  # the add-on's record of the Cycles settings it mapped (addon/export)
            ctx.stats["cycles_light_paths"] = dict(cyc, applied_by="PATH")
        if self.spectral:
            ctx.stats["path"]["spectral"] = {"wavelengths": N_LAMBDA,
                                             "dispersive_materials": int(np.sum(self.disp[:, 1] != 0))}

    def render_rows(self, y0, y1, s0, s1):
        c = self.ctx
        sc, f = c.scene, c.film
        x0, _, x1, _ = c.region
        before = int(self.rays_row.sum())
        ls = self.lights
        if self.spectral:
            _path_rows_spectral(
                c.scene_accel().data, c.cam, f.table, sc.vertices, sc.triangles, self.shn, sc.smooth,
                sc.material, self.mt, self.disp, BASIS, RGB_BAR, self.shade.data,
                self.shade.max_regs + 1, self.spread, ls.ltab, ls.ekind, ls.eidx, ls.ecdf,
                ls.tri_sel, ls.tri_area, ls.world, ls.tree, ls.tri_leaf,
                self.params, self.fparams, f.width, x0, x1, y0, y1,
                s0, s1, c.settings.seed, f.sum, f.sum_sq, f.count, f.nonfinite, f.depth,
                f.normal_sum, self.albedo, self.rays_row, f.active)
            return int(self.rays_row.sum()) - before
        _path_rows(c.scene_accel().data, c.cam, f.table, sc.vertices, sc.triangles, self.shn, sc.smooth,
                   sc.material, self.mt, self.shade.data, self.shade.max_regs + 1, self.spread,
                   ls.ltab, ls.ekind, ls.eidx, ls.ecdf, ls.tri_sel,
                   ls.tri_area, ls.world, ls.tree, ls.tri_leaf,
                   self.params, self.fparams, f.width, x0, x1, y0, y1, s0, s1,
                   c.settings.seed, f.sum, f.sum_sq, f.count, f.nonfinite, f.depth, f.normal_sum,
                   self.albedo, self.rays_row, f.active, self.dalb, self.dnrm)
        return int(self.rays_row.sum()) - before


def camera_space(cam):
    """3x3 world-to-camera rotation of Cycles' camera space (x right, y up, z
    forward: the Denoising Normal pass is written in it)."""
    m = np.asarray(cam.matrix, np.float64)[:3, :3].copy()
    m /= np.linalg.norm(m, axis=0, keepdims=True)
    return np.stack([m[:, 0], m[:, 1], -m[:, 2]]).astype(np.float32)


register_mode("PATH", Path)
