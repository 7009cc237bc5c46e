"""Ray trees with an explicit stack: the kernel WHITTED and DISTRIBUTED share.

Whitted (1979): at the nearest hit of a ray the classic local model
(engine.materials.models, lights from engine.lights) is evaluated for every
light that a shadow ray finds unoccluded, and an ideally reflected ray
(weight r_r = ``materials.mirror``) and an ideally refracted ray (Snell's
law, weight r_b = ``materials.transmittance``, IOR ``materials.ior``) are
spawned; their radiance is summed up the tree::

    I = emission + ka·Ia + Σ_unoccluded lights Ii·(kd (L·N) + ks spec) + r_r·I_r + r_b·I_t

Entering / leaving a dielectric is decided by the side of the GEOMETRIC
normal the ray arrives on (entering: η1 = 1, η2 = ior; leaving: swapped; no
nested media).  Total internal reflection sends the refracted weight into
the reflected ray.  With ``fresnel`` the weights of a transmissive material
are the exact dielectric Fresnel reflectance F (unpolarised, Fresnel's
equations; Cycles' smooth glass): reflection F (untinted), refraction
(1 − F)·r_b — F replaces the material's mirror, which for exported glass is
only F's normal-incidence value F0.

Cook, Porter & Carpenter (1984) distribute the same rays (``glossy``,
``soft`` flags, DISTRIBUTED):

* glossy reflection / refraction: a material with roughness ≥ 0.05
  (the exporter's ideal-mirror limit) has its reflected and refracted rays
  drawn from the Phong lobe ∝ cos^n about the ideal direction (pdf
  (n+1)/(2π) cos^n α, n = ``materials.n``) with the weight r_r / r_b itself —
  the lobe AVERAGE of the incident radiance, which tends to the ideal mirror
  as n → ∞; a direction on the wrong side of the surface is dropped
  (absorbed).  The ks part of a material spawns one more such ray (weight
  ks, ideal direction R, exponent n): Cook's glossy reflection of other
  objects; its highlight from lights stays the model's own term.
* soft shadows: area, spherical / disk point and finite-angle sun lights are
  sampled with m × m jittered strata (``shadow_samples`` rounded up to a
  square); each sample is a shadow ray and the light's radiance times the
  sample's solid-angle weight (``sample_light``), so the fraction of occluded
  samples is the shadow's strength, and diffuse surfaces get exactly Cycles'
  direct light (area: by area with pdf 1/A, radiance P/(πA), cosines, 1/r²).

The world is a light in both modes (``world_shadows``, on unless the world is
black): a diffuse hit's ambient term ka·Ia takes Ia = (1/π) ∫ L_world V cos θ dω
from m × m stratified directions (``world_samples`` 16), each with a shadow ray
(``world_direct``): Cycles' occluded direct world light on a Lambert surface
with ka = kd.  The glossy (ks) highlight of the world is not a term of the
model; mirrors and glossy rays see the world itself.  Off: the classic
unoccluded ambient (the SH irradiance of a varying world, engine/world.py).

Spectral mode (``options["spectral"]``, both modes): hero-wavelength sampling
(Wilkie et al. 2014, engine/spectral.py) with the tree's three weight
channels as three wavelengths — per camera sample a hero λ_0 uniform in
[380, 720] nm (DIM_WAVELENGTH) and λ_1, λ_2 rotated by Δ/3 (``rotated``).
Every RGB quantity the tree reads (kd, ks, ka, mirror, transmittance,
emission, light colours, ambient, world) goes through ``chan3``: itself in RGB
mode (lam = 0, so RGB images are bit-identical to the RGB-only kernel), its
linear upsampled spectrum at λ_k otherwise; the camera sample's channel
radiances become RGB = (Δ/3) Σ_k L_k rgb̄(λ_k) (``hero_rgb``).  With
``options["dispersion"]`` (an Abbe number > 0 for every material with
transmittance, or {material: V_d}) a dispersive material refracts with the
Cauchy n(λ_0) through its ior (engine.spectral.cauchy_n, Fresnel and total
internal reflection at n(λ_0) too); its children carry the hero alone —
weight (3 w_0, 0, 0), the stack's hero flag set, as path.py's rule — and
their contribution cut-off compares w_0 (3 w_0 / 3) against ``cutoff``.  Its
own local terms keep all three wavelengths.  Shadow rays stop at glass
(no caustics), so dispersion shows in what is seen through glass.

Adaptive depth control (Hall & Greenberg 1983): a child ray whose weight —
the product of the reflectances from the pixel down, i.e. its largest
possible contribution to the pixel — is below ``cutoff`` is not traced
(``rays_cut_contribution``); a child beyond ``max_depth`` is not traced
(``rays_cut_depth``).  Depth 0 is the camera ray; every hit with depth ≤
max_depth is shaded (Cycles' max_bounces = max_depth gives the same tree).

No recursion and no allocation per ray: the stack is a (STACK, 10) float64
array (origin, direction, weight, tmax) plus (STACK, 4) int64 (depth, node
id, kind, hero-only flag) allocated once per image row; depth-first order keeps at most
2·depth + 1 entries live (3·depth + 1 with glossy ks rays), STACK covers
MAX_DEPTH = 64.  Random numbers of a tree node come from the pixel's stream
re-keyed by the node id (a hash of the path of branches), so the reflected
and refracted sub-trees of one sample are independent.
"""
import math

import numba as nb
import numpy as np

from ..modespec import value
from ..aa import ADAPTIVE_MAX_DEPTH, AD_C, AD_CC, AD_LEVEL, AD_SIZE, AD_SIZEOF, AD_X, AD_Y, aa_sample, differs
from ..accel.offset import spawn
from ..camera import C_APERTURE, C_SHUTTER0, C_SHUTTER1, camera_forward, camera_ray
from ..film import film_add, filter_sample
from ..lights import (LIGHT_MESH, LP_DIR, MESH_LIGHT_EPS, LP_KIND, LP_POS, LP_RGB, light_incident, mesh_lights,
                      spot_factor)
from ..materials.models import classic_factors
from ..sphtri import sample as sph_sample, use_solid_angle
from ..motion import hit_matrix, new_mats, scene_any, scene_closest, set_time, slot_instance
from ..bsdf import layout as BL
from ..sampling import DIM_LENS_U, DIM_LENS_V, DIM_TIME, concentric_disk, mix32, pixel_key, rand
from ..scene import (AREA_DISK, AREA_ELLIPSE, LIGHT_AREA, LIGHT_POINT, LIGHT_SPOT,
                     LIGHT_SUN)
from ..spectral import (BASIS, LAMBDA_MIN, LAMBDA_RANGE, RGB_BAR, cauchy_n, dispersion_table,
                        rotated, spectral_options, table_lookup, upsample)
from .common import ESCAPE_NONE, escapes, hit_frame, plan_flags
from ..bsdf.layout import MT_SIZE as BSDF_SIZE
from ..camera import pixel_spread
from ..shader.closure import (CL_SIZE, CT_EMIT, CT_IOR, CT_KA, CT_KD, CT_KS, CT_MIRROR, CT_N,
                              CT_ROUGH, CT_SIZE, CT_TRANS, CT_TROUGH, classic_row)
from ..shader.hit import RAY_CAMERA, RAY_GLOSSY, RAY_REFLECT, RAY_SHADOW, RAY_SINGULAR, RAY_TRANSMIT, SD_SIZE
from ..shader.svm import shade_hit
from ..world import W_MW, W_PROG, ambient_at, background, classic_ambient, world_pdf, world_sample
from ..bsdf.lambert import cosine_hemisphere
from .._jit import INLINE

MAX_DEPTH = 64
ADAPTIVE_CAP = ADAPTIVE_MAX_DEPTH
STACK = 3 * MAX_DEPTH + 4
SHADOW_EPS = 1e-6
GLOSSY_ROUGHNESS = 0.05          # engine's / exporter's ideal-mirror limit (addon/export/material.py)
KIND_CAMERA, KIND_REFLECT, KIND_REFRACT, KIND_GLOSSY = 0, 1, 2, 3

# Packed material row (pack_materials): the classic layout engine/shader/closure.py derives
# node materials into.
MT_KA, MT_KD, MT_KS, MT_N, MT_MIRROR, MT_TRANS, MT_IOR, MT_EMIT, MT_ROUGH, MT_TROUGH, MT_SIZE = \
    CT_KA, CT_KD, CT_KS, CT_N, CT_MIRROR, CT_TRANS, CT_IOR, CT_EMIT, CT_ROUGH, CT_TROUGH, CT_SIZE
# Extra light row (pack_light_shapes), beside engine.lights.pack_lights.
LX_RADIUS, LX_SOFT, LX_ANGLE, LX_SHAPE, LX_AX, LX_AY, LX_AREA, LX_NORMAL, LX_SPREAD, LX_SIZE = \
    0, 1, 2, 3, 4, 7, 10, 11, 14, 16
# Parameters (RayTreeParams.pack).
P_MAXD, P_CUTOFF, P_FRESNEL, P_GLOSSY, P_SOFT, P_SHADOW_M, P_MODEL, P_AA, P_AA_N, \
    P_ADAPTIVE, P_AD_THR, P_AD_DEPTH, P_RECORD, P_GLOSSY_KS, P_SPECTRAL, P_VIS, P_ESCAPE, \
    P_TSHADOW, P_WORLD_M, P_SIZE = range(20)
