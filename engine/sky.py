"""Blender's Sky Texture (ShaderNodeTexSky) as Cycles 5.0 evaluates it.

Four models, Blender 5.0's ``sky_type`` items:

* ``SINGLE_SCATTERING`` (formerly Nishita) and ``MULTIPLE_SCATTERING`` (the 5.0
  default; Fernando García Liñán's spectral fit, 4 wavelengths, a multiple-scattering
  fit and 2nd-order ground bounce): the sky is *precomputed once* into a 512 x 256
  XYZ image, as Cycles' SkyLoader does at scene sync (intern/sky/source/
  sky_single_scattering.cpp, sky_multiple_scattering.cpp), and looked up per ray with
  linear interpolation and EXTEND (Cycles' ImageParams for the sky); the sun disc is
  evaluated analytically (two precomputed XYZ pixels at the bottom and top of the
  disc, linear in elevation between them, limb darkening 1 - 0.6 (1 - sqrt(1 - r²)),
  kernel/svm/sky.h).  Units: W / (m² sr) as Blender's Cycles reads them (the sun at
  15° elevation gives an irradiance of order 10³ on a horizontal plane).
* ``PREETHAM`` (Preetham, Shirley & Smits 1999: Perez' formula in xyY) from the
  legacy ``sun_direction`` and ``turbidity`` (scene/shader_nodes.cpp
  sky_texture_precompute_preetham).
* ``HOSEK_WILKIE`` needs the fitted coefficient tables of Hosek & Wilkie 2012: not
  carried (the compiler lists it in left_out; it reads black).

Axes are Cycles' world axes (Z up).  The sun direction for the scattering models is
``(cos e sin ρ, cos e cos ρ, sin e)`` for Blender's ``sun_elevation`` e and
``sun_rotation`` ρ (rotation 0: the sun towards +Y), after Cycles' wrapping of e
into [-π/2, π/2] (SkyTextureNode::simplify_settings).

The packed table one node appends to its program's constants (``sky_table``):

    [0] model (0 Preetham, 1 Hosek-Wilkie, 2 single, 3 multiple scattering)
    scattering models:
    [1] sun elevation e, [2] Cycles' rotation r = 2π - ρ (wrapped), [3] angular
    diameter (< 0: no disc), [4] sun intensity, [5] earth intersection angle (the
    disc shows while the direction's elevation is above it), [6:9] bottom pixel RGB,
    [9:12] top pixel RGB, [12] W, [13] H, [14:] W x H x 3 image RGB (row 0 = v 0)
    Preetham: [1] sun θ, [2] sun φ, [3:6] zenith Y, x, y, [6:21] Perez configs Y, x, y
RGB is stored unclamped (Rec.709 from XYZ by a linear map: interpolating it then
clamping at 0 is Cycles' interpolate-XYZ-then-xyz_to_rgb_clamped).
"""
import functools
import math

import numba as nb
import numpy as np

from ._jit import INLINE
from .color import XYZ_TO_RGB

SKY_TYPES = ("PREETHAM", "HOSEK_WILKIE", "SINGLE_SCATTERING", "MULTIPLE_SCATTERING")
SKY_PREETHAM, SKY_HOSEK, SKY_SINGLE, SKY_MULTIPLE = range(4)
SKY_ALIASES = {"NISHITA": "SINGLE_SCATTERING"}     # Blender < 5.0's name (5.0 versions it so)
LUT_W, LUT_H = 512, 256              # Cycles 5.0 SkyLoader::load_metadata
HEADER = 14
MIN_SUN_SIZE = 0.0005                # SkyTextureNode::get_sun_size clamps the diameter here

DEFAULTS = {"sky_type": "MULTIPLE_SCATTERING", "sun_disc": True, "sun_size": 0.009512044489383698,
            "sun_intensity": 1.0, "sun_elevation": 0.2617993950843811, "sun_rotation": 0.0,
            "altitude": 100.0, "air_density": 1.0, "aerosol_density": 1.0, "ozone_density": 1.0,
            "sun_direction": (0.0, 0.0, 1.0), "turbidity": 2.2, "ground_albedo": 0.3}


