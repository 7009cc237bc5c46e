"""Colour nodes as Cycles' SVM computes them: Mix blend modes, HSV / HSL, Hue/Saturation/
Value, Bright/Contrast, Gamma, Invert, Separate / Combine Color, RGB to BW, Fresnel,
Layer Weight, and the kernel side of Color Ramp / RGB Curves / Float Curve.

Colours are scene-linear RGB (Rec.709 primaries, Blender's default scene_linear);
hue, saturation, value and lightness are in [0, 1] (hue 1 = a full turn). Scalar
numba functions in float64 (see ops_math.py on float32), matching Cycles v5.0.0:

* ``kernel/svm/color_util.h`` — svm_mix and every svm_mix_* blend,
  svm_brightness_contrast, svm_combine_color / svm_separate_color;
* ``kernel/svm/mix.h`` — where the factor and the result are clamped:
  the legacy MixRGB node (``NODE_MIX``, ``svm_node_mix``) ALWAYS clamps the factor to
  [0, 1] (svm_mix_clamped_factor) and clamps the result only with ``use_clamp``
  (a second NODE_MIX with NODE_MIX_CLAMP); the Mix node (``NODE_MIX_COLOR``) clamps
  the factor only with ``clamp_factor`` (``use_clamp``, default on) and the result
  only with ``clamp_result``; Mix Float / Mix Vector clamp the factor with
  ``clamp_factor`` and never the result. ``mix_blend`` itself clamps nothing:
  ``mix_legacy`` and ``mix_color`` are the two node behaviours;
* ``util/color.h`` — rgb_to_hsv, hsv_to_rgb, rgb_to_hsl, hsl_to_rgb;
* ``kernel/svm/hsv.h``, ``brightness.h``, ``gamma.h`` (svm_math_gamma_color in
  math_util.h), ``invert.h``, ``sepcomb_color.h``;
* ``kernel/svm/fresnel.h`` with ``kernel/closure/bsdf_util.h``
  fresnel_dielectric_cos;
* ``kernel/svm/ramp.h`` — rgb_ramp_lookup / float_ramp_lookup, svm_node_rgb_ramp,
  svm_node_curves, svm_node_curve, over tables the host bakes: ``ramp_table``
  reproduces Blender's BKE_colorband_evaluate (blenkernel/intern/colorband.cc,
  with blenkernel/intern/key.cc key_curve_position_weights and blenlib
  math_color.cc rgb_to_hsv / hsv_to_rgb / rgb_to_hsl / hsl_to_rgb) sampled as
  Blender 5.0's Cycles sync does (intern/cycles/blender/util.h colorramp_to_array,
  curvemapping_*_to_array): TABLE_SIZE = RAMP_TABLE_SIZE + 1 = 257 entries at
  x = i / 256 (measured: a Cycles render in bpy 5.0.1 of EASE, B-spline,
  cardinal and HSV ramps and of RGB Curves agrees with 257-entry tables to 1e-7
  and differs from 256 entries at i / 255 by up to 2e-2). Older Blender (the
  BL:: API sync) baked 256 entries at i / 255: ``ramp_table(size=256)`` and
  ``table_lookup(n=256)`` give that.

RGB to BW and the colour -> float link conversion (NODE_CONVERT_CF) are
``dot(rgb, rgb_to_y)`` where Cycles derives ``rgb_to_y`` from the OCIO config
(scene/shader.cpp ShaderManager::init_xyz_transforms: the Y row of the inverse
of scene_linear <- XYZ, XYZ reached through the ``aces_interchange`` role). For
Blender 5.0's config that is (0.2126390946, 0.7151691213, 0.0721927524) —
measured: a Cycles render of RGB to BW of pure R, G, B in bpy 5.0.1 gives
0.21263912, 0.71516913, 0.07219276 (float32) — not the fallback (0.2126729, 0.7151522, 0.0721750) that
Cycles uses without a config (``LUMA_FALLBACK``).
"""
import math

import numba as nb
import numpy as np

from .._jit import INLINE
from .ops_math import clampf, cmax, cmin, fmaxf, saturate

# Cycles' NodeMix (kernel/svm/types.h)
MIX_BLEND, MIX_ADD, MIX_MUL, MIX_SUB, MIX_SCREEN, MIX_DIV, MIX_DIFF = 0, 1, 2, 3, 4, 5, 6
MIX_DARK, MIX_LIGHT, MIX_OVERLAY, MIX_DODGE, MIX_BURN, MIX_HUE = 7, 8, 9, 10, 11, 12
MIX_SAT, MIX_VAL, MIX_COL, MIX_SOFT, MIX_LINEAR, MIX_EXCLUSION = 13, 14, 15, 16, 17, 18
MIX_CLAMP = 19      # NODE_MIX_CLAMP: saturate(color1); not a Blender blend type