TRANSPARENT_SHADOW_MAX = 8       # Cycles' transparent_max_bounces default
# P_VIS / P_ESCAPE: the render plan's shadow test and escaping child rays
# (integrators/common.py: plan_flags)
# Per-row counters.
C_CAMERA, C_REFLECT, C_REFRACT, C_GLOSSY, C_SHADOW, C_CUT_DEPTH, C_CUT_CONTRIB, C_TIR, \
    C_MISS, C_AA_MAX, C_SIZE = range(11)
COUNTER_NAMES = ("camera_rays", "reflection_rays", "refraction_rays", "glossy_rays", "shadow_rays",
                 "rays_cut_depth", "rays_cut_contribution", "total_internal_reflections",
                 "misses", "aa_rays_max")
REC_SIZE = 7                     # recorded ray: origin, direction, tmax (float32)

INV_PI = 1.0 / math.pi
WORLD_DIM = 1 << 20              # first random dimension of the world's shadow-ray samples

# Spectral mode (options["spectral"]): the three weight channels of the tree
# hold three wavelengths; SPD = [B_r B_g B_b | r̄ ḡ b̄] on engine.spectral's 1 nm grid.
NL = 3
DIM_WAVELENGTH = 7               # free camera dimension (as path.py's)
SPD = np.ascontiguousarray(np.hstack([BASIS, RGB_BAR]))
SPD.setflags(write=False)


# ------------------------------------------------------------------ packing
def pack_materials(m):
    """(M, MT_SIZE) float64 rows of the material table (layout constants above)."""
    out = np.zeros((max(m.count, 1), MT_SIZE), np.float64)
    out[:m.count, MT_KA:MT_KA + 3] = m.ka
    out[:m.count, MT_KD:MT_KD + 3] = m.kd
    out[:m.count, MT_KS:MT_KS + 3] = m.ks
    out[:m.count, MT_N] = m.n
    out[:m.count, MT_MIRROR:MT_MIRROR + 3] = m.mirror
    out[:m.count, MT_TRANS:MT_TRANS + 3] = m.transmittance
    out[:m.count, MT_IOR] = m.ior
    out[:m.count, MT_EMIT:MT_EMIT + 3] = m.emission
    out[:m.count, MT_ROUGH] = m.roughness
    out[:m.count, MT_TROUGH] = m.roughness
    return out


def pack_light_shapes(lights):
    """(L, LX_SIZE) float64: radius, soft falloff, sun angle, area shape, the
    world edge vectors of the area (matrix 3×3 @ (size_x,0,0) / (0,size_y,0)),
    its world area A (× π/4 for disk/ellipse), unit emission normal, spread."""
    L = lights.count
    lx = np.zeros((max(L, 1), LX_SIZE), np.float64)
    for i in range(L):
        m3 = lights.matrix[i, :3, :3]
        sx = lights.size_x[i]
        sy = lights.size_x[i] if lights.shape[i] in (0, AREA_DISK) else lights.size_y[i]
        ax = m3 @ np.array([sx, 0.0, 0.0])
        ay = m3 @ np.array([0.0, sy, 0.0])
        cr = np.cross(ax, ay)
        area = float(np.linalg.norm(cr))
        if lights.shape[i] in (AREA_DISK, AREA_ELLIPSE):
            area *= math.pi / 4.0
        nz = -m3[:, 2]
        nl = np.linalg.norm(nz)
        lx[i, LX_RADIUS] = lights.radius[i]
        lx[i, LX_SOFT] = 1.0 if lights.soft_falloff[i] else 0.0
        lx[i, LX_ANGLE] = lights.angle[i]
        lx[i, LX_SHAPE] = lights.shape[i]
        lx[i, LX_AX:LX_AX + 3] = ax
        lx[i, LX_AY:LX_AY + 3] = ay
        lx[i, LX_AREA] = area
        lx[i, LX_NORMAL:LX_NORMAL + 3] = nz / nl if nl > 0 else (0.0, 0.0, -1.0)
        lx[i, LX_SPREAD] = lights.spread[i]
    return lx if L else lx[:0]


# ------------------------------------------------------------ small helpers
@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def onb(nx, ny, nz):
    """Two unit tangents completing n (Duff et al. 2017, branchless ONB)."""
    sign = 1.0 if nz >= 0.0 else -1.0
    a = -1.0 / (sign + nz)
    b = nx * ny * a
    return (1.0 + sign * nx * nx * a, sign * b, -sign * nx,
            b, sign + ny * ny * a, -ny)


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def phong_lobe_dir(ax, ay, az, n, u1, u2):
    """Direction about unit axis a with pdf (n+1)/(2π) cos^n α (cos α = u1^(1/(n+1)))."""
    c = u1 ** (1.0 / (n + 1.0))
    s = math.sqrt(max(0.0, 1.0 - c * c))
    phi = 2.0 * math.pi * u2
    t1x, t1y, t1z, t2x, t2y, t2z = onb(ax, ay, az)
    cp = s * math.cos(phi)
    sp = s * math.sin(phi)
    return (c * ax + cp * t1x + sp * t2x, c * ay + cp * t1y + sp * t2y, c * az + cp * t1z + sp * t2z)


@nb.njit(cache=True, error_model="numpy")
def fresnel_dielectric(cos_i, cos_t, n1, n2):
    """Unpolarised Fresnel reflectance (rs² + rp²)/2 of a smooth dielectric
    (cos_t of the refracted direction; the caller handles total internal reflection)."""
    rs = (n1 * cos_i - n2 * cos_t) / (n1 * cos_i + n2 * cos_t)
    rp = (n2 * cos_i - n1 * cos_t) / (n2 * cos_i + n1 * cos_t)
    return 0.5 * (rs * rs + rp * rp)


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def refract(dx, dy, dz, nx, ny, nz, eta):
    """Snell refraction of unit d through unit n (n facing the incident side),
    eta = η1/η2.  Returns (tx, ty, tz, cos_i, cos_t, ok); ok False = TIR."""
    cos_i = -(dx * nx + dy * ny + dz * nz)
    if cos_i > 1.0:
        cos_i = 1.0
    sin2t = eta * eta * max(0.0, 1.0 - cos_i * cos_i)
    if sin2t >= 1.0:
        return 0.0, 0.0, 0.0, cos_i, 0.0, False
    cos_t = math.sqrt(1.0 - sin2t)
    k = eta * cos_i - cos_t
    return eta * dx + k * nx, eta * dy + k * ny, eta * dz + k * nz, cos_i, cos_t, True


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def node_key(key, nid):
    return mix32(key ^ mix32(np.uint32(nid & 0xFFFFFFFF) + np.uint32(0x632BE5AB)))


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def child_id(nid, branch):
    return np.int64(mix32(np.uint32((nid * 4 + branch + 1) & 0xFFFFFFFF)))


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def chan3(spd, lam, r, g, b):
    """The three channels of an RGB quantity: (r, g, b) itself when lam = 0 (RGB
    mode), else its upsampled spectrum at the hero set λ_k = rotated(lam, k, NL)."""
    if lam == 0.0:
        return r, g, b
    return (upsample(spd, lam, r, g, b), upsample(spd, rotated(lam, 1, NL), r, g, b),
            upsample(spd, rotated(lam, 2, NL), r, g, b))


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def hero_rgb(spd, lam, l0, l1, l2):
    """Linear RGB (Δ/NL) Σ_k L_k rgb̄(λ_k) of the channel radiances L_k (λ_k uniform, pdf 1/Δ)."""
    r = 0.0
    g = 0.0
    b = 0.0
    for k in range(NL):
        lk = lam if k == 0 else rotated(lam, k, NL)
        v = (l0 if k == 0 else (l1 if k == 1 else l2)) * (LAMBDA_RANGE / NL)
        r += v * table_lookup(spd, lk, 3)
        g += v * table_lookup(spd, lk, 4)
        b += v * table_lookup(spd, lk, 5)
    return r, g, b


# ------------------------------------------------------------ light sampling
@nb.njit(cache=True, error_model="numpy")
def light_is_soft(lp, lx, i):
    """Whether light i has extent (an area, a radius, a sun angle)."""
    kind = int(lp[i, LP_KIND])
    if kind == LIGHT_AREA or kind == LIGHT_MESH:
        return True
    if kind == LIGHT_POINT or kind == LIGHT_SPOT:
        return lx[i, LX_RADIUS] > 0.0
    if kind == LIGHT_SUN:
        return lx[i, LX_ANGLE] > 0.0
    return False