# ---------------------------------------------------------------- sun position
def simplify_sun(elevation, rotation):
    """(e, r): Cycles' wrapped elevation in [-π/2, π/2] and kernel rotation r
    (SkyTextureNode::simplify_settings; float32 as Cycles' sockets)."""
    e = float(np.float32(elevation))
    r = float(np.float32(rotation))
    e = math.fmod(e, 2 * math.pi)
    if abs(e) >= math.pi:
        e -= math.copysign(2.0, e) * math.pi
    if e >= math.pi / 2 or e <= -math.pi / 2:
        e = math.copysign(math.pi, e) - e
        r += math.pi
    r = math.fmod(r, 2 * math.pi)
    if r < 0.0:
        r += 2 * math.pi
    return e, 2 * math.pi - r


def sun_direction(elevation, rotation):
    """(3,) unit world direction of the sun for Blender's sun_elevation / sun_rotation."""
    e, r = simplify_sun(elevation, rotation)
    return np.array([-math.cos(e) * math.sin(r), math.cos(e) * math.cos(r), math.sin(e)])


def _ray_sphere(pos, d, radius):
    """Distance along unit d from pos to the sphere of ``radius`` about the origin
    (sky_math.h ray_sphere_intersection: -1 for none); arrays broadcast, (..., 3)."""
    b = np.sum(pos * d, axis=-1)
    c = np.sum(pos * pos, axis=-1) - radius * radius
    disc = b * b - c
    sq = np.sqrt(np.maximum(disc, 0.0))
    t = np.where(disc >= b * b, -b + sq, -b - sq)
    return np.where((c > 0.0) & (b > 0.0) | (disc < 0.0), -1.0, t)


# ---------------------------------------------------------------- single scattering
# Constants of sky_single_scattering.cpp (Nishita 1993 / Blender's 2.90 sky): metres.
SS_RAYLEIGH_SCALE, SS_MIE_SCALE, SS_MIE_COEFF, SS_MIE_G = 8e3, 1.2e3, 2e-5, 0.76
SS_EARTH_R, SS_ATMOS_R, SS_STEPS = 6360e3, 6420e3, 32
SS_IRRADIANCE = np.array([  # W m^-2 nm^-1 at the top of the atmosphere, 380..780 nm step 20
    1.45756829855592995315, 1.56596305559738380175, 1.65148449067670455293, 1.71496242737209314555,
    1.75797983805020541226, 1.78256407885924539336, 1.79095108475838560302, 1.78541550133410664714,
    1.76815554864306845317, 1.74122069647250410362, 1.70647127164943679389, 1.66556087452739887134,
    1.61993437242451854274, 1.57083597368892080581, 1.51932335059305478886, 1.46628494965214395407,
    1.41245852740172450623, 1.35844961970384092709, 1.30474913844739281998, 1.25174963272610817455,
    1.19975998755420620867])
SS_RAYLEIGH = np.array([  # m^-1
    5.424820087636473e-05, 4.418549866505454e-05, 3.635151910165377e-05, 3.017929012024763e-05,
    2.526320226989157e-05, 2.130859310621843e-05, 1.809838025320633e-05, 1.547057129129042e-05,
    1.330284977336850e-05, 1.150184784075764e-05, 9.99557429990163e-06, 8.72799973630707e-06,
    7.65513700977967e-06, 6.74217203751443e-06, 5.96134125832052e-06, 5.29034598065810e-06,
    4.71115687557433e-06, 4.20910481110487e-06, 3.77218381260133e-06, 3.39051255477280e-06,
    3.05591531679811e-06])
SS_OZONE = np.array([  # m^-1
    3.25126849861e-09, 5.85395365047e-09, 1.977191155085e-08, 7.309568762914e-08,
    2.0084561514287e-07, 4.0383958096161e-07, 6.3551335912363e-07, 9.6707041180970e-07,
    1.54797400424410e-06, 2.09038647223331e-06, 2.46128056164565e-06, 2.73551299461512e-06,
    2.15125863128643e-06, 1.59051840791988e-06, 1.12356197979857e-06, 7.3527551487574e-07,
    4.6450130357806e-07, 3.3096079921048e-07, 2.2512612292678e-07, 1.4879129266490e-07,
    1.6828623364192e-07])