BLEND = {
    "MIX": MIX_BLEND, "DARKEN": MIX_DARK, "MULTIPLY": MIX_MUL, "BURN": MIX_BURN,
    "LIGHTEN": MIX_LIGHT, "SCREEN": MIX_SCREEN, "DODGE": MIX_DODGE, "ADD": MIX_ADD,
    "OVERLAY": MIX_OVERLAY, "SOFT_LIGHT": MIX_SOFT, "LINEAR_LIGHT": MIX_LINEAR,
    "DIFFERENCE": MIX_DIFF, "EXCLUSION": MIX_EXCLUSION, "SUBTRACT": MIX_SUB,
    "DIVIDE": MIX_DIV, "HUE": MIX_HUE, "SATURATION": MIX_SAT, "VALUE": MIX_VAL,
    "COLOR": MIX_COL,
}

COMBSEP_RGB, COMBSEP_HSV, COMBSEP_HSL = 0, 1, 2
COMBSEP = {"RGB": COMBSEP_RGB, "HSV": COMBSEP_HSV, "HSL": COMBSEP_HSL}

LUMA = (0.2126390946, 0.7151691213, 0.0721927524)    # Blender 5.0 OCIO config (doc)
LUMA_FALLBACK = (0.2126729, 0.7151522, 0.0721750)    # Cycles without a config
_LR, _LG, _LB = LUMA

RAMP_TABLE_SIZE = 256      # Cycles' RAMP_TABLE_SIZE (kernel/types.h)
TABLE_SIZE = RAMP_TABLE_SIZE + 1     # entries Blender 5.0 bakes per ramp / curve (doc)


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _lerp(a, b, t):
    """Cycles' interp(a, b, t) = a + t (b - a)."""
    return a + t * (b - a)


# --- HSV / HSL (util/color.h) -------------------------------------------------------

@nb.njit(cache=True, error_model="numpy")
def rgb_to_hsv(r, g, b):
    """Cycles' rgb_to_hsv -> (h, s, v); h = s = 0 for greys and black."""
    cmx = fmaxf(r, fmaxf(g, b))
    cmn = cmin(r, cmin(g, b))
    cdelta = cmx - cmn
    v = cmx
    s = cdelta / cmx if cmx != 0.0 else 0.0
    h = 0.0
    if s != 0.0:
        cr = (cmx - r) / cdelta
        cg = (cmx - g) / cdelta
        cb = (cmx - b) / cdelta
        if r == cmx:
            h = cb - cg
        elif g == cmx:
            h = 2.0 + cr - cb
        else:
            h = 4.0 + cg - cr
        h /= 6.0
        if h < 0.0:
            h += 1.0
    return h, s, v


@nb.njit(cache=True, error_model="numpy")
def hsv_to_rgb(h, s, v):
    """Cycles' hsv_to_rgb (h == 1 is h == 0; a sector outside 0..4 takes (v, p, q))."""
    if s == 0.0:
        return v, v, v
    if h == 1.0:
        h = 0.0
    h *= 6.0
    i = np.floor(h)
    f = h - i
    p = v * (1.0 - s)
    q = v * (1.0 - s * f)
    t = v * (1.0 - s * (1.0 - f))
    if i == 0.0:
        return v, t, p
    if i == 1.0:
        return q, v, p
    if i == 2.0:
        return p, v, t
    if i == 3.0:
        return p, q, v
    if i == 4.0:
        return t, p, v
    return v, p, q


@nb.njit(cache=True, error_model="numpy")
def rgb_to_hsl(r, g, b):
    """Cycles' rgb_to_hsl -> (h, s, l), l capped at 1."""
    cmx = fmaxf(r, fmaxf(g, b))
    cmn = cmin(r, cmin(g, b))
    lum = cmin(1.0, (cmx + cmn) / 2.0)
    if cmx == cmn:
        return 0.0, 0.0, lum
    d = cmx - cmn
    s = d / (2.0 - cmx - cmn) if lum > 0.5 else d / (cmx + cmn)
    if cmx == r:
        h = (g - b) / d + (6.0 if g < b else 0.0)
    elif cmx == g:
        h = (b - r) / d + 2.0
    else:
        h = (r - g) / d + 4.0
    return h / 6.0, s, lum