@nb.njit(cache=True, error_model="numpy")
def sample_light(lp, lx, i, px, py, pz, u1, u2):
    """One sample of light i seen from P: (Ir, Ig, Ib, wx, wy, wz, dist).

    I is the sample's incident intensity in the classic models' units
    (engine.lights: a Lambert surface shows kd·I·(w·N)), so that averaging
    over samples gives Cycles' irradiance / π:

    * AREA (radiance L = P/(πA), one-sided along its normal n_l): point q
      uniform on the shape (pdf 1/A): I = L·A·cos θ_l / (π r²)
      = P·cos θ_l / (π² r²);
    * an emissive triangle (engine.lights.mesh_lights, P = π A Le): the same with
      |cos θ_l| (two-sided), q uniform on the triangle; where it is near and large
      (engine.sphtri.use_solid_angle) w uniform in its solid angle Ω: I = Le·Ω/π;
    * POINT/SPOT radius r, soft falloff (a disk facing P, L = P/(4π²r²)):
      I = P·cos θ_l / (4π² r_q²), q uniform on the disk, times the spot factor;
    * POINT/SPOT radius r, no soft falloff (a sphere): w uniform in the cone
      of the sphere (solid angle Ω): I = L·Ω/π;
    * SUN of angular diameter a (disk radiance S/(π sin²(a/2))): w uniform in
      the cone of half-angle a/2: I = L·Ω/π.
    """
    kind = int(lp[i, LP_KIND])
    r = lp[i, LP_RGB]
    g = lp[i, LP_RGB + 1]
    b = lp[i, LP_RGB + 2]
    if kind == LIGHT_SUN:
        h = 0.5 * lx[i, LX_ANGLE]
        if h <= 0.0:
            return light_incident(lp, i, px, py, pz)
        cmax = math.cos(h)
        sh = math.sin(h)
        omega = 2.0 * math.pi * (1.0 - cmax)
        s = omega / (math.pi * sh * sh) * INV_PI
        wx, wy, wz = _cone_dir(-lp[i, LP_DIR], -lp[i, LP_DIR + 1], -lp[i, LP_DIR + 2], cmax, u1, u2)
        return r * s, g * s, b * s, wx, wy, wz, math.inf
    cx = lp[i, LP_POS]
    cy = lp[i, LP_POS + 1]
    cz = lp[i, LP_POS + 2]
    if kind == LIGHT_MESH or kind == LIGHT_AREA:
        ax, ay, az = lx[i, LX_AX], lx[i, LX_AX + 1], lx[i, LX_AX + 2]
        bx, by, bz = lx[i, LX_AY], lx[i, LX_AY + 1], lx[i, LX_AY + 2]
        if kind == LIGHT_MESH:
            # an emissive triangle (two-sided, radiance Le, LP_RGB = π A Le), corner 0 =
            # centroid - (a + b) / 3.  Near and large (engine/sphtri.py's rule): w uniform in
            # its solid angle Ω, I = Le Ω / π; else q uniform on it.
            v0x = cx - (ax + bx) / 3.0
            v0y = cy - (ay + by) / 3.0
            v0z = cz - (az + bz) / 3.0
            if use_solid_angle(px, py, pz, v0x, v0y, v0z, v0x + ax, v0y + ay, v0z + az,
                               v0x + bx, v0y + by, v0z + bz):
                wx, wy, wz, om = sph_sample(px, py, pz, v0x, v0y, v0z, v0x + ax, v0y + ay, v0z + az,
                                            v0x + bx, v0y + by, v0z + bz, u1, u2)
                nlx, nly, nlz = lx[i, LX_NORMAL], lx[i, LX_NORMAL + 1], lx[i, LX_NORMAL + 2]
                den = wx * nlx + wy * nly + wz * nlz
                if not (om > 0.0) or den == 0.0:
                    return 0.0, 0.0, 0.0, wx, wy, wz, 0.0
                t = ((v0x - px) * nlx + (v0y - py) * nly + (v0z - pz) * nlz) / den
                s = om / (math.pi * math.pi * lx[i, LX_AREA])
                return r * s, g * s, b * s, wx, wy, wz, max(t, 0.0) * (1.0 - MESH_LIGHT_EPS)
            su = math.sqrt(u1)
            du, dv = 1.0 - su - 1.0 / 3.0, u2 * su - 1.0 / 3.0
        elif int(lx[i, LX_SHAPE]) == AREA_DISK or int(lx[i, LX_SHAPE]) == AREA_ELLIPSE:
            du, dv = concentric_disk(u1, u2)
            du *= 0.5
            dv *= 0.5
        else:
            du = u1 - 0.5
            dv = u2 - 0.5
        qx = cx + du * ax + dv * bx
        qy = cy + du * ay + dv * by
        qz = cz + du * az + dv * bz
        vx, vy, vz = qx - px, qy - py, qz - pz
        d2 = vx * vx + vy * vy + vz * vz
        if not (d2 > 0.0):
            return 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0
        d = math.sqrt(d2)
        wx, wy, wz = vx / d, vy / d, vz / d
        cos_l = -(lx[i, LX_NORMAL] * wx + lx[i, LX_NORMAL + 1] * wy + lx[i, LX_NORMAL + 2] * wz)
        if kind == LIGHT_MESH:
            # two-sided; q lies on a BVH triangle: the shadow ray stops short of it
            cos_l = abs(cos_l)
            d *= 1.0 - MESH_LIGHT_EPS
        if not (cos_l > 0.0):
            return 0.0, 0.0, 0.0, wx, wy, wz, d
        s = cos_l / (math.pi * math.pi * d2)
        return r * s, g * s, b * s, wx, wy, wz, d
    if kind != LIGHT_POINT and kind != LIGHT_SPOT:
        return light_incident(lp, i, px, py, pz)
    rad = lx[i, LX_RADIUS]
    vx, vy, vz = cx - px, cy - py, cz - pz
    d2 = vx * vx + vy * vy + vz * vz
    if rad <= 0.0 or d2 <= rad * rad:
        return light_incident(lp, i, px, py, pz)
    d = math.sqrt(d2)
    fac = 1.0
    if kind == LIGHT_SPOT:
        fac = spot_factor(lp, i, -vx, -vy, -vz)
        if fac == 0.0:
            return 0.0, 0.0, 0.0, vx / d, vy / d, vz / d, d
    if lx[i, LX_SOFT] > 0.0:
        # Disk of radius rad through the centre, facing P (normal towards P).
        nx, ny, nz = -vx / d, -vy / d, -vz / d
        t1x, t1y, t1z, t2x, t2y, t2z = onb(nx, ny, nz)
        du, dv = concentric_disk(u1, u2)
        du *= rad
        dv *= rad
        qx = cx + du * t1x + dv * t2x
        qy = cy + du * t1y + dv * t2y
        qz = cz + du * t1z + dv * t2z
        wx, wy, wz = qx - px, qy - py, qz - pz
        q2 = wx * wx + wy * wy + wz * wz
        q = math.sqrt(q2)
        wx, wy, wz = wx / q, wy / q, wz / q
        cos_l = -(nx * wx + ny * wy + nz * wz)
        s = fac * max(cos_l, 0.0) / (4.0 * math.pi * math.pi * q2)
        return r * s, g * s, b * s, wx, wy, wz, q
    # Sphere: uniform directions in its cone, to its near surface.
    cmax = math.sqrt(max(0.0, 1.0 - rad * rad / d2))
    omega = 2.0 * math.pi * (1.0 - cmax)
    wx, wy, wz = _cone_dir(vx / d, vy / d, vz / d, cmax, u1, u2)
    bq = wx * vx + wy * vy + wz * vz
    disc = bq * bq - (d2 - rad * rad)
    tq = bq - math.sqrt(max(disc, 0.0))
    s = fac * omega / (4.0 * math.pi * math.pi * rad * rad) * INV_PI
    return r * s, g * s, b * s, wx, wy, wz, tq


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _cone_dir(ax, ay, az, cmax, u1, u2):
    """Uniform direction in the cone of cos half-angle cmax about unit a."""
    c = 1.0 - u1 * (1.0 - cmax)
    s = math.sqrt(max(0.0, 1.0 - c * c))
    phi = 2.0 * math.pi * u2
    t1x, t1y, t1z, t2x, t2y, t2z = onb(ax, ay, az)
    cp = s * math.cos(phi)
    sp = s * math.sin(phi)
    return (c * ax + cp * t1x + sp * t2x, c * ay + cp * t1y + sp * t2y, c * az + cp * t1z + sp * t2z)


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _record(rec, rpos, slot, ox, oy, oz, dx, dy, dz, tmax):
    j = rpos[slot]
    if j < rec.shape[0]:
        rec[j, 0], rec[j, 1], rec[j, 2] = ox, oy, oz
        rec[j, 3], rec[j, 4], rec[j, 5] = dx, dy, dz
        rec[j, 6] = tmax
    rpos[slot] = j + 1


# ------------------------------------------------------------ direct light
@nb.njit(cache=True, error_model="numpy")
def shadow_transmit(bvh, mo, mats, nmov, shd, scr, tsp, verts, tris, shn, smooth, mat,
                    ox, oy, oz, dx, dy, dz, tmax, cnt):
    """(r, g, b) a shadow segment lets through: Cycles' transparent shadows — each
    surface met multiplies by its transparent colour (Transparent BSDF, alpha),
    an opaque one blocks; at most TRANSPARENT_SHADOW_MAX surfaces."""
    tr = tg = tb = 1.0
    left = tmax
    for _b in range(TRANSPARENT_SHADOW_MAX + 1):
        cnt[C_SHADOW] += 1
        t, prim, u, v, k = scene_closest(bvh, mo, mats, nmov, ox, oy, oz, dx, dy, dz, left)
        if prim < 0:
            return tr, tg, tb
        m = mat[prim]
        cr, cg, cb = tsp[m, 0], tsp[m, 1], tsp[m, 2]
        px, py, pz, gx, gy, gz, nx, ny, nz = hit_frame(verts, tris, shn, smooth, prim, u, v,
                                                       hit_matrix(bvh, mats, nmov, k), k)
        front = dx * gx + dy * gy + dz * gz < 0.0
        if not front:
            gx, gy, gz, nx, ny, nz = -gx, -gy, -gz, -nx, -ny, -nz
        if shd[2][m, 1] > 0:
            shade_hit(shd, scr[3], m, scr[0], scr[1], scr[2], scr[3], verts, tris, prim, u, v,
                      px, py, pz, gx, gy, gz, nx, ny, nz, dx, dy, dz, front, slot_instance(nmov, k),
                      RAY_SHADOW, t, t, 0.0)
            cr, cg, cb = scr[3][0, BL.MT_TRANSP], scr[3][0, BL.MT_TRANSP + 1], scr[3][0, BL.MT_TRANSP + 2]
        tr, tg, tb = tr * cr, tg * cg, tb * cb
        if tr <= 0.0 and tg <= 0.0 and tb <= 0.0:
            return 0.0, 0.0, 0.0
        ox, oy, oz = spawn(bvh, px, py, pz, -gx, -gy, -gz)
        if left < math.inf:
            left -= t
            if left <= 0.0:
                return tr, tg, tb
    return 0.0, 0.0, 0.0