SS_CMF = np.array([  # CIE 1931 2° colour matching functions at the 21 wavelengths
    [0.001368, 0.000039, 0.006450001], [0.01431, 0.000396, 0.06785001], [0.13438, 0.004, 0.6456],
    [0.34828, 0.023, 1.74706], [0.2908, 0.06, 1.6692], [0.09564, 0.13902, 0.8129501],
    [0.0049, 0.323, 0.272], [0.06327, 0.71, 0.07824999], [0.2904, 0.954, 0.0203],
    [0.5945, 0.995, 0.0039], [0.9163, 0.87, 0.001650001], [1.0622, 0.631, 0.0008],
    [0.8544499, 0.381, 0.00019], [0.4479, 0.175, 0.00002], [0.1649, 0.061, 0.0],
    [0.04677, 0.017, 0.0], [0.01135916, 0.004102, 0.0], [0.002899327, 0.001047, 0.0],
    [0.0006900786, 0.0002492, 0.0], [0.0001661505, 0.00006, 0.0], [0.00004150994, 0.00001499, 0.0]])
SS_STEP_LAMBDA = 20.0
# 8-point Gauss-Laguerre nodes / weights (exp(x) folded in) on [0, 1] of a ray
SS_QN = np.array([0.006811185292, 0.03614807107, 0.09004346519, 0.1706680068, 0.2818362161,
                  0.4303406404, 0.6296271457, 0.9145252695])
SS_QW = np.array([0.01750893642, 0.04135477391, 0.06678839063, 0.09507698807, 0.1283416365,
                  0.1707430204, 0.2327233347, 0.3562490486])


def _ss_density(h):
    """(..., 3) Rayleigh, Mie, ozone density factors at height h (m)."""
    return np.stack([np.exp(-h / SS_RAYLEIGH_SCALE), np.exp(-h / SS_MIE_SCALE),
                     np.maximum(0.0, 1.0 - np.abs(h - 25000.0) / 15000.0)], axis=-1)


def _ss_atmos_exit(pos, d):
    b = 2.0 * np.sum(d * pos, axis=-1)
    c = np.sum(pos * pos, axis=-1) - SS_ATMOS_R ** 2
    return (-b + np.sqrt(np.maximum(b * b - 4.0 * c, 0.0))) / 2.0


def _ss_optical_depth(origin, d):
    """(..., 3) unscaled optical depth factors from origin along d to the top."""
    length = _ss_atmos_exit(origin, d)
    od = 0.0
    for q, w in zip(SS_QN, SS_QW):
        P = origin + (q * length)[..., None] * d
        od = od + _ss_density(np.linalg.norm(P, axis=-1) - SS_EARTH_R) * w
    return od * length[..., None]


def _ss_phase(mu):
    g2 = SS_MIE_G ** 2
    ray = 0.1875 / math.pi * (1.0 + mu * mu)
    mie = 3.0 * (1.0 - g2) * (1.0 + mu * mu) / (8.0 * math.pi * (2.0 + g2)
                                                 * (1.0 + g2 - 2.0 * SS_MIE_G * mu) ** 1.5)
    return ray, mie


def _ss_texture(sun_elevation, altitude, air, aerosol, ozone, W=LUT_W, H=LUT_H):
    """(H, W, 3) XYZ of single scattering (SKY_single_scattering_precompute_texture)."""
    altitude = min(max(altitude, 1.0), 59999.0)
    out = np.zeros((H, W, 3))
    hh, hw = H // 2, W // 2
    ys = np.arange(hh + 1, H)
    lat = math.pi / 2 * (ys / hh - 1.0) ** 2
    lon = 2 * math.pi / W * np.arange(hw) - math.pi
    cl = np.cos(lat)[:, None]
    d = np.stack([cl * np.cos(lon)[None], cl * np.sin(lon)[None],
                  np.broadcast_to(np.sin(lat)[:, None], (len(ys), hw))], axis=-1)
    cam = np.array([0.0, 0.0, SS_EARTH_R + altitude])
    sun = np.array([math.cos(sun_elevation), 0.0, math.sin(sun_elevation)])
    scale = np.array([air, aerosol, ozone])
    length = _ss_atmos_exit(cam, d)
    seg = length / SS_STEPS                                          # (R, C)
    pr, pm = _ss_phase(np.sum(d * sun, axis=-1))
    od = np.zeros(d.shape[:2] + (3,))
    spec = np.zeros(d.shape[:2] + (21,))
    coef_ext = np.stack([SS_RAYLEIGH, np.full(21, 1.11 * SS_MIE_COEFF), SS_OZONE], axis=0)  # (3, 21)
    for i in range(SS_STEPS):
        P = cam + ((i + 0.5) * seg)[..., None] * d
        dens = scale * _ss_density(np.linalg.norm(P, axis=-1) - SS_EARTH_R)
        od = od + seg[..., None] * dens
        # the Earth in the way of the sun (surface_intersection)
        blocked = False
        if sun[2] < 0:
            b = 2.0 * np.sum(sun * P, axis=-1)
            c = np.sum(P * P, axis=-1) - SS_EARTH_R ** 2
            blocked = b * b - 4.0 * c >= 0.0
        tot = od + scale * _ss_optical_depth(P, np.broadcast_to(sun, P.shape))
        att = np.exp(-(tot @ coef_ext))                               # (R, C, 21)
        sc = (pr * dens[..., 0])[..., None] * SS_RAYLEIGH + (pm * dens[..., 1] * SS_MIE_COEFF)[..., None]
        spec += np.where(np.asarray(blocked)[..., None], 0.0, att * sc * SS_IRRADIANCE * seg[..., None])
    xyz = spec @ SS_CMF * SS_STEP_LAMBDA
    out[hh + 1:, :hw] = xyz
    out[hh + 1:, hw:] = xyz[:, ::-1]
    return out