@nb.njit(cache=True, error_model="numpy")
def hsl_to_rgb(h, s, lum):
    """Cycles' hsl_to_rgb."""
    nr = clampf(abs(h * 6.0 - 3.0) - 1.0, 0.0, 1.0)
    ng = clampf(2.0 - abs(h * 6.0 - 2.0), 0.0, 1.0)
    nb_ = clampf(2.0 - abs(h * 6.0 - 4.0), 0.0, 1.0)
    chroma = (1.0 - abs(2.0 * lum - 1.0)) * s
    return (nr - 0.5) * chroma + lum, (ng - 0.5) * chroma + lum, (nb_ - 0.5) * chroma + lum


# --- Mix ----------------------------------------------------------------------------

@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _dodge(c1, c2, t):
    if c1 == 0.0:
        return c1
    tmp = 1.0 - t * c2
    if tmp <= 0.0:
        return 1.0
    tmp = c1 / tmp
    return 1.0 if tmp > 1.0 else tmp


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _burn(c1, c2, t):
    tmp = (1.0 - t) + t * c2
    if tmp <= 0.0:
        return 0.0
    tmp = 1.0 - (1.0 - c1) / tmp
    if tmp < 0.0:
        return 0.0
    return 1.0 if tmp > 1.0 else tmp


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _overlay(c1, c2, t):
    tm = 1.0 - t
    if c1 < 0.5:
        return c1 * (tm + 2.0 * t * c2)
    return 1.0 - (tm + 2.0 * t * (1.0 - c2)) * (1.0 - c1)


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _div(c1, c2, t):
    return (1.0 - t) * c1 + t * c1 / c2 if c2 != 0.0 else c1


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _soft(c1, c2, t):
    scr = 1.0 - (1.0 - c2) * (1.0 - c1)
    return (1.0 - t) * c1 + t * ((1.0 - c1) * c2 * c1 + c1 * scr)


@nb.njit(cache=True, error_model="numpy")
def mix_blend(blend, t, r1, g1, b1, r2, g2, b2):
    """Cycles' svm_mix(blend, t, color1, color2) -> (r, g, b); ``t`` used as given."""
    if blend == MIX_BLEND:
        return _lerp(r1, r2, t), _lerp(g1, g2, t), _lerp(b1, b2, t)
    if blend == MIX_ADD:
        return _lerp(r1, r1 + r2, t), _lerp(g1, g1 + g2, t), _lerp(b1, b1 + b2, t)
    if blend == MIX_MUL:
        return _lerp(r1, r1 * r2, t), _lerp(g1, g1 * g2, t), _lerp(b1, b1 * b2, t)
    if blend == MIX_SUB:
        return _lerp(r1, r1 - r2, t), _lerp(g1, g1 - g2, t), _lerp(b1, b1 - b2, t)
    if blend == MIX_SCREEN:
        tm = 1.0 - t
        return (1.0 - (tm + t * (1.0 - r2)) * (1.0 - r1),
                1.0 - (tm + t * (1.0 - g2)) * (1.0 - g1),
                1.0 - (tm + t * (1.0 - b2)) * (1.0 - b1))
    if blend == MIX_DIV:
        return _div(r1, r2, t), _div(g1, g2, t), _div(b1, b2, t)
    if blend == MIX_DIFF:
        return _lerp(r1, abs(r1 - r2), t), _lerp(g1, abs(g1 - g2), t), _lerp(b1, abs(b1 - b2), t)
    if blend == MIX_EXCLUSION:
        return (cmax(_lerp(r1, r1 + r2 - 2.0 * r1 * r2, t), 0.0),
                cmax(_lerp(g1, g1 + g2 - 2.0 * g1 * g2, t), 0.0),
                cmax(_lerp(b1, b1 + b2 - 2.0 * b1 * b2, t), 0.0))
    if blend == MIX_DARK:
        return _lerp(r1, cmin(r1, r2), t), _lerp(g1, cmin(g1, g2), t), _lerp(b1, cmin(b1, b2), t)
    if blend == MIX_LIGHT:
        return _lerp(r1, cmax(r1, r2), t), _lerp(g1, cmax(g1, g2), t), _lerp(b1, cmax(b1, b2), t)
    if blend == MIX_DODGE:
        return _dodge(r1, r2, t), _dodge(g1, g2, t), _dodge(b1, b2, t)
    if blend == MIX_BURN:
        return _burn(r1, r2, t), _burn(g1, g2, t), _burn(b1, b2, t)
    if blend == MIX_OVERLAY:
        return _overlay(r1, r2, t), _overlay(g1, g2, t), _overlay(b1, b2, t)
    if blend == MIX_SOFT:
        return _soft(r1, r2, t), _soft(g1, g2, t), _soft(b1, b2, t)
    if blend == MIX_LINEAR:
        return r1 + t * (2.0 * r2 - 1.0), g1 + t * (2.0 * g2 - 1.0), b1 + t * (2.0 * b2 - 1.0)
    if blend == MIX_HUE or blend == MIX_COL:
        h2, s2, v2 = rgb_to_hsv(r2, g2, b2)
        if s2 == 0.0:
            return r1, g1, b1
        h, s, v = rgb_to_hsv(r1, g1, b1)
        if blend == MIX_COL:
            s = s2
        x, y, z = hsv_to_rgb(h2, s, v)
        return _lerp(r1, x, t), _lerp(g1, y, t), _lerp(b1, z, t)
    if blend == MIX_SAT:
        h, s, v = rgb_to_hsv(r1, g1, b1)
        if s == 0.0:
            return r1, g1, b1
        h2, s2, v2 = rgb_to_hsv(r2, g2, b2)
        return hsv_to_rgb(h, (1.0 - t) * s + t * s2, v)
    if blend == MIX_VAL:
        h, s, v = rgb_to_hsv(r1, g1, b1)
        h2, s2, v2 = rgb_to_hsv(r2, g2, b2)
        return hsv_to_rgb(h, s, (1.0 - t) * v + t * v2)
    if blend == MIX_CLAMP:
        return saturate(r1), saturate(g1), saturate(b1)
    return 0.0, 0.0, 0.0