@nb.njit(cache=True, error_model="numpy")
def direct_light(bvh, mo, mats, nmov, lp, lx, prm, spd, lam, mt, m, px, py, pz,
                 nx, ny, nz, gx, gy, gz, sg, vx, vy, vz, nkey, s, cnt, rec_a, rpos,
                 shd, scr, tsp, verts, tris, shn, smooth, mat):
    """Σ over lights of Ii·(kd (L·N) + ks spec) where the shadow ray is free.

    N (shading) and Ng (geometric) face the viewer; sg = +1 when that is the
    winding's side (sg·Ng is the face's own normal).  Soft lights (with
    prm[P_SOFT]) take m² jittered samples, delta lights one.  Channels as
    chan3.  prm[P_VIS] is the plan's shadow test (0: nothing can block a
    light, 2: blocked exactly when behind the face's own plane, 1: rays)."""
    vis = int(prm[P_VIS])
    soft = prm[P_SOFT] > 0.0
    sm = int(prm[P_SHADOW_M])
    model = int(prm[P_MODEL])
    record = prm[P_RECORD] > 0.0
    nexp = mt[m, MT_N]
    kdr, kdg, kdb = chan3(spd, lam, mt[m, MT_KD], mt[m, MT_KD + 1], mt[m, MT_KD + 2])
    ksr, ksg, ksb = chan3(spd, lam, mt[m, MT_KS], mt[m, MT_KS + 1], mt[m, MT_KS + 2])
    r = 0.0
    g = 0.0
    b = 0.0
    for i in range(lp.shape[0]):
        many = soft and light_is_soft(lp, lx, i)
        ns = sm * sm if many else 1
        inv = 1.0 / ns
        for j in range(ns):
            if many:
                u1 = ((j % sm) + rand(nkey, s, 16 + 2 * (i * ns + j))) / sm
                u2 = ((j // sm) + rand(nkey, s, 17 + 2 * (i * ns + j))) / sm
                ir, ig, ib, lx_, ly_, lz_, dist = sample_light(lp, lx, i, px, py, pz, u1, u2)
            else:
                ir, ig, ib, lx_, ly_, lz_, dist = light_incident(lp, i, px, py, pz)
            if ir == 0.0 and ig == 0.0 and ib == 0.0:
                continue
            dfac, sfac = classic_factors(model, nexp, lx_, ly_, lz_, nx, ny, nz, vx, vy, vz)
            if dfac == 0.0 and sfac == 0.0:
                continue
            side = 1.0 if (gx * lx_ + gy * ly_ + gz * lz_) >= 0.0 else -1.0
            if vis == 2:
                if side * sg < 0.0:
                    continue
            elif vis == 1:
                ox, oy, oz = spawn(bvh, px, py, pz, side * gx, side * gy, side * gz)
                tmax = dist * (1.0 - SHADOW_EPS) if dist < math.inf else math.inf
                cnt[C_SHADOW] += 1
                if record:
                    _record(rec_a, rpos, 1, ox, oy, oz, lx_, ly_, lz_, tmax)
                if prm[P_TSHADOW] > 0.0:           # transparent surfaces tint, not block
                    cnt[C_SHADOW] -= 1
                    kr, kg, kb = shadow_transmit(bvh, mo, mats, nmov, shd, scr, tsp, verts, tris, shn,
                                                 smooth, mat, ox, oy, oz, lx_, ly_, lz_, tmax, cnt)
                    if kr <= 0.0 and kg <= 0.0 and kb <= 0.0:
                        continue
                    ir, ig, ib = ir * kr, ig * kg, ib * kb
                elif scene_any(bvh, mo, mats, nmov, ox, oy, oz, lx_, ly_, lz_, tmax):
                    continue
            ir, ig, ib = chan3(spd, lam, ir, ig, ib)
            r += inv * ir * (kdr * dfac + ksr * sfac)
            g += inv * ig * (kdg * dfac + ksg * sfac)
            b += inv * ib * (kdb * dfac + ksb * sfac)
    return r, g, b


@nb.njit(cache=True, error_model="numpy")
def world_direct(bvh, mo, mats, nmov, shd, scr, tsp, world, prm, px, py, pz, nx, ny, nz,
                 gx, gy, gz, nkey, s, cnt, rec_a, rpos, verts, tris, shn, smooth, mat):
    """(r, g, b) Ia of the world at a surface: (1/π) ∫ L_world(ω) V(ω) cos θ dω over the
    hemisphere of the shading normal n (facing the viewer), by m × m stratified samples
    (m = prm[P_WORLD_M]) with a shadow ray each; directions below the face's own plane
    (geometric normal g, facing the viewer) see nothing.

    A uniform world (or one without an importance map) is sampled by the cosine lobe
    alone: an unoccluded flat surface gets exactly L, with no noise.  A world program
    with a map adds one map sample per stratum (engine/world.py world_sample) and the
    two are weighted by the balance heuristic (Veach 1997), so a small bright sun is
    found by the map and a broad sky by the lobe.  Radiance is the program's (RAY_SHADOW);
    shadow rays pass transparent surfaces as direct_light's (prm[P_TSHADOW]) and are
    not traced when the plan proves nothing can block (prm[P_VIS] != 1)."""
    wm = int(prm[P_WORLD_M])
    ns = wm * wm
    inv = 1.0 / ns
    vis = int(prm[P_VIS])
    record = prm[P_RECORD] > 0.0
    use_map = world[W_PROG] >= 0.0 and world[W_MW] > 0.0
    nstrat = 2 if use_map else 1
    t1x, t1y, t1z, t2x, t2y, t2z = onb(nx, ny, nz)
    ox, oy, oz = spawn(bvh, px, py, pz, gx, gy, gz)
    r = 0.0
    g = 0.0
    b = 0.0
    for j in range(ns):
        for k in range(nstrat):
            dim = WORLD_DIM + 4 * j + 2 * k
            u1 = ((j % wm) + rand(nkey, s, dim)) / wm
            u2 = ((j // wm) + rand(nkey, s, dim + 1)) / wm
            if k == 0:
                ax, ay, az, _p = cosine_hemisphere(u1, u2)
                dx = ax * t1x + ay * t2x + az * nx
                dy = ax * t1y + ay * t2y + az * ny
                dz = ax * t1z + ay * t2z + az * nz
                cn = az
            else:
                dx, dy, dz, pm = world_sample(world, u1, u2)
                if not (pm > 0.0):
                    continue
                cn = dx * nx + dy * ny + dz * nz
            if not (cn > 0.0) or dx * gx + dy * gy + dz * gz <= 0.0:
                continue
            pc = cn * INV_PI
            w = 1.0
            if use_map:
                w = pc / (pc + world_pdf(world, dx, dy, dz))
            lr, lg, lb = background(shd, world, scr[0], scr[1], scr[2], dx, dy, dz, RAY_SHADOW)
            if not (lr > 0.0 or lg > 0.0 or lb > 0.0):
                continue
            if vis == 1:
                cnt[C_SHADOW] += 1
                if record:
                    _record(rec_a, rpos, 1, ox, oy, oz, dx, dy, dz, math.inf)
                if prm[P_TSHADOW] > 0.0:
                    cnt[C_SHADOW] -= 1
                    kr, kg, kb = shadow_transmit(bvh, mo, mats, nmov, shd, scr, tsp, verts, tris, shn,
                                                 smooth, mat, ox, oy, oz, dx, dy, dz, math.inf, cnt)
                    lr, lg, lb = lr * kr, lg * kg, lb * kb
                elif scene_any(bvh, mo, mats, nmov, ox, oy, oz, dx, dy, dz, math.inf):
                    continue
            r += inv * w * lr
            g += inv * w * lg
            b += inv * w * lb
    return r, g, b


# ------------------------------------------------------------ the tree
@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _push(stf, sti, sp, cnt, ox, oy, oz, dx, dy, dz, wr, wg, wb, depth, nid, kind, hero, maxd,
          cutoff):
    """Push a child ray unless a termination rule cuts it (counted)."""
    c = max(wr, max(wg, wb))
    if not (c > 0.0):
        return sp
    if depth > maxd or sp >= STACK:
        cnt[C_CUT_DEPTH] += 1
        return sp
    if c < cutoff:
        cnt[C_CUT_CONTRIB] += 1
        return sp
    stf[sp, 0], stf[sp, 1], stf[sp, 2] = ox, oy, oz
    stf[sp, 3], stf[sp, 4], stf[sp, 5] = dx, dy, dz
    stf[sp, 6], stf[sp, 7], stf[sp, 8] = wr, wg, wb
    stf[sp, 9] = math.inf
    sti[sp, 0], sti[sp, 1], sti[sp, 2], sti[sp, 3] = depth, nid, kind, hero
    return sp + 1


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _mark_escape(stf, sp0, sp, escape, front, cgl):
    """A child just pushed (sp > sp0) that the plan proves meets no geometry
    gets tmax -1: popped as a miss without tracing."""
    if sp > sp0 and escape != ESCAPE_NONE and escapes(escape, front, cgl):
        stf[sp - 1, 9] = -1.0


@nb.njit(cache=True, error_model="numpy")
def trace_tree(bvh, mo, mats, nmov, verts, tris, shn, smooth, mat, mt, shd, scr, spread, lp, lx, ia, world, prm,
               spd, disp, lam, ox, oy, oz, dx, dy, dz, tmax, key, s, stf, sti, cnt, rec_c, rec_a,
               rpos):
    """Radiance of one camera ray through its whole ray tree.

    lam = 0: RGB; else the hero wavelength (nm) and the three channels are the
    radiances at rotated(lam, k, NL) (chan3; disp (M, 3) Cauchy table).
    Returns (r, g, b, t_first) with t_first the camera ray's hit distance (inf on a miss)."""
    maxd = int(prm[P_MAXD])
    cutoff = prm[P_CUTOFF]
    fresnel = prm[P_FRESNEL] > 0.0
    glossy = prm[P_GLOSSY] > 0.0
    glossy_ks = prm[P_GLOSSY_KS] > 0.0
    record = prm[P_RECORD] > 0.0
    escape = int(prm[P_ESCAPE])
    ar = 0.0
    ag = 0.0
    ab = 0.0
    t_first = math.inf
    sp = 0
    stf[0, 0], stf[0, 1], stf[0, 2] = ox, oy, oz
    stf[0, 3], stf[0, 4], stf[0, 5] = dx, dy, dz
    stf[0, 6], stf[0, 7], stf[0, 8] = 1.0, 1.0, 1.0
    stf[0, 9] = tmax
    sti[0, 0], sti[0, 1], sti[0, 2], sti[0, 3] = 0, 0, KIND_CAMERA, 0
    sp = 1
    while sp > 0:
        sp -= 1
        rox, roy, roz = stf[sp, 0], stf[sp, 1], stf[sp, 2]
        rdx, rdy, rdz = stf[sp, 3], stf[sp, 4], stf[sp, 5]
        wr, wg, wb = stf[sp, 6], stf[sp, 7], stf[sp, 8]
        rtmax = stf[sp, 9]
        depth = sti[sp, 0]
        nid = sti[sp, 1]
        kind = sti[sp, 2]
        hero = sti[sp, 3]                       # 1: only the hero wavelength is left
        if rtmax < 0.0:                         # the plan proved it meets no geometry: not traced
            t, prim, u, v, k = math.inf, -1, 0.0, 0.0, -1
        else:
            cnt[kind] += 1                      # C_CAMERA .. C_GLOSSY share the kind ids
            if record:
                _record(rec_c, rpos, 0, rox, roy, roz, rdx, rdy, rdz, rtmax)
            t, prim, u, v, k = scene_closest(bvh, mo, mats, nmov, rox, roy, roz, rdx, rdy, rdz, rtmax)
        if prim < 0:
            cnt[C_MISS] += 1
            er, eg, eb = background(shd, world, scr[0], scr[1], scr[2], rdx, rdy, rdz,
                                    RAY_CAMERA if kind == KIND_CAMERA else RAY_REFLECT | RAY_GLOSSY)
            er, eg, eb = chan3(spd, lam, er, eg, eb)
            ar += wr * er
            ag += wg * eg
            ab += wb * eb
            continue
        if kind == KIND_CAMERA:
            t_first = t
        px, py, pz, gx, gy, gz, nx, ny, nz = hit_frame(verts, tris, shn, smooth, prim, u, v,
                                                       hit_matrix(bvh, mats, nmov, k), k)
        front = rdx * gx + rdy * gy + rdz * gz < 0.0
        sg = 1.0 if front else -1.0
        gx, gy, gz = sg * gx, sg * gy, sg * gz
        nx, ny, nz = sg * nx, sg * ny, sg * nz
        if nx * gx + ny * gy + nz * gz < 0.0:     # corner normals wound against the face
            nx, ny, nz = -nx, -ny, -nz
        m = mat[prim]
        tab, mi = mt, m
        if shd[2][m, 1] > 0:                    # a node material that varies: evaluate it here
            ray = RAY_CAMERA if kind == KIND_CAMERA else (
                RAY_TRANSMIT | RAY_SINGULAR if kind == KIND_REFRACT else
                RAY_REFLECT | (RAY_GLOSSY if kind == KIND_GLOSSY else RAY_SINGULAR | RAY_GLOSSY))
            _t, _i, nx, ny, nz = shade_hit(shd, scr[3], m, scr[0], scr[1], scr[2], scr[3],
                                           verts, tris, prim, u, v, px, py, pz, gx, gy, gz,
                                           nx, ny, nz, rdx, rdy, rdz, front, slot_instance(nmov, k),
                                           ray, t, t, spread)
            classic_row(scr[3], 0, scr[4], 0)
            tab, mi = scr[4], 0
        # -- emission, ambient, lights -----------------------------------
        er, eg, eb = chan3(spd, lam, tab[mi, MT_EMIT], tab[mi, MT_EMIT + 1], tab[mi, MT_EMIT + 2])
        kar, kag, kab = chan3(spd, lam, tab[mi, MT_KA], tab[mi, MT_KA + 1], tab[mi, MT_KA + 2])
        iar, iag, iab = ambient_at(ia, nx, ny, nz)       # the world's SH irradiance when it varies
        nkey = node_key(key, nid)
        if prm[P_WORLD_M] > 0.0 and kar + kag + kab > 0.0:     # the world as a light: shadow rays
            war, wag, wab = world_direct(bvh, mo, mats, nmov, shd, scr, scr[5], world, prm, px, py, pz,
                                         nx, ny, nz, gx, gy, gz, nkey, s, cnt, rec_a, rpos, verts,
                                         tris, shn, smooth, mat)
            iar, iag, iab = iar + war, iag + wag, iab + wab
        iar, iag, iab = chan3(spd, lam, iar, iag, iab)
        lr = er + kar * iar
        lg = eg + kag * iag
        lb = eb + kab * iab
        if (tab[mi, MT_KD] + tab[mi, MT_KD + 1] + tab[mi, MT_KD + 2] + tab[mi, MT_KS] + tab[mi, MT_KS + 1]
                + tab[mi, MT_KS + 2]) > 0.0:
            dr, dg, db = direct_light(bvh, mo, mats, nmov, lp, lx, prm, spd, lam, tab, mi, px, py, pz,
                                      nx, ny, nz, gx, gy, gz, sg, -rdx, -rdy, -rdz, nkey, s, cnt,
                                      rec_a, rpos, shd, scr, scr[5], verts, tris, shn, smooth, mat)
            lr += dr
            lg += dg
            lb += db
        ar += wr * lr
        ag += wg * lg
        ab += wb * lb
        # -- children ----------------------------------------------------
        krr, krg, krb = tab[mi, MT_MIRROR], tab[mi, MT_MIRROR + 1], tab[mi, MT_MIRROR + 2]
        ktr, ktg, ktb = tab[mi, MT_TRANS], tab[mi, MT_TRANS + 1], tab[mi, MT_TRANS + 2]
        ksr, ksg, ksb = tab[mi, MT_KS], tab[mi, MT_KS + 1], tab[mi, MT_KS + 2]
        has_t = ktr + ktg + ktb > 0.0
        has_r = krr + krg + krb > 0.0
        has_g = glossy and glossy_ks and ksr + ksg + ksb > 0.0
        if not (has_t or has_r or has_g):
            continue
        krr, krg, krb = chan3(spd, lam, krr, krg, krb)
        ktr, ktg, ktb = chan3(spd, lam, ktr, ktg, ktb)
        ksr, ksg, ksb = chan3(spd, lam, ksr, ksg, ksb)
        ior = tab[mi, MT_IOR]
        if lam > 0.0 and disp[m, 1] != 0.0:
            # Dispersive (Cauchy n(λ)): the companions' refracted rays would part, so
            # below this node only the hero goes on, with NL × its weight (as path.py)
            ior = cauchy_n(disp[m, 0], disp[m, 1], lam)
            if hero == 0:
                wr, wg, wb = NL * wr, 0.0, 0.0
                hero = 1
        cut = cutoff * NL if hero != 0 else cutoff   # the pixel share of a hero weight is 1/NL
        cos_i = -(rdx * nx + rdy * ny + rdz * nz)
        if cos_i < 0.0:                          # shading normal turned away: use the face's
            nx, ny, nz = gx, gy, gz
            cos_i = -(rdx * nx + rdy * ny + rdz * nz)
        rx = rdx + 2.0 * cos_i * nx
        ry = rdy + 2.0 * cos_i * ny
        rz = rdz + 2.0 * cos_i * nz
        rough = glossy and tab[mi, MT_ROUGH] >= GLOSSY_ROUGHNESS
        nexp = tab[mi, MT_N]
        d1 = depth + 1
        if has_t:
            n1 = 1.0 if front else ior
            n2 = ior if front else 1.0
            tx, ty, tz, ci, ct, ok = refract(rdx, rdy, rdz, nx, ny, nz, n1 / n2)
            if not ok:
                cnt[C_TIR] += 1
                if fresnel:
                    krr, krg, krb = 1.0, 1.0, 1.0
                else:
                    krr, krg, krb = krr + ktr, krg + ktg, krb + ktb
                has_r = True
            else:
                if fresnel:
                    f = fresnel_dielectric(ci, ct, n1, n2)
                    krr, krg, krb = f, f, f
                    ktr, ktg, ktb = (1.0 - f) * ktr, (1.0 - f) * ktg, (1.0 - f) * ktb
                    has_r = True
                if glossy and tab[mi, MT_TROUGH] >= GLOSSY_ROUGHNESS:   # not a Transparent part
                    tx, ty, tz = phong_lobe_dir(tx, ty, tz, nexp, rand(nkey, s, 2), rand(nkey, s, 3))
                cgl = tx * gx + ty * gy + tz * gz
                if cgl < 0.0:
                    qx, qy, qz = spawn(bvh, px, py, pz, -gx, -gy, -gz)
                    sp0 = sp
                    sp = _push(stf, sti, sp, cnt, qx, qy, qz, tx, ty, tz, wr * ktr, wg * ktg,
                               wb * ktb, d1, child_id(nid, 1), KIND_REFRACT, hero, maxd, cut)
                    _mark_escape(stf, sp0, sp, escape, front, cgl)
        qx, qy, qz = spawn(bvh, px, py, pz, gx, gy, gz)
        if has_r:
            ex, ey, ez = rx, ry, rz
            if rough:
                ex, ey, ez = phong_lobe_dir(rx, ry, rz, nexp, rand(nkey, s, 0), rand(nkey, s, 1))
            cgl = ex * gx + ey * gy + ez * gz
            if cgl > 0.0:
                sp0 = sp
                sp = _push(stf, sti, sp, cnt, qx, qy, qz, ex, ey, ez, wr * krr, wg * krg, wb * krb,
                           d1, child_id(nid, 0), KIND_REFLECT, hero, maxd, cut)
                _mark_escape(stf, sp0, sp, escape, front, cgl)
        if has_g:
            ex, ey, ez = phong_lobe_dir(rx, ry, rz, nexp, rand(nkey, s, 4), rand(nkey, s, 5))
            cgl = ex * gx + ey * gy + ez * gz
            if cgl > 0.0:
                sp0 = sp
                sp = _push(stf, sti, sp, cnt, qx, qy, qz, ex, ey, ez, wr * ksr, wg * ksg, wb * ksb,
                           d1, child_id(nid, 2), KIND_GLOSSY, hero, maxd, cut)
                _mark_escape(stf, sp0, sp, escape, front, cgl)
    return ar, ag, ab, t_first


# ------------------------------------------------------------ camera side
@nb.njit(cache=True, error_model="numpy")
def trace_camera(bvh, mo, mats, nmov, cam, verts, tris, shn, smooth, mat, mt, shd, scr, spread,
                 lp, lx, ia, world, prm, spd, disp, fx, fy, key, s, stf, sti, cnt, rec_c, rec_a,
                 rpos):
    """One camera sample at raster (fx, fy): lens (DIM_LENS_*), time (DIM_TIME),
    hero wavelength (DIM_WAVELENGTH, spectral mode) and its tree; linear RGB."""
    t0 = cam[C_SHUTTER0]
    t1 = cam[C_SHUTTER1]
    if nmov > 0:
        set_time(mats, nmov, t0 + (t1 - t0) * rand(key, s, DIM_TIME) if t1 > t0 else t0)
    lu = 0.5
    lv = 0.5
    if cam[C_APERTURE] > 0.0:
        lu = rand(key, s, DIM_LENS_U)
        lv = rand(key, s, DIM_LENS_V)
    ox, oy, oz, dx, dy, dz, tmin, tmax = camera_ray(cam, fx, fy, lu, lv)
    ox += dx * tmin
    oy += dy * tmin
    oz += dz * tmin
    lam = 0.0
    if prm[P_SPECTRAL] > 0.0:
        lam = LAMBDA_MIN + LAMBDA_RANGE * rand(key, s, DIM_WAVELENGTH)
    r, g, b, tf = trace_tree(bvh, mo, mats, nmov, verts, tris, shn, smooth, mat, mt, shd, scr, spread, lp, lx,
                             ia, world, prm, spd, disp, lam, ox, oy, oz, dx, dy, dz, tmax - tmin,
                             key, s, stf, sti, cnt, rec_c, rec_a, rpos)
    if lam > 0.0:
        r, g, b = hero_rgb(spd, lam, r, g, b)
    return r, g, b, tf + tmin, dx, dy, dz


@nb.njit(cache=True, error_model="numpy")
def adaptive_pixel(bvh, mo, mats, nmov, cam, verts, tris, shn, smooth, mat,
                   mt, shd, scr, spread, lp, lx, ia, world, prm, spd, disp, x, y, key, stf, sti, cnt,
                   rec_c, rec_a,
                   rpos, ast, lat):
    """Whitted's adaptive supersampling of pixel (x, y) (engine/aa.py).  Scratch:
    ``ast`` (3·depth+4, AD_SIZEOF) square stack, ``lat`` (3,3,3) lattice.
    Returns (r, g, b, rays)."""
    thr = prm[P_AD_THR]
    maxl = int(prm[P_AD_DEPTH])
    nr = np.int64(0)      # not Literal[int](0): one specialisation of trace_camera (and all below it)
    # Corners (0,0), (1,0), (0,1), (1,1) and the centre.
    ast[0, AD_X], ast[0, AD_Y], ast[0, AD_SIZE], ast[0, AD_LEVEL] = 0.0, 0.0, 1.0, 0.0
    for c in range(5):
        ux = 0.5 if c == 4 else float(c % 2)
        uy = 0.5 if c == 4 else float(c // 2)
        r, g, b, tf, _, _, _ = trace_camera(bvh, mo, mats, nmov, cam, verts,
                                            tris, shn, smooth, mat, mt, shd, scr, spread, lp, lx, ia, world, prm,
                                            spd, disp, x + ux, y + uy, key, nr, stf, sti, cnt,
                                            rec_c, rec_a, rpos)
        nr += 1
        o = AD_CC if c == 4 else AD_C + 3 * c
        ast[0, o], ast[0, o + 1], ast[0, o + 2] = r, g, b
    sp = 1
    pr = 0.0
    pg = 0.0
    pb = 0.0
    while sp > 0:
        sp -= 1
        sx, sy, size, level = ast[sp, AD_X], ast[sp, AD_Y], ast[sp, AD_SIZE], ast[sp, AD_LEVEL]
        cr, cg, cb = ast[sp, AD_CC], ast[sp, AD_CC + 1], ast[sp, AD_CC + 2]
        split = False
        if level < maxl:
            for c in range(4):
                o = AD_C + 3 * c
                if differs(ast[sp, o], ast[sp, o + 1], ast[sp, o + 2], cr, cg, cb, thr):
                    split = True
                    break
        if not split:
            mr = 0.0
            mg = 0.0
            mb = 0.0
            for c in range(4):
                o = AD_C + 3 * c
                mr += ast[sp, o]
                mg += ast[sp, o + 1]
                mb += ast[sp, o + 2]
            a = size * size
            pr += a * (0.125 * mr + 0.5 * cr)
            pg += a * (0.125 * mg + 0.5 * cg)
            pb += a * (0.125 * mb + 0.5 * cb)
            continue
        # 3x3 lattice of the square: corners known, centre known, 4 edge midpoints new.
        for c in range(4):
            o = AD_C + 3 * c
            i, j = 2 * (c % 2), 2 * (c // 2)
            lat[j, i, 0], lat[j, i, 1], lat[j, i, 2] = ast[sp, o], ast[sp, o + 1], ast[sp, o + 2]
        lat[1, 1, 0], lat[1, 1, 1], lat[1, 1, 2] = cr, cg, cb
        h = 0.5 * size
        for (i, j) in ((1, 0), (0, 1), (2, 1), (1, 2)):
            r, g, b, tf, _, _, _ = trace_camera(bvh, mo, mats, nmov, cam, verts,
                                                tris, shn, smooth, mat, mt, shd, scr, spread, lp, lx, ia, world, prm,
                                                spd, disp, x + sx + i * h, y + sy + j * h, key, nr, stf, sti,
                                                cnt, rec_c, rec_a, rpos)
            nr += 1
            lat[j, i, 0], lat[j, i, 1], lat[j, i, 2] = r, g, b
        base = sp
        for q in range(4):
            qi, qj = q % 2, q // 2
            e = base + q
            ast[e, AD_X] = sx + qi * h
            ast[e, AD_Y] = sy + qj * h
            ast[e, AD_SIZE] = h
            ast[e, AD_LEVEL] = level + 1.0
            for c in range(4):
                ci, cj = qi + c % 2, qj + c // 2
                o = AD_C + 3 * c
                ast[e, o], ast[e, o + 1], ast[e, o + 2] = lat[cj, ci, 0], lat[cj, ci, 1], lat[cj, ci, 2]
        # Centres of the four sub-squares.
        for q in range(4):
            e = base + q
            r, g, b, tf, _, _, _ = trace_camera(bvh, mo, mats, nmov, cam, verts,
                                                tris, shn, smooth, mat, mt, shd, scr, spread, lp, lx, ia, world, prm,
                                                spd, disp, x + ast[e, AD_X] + 0.5 * h, y + ast[e, AD_Y] + 0.5 * h,
                                                key, nr, stf, sti, cnt, rec_c, rec_a, rpos)
            nr += 1
            ast[e, AD_CC], ast[e, AD_CC + 1], ast[e, AD_CC + 2] = r, g, b
        sp = base + 4
    return pr, pg, pb, nr


@nb.njit(cache=True, parallel=True, error_model="numpy")
def tree_rows(bvh, mtop, blist, mdeltas, mtimes, mslot, nmov, cam, table, verts, tris, shn, smooth, mat, mt,
              shd, nregs, spread, tsp,
              lp, lx, ia, world, prm, spd, disp, W, x0, x1, y0, y1, s0, s1, seed,
              fsum, fsq, fcount, nonfinite, depth, nsum, aa_pass, counts, rec_c, rec_a, rec_off):
    """Rows [y0, y1) × columns [x0, x1) for samples [s0, s1) into the film.

    bvh: ``SceneAccel.data`` of the static scene (base triangles + instances);
    mtop / blist / mdeltas / mtimes / mslot: ``MotionSet.data`` of the nmov
    moving slots (engine/motion.py), unpacked.

    counts (H, C_SIZE) int64 per-row counters; aa_pass (H,W,1) camera rays of
    an adaptive pixel; rec_* recorded rays when prm[P_RECORD] (benchmarks)."""
    pattern = int(prm[P_AA])
    n_aa = int(prm[P_AA_N])
    adaptive = prm[P_ADAPTIVE] > 0.0
    fwx, fwy, fwz = camera_forward(cam)
    base, top, protos, imats, iproto = bvh       # parfors cannot pass nested tuples: unpack
    h0, h1, h2, h3, h4, h5, h6, h7, h8, h9 = shd
    for y in nb.prange(y0, y1):
        bvh = (base, top, protos, imats, iproto)
        mo = (mtop, blist, mdeltas, mtimes, mslot)
        shd = (h0, h1, h2, h3, h4, h5, h6, h7, h8, h9)
        # node-material scratch: sd, registers, closure, BSDF row, classic row
        scr = (np.zeros(SD_SIZE), np.zeros(nregs), np.zeros(CL_SIZE), np.zeros((1, BSDF_SIZE)),
               np.zeros((1, MT_SIZE)), tsp)
        stf = np.empty((STACK, 10))
        sti = np.empty((STACK, 4), np.int64)
        mats = new_mats(nmov)
        ast = np.empty((3 * ADAPTIVE_CAP + 4, AD_SIZEOF))
        lat = np.empty((3, 3, 3))
        cnt = counts[y]
        rpos = rec_off[y]
        for x in range(x0, x1):
            key = pixel_key(seed, y * W + x)
            if adaptive:
                r, g, b, nr = adaptive_pixel(bvh, mo, mats, nmov, cam, verts,
                                             tris, shn, smooth, mat, mt, shd, scr, spread, lp, lx, ia, world, prm,
                                             spd, disp, x, y, key, stf, sti, cnt, rec_c, rec_a, rpos, ast, lat)
                film_add(fsum, fsq, fcount, nonfinite, y, x, r, g, b, 1.0)
                aa_pass[y, x, 0] += nr
                if nr > cnt[C_AA_MAX]:
                    cnt[C_AA_MAX] = nr
                continue
            for s in range(s0, s1):
                ux, uy = aa_sample(pattern, n_aa, s, key)
                fx = x + 0.5 + filter_sample(table, ux)
                fy = y + 0.5 + filter_sample(table, uy)
                r, g, b, tf, dx, dy, dz = trace_camera(bvh, mo, mats, nmov, cam,
                                                       verts, tris, shn, smooth, mat, mt, shd, scr, spread, lp, lx, ia,
                                                       world, prm, spd, disp, fx, fy, key, s, stf, sti, cnt,
                                                       rec_c, rec_a, rpos)
                film_add(fsum, fsq, fcount, nonfinite, y, x, r, g, b, 1.0 if tf < math.inf else 0.0)
                if s == 0 and tf < math.inf:
                    depth[y, x] = tf * (dx * fwx + dy * fwy + dz * fwz)



# ------------------------------------------------------------ integrator
class RayTreeIntegrator:
    """Render-loop object shared by WHITTED and DISTRIBUTED (engine.render).

    Subclasses set ``mode`` and ``distributed``.  Options (settings.options):
    fresnel (bool, False), adaptive (bool), adaptive_threshold (0.05),
    adaptive_depth (3, ≤ 8), spectral (bool, False), dispersion (Abbe number
    > 0 or {material: V_d}; spectral only — see the module doc); DISTRIBUTED
    also shadow_samples (16, rounded up to a square), glossy (True), glossy_ks
    (True), motion_blur (True); both world_shadows (True: the world lights surfaces
    through shadow rays, world_direct; False: the classic unoccluded ka·Ia) and
    world_samples (16, rounded up to a square).  stats["raytree"]["spectral"] = {wavelengths,
    dispersive_materials} in spectral mode.
    """
    mode = "WHITTED"
    distributed = False

    def __init__(self, ctx):
        from ..aa import ADAPTIVE_DEPTH, ADAPTIVE_THRESHOLD, pattern_id, samples_for
        from ..lights import ambient, pack_lights
        from ..materials.models import model_id
        from ..motion import MotionSet
        from ..scene import LIGHT_AMBIENT
        self.ctx = ctx
        sc, st = ctx.scene, ctx.settings
        opts = dict(st.options or {})
        self.opts = opts
        maxd = int(st.max_depth)
        if maxd > MAX_DEPTH:
            ctx.stats["warnings"].append(f"max_depth {maxd} clamped to {MAX_DEPTH} (ray-tree stack)")
            maxd = MAX_DEPTH
        self.max_depth = maxd
        want_motion = self.distributed and bool(value(opts, "motion_blur"))
        self.motion = MotionSet.build(sc, ctx.scene_accel(), enable=want_motion)
        self.bvh_data = self.motion.bvh.data
        self.shn = sc.shading_normals()
        self.mt = pack_materials(sc.materials)
        self.shade = sc.shader_table()
        self.spread = pixel_spread(sc.camera)
        from ..bsdf import pack_materials as pack_bsdf
        bs = self.shade.bsdf_rows(pack_bsdf(sc.materials))
        self.tsp = np.ascontiguousarray(bs[:, BL.MT_TRANSP:BL.MT_TRANSP + 3])     # transparent shadows
        lp = pack_lights(sc.lights)
        lx = pack_light_shapes(sc.lights)
        keep = lp[:, LP_KIND] != LIGHT_AMBIENT if len(lp) else np.zeros(0, bool)
        lp = lp[keep]
        lx = lx[keep] if len(lx) else np.zeros((0, LX_SIZE))
        mlp, corners, notes = mesh_lights(sc)          # emissive triangles as two-sided area lights
        if len(mlp):
            mlx = np.zeros((len(mlp), LX_SIZE))
            mlx[:, LX_SHAPE] = -1                      # a triangle: corner 0, edge vectors
            mlx[:, LX_AX:LX_AX + 3] = corners[:, 1] - corners[:, 0]
            mlx[:, LX_AY:LX_AY + 3] = corners[:, 2] - corners[:, 0]
            mlx[:, LX_AREA] = 0.5 * np.linalg.norm(np.cross(mlx[:, LX_AX:LX_AX + 3], mlx[:, LX_AY:LX_AY + 3]), axis=1)
            mlx[:, LX_NORMAL:LX_NORMAL + 3] = mlp[:, LP_DIR:LP_DIR + 3]
            mlx[:, LX_SPREAD] = math.pi
            lp = np.concatenate([lp, mlp])
            lx = np.concatenate([lx, mlx])
            ctx.left_out.append(
                f"{len(mlp)} emissive triangles are lights: {'m x m stratified samples on each' if self.distributed else 'each one point (its centroid, two-sided cosine lobe) with one shadow ray'}")
        ctx.left_out.extend(notes)
        self.lp = np.ascontiguousarray(lp)
        self.lx = np.ascontiguousarray(lx)
        self.world = np.ascontiguousarray(sc.world_light()[0], np.float64)
        # The world as a light with shadow rays (world_direct) unless turned off or black;
        # AMBIENT lights stay the classic unoccluded ka·Ia.
        wss = int(value(opts, "world_samples"))
        self.world_lit = (bool(value(opts, "world_shadows")) and wss > 0
                          and (sc.world_varies or bool(np.any(np.asarray(sc.world) > 0))))
        if self.world_lit:
            self.ia = np.maximum(ambient(sc) - np.asarray(sc.world, np.float64), 0.0)
        else:
            self.ia = np.ascontiguousarray(classic_ambient(sc, ambient(sc)), np.float64)
        self.adaptive = bool(value(opts, "adaptive"))
        self.samples_per_pixel = 1 if self.adaptive else samples_for(st.aa_pattern, st.samples)
        ss = int(value(opts, "shadow_samples")) if self.distributed else 1
        sm = max(1, int(math.ceil(math.sqrt(max(ss, 1)) - 1e-9)))
        prm = np.zeros(P_SIZE, np.float64)
        prm[P_MAXD] = maxd
        prm[P_TSHADOW] = 1.0 if (np.any(self.tsp > 0) or self.shade.uses("transparent")) else 0.0
        prm[P_CUTOFF] = st.cutoff
        prm[P_FRESNEL] = 1.0 if value(opts, "fresnel") else 0.0
        prm[P_GLOSSY] = 1.0 if (self.distributed and value(opts, "glossy")) else 0.0
        prm[P_GLOSSY_KS] = 1.0 if value(opts, "glossy_ks") else 0.0
        prm[P_SOFT] = 1.0 if self.distributed else 0.0
        prm[P_SHADOW_M] = sm
        prm[P_WORLD_M] = max(1, int(math.ceil(math.sqrt(wss) - 1e-9))) if self.world_lit else 0.0
        prm[P_MODEL] = model_id(st.model)
        prm[P_AA] = pattern_id(st.aa_pattern)
        prm[P_AA_N] = self.samples_per_pixel
        prm[P_ADAPTIVE] = 1.0 if self.adaptive else 0.0
        prm[P_AD_THR] = float(opts.get("adaptive_threshold", ADAPTIVE_THRESHOLD))
        prm[P_AD_DEPTH] = min(int(opts.get("adaptive_depth", ADAPTIVE_DEPTH)), ADAPTIVE_CAP)
        self.spectral, disp = spectral_options(opts)
        prm[P_SPECTRAL] = 1.0 if self.spectral else 0.0
        prm[P_VIS], prm[P_ESCAPE] = plan_flags(ctx)
        # Cauchy table for every material with transmittance (the trees' refraction weight)
        self.disp = dispersion_table(sc.materials, disp if self.spectral else None,
                                     transmissive=np.asarray(sc.materials.transmittance).max(axis=1) > 0
                                     if sc.materials.count else None)
        self.prm = prm
        H = sc.camera.height
        self.counts = np.zeros((H, C_SIZE), np.int64)
        self.aa_pass = (ctx.film.add_pass("AA Rays", 1) if self.adaptive
                        else np.zeros((1, 1, 1), np.float32))
        self.rec_c = np.zeros((0, REC_SIZE), np.float32)
        self.rec_a = np.zeros((0, REC_SIZE), np.float32)
        self.rec_off = np.zeros((H, 2), np.int64)
        self._left_out()
        self._update_stats()

    # -- bookkeeping -------------------------------------------------------
    def _left_out(self):
        sc, lo = self.ctx.scene, self.ctx.left_out
        lt, m = sc.lights, sc.materials
        kinds = set(int(k) for k in lt.kind)
        if not self.distributed:
            if LIGHT_AREA in kinds:
                lo.append("area light size: lit as a point at the centre with a cosine lobe (DISTRIBUTED samples the area)")
            if np.any((lt.radius > 0) & np.isin(lt.kind, (LIGHT_POINT, LIGHT_SPOT))):
                lo.append("point/spot light radius: hard shadows from the centre (DISTRIBUTED)")
            if np.any((lt.angle > 0) & (lt.kind == LIGHT_SUN)):
                lo.append("sun angle: a delta light (DISTRIBUTED)")
            used = np.unique(sc.material) if sc.triangle_count else np.zeros(0, np.int64)
            spec = (m.mirror[used].max(axis=1) > 0) | (m.transmittance[used].max(axis=1) > 0) \
                if used.size else np.zeros(0, bool)
            if used.size and np.any(spec & (m.roughness[used] >= GLOSSY_ROUGHNESS)):
                lo.append("rough reflection/refraction: traced as ideal (DISTRIBUTED: glossy lobes)")
            if sc.has_motion:
                lo.append("motion blur: geometry at the frame time (DISTRIBUTED)")
        if LIGHT_AREA in kinds and np.any(lt.spread[lt.kind == LIGHT_AREA] < np.pi - 1e-9):
            lo.append("area light spread (treated as 180°)")
        if LIGHT_AREA in kinds or (self.distributed and np.any(lt.radius > 0)):
            lo.append("lights seen in reflections/refractions (lights are not geometry; Cycles shows them)")
        if self.world_lit:
            m = int(self.prm[P_WORLD_M])
            how = ("cosine-lobe and importance-map samples weighted by the balance heuristic"
                   if self.world[W_PROG] >= 0 and self.world[W_MW] > 0 else "cosine-lobe samples")
            lo.append(f"world light on surfaces is ka·Ia, Ia = (1/π)∫ L_world V cos from {m}x{m} stratified "
                      f"{how}, a shadow ray each; its glossy (ks) highlight is not modelled "
                      "(seen only in mirror / glossy rays)")
        elif sc.world_varies:
            lo.append("world light on diffuse surfaces is ka·Ia(N), Ia the irradiance of the world's "
                      "order-2 spherical harmonics / π, unoccluded (world_shadows off; Cycles: the world "
                      "itself, occluded)")
        elif np.any(sc.world > 0):
            lo.append("world light on diffuse surfaces is ka·Ia, unoccluded (world_shadows off; Cycles: "
                      "occluded by geometry)")
        lo.append("shadow rays are blocked by transmissive surfaces (as Cycles without caustics)")
        if self.spectral and np.any(self.disp[:, 1] != 0):
            lo.append("dispersion shows in what is seen through glass only: no dispersed caustics "
                      "on surfaces (shadow rays stop at glass; PATH traces them)")

    def _update_stats(self):
        tot = self.counts.sum(axis=0)
        st = self.ctx.stats
        d = {name: int(tot[i]) for i, name in enumerate(COUNTER_NAMES)}
        d["aa_rays_max"] = int(self.counts[:, C_AA_MAX].max()) if self.counts.size else 0
        d.update(mode=self.mode, max_depth=self.max_depth, cutoff=float(self.prm[P_CUTOFF]),
                 fresnel=bool(self.prm[P_FRESNEL]), adaptive=self.adaptive,
                 aa_pattern=self.ctx.settings.aa_pattern, samples_per_pixel=self.samples_per_pixel,
                 shadow_samples=int(self.prm[P_SHADOW_M]) ** 2 if self.distributed else 1,
                 world_samples=int(self.prm[P_WORLD_M]) ** 2,
                 moving_objects=len(self.motion.moving_objects),
                 moving_instances=len(self.motion.moving_instances))
        if self.spectral:
            d["spectral"] = {"wavelengths": NL,
                             "dispersive_materials": int(np.sum(self.disp[:, 1] != 0))}
        x0, y0, x1, y1 = self.ctx.region
        npix = max(1, (x1 - x0) * (y1 - y0))
        d["aa_rays_per_pixel"] = d["camera_rays"] / npix
        st["raytree"] = d
        for k in ("rays_cut_depth", "rays_cut_contribution", "shadow_rays", "reflection_rays",
                  "refraction_rays", "glossy_rays", "camera_rays", "total_internal_reflections"):
            st[k] = d[k]

    # -- render loop -------------------------------------------------------
    def _run(self, y0, y1, s0, s1, film):
        c = self.ctx
        sc = c.scene
        x0, _, x1, _ = c.region
        mo = self.motion
        mtop, blist, mdeltas, mtimes, mslot = mo.data
        tree_rows(self.bvh_data, mtop, blist, mdeltas, mtimes, mslot, mo.count, c.cam, film.table,
                  sc.vertices, sc.triangles, self.shn, sc.smooth, sc.material, self.mt,
                  self.shade.data, self.shade.max_regs + 1, self.spread, self.tsp, self.lp,
                  self.lx, self.ia, self.world, self.prm, SPD, self.disp, film.width, x0, x1, y0, y1, s0, s1,
                  c.settings.seed, film.sum, film.sum_sq, film.count, film.nonfinite, film.depth,
                  film.normal_sum, self.aa_pass, self.counts, self.rec_c, self.rec_a, self.rec_off)

    def render_rows(self, y0, y1, s0, s1):
        rays_cols = [C_CAMERA, C_REFLECT, C_REFRACT, C_GLOSSY, C_SHADOW]
        before = int(self.counts[y0:y1, rays_cols].sum())
        self._run(y0, y1, s0, s1, self.ctx.film)
        after = int(self.counts[y0:y1, rays_cols].sum())
        self._update_stats()
        return after - before

    def finish(self):
        self._update_stats()

    # -- benchmarks ----------------------------------------------------------
    def record_rays(self, s1):
        """Re-render the region for samples [0, s1) and return every traced ray:
        (closest (Nc, 7), any (Na, 7)) float32 rows (origin, direction, tmax),
        in the order the kernel traced them.  Needs a finished render of the
        same samples (its per-row counts size the buffers); the film is a copy."""
        import copy
        cols_c = [C_CAMERA, C_REFLECT, C_REFRACT, C_GLOSSY]
        per_row = np.stack([self.counts[:, cols_c].sum(axis=1), self.counts[:, C_SHADOW]], axis=1)
        start = np.zeros_like(per_row)
        start[1:] = np.cumsum(per_row, axis=0)[:-1]
        total = per_row.sum(axis=0)
        self.rec_c = np.zeros((int(total[0]), REC_SIZE), np.float32)
        self.rec_a = np.zeros((int(total[1]), REC_SIZE), np.float32)
        self.rec_off = np.ascontiguousarray(start)
        saved = self.counts.copy()
        film = copy.deepcopy(self.ctx.film)
        film.sum[:] = 0
        film.sum_sq[:] = 0
        film.count[:] = 0
        self.prm[P_RECORD] = 1.0
        _, y0, _, y1 = self.ctx.region
        try:
            self._run(y0, y1, 0, s1, film)
        finally:
            self.prm[P_RECORD] = 0.0
            self.counts[:] = saved
        rc, ra = self.rec_c, self.rec_a
        self.rec_c = np.zeros((0, REC_SIZE), np.float32)
        self.rec_a = np.zeros((0, REC_SIZE), np.float32)
        self.rec_off = np.zeros_like(self.rec_off)
        return rc, ra