def _ss_sun(sun_elevation, diameter, altitude, air, aerosol):
    """(bottom, top) XYZ of the sun disc (SKY_single_scattering_precompute_sun)."""
    altitude = min(max(altitude, 1.0), 59999.0)
    half = diameter / 2.0
    omega = 2 * math.pi * (1.0 - math.cos(half))
    bottom, top = max(sun_elevation - half, 0.0), max(sun_elevation + half, 0.0)
    if top <= 0.0:
        return np.zeros(3), np.zeros(3)
    cam = np.array([0.0, 0.0, SS_EARTH_R + altitude])
    res = []
    for e in (bottom, top):
        d = np.array([math.cos(e), 0.0, math.sin(e)])
        od = _ss_optical_depth(cam, d)
        tr = SS_RAYLEIGH * od[0] * air + 1.11 * SS_MIE_COEFF * od[1] * aerosol
        res.append((SS_IRRADIANCE * np.exp(-tr) / omega) @ SS_CMF * SS_STEP_LAMBDA)
    return res[0], res[1]


# ---------------------------------------------------------------- multiple scattering
# Constants of sky_multiple_scattering.cpp (García Liñán 2022-2024): kilometres.
MS_EARTH_R, MS_THICK = 6371.0, 100.0
MS_ATMOS_R = MS_EARTH_R + MS_THICK
MS_G, MS_ALBEDO, MS_STEPS = 0.8, 0.3, 64
MS_TW, MS_TH = 256, 64
MS_SUN = np.array([1.679, 1.828, 1.986, 1.307])           # 630, 560, 490, 430 nm
MS_MOL_SCAT = np.array([6.605e-3, 1.067e-2, 1.842e-2, 3.156e-2])
MS_OZONE_CS = np.array([3.472e-25, 3.914e-25, 1.349e-25, 11.03e-27])
MS_OZONE_DOBSON = 334.5
MS_AER_ABS = np.array([2.8722e-24, 4.6168e-24, 7.9706e-24, 1.3578e-23])
MS_AER_SCAT = np.array([1.5908e-22, 1.7711e-22, 2.0942e-22, 2.4033e-22])
MS_AER_BASE, MS_AER_BG, MS_AER_H = 1.3681e20, 2e6, 0.73
MS_XYZ = np.array([[53.386917738564668023, 22.981337506691024754, 0.0],
                   [43.904844466369358263, 71.347795700053393866, 0.102506867965741307],
                   [1.6137278251608962005, 18.422960591455485011, 31.742921188390805758],
                   [20.762668673810577145, 2.3614213523314368527, 110.48009643252140334]])


def _ms_coefficients(h, air, aerosol, ozone):
    """(scattering, extinction) (..., 4) per km at altitude h (km)."""
    h = np.asarray(h, np.float64)[..., None]
    aer = MS_AER_BASE * (np.exp(-h / MS_AER_H) + MS_AER_BG / MS_AER_BASE) * aerosol
    lh = np.log(np.maximum(h, 1e-4))
    o3 = MS_OZONE_CS * MS_OZONE_DOBSON * 3.78547397e20 * np.exp(-(lh - 3.22261) ** 2 * 5.55555555 - lh) * ozone
    mol = MS_MOL_SCAT * np.exp(-0.07771971 * np.power(h, 1.16364243)) * air
    aer_s = MS_AER_SCAT * aer
    return mol, aer_s, MS_AER_ABS * aer + aer_s + o3 + mol