@nb.njit(cache=True, error_model="numpy")
def mix_legacy(blend, fac, r1, g1, b1, r2, g2, b2, use_clamp):
    """The legacy MixRGB node (svm_node_mix): factor always clamped, result with use_clamp."""
    r, g, b = mix_blend(blend, saturate(fac), r1, g1, b1, r2, g2, b2)
    if use_clamp:
        return saturate(r), saturate(g), saturate(b)
    return r, g, b


@nb.njit(cache=True, error_model="numpy")
def mix_color(blend, fac, r1, g1, b1, r2, g2, b2, clamp_factor, clamp_result):
    """The Mix node in Color mode (svm_node_mix_color)."""
    t = saturate(fac) if clamp_factor else fac
    r, g, b = mix_blend(blend, t, r1, g1, b1, r2, g2, b2)
    if clamp_result:
        return saturate(r), saturate(g), saturate(b)
    return r, g, b


@nb.njit(cache=True, error_model="numpy")
def mix_float(fac, a, b, clamp_factor):
    """The Mix node in Float mode (svm_node_mix_float): a (1 - t) + b t."""
    t = saturate(fac) if clamp_factor else fac
    return a * (1.0 - t) + b * t


@nb.njit(cache=True, error_model="numpy")
def mix_vector(fx, fy, fz, ax, ay, az, bx, by, bz, clamp_factor):
    """The Mix node in Vector mode: uniform factor (fx = fy = fz, svm_node_mix_vector)
    or non-uniform (svm_node_mix_vector_non_uniform); a (1 - t) + b t per component."""
    if clamp_factor:
        fx, fy, fz = saturate(fx), saturate(fy), saturate(fz)
    return (ax * (1.0 - fx) + bx * fx, ay * (1.0 - fy) + by * fy, az * (1.0 - fz) + bz * fz)


# --- Hue/Saturation/Value, Bright/Contrast, Gamma, Invert, Separate/Combine ----------

@nb.njit(cache=True, error_model="numpy")
def hsv_adjust(hue, sat, val, fac, r, g, b):
    """The Hue/Saturation/Value node (svm_node_hsv): hue 0.5 is no shift."""
    h, s, v = rgb_to_hsv(r, g, b)
    h = h + hue + 0.5
    h = h - np.floor(h)
    s = saturate(s * sat)
    v *= val
    x, y, z = hsv_to_rgb(h, s, v)
    x = fac * x + (1.0 - fac) * r
    y = fac * y + (1.0 - fac) * g
    z = fac * z + (1.0 - fac) * b
    return cmax(x, 0.0), cmax(y, 0.0), cmax(z, 0.0)


@nb.njit(cache=True, error_model="numpy")
def bright_contrast(r, g, b, bright, contrast):
    """svm_brightness_contrast: max((1 + contrast) c + bright - contrast / 2, 0)."""
    a = 1.0 + contrast
    o = bright - contrast * 0.5
    return cmax(a * r + o, 0.0), cmax(a * g + o, 0.0), cmax(a * b + o, 0.0)


@nb.njit(cache=True, error_model="numpy")
def gamma_node(r, g, b, gamma):
    """svm_math_gamma_color: c^gamma for c > 0 (others unchanged); gamma 0 gives white."""
    if gamma == 0.0:
        return 1.0, 1.0, 1.0
    if r > 0.0:
        r = r ** gamma
    if g > 0.0:
        g = g ** gamma
    if b > 0.0:
        b = b ** gamma
    return r, g, b