def _ms_transmittance(cos_theta, nalt, air, aerosol, ozone):
    """(..., 4) transmittance to the top of the atmosphere (get_transmittance)."""
    c, nalt = np.broadcast_arrays(np.asarray(cos_theta, np.float64), np.asarray(nalt, np.float64))
    d = np.stack([-np.sqrt(np.maximum(1.0 - c * c, 0.0)), np.zeros_like(c), c], axis=-1)
    o = np.zeros(d.shape)
    o[..., 2] = MS_EARTH_R + (MS_ATMOS_R - MS_EARTH_R) * nalt
    td = _ray_sphere(o, d, MS_ATMOS_R)
    dt = td / MS_STEPS
    acc = 0.0
    for s in range(MS_STEPS):
        x = o + ((s + 0.5) * dt)[..., None] * d
        h = np.maximum(np.linalg.norm(x, axis=-1) - MS_EARTH_R, 0.0)
        acc = acc + _ms_coefficients(h, air, aerosol, ozone)[2] * dt[..., None]
    return np.exp(-acc)


class _MSLut:
    """The transmittance LUT (256 x 64) and its bilinear lookups (precompute_lut)."""

    def __init__(self, air, aerosol, ozone):
        u = np.arange(MS_TW) / (MS_TW - 1)
        v = np.arange(MS_TH) / (MS_TH - 1)
        self.t = _ms_transmittance(u[None, :] * 2 - 1, np.broadcast_to(v[:, None], (MS_TH, MS_TW)),
                                   air, aerosol, ozone)                  # (TH, TW, 4)

    def lookup(self, cos_theta, nalt):
        x = (MS_TW - 1) * np.clip(cos_theta * 0.5 + 0.5, 0, 1)
        y = (MS_TH - 1) * np.clip(nalt, 0, 1)
        x1, y1 = x.astype(int), y.astype(int)
        x2, y2 = np.minimum(x1 + 1, MS_TW - 1), np.minimum(y1 + 1, MS_TH - 1)
        fx, fy = (x - x1)[..., None], (y - y1)[..., None]
        b = self.t[y1, x1] + fx * (self.t[y1, x2] - self.t[y1, x1])
        t = self.t[y2, x1] + fx * (self.t[y2, x2] - self.t[y2, x1])
        return b + fy * (t - b)

    def multiscattering(self, cos_theta, nalt, dist):
        omega = 2 * math.pi * (1.0 - np.sqrt(np.maximum(1.0 - (MS_EARTH_R / dist) ** 2, 0.0)))
        t_ground = self.lookup(cos_theta, np.zeros_like(cos_theta))
        t_g2s = self.lookup(np.ones_like(nalt), np.zeros_like(nalt)) / self.lookup(np.ones_like(nalt), nalt)
        l_ground = (1 / (4 * math.pi)) * omega[..., None] * (MS_ALBEDO / math.pi) * t_ground * t_g2s \
            * cos_theta[..., None]
        l_ms = 0.02 * np.array([0.217, 0.347, 0.594, 1.0]) * (1.0 / (1.0 + 5.0 * np.exp(-17.92 * cos_theta)))[..., None]
        return l_ms + l_ground


def _ms_texture(sun_elevation, altitude, air, aerosol, ozone, W=LUT_W, H=LUT_H):
    """(H, W, 3) XYZ of the multiple-scattering sky (SKY_multiple_scattering_precompute_texture)."""
    lut = _MSLut(air, aerosol, ozone)
    alt = min(max(altitude, 1.0), 99999.0) / 1000.0
    c = math.cos(math.pi / 2 - sun_elevation)
    sun = np.array([-math.sqrt(max(1 - c * c, 0.0)), 0.0, c])
    hw = W // 2
    az = 2 * math.pi * (np.arange(hw) + 0.5) / W
    ll = (np.arange(H) + 0.5) / H * 2 - 1
    el = np.copysign(ll * ll, ll) * math.pi / 2
    ce = np.cos(el)[:, None]
    d = np.stack([ce * np.cos(az)[None], ce * np.sin(az)[None],
                  np.broadcast_to(np.sin(el)[:, None], (H, hw))], axis=-1)
    o = np.array([0.0, 0.0, MS_EARTH_R + alt])
    ta, tg = _ray_sphere(o, d, MS_ATMOS_R), _ray_sphere(o, d, MS_EARTH_R)
    td = np.where(tg < 0.0, ta, tg)
    cth = np.sum(-d * sun, axis=-1)
    mol_ph = 3.0 / (16.0 * math.pi) * (1.0 + cth * cth)
    den = 1.0 + MS_G * MS_G + 2.0 * MS_G * cth
    aer_ph = (1 / (4 * math.pi)) * (1.0 - MS_G * MS_G) / (den * np.sqrt(den))
    dt = td / MS_STEPS
    L = np.zeros((H, hw, 4))
    T = np.ones((H, hw, 4))
    for i in range(MS_STEPS):
        x = o + ((i + 0.5) * dt)[..., None] * d
        dist = np.linalg.norm(x, axis=-1)
        h = np.maximum(dist - MS_EARTH_R, 0.0)
        na = h / MS_THICK
        sc = np.sum(x / dist[..., None] * sun, axis=-1)
        mol, aer_s, ext = _ms_coefficients(h, air, aerosol, ozone)
        t_sun = lut.lookup(sc, na)
        ms = lut.multiscattering(sc, na, dist)
        S = MS_SUN * (mol * (mol_ph[..., None] * t_sun + ms) + aer_s * (aer_ph[..., None] * t_sun + ms))
        st = np.exp(-dt[..., None] * ext)
        L += T * (S - S * st) / np.maximum(ext, 1e-7)
        T *= st
    xyz = L @ MS_XYZ
    out = np.empty((H, W, 3))
    out[:, :hw] = xyz
    out[:, hw:] = xyz[:, ::-1]
    return out


def _ms_sun(sun_elevation, diameter, altitude, air, aerosol, ozone):
    """(bottom, top) XYZ of the sun disc (SKY_multiple_scattering_precompute_sun)."""
    alt = min(max(altitude, 1.0), 99999.0) / 1000.0
    half = diameter / 2.0
    omega = 2 * math.pi * (1.0 - math.cos(half))
    res = []
    for e in (sun_elevation - half, sun_elevation + half):
        t = _ms_transmittance(np.array(math.cos(math.pi / 2 - e)), np.array(alt / MS_THICK),
                              air, aerosol, ozone)
        res.append((MS_SUN * t / omega) @ MS_XYZ)
    return res[0], res[1]


def earth_intersection_angle(altitude):
    """Angle (rad) below the horizon at which the Earth's surface is seen from
    ``altitude`` metres (SKY_earth_intersection_angle, 6371 km)."""
    return math.pi / 2 - math.asin(MS_EARTH_R / (MS_EARTH_R + altitude / 1000.0))


# ---------------------------------------------------------------- Preetham
def _perez(lam, theta, gamma):
    return (1.0 + lam[0] * math.exp(lam[1] / math.cos(theta))) * \
        (1.0 + lam[2] * math.exp(lam[3] * gamma) + lam[4] * math.cos(gamma) ** 2)


def _preetham(sun_dir, turbidity):
    """(θs, φs, zenith (Y, x, y), configs (3, 5)) of Preetham's model (sky_texture_precompute_preetham)."""
    d = np.asarray(sun_dir, np.float64)
    n = np.linalg.norm(d)
    d = d / n if n > 0 else np.array([0.0, 0.0, 1.0])
    theta = math.acos(min(max(d[2], -1.0), 1.0))
    phi = math.atan2(d[0], d[1])
    T = float(turbidity)
    t2, t3 = theta * theta, theta ** 3
    chi = (4.0 / 9.0 - T / 120.0) * (math.pi - 2.0 * theta)
    Y = ((4.0453 * T - 4.9710) * math.tan(chi) - 0.2155 * T + 2.4192) * 0.06
    x = (0.00166 * t3 - 0.00375 * t2 + 0.00209 * theta) * T * T + \
        (-0.02903 * t3 + 0.06377 * t2 - 0.03202 * theta + 0.00394) * T + \
        (0.11693 * t3 - 0.21196 * t2 + 0.06052 * theta + 0.25886)
    y = (0.00275 * t3 - 0.00610 * t2 + 0.00317 * theta) * T * T + \
        (-0.04214 * t3 + 0.08970 * t2 - 0.04153 * theta + 0.00516) * T + \
        (0.15346 * t3 - 0.26756 * t2 + 0.06670 * theta + 0.26688)
    cfg = np.array([[0.1787 * T - 1.4630, -0.3554 * T + 0.4275, -0.0227 * T + 5.3251,
                     0.1206 * T - 2.5771, -0.0670 * T + 0.3703],
                    [-0.0193 * T - 0.2592, -0.0665 * T + 0.0008, -0.0004 * T + 0.2125,
                     -0.0641 * T - 0.8989, -0.0033 * T + 0.0452],
                    [-0.0167 * T - 0.2608, -0.0950 * T + 0.0092, -0.0079 * T + 0.2102,
                     -0.0441 * T - 1.6537, -0.0109 * T + 0.0529]])
    zen = np.array([Y / _perez(cfg[0], 0.0, theta), x / _perez(cfg[1], 0.0, theta),
                    y / _perez(cfg[2], 0.0, theta)])
    return theta, phi, zen, cfg