@nb.njit(cache=True, error_model="numpy")
def invert_node(fac, r, g, b):
    """svm_node_invert: fac (1 - c) + (1 - fac) c."""
    return (fac * (1.0 - r) + (1.0 - fac) * r, fac * (1.0 - g) + (1.0 - fac) * g,
            fac * (1.0 - b) + (1.0 - fac) * b)


@nb.njit(cache=True, error_model="numpy")
def separate_color(mode, r, g, b):
    """Separate Color: RGB -> (r, g, b), (h, s, v) or (h, s, l) by COMBSEP id."""
    if mode == COMBSEP_HSV:
        return rgb_to_hsv(r, g, b)
    if mode == COMBSEP_HSL:
        return rgb_to_hsl(r, g, b)
    return r, g, b


@nb.njit(cache=True, error_model="numpy")
def combine_color(mode, x, y, z):
    """Combine Color: (r, g, b), (h, s, v) or (h, s, l) -> RGB by COMBSEP id."""
    if mode == COMBSEP_HSV:
        return hsv_to_rgb(x, y, z)
    if mode == COMBSEP_HSL:
        return hsl_to_rgb(x, y, z)
    return x, y, z


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def rgb_to_bw(r, g, b):
    """RGB to BW node: Cycles' linear_rgb_to_gray with Blender 5.0's rgb_to_y (LUMA)."""
    return _LR * r + _LG * g + _LB * b


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def rgb_to_float_luminance(r, g, b):
    """A colour output linked to a float input (NODE_CONVERT_CF): the same luminance."""
    return _LR * r + _LG * g + _LB * b


# --- Fresnel and Layer Weight (kernel/svm/fresnel.h) --------------------------------

@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def fresnel_dielectric_cos(cosi, eta):
    """Unpolarised dielectric Fresnel reflectance for cos(incidence) and relative IOR
    eta (kernel/closure/bsdf_util.h); 1 on total internal reflection."""
    c = abs(cosi)
    g = eta * eta - 1.0 + c * c
    if g > 0.0:
        g = math.sqrt(g)
        a = (g - c) / (g + c)
        b = (c * (g + c) - 1.0) / (c * (g - c) + 1.0)
        return 0.5 * a * a * (1.0 + b * b)
    return 1.0


@nb.njit(cache=True, error_model="numpy")
def fresnel(ior, cos_i, backfacing):
    """The Fresnel node: cos_i = dot(I, N) with I towards the viewer and N the (bump-
    mapped) Normal input; on a back face the IOR is inverted."""
    eta = fmaxf(ior, 1e-5)
    if backfacing:
        eta = 1.0 / eta
    return fresnel_dielectric_cos(cos_i, eta)


@nb.njit(cache=True, error_model="numpy")
def layer_weight(blend, cos_i, backfacing):
    """The Layer Weight node -> (Fresnel, Facing), cos_i as for ``fresnel``.

    Fresnel: eta = max(1 - blend, 1e-5), inverted on front faces (1 / eta there).
    Facing: 1 - |cos_i|^e with e = 2 blend below 0.5, 0.5 / (1 - blend) above (blend
    clamped to [0, 1 - 1e-5]); e = 1 at blend 0.5.
    """
    eta = fmaxf(1.0 - blend, 1e-5)
    if not backfacing:
        eta = 1.0 / eta
    fres = fresnel_dielectric_cos(cos_i, eta)
    f = abs(cos_i)
    if blend != 0.5:
        bl = clampf(blend, 0.0, 1.0 - 1e-5)
        bl = 2.0 * bl if bl < 0.5 else 0.5 / (1.0 - bl)
        f = f ** bl
    return fres, 1.0 - f


# --- Ramp / curve tables (kernel/svm/ramp.h) ----------------------------------------

@nb.njit(cache=True, error_model="numpy")
def table_lookup(consts, off, n, f, interpolate, extrapolate):
    """Cycles' rgb_ramp_lookup over ``n`` RGBA float32 entries at consts[off:off + 4n]
    -> (r, g, b, a). f in [0, 1] spans the table; outside it the end entry, or with
    ``extrapolate`` the straight line through the last two entries."""
    if extrapolate and (f < 0.0 or f > 1.0):
        if f < 0.0:
            i0 = off
            i1 = off + 4
            f = -f
        else:
            i0 = off + 4 * (n - 1)
            i1 = off + 4 * (n - 2)
            f = f - 1.0
        k = f * (n - 1)
        r0 = np.float64(consts[i0])
        g0 = np.float64(consts[i0 + 1])
        b0 = np.float64(consts[i0 + 2])
        a0 = np.float64(consts[i0 + 3])
        return (r0 + (r0 - consts[i1]) * k, g0 + (g0 - consts[i1 + 1]) * k,
                b0 + (b0 - consts[i1 + 2]) * k, a0 + (a0 - consts[i1 + 3]) * k)
    f = saturate(f) * (n - 1)
    fi = np.floor(f)                     # f >= 0: C's (int) truncation
    i = 0 if not fi > 0.0 else (n - 1 if fi > n - 1 else int(fi))
    t = f - i
    j = off + 4 * i
    r = np.float64(consts[j])
    g = np.float64(consts[j + 1])
    b = np.float64(consts[j + 2])
    a = np.float64(consts[j + 3])
    if interpolate and t > 0.0:
        r = (1.0 - t) * r + t * consts[j + 4]
        g = (1.0 - t) * g + t * consts[j + 5]
        b = (1.0 - t) * b + t * consts[j + 6]
        a = (1.0 - t) * a + t * consts[j + 7]
    return r, g, b, a


@nb.njit(cache=True, error_model="numpy")
def ramp_lookup(consts, off, t, interpolate):
    """Color Ramp (svm_node_rgb_ramp) -> (r, g, b, alpha) from its TABLE_SIZE-entry
    table (``ramp_table``). Cycles' Blender sync sets interpolate = (interpolation !=
    'CONSTANT') from the interpolation alone: a CONSTANT ramp in HSV / HSL colour mode
    has a linearly blended table (Blender ignores the interpolation there) read with
    nearest-lower lookups."""
    return table_lookup(consts, off, TABLE_SIZE, t, interpolate, False)


@nb.njit(cache=True, error_model="numpy")
def curve_lookup(consts, off, t, extrapolate):
    """A TABLE_SIZE-entry curve table lookup (always interpolated) -> (r, g, b, a)."""
    return table_lookup(consts, off, TABLE_SIZE, t, True, extrapolate)


@nb.njit(cache=True, error_model="numpy")
def rgb_curves(consts, off, fac, r, g, b, min_x, max_x, extrapolate):
    """RGB Curves / Vector Curves (svm_node_curves): each channel looked up at
    (c - min_x) / (max_x - min_x) in its own table column, then mixed by fac."""
    rng = max_x - min_x
    x = curve_lookup(consts, off, (r - min_x) / rng, extrapolate)[0]
    y = curve_lookup(consts, off, (g - min_x) / rng, extrapolate)[1]
    z = curve_lookup(consts, off, (b - min_x) / rng, extrapolate)[2]
    return (1.0 - fac) * r + fac * x, (1.0 - fac) * g + fac * y, (1.0 - fac) * b + fac * z


@nb.njit(cache=True, error_model="numpy")
def float_curve(consts, off, fac, v, min_x, max_x, extrapolate):
    """Float Curve (svm_node_curve): column 0 of the table at (v - min_x) / (max_x - min_x)."""
    c = curve_lookup(consts, off, (v - min_x) / (max_x - min_x), extrapolate)[0]
    return (1.0 - fac) * v + fac * c


# --- Host side: baking a Color Ramp (Blender's BKE_colorband_evaluate) --------------

# DNA_texture_types.h COLBAND_INTERP_*, COLBAND_BLEND_*, COLBAND_HUE_*
RAMP_INTERP = {"LINEAR": 0, "EASE": 1, "B_SPLINE": 2, "CARDINAL": 3, "CONSTANT": 4}
RAMP_COLOR_MODE = {"RGB": 0, "HSV": 1, "HSL": 2}
RAMP_HUE_INTERP = {"NEAR": 0, "FAR": 1, "CW": 2, "CCW": 3}
_LINEAR, _EASE, _BSPLINE, _CARDINAL, _CONSTANT = 0, 1, 2, 3, 4


def _bli_rgb_to_hsv(r, g, b):
    """blenlib math_color.cc rgb_to_hsv (not Cycles' version)."""
    k = 0.0
    if g < b:
        g, b = b, g
        k = -1.0
    min_gb = b
    if r < g:
        r, g = g, r
        k = -2.0 / 6.0 - k
        min_gb = min(g, b)
    chroma = r - min_gb
    return abs(k + (g - b) / (6.0 * chroma + 1e-20)), chroma / (r + 1e-20), r


def _bli_hsv_to_rgb(h, s, v):
    nr = min(max(abs(h * 6.0 - 3.0) - 1.0, 0.0), 1.0)
    ng = min(max(2.0 - abs(h * 6.0 - 2.0), 0.0), 1.0)
    nb_ = min(max(2.0 - abs(h * 6.0 - 4.0), 0.0), 1.0)
    return ((nr - 1.0) * s + 1.0) * v, ((ng - 1.0) * s + 1.0) * v, ((nb_ - 1.0) * s + 1.0) * v