# ---------------------------------------------------------------- the node's table
def _p(params, key):
    v = params.get(key, DEFAULTS[key])
    if key == "sky_type":
        v = SKY_ALIASES.get(v, v)
        if v not in SKY_TYPES:
            raise ValueError(f"sky_type {v!r}: expected one of {list(SKY_TYPES)}")
        return v
    if key == "sun_disc":
        return bool(v)
    if key == "sun_direction":
        return tuple(float(c) for c in v)
    return float(v)


def sky_table(params):
    """(N,) float64 packed table of one Sky Texture node's ``params`` (module doc)."""
    key = tuple((k, _p(params, k)) for k in sorted(DEFAULTS))
    return _sky_table(key).copy()


@functools.lru_cache(maxsize=8)
def _sky_table(key):
    p = dict(key)
    model = SKY_TYPES.index(p["sky_type"])
    if model == SKY_PREETHAM:
        th, ph, zen, cfg = _preetham(p["sun_direction"], p["turbidity"])
        return np.concatenate([[model, th, ph], zen, cfg.reshape(-1)])
    if model == SKY_HOSEK:
        return np.array([float(model)])
    e, r = simplify_sun(p["sun_elevation"], p["sun_rotation"])
    size = max(p["sun_size"], MIN_SUN_SIZE)
    args = (p["altitude"], p["air_density"], p["aerosol_density"], p["ozone_density"])
    if model == SKY_MULTIPLE:
        img = _ms_texture(e, *args)
        bottom, top = _ms_sun(e, size, *args)
    else:
        img = _ss_texture(e, *args)
        bottom, top = _ss_sun(e, size, *args[:3])
    M = XYZ_TO_RGB
    head = [model, e, r, size if p["sun_disc"] else -1.0, p["sun_intensity"],
            -earth_intersection_angle(p["altitude"])]
    return np.concatenate([head, M @ bottom, M @ top, [LUT_W, LUT_H], (img @ M.T).reshape(-1)])


def sun_of(params):
    """(direction (3,), half angle, rgb radiance at the disc centre (3,)) of a
    scattering sky's sun disc as the kernel shows it, or None (no disc / no sun
    model).  For the world's explicit sun sampling (engine/world.py)."""
    t = sky_table(params)
    if int(t[0]) < SKY_SINGLE or t[3] < 0.0:
        return None
    e, r, size = t[1], t[2], t[3]
    d = np.array([-math.cos(e) * math.sin(r), math.cos(e) * math.cos(r), math.sin(e)])
    rgb = np.maximum(0.5 * (t[6:9] + t[9:12]), 0.0) * t[4]
    return d, size / 2.0, rgb


# ---------------------------------------------------------------- kernel
@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _lut(c, o, W, H, u, v):
    """Bilinear lookup with EXTEND of the RGB image at c[o:] (Cycles' pixel centres)."""
    x = u * W - 0.5
    y = v * H - 0.5
    ix, iy = math.floor(x), math.floor(y)
    tx, ty = x - ix, y - iy
    x0, x1 = min(max(int(ix), 0), W - 1), min(max(int(ix) + 1, 0), W - 1)
    y0, y1 = min(max(int(iy), 0), H - 1), min(max(int(iy) + 1, 0), H - 1)
    out = np.empty(3)
    for k in range(3):
        a = c[o + (y0 * W + x0) * 3 + k] * (1 - tx) + c[o + (y0 * W + x1) * 3 + k] * tx
        b = c[o + (y1 * W + x0) * 3 + k] * (1 - tx) + c[o + (y1 * W + x1) * 3 + k] * tx
        out[k] = a * (1 - ty) + b * ty
    return out[0], out[1], out[2]


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _perez_nb(c, o, theta, gamma):
    return (1.0 + c[o] * math.exp(c[o + 1] / math.cos(theta))) * \
        (1.0 + c[o + 2] * math.exp(c[o + 3] * gamma) + c[o + 4] * math.cos(gamma) ** 2)