def _bli_rgb_to_hsl(r, g, b):
    """blenlib rgb_to_hsl (the formula Cycles copied)."""
    cmx, cmn = max(r, g, b), min(r, g, b)
    lum = min(1.0, (cmx + cmn) / 2.0)
    if cmx == cmn:
        return 0.0, 0.0, lum
    d = cmx - cmn
    s = d / (2.0 - cmx - cmn) if lum > 0.5 else d / (cmx + cmn)
    if cmx == r:
        h = (g - b) / d + (6.0 if g < b else 0.0)
    elif cmx == g:
        h = (b - r) / d + 2.0
    else:
        h = (r - g) / d + 4.0
    return h / 6.0, s, lum


def _bli_hsl_to_rgb(h, s, lum):
    nr = min(max(abs(h * 6.0 - 3.0) - 1.0, 0.0), 1.0)
    ng = min(max(2.0 - abs(h * 6.0 - 2.0), 0.0), 1.0)
    nb_ = min(max(2.0 - abs(h * 6.0 - 4.0), 0.0), 1.0)
    chroma = (1.0 - abs(2.0 * lum - 1.0)) * s
    return (nr - 0.5) * chroma + lum, (ng - 0.5) * chroma + lum, (nb_ - 0.5) * chroma + lum


def _hue_interp(mode, mfac, fac, h1, h2):
    """colorband.cc colorband_hue_interp: h1 from the stop right of the sample."""
    h1 = h1 if h1 < 1.0 else h1 - 1.0
    h2 = h2 if h2 < 1.0 else h2 - 1.0
    way = 0
    if mode == 0:        # NEAR
        way = 1 if (h1 < h2 and h2 - h1 > 0.5) else (2 if (h1 > h2 and h2 - h1 < -0.5) else 0)
    elif mode == 1:      # FAR
        if h1 == h2 or (h1 < h2 and h2 - h1 < 0.5):
            way = 1
        elif h1 > h2 and h2 - h1 > -0.5:
            way = 2
    elif mode == 2:      # CW
        way = 1 if h1 < h2 else 0
    elif mode == 3:      # CCW
        way = 2 if h1 > h2 else 0
    if way == 1:
        h = mfac * (h1 + 1.0) + fac * h2
    elif way == 2:
        h = mfac * h1 + fac * (h2 + 1.0)
    else:
        return mfac * h1 + fac * h2
    return h if h < 1.0 else h - 1.0


def key_curve_position_weights(t, cardinal):
    """key.cc key_curve_position_weights for KEY_CARDINAL / KEY_BSPLINE (Blender's float
    literals): weights of the stops (next-right, right, left, next-left)."""
    t2 = t * t
    t3 = t2 * t
    if cardinal:
        fc = 0.71
        return (-fc * t3 + 2.0 * fc * t2 - fc * t, (2.0 - fc) * t3 + (fc - 3.0) * t2 + 1.0,
                (fc - 2.0) * t3 + (3.0 - 2.0 * fc) * t2 + fc * t, fc * t3 - fc * t2)
    return (-0.16666666 * t3 + 0.5 * t2 - 0.5 * t + 0.16666666, 0.5 * t3 - t2 + 0.66666666,
            -0.5 * t3 + 0.5 * t2 + 0.5 * t + 0.16666666, 0.16666666 * t3)


def colorband_evaluate(stops, ipotype, color_mode, hue_mode, x):
    """BKE_colorband_evaluate at ``x`` -> [r, g, b, a]; ``stops`` sorted (pos, r, g, b, a)
    tuples, the mode arguments RAMP_* ids. HSV / HSL modes always blend linearly."""
    tot = len(stops)
    ipo = ipotype if color_mode == 0 else _LINEAR
    step = ipo in (_LINEAR, _EASE, _CONSTANT)
    if tot == 1 or (x <= stops[0][0] and step):
        return list(stops[0][1:])
    a = next((k for k in range(tot) if stops[k][0] > x), tot)
    if a == tot:
        left, right = stops[-1], (1.0,) + tuple(stops[-1][1:])
    elif a == 0:
        left, right = (0.0,) + tuple(stops[0][1:]), stops[0]
    else:
        left, right = stops[a - 1], stops[a]
    if (a == tot and step) or ipo == _CONSTANT:
        return list(left[1:])
    if left[0] != right[0]:
        fac = (x - right[0]) / (left[0] - right[0])     # the left stop's weight
    else:
        fac = 0.0 if a != tot else 1.0
    if ipo in (_BSPLINE, _CARDINAL):
        nxt = right if a >= tot - 1 else stops[a + 1]
        prv = left if a < 2 else stops[a - 2]
        w0, w1, w2, w3 = key_curve_position_weights(min(max(fac, 0.0), 1.0), ipo == _CARDINAL)
        return [min(max(w3 * prv[c] + w2 * left[c] + w1 * right[c] + w0 * nxt[c], 0.0), 1.0)
                for c in range(1, 5)]
    if ipo == _EASE:
        fac2 = fac * fac
        fac = 3.0 * fac2 - 2.0 * fac2 * fac
    mfac = 1.0 - fac
    alpha = mfac * right[4] + fac * left[4]
    if color_mode == 0:
        return [mfac * right[c] + fac * left[c] for c in range(1, 4)] + [alpha]
    if color_mode == 1:
        to_h, from_h = _bli_rgb_to_hsv, _bli_hsv_to_rgb
    else:
        to_h, from_h = _bli_rgb_to_hsl, _bli_hsl_to_rgb
    c1 = to_h(*right[1:4])
    c2 = to_h(*left[1:4])
    h = _hue_interp(hue_mode, mfac, fac, c1[0], c2[0])
    return list(from_h(h, mfac * c1[1] + fac * c2[1], mfac * c1[2] + fac * c2[2])) + [alpha]


def _enum(value, table, what):
    if isinstance(value, str):
        if value not in table:
            raise ValueError(f"{what} {value!r}: expected one of {sorted(table)}")
        return table[value]
    return int(value)


def ramp_table(elements, interpolation="LINEAR", color_mode="RGB", hue_interpolation="NEAR",
               size=TABLE_SIZE):
    """Bake a Color Ramp as Cycles does -> (size, 4) float32 RGBA.

    ``elements``: [[pos, r, g, b, a], ...] (bpy ColorRamp.elements: position, color);
    enum arguments as Blender spells them (or the RAMP_* ids). Values are rounded to
    float32 as Blender stores them; stops are sorted by position (stable), as Blender
    keeps them. Entry i is the ramp at float32(i) / float32(size - 1) (i / 256 for
    the default TABLE_SIZE, as Blender 5.0). Computed in
    float64 and rounded: within about one float32 ulp of Blender's own evaluation.
    Store ``ramp_table(...).ravel()`` in the evaluator's consts at the node's offset.
    """
    ipo = _enum(interpolation, RAMP_INTERP, "interpolation")
    mode = _enum(color_mode, RAMP_COLOR_MODE, "color_mode")
    hue = _enum(hue_interpolation, RAMP_HUE_INTERP, "hue_interpolation")
    stops = [tuple(float(v) for v in np.asarray(e, np.float32)) for e in elements]
    if not stops or any(len(st) != 5 for st in stops):
        raise ValueError("elements: expected one or more [pos, r, g, b, a]")
    stops.sort(key=lambda st: st[0])
    xs = np.arange(size, dtype=np.float32) / np.float32(size - 1)
    out = np.empty((size, 4), np.float32)
    for i, x in enumerate(xs):
        out[i] = colorband_evaluate(stops, ipo, mode, hue, float(x))
    return out


def pack_table(samples, size=TABLE_SIZE):
    """Curve samples -> the (size, 4) float32 layout the lookups read: (size,) floats
    fill all four columns (Cycles' make_float4(float)), (size, 3) colours get alpha 1
    (make_float4(float3)), (size, 4) is copied.

    What Blender 5.0's sync bakes (intern/cycles/blender/util.h), x_i = min_x +
    i / (size - 1) (max_x - min_x), min_x / max_x = the smallest first / largest last
    point x over the curves used (curvemapping_minmax; also the node's min_x, max_x):
    RGB Curves (R(C(x_i)), G(C(x_i)), B(C(x_i))) with C = mapping.curves[3]; Vector
    Curves (X(x_i), Y(x_i), Z(x_i)) from curves 0..2; Float Curve curve 0 at x_i.
    The node's extrapolate flag is mapping.extend == 'EXTRAPOLATED'.
    """
    a = np.asarray(samples, np.float64)
    if a.ndim == 1:
        a = np.repeat(a[:, None], 4, axis=1)
    elif a.ndim == 2 and a.shape[1] == 3:
        a = np.concatenate([a, np.ones((a.shape[0], 1))], axis=1)
    if a.ndim != 2 or a.shape != (size, 4):
        raise ValueError(f"samples: expected ({size},), ({size}, 3) or ({size}, 4), got {np.shape(samples)}")
    return a.astype(np.float32)