@nb.njit(cache=True, error_model="numpy")
def sky_eval(c, o, dx, dy, dz, no_sun):
    """(r, g, b) radiance of the sky table at c[o:] along direction d (need not be
    unit); ``no_sun``: leave the disc out (the importance map's bake, which samples
    the sun on its own as Cycles' sun guiding does)."""
    n = math.sqrt(dx * dx + dy * dy + dz * dz)
    if n == 0.0:
        dx, dy, dz, n = 0.0, 0.0, 1.0, 1.0
    dx, dy, dz = dx / n, dy / n, dz / n
    model = int(c[o])
    if model == 0:
        theta = math.acos(min(max(dz, -1.0), 1.0))
        phi = -math.atan2(dy, dx) + math.pi / 2
        st, sp = c[o + 1], c[o + 2]
        cg = math.sin(theta) * math.sin(st) * math.cos(sp - phi) + math.cos(theta) * math.cos(st)
        gamma = math.acos(min(max(cg, -1.0), 1.0))
        theta = min(theta, math.pi / 2 - 0.001)
        Y = c[o + 3] * _perez_nb(c, o + 6, theta, gamma)
        x = c[o + 4] * _perez_nb(c, o + 11, theta, gamma)
        y = c[o + 5] * _perez_nb(c, o + 16, theta, gamma)
        X = x / y * Y if y != 0.0 else 0.0
        Z = (1.0 - x - y) / y * Y if (y != 0.0 and Y != 0.0) else 0.0
        r = _M[0, 0] * X + _M[0, 1] * Y + _M[0, 2] * Z
        g = _M[1, 0] * X + _M[1, 1] * Y + _M[1, 2] * Z
        b = _M[2, 0] * X + _M[2, 1] * Y + _M[2, 2] * Z
        return max(r, 0.0), max(g, 0.0), max(b, 0.0)
    if model == 1:
        return 0.0, 0.0, 0.0
    e, rot, diam, inten, earth = c[o + 1], c[o + 2], c[o + 3], c[o + 4], c[o + 5]
    W, H = int(c[o + 12]), int(c[o + 13])
    img = o + HEADER
    elev = math.asin(min(max(dz, -1.0), 1.0))
    rs, gs, bs = 0.0, 0.0, 0.0
    if diam >= 0.0 and not no_sun and elev > earth and not (model == 2 and dz < 0.0):
        sx, sy, sz = -math.cos(e) * math.sin(rot), math.cos(e) * math.cos(rot), math.sin(e)
        # precise_angle: 2 atan2(|a - b|, |a + b|)
        ax, ay, az = dx - sx, dy - sy, dz - sz
        bx, by, bz = dx + sx, dy + sy, dz + sz
        ang = 2.0 * math.atan2(math.sqrt(ax * ax + ay * ay + az * az), math.sqrt(bx * bx + by * by + bz * bz))
        half = 0.5 * diam
        if ang < half:
            t = (elev - e) / diam + 0.5
            q = ang / half
            limb = 1.0 - 0.6 * (1.0 - math.sqrt(max(1.0 - q * q, 0.0)))
            rs = max(c[o + 6] + t * (c[o + 9] - c[o + 6]), 0.0) * limb * inten
            gs = max(c[o + 7] + t * (c[o + 10] - c[o + 7]), 0.0) * limb * inten
            bs = max(c[o + 8] + t * (c[o + 11] - c[o + 8]), 0.0) * limb * inten
    u = (-math.atan2(dy, dx) - math.pi / 2 + rot) / (2.0 * math.pi)
    u -= math.floor(u)
    if model == 2 and dz < 0.0:
        if dz < -0.4:
            return 0.0, 0.0, 0.0
        fade = (1.0 + dz * 2.5) ** 3
        r, g, b = _lut(c, img, W, H, u, 0.508)
        return max(r, 0.0) * fade, max(g, 0.0) * fade, max(b, 0.0) * fade
    v = math.sqrt(abs(elev) / (math.pi / 2)) * (1.0 if elev >= 0.0 else -1.0) * 0.5 + 0.5
    r, g, b = _lut(c, img, W, H, u, v)
    return rs + max(r, 0.0), gs + max(g, 0.0), bs + max(b, 0.0)


_M = np.ascontiguousarray(XYZ_TO_RGB)
