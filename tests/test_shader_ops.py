"""engine.shader.ops_math / ops_color against Cycles' formulas.

Every Math, Vector Math and Mix blend op is compared with an independent numpy
implementation of Cycles' formulas (kernel/svm/math_util.h, util/math_base.h,
kernel/svm/color_util.h, util/color.h), written here in array form and evaluated
twice: in float64 (agreement to rounding) and in float32 (Cycles' own precision:
agreement to ~1e-6). The grids are dyadic (exact in float32) and include 0,
negatives, values > 1, division by zero, logarithms of negatives and negative
bases with fractional exponents. Colour conversions are checked against
colour-science, Color Ramp tables against closed forms and against Blender's own
ColorRamp.evaluate, and, last, every op against Cycles itself: one CPU render in
bpy 5.0.1 whose pixels are node outputs (bpy tests run in a subprocess and skip
without bpy).
"""
import importlib.util
import json
import math
import subprocess
import sys

import numpy as np
import pytest

from engine.shader import ops_color as C
from engine.shader import ops_math as M

colour = pytest.importorskip("colour")

F32 = np.float32
GRID = np.array([-4.0, -2.5, -1.0, -0.75, -0.5, -0.125, 0.0, 0.125, 0.5, 0.75, 1.0, 1.5, 2.0, 3.25])
GRID_C = np.array([-1.0, 0.0, 0.25, 0.5, 2.0])


# ------------------------------------------------------------- numpy references

def ref_math(name, a, b, c, dt):
    """Cycles' svm_math in numpy, computed in dtype ``dt``."""
    a, b, c = (np.asarray(x, dt) for x in np.broadcast_arrays(a, b, c))
    one, zero = dt(1), dt(0)
    nz = np.where(b != 0, b, one)
    if name == "ADD":
        return a + b
    if name == "SUBTRACT":
        return a - b
    if name == "MULTIPLY":
        return a * b
    if name == "DIVIDE":
        return np.where(b != 0, a / nz, zero)
    if name == "MULTIPLY_ADD":
        return a * b + c
    if name == "POWER":
        frac_of_neg = (a < 0) & (b != np.trunc(b))
        safe_a = np.where(frac_of_neg | (a == 0), one, a)
        p = np.power(safe_a, b)
        return np.where(frac_of_neg, zero, np.where(b == 0, one, np.where(a == 0, zero, p)))
    if name == "LOGARITHM":
        ok = (a > 0) & (b > 0)
        la = np.log(np.where(ok, a, one))
        lb = np.log(np.where(ok, b, one + one))
        return np.where(ok & (lb != 0), la / np.where(lb != 0, lb, one), zero)
    if name == "SQRT":
        return np.sqrt(np.where(a > 0, a, zero))
    if name == "INVERSE_SQRT":
        return np.where(a > 0, one / np.sqrt(np.where(a > 0, a, one)), zero)
    if name == "ABSOLUTE":
        return np.abs(a)
    if name == "EXPONENT":
        return np.exp(a)
    if name == "MINIMUM":
        return np.fmin(a, b)
    if name == "MAXIMUM":
        return np.fmax(a, b)
    if name == "LESS_THAN":
        return (a < b).astype(dt)
    if name == "GREATER_THAN":
        return (a > b).astype(dt)
    if name == "SIGN":
        return np.where(a == 0, zero, np.where(a < 0, -one, one))
    if name == "COMPARE":
        return ((a == b) | (np.abs(a - b) <= np.fmax(c, np.finfo(np.float32).eps))).astype(dt)
    if name in ("SMOOTH_MIN", "SMOOTH_MAX"):
        s = one if name == "SMOOTH_MIN" else -one
        x, y = s * a, s * b
        h = np.fmax(c - np.abs(x - y), zero) / np.where(c != 0, c, one)
        r = np.where(c != 0, np.fmin(x, y) - h * h * h * c * dt(1.0 / 6.0), np.fmin(x, y))
        return s * r
    if name == "ROUND":
        return np.floor(a + dt(0.5))
    if name == "FLOOR":
        return np.floor(a)
    if name == "CEIL":
        return np.ceil(a)
    if name == "TRUNC":
        return np.where(a >= 0, np.floor(a), np.ceil(a))
    if name == "FRACT":
        return a - np.floor(a)
    if name == "MODULO":
        return np.where(b != 0, np.fmod(a, nz), zero)
    if name == "FLOORED_MODULO":
        return np.where(b != 0, a - np.floor(a / nz) * b, zero)
    if name == "WRAP":
        r = b - c
        return np.where(r != 0, a - r * np.floor((a - c) / np.where(r != 0, r, one)), c)
    if name == "SNAP":
        return np.floor(np.where(b != 0, a / nz, zero)) * b
    if name == "PINGPONG":
        q = (a - b) / (nz * 2)
        return np.where(b != 0, np.abs((q - np.floor(q)) * b * 2 - b), zero)
    if name in ("SINE", "COSINE", "TANGENT", "SINH", "COSH", "TANH"):
        return {"SINE": np.sin, "COSINE": np.cos, "TANGENT": np.tan,
                "SINH": np.sinh, "COSH": np.cosh, "TANH": np.tanh}[name](a)
    if name == "ARCSINE":
        return np.arcsin(np.clip(a, -1, 1))
    if name == "ARCCOSINE":
        return np.arccos(np.clip(a, -1, 1))
    if name == "ARCTANGENT":
        return np.arctan(a)
    if name == "ARCTAN2":
        return np.where((a == 0) & (b == 0), zero, np.arctan2(a, b))
    if name == "RADIANS":
        return a * dt(math.pi / 180)
    if name == "DEGREES":
        return a * dt(180 / math.pi)
    raise KeyError(name)


def _dot(a, b):
    return (a * b).sum(-1)


def _nrm(a):
    n = np.sqrt(_dot(a, a))[..., None]
    return np.where(n != 0, a / np.where(n != 0, n, 1), a)


def ref_vector(name, a, b, c, s):
    """Cycles' svm_vector_math in numpy (float64): (vector (N, 3), value (N,))."""
    z3, z1 = np.zeros_like(a), np.zeros(a.shape[0])
    nzb = np.where(b != 0, b, 1.0)
    unary = {"FLOOR": np.floor, "CEIL": np.ceil, "ABSOLUTE": np.abs, "SINE": np.sin,
             "COSINE": np.cos, "TANGENT": np.tan, "FRACTION": lambda x: x - np.floor(x),
             "SIGN": lambda x: np.where(x == 0, 0.0, np.where(x < 0, -1.0, 1.0))}
    if name in unary:
        return unary[name](a), z1
    if name in ("DOT_PRODUCT", "DISTANCE", "LENGTH"):
        v = {"DOT_PRODUCT": _dot(a, b), "DISTANCE": np.sqrt(_dot(a - b, a - b)),
             "LENGTH": np.sqrt(_dot(a, a))}[name]
        return z3, v
    if name == "ADD":
        r = a + b
    elif name == "SUBTRACT":
        r = a - b
    elif name == "MULTIPLY":
        r = a * b
    elif name == "DIVIDE":
        r = np.where(b != 0, a / nzb, 0.0)
    elif name == "MULTIPLY_ADD":
        r = a * b + c
    elif name == "CROSS_PRODUCT":
        r = np.cross(a, b)
    elif name == "PROJECT":
        lsq = _dot(b, b)[:, None]
        r = np.where(lsq != 0, _dot(a, b)[:, None] / np.where(lsq != 0, lsq, 1) * b, 0.0)
    elif name == "REFLECT":
        n = _nrm(b)
        r = a - 2 * n * _dot(a, n)[:, None]
    elif name == "REFRACT":
        n = _nrm(b)
        d = _dot(n, a)[:, None]
        k = 1 - s * s * (1 - d * d)
        r = np.where(k < 0, 0.0, s * a - (s * d + np.sqrt(np.maximum(k, 0))) * n)
    elif name == "FACEFORWARD":
        r = np.where(_dot(c, b)[:, None] < 0, a, -a)
    elif name == "SCALE":
        r = a * s
    elif name == "NORMALIZE":
        r = _nrm(a)
    elif name == "SNAP":
        r = np.floor(np.where(b != 0, a / nzb, 0.0)) * b
    elif name == "MODULO":
        r = np.where(b != 0, np.fmod(a, nzb), 0.0)
    elif name == "WRAP":
        rng = b - c
        r = np.where(rng != 0, (a - c) - np.floor((a - c) / np.where(rng != 0, rng, 1)) * rng, 0.0) + c
    elif name == "POWER":
        r = ref_math("POWER", a, b, 0.0, np.float64)
    elif name == "MINIMUM":
        r = np.minimum(a, b)
    elif name == "MAXIMUM":
        r = np.maximum(a, b)
    else:
        raise KeyError(name)
    return r, z1


def np_rgb_to_hsv(rgb):
    """Cycles' rgb_to_hsv, vectorised (..., 3) -> (..., 3)."""
    dt = rgb.dtype.type
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    cmax = np.fmax(r, np.fmax(g, b))
    delta = cmax - np.minimum(r, np.minimum(g, b))
    s = np.where(cmax != 0, delta / np.where(cmax != 0, cmax, 1), dt(0))
    d = np.where(delta != 0, delta, 1)
    cr, cg, cb = (cmax - r) / d, (cmax - g) / d, (cmax - b) / d
    h = np.where(r == cmax, cb - cg, np.where(g == cmax, 2 + cr - cb, 4 + cg - cr)) / dt(6)
    h = np.where(h < 0, h + 1, h)
    return np.stack([np.where(s != 0, h, dt(0)), s, cmax], -1)


def np_hsv_to_rgb(hsv):
    h, s, v = hsv[..., 0], hsv[..., 1], hsv[..., 2]
    h6 = np.where(h == 1, 0, h) * 6
    i = np.floor(h6)
    f = h6 - i
    p, q, t = v * (1 - s), v * (1 - s * f), v * (1 - s * (1 - f))
    conds = [i == k for k in range(5)]
    out = np.stack([np.select(conds, [v, q, p, p, t], v), np.select(conds, [t, v, v, q, p], p),
                    np.select(conds, [p, p, t, v, v], q)], -1)
    return np.where((s == 0)[..., None], np.stack([v, v, v], -1), out)


def ref_mix(name, t, c1, c2):
    """Cycles' svm_mix in numpy: t (N, 1), colours (N, 3), any float dtype."""
    one = c1.dtype.type(1)
    tm = one - t
    lerp = lambda x, y: x + t * (y - x)       # noqa: E731
    if name == "MIX":
        return lerp(c1, c2)
    if name == "ADD":
        return lerp(c1, c1 + c2)
    if name == "MULTIPLY":
        return lerp(c1, c1 * c2)
    if name == "SUBTRACT":
        return lerp(c1, c1 - c2)
    if name == "SCREEN":
        return one - (tm + t * (one - c2)) * (one - c1)
    if name == "DIVIDE":
        return np.where(c2 != 0, tm * c1 + t * c1 / np.where(c2 != 0, c2, one), c1)
    if name == "DIFFERENCE":
        return lerp(c1, np.abs(c1 - c2))
    if name == "EXCLUSION":
        return np.maximum(lerp(c1, c1 + c2 - 2 * c1 * c2), 0)
    if name == "DARKEN":
        return lerp(c1, np.minimum(c1, c2))
    if name == "LIGHTEN":
        return lerp(c1, np.maximum(c1, c2))
    if name == "OVERLAY":
        return np.where(c1 < 0.5, c1 * (tm + 2 * t * c2), one - (tm + 2 * t * (one - c2)) * (one - c1))
    if name == "DODGE":
        tmp = one - t * c2
        q = c1 / np.where(tmp > 0, tmp, one)
        return np.where(c1 == 0, c1, np.where(tmp <= 0, one, np.where(q > 1, one, q)))
    if name == "BURN":
        tmp = tm + t * c2
        q = one - (one - c1) / np.where(tmp > 0, tmp, one)
        return np.where(tmp <= 0, 0, np.clip(q, 0, 1))
    if name == "SOFT_LIGHT":
        scr = one - (one - c2) * (one - c1)
        return tm * c1 + t * ((one - c1) * c2 * c1 + c1 * scr)
    if name == "LINEAR_LIGHT":
        return c1 + t * (2 * c2 - one)
    hsv1, hsv2 = np_rgb_to_hsv(c1), np_rgb_to_hsv(c2)
    if name in ("HUE", "COLOR"):
        h = hsv1.copy()
        h[:, 0] = hsv2[:, 0]
        if name == "COLOR":
            h[:, 1] = hsv2[:, 1]
        return np.where((hsv2[:, 1] != 0)[:, None], lerp(c1, np_hsv_to_rgb(h)), c1)
    if name == "SATURATION":
        h = hsv1.copy()
        h[:, 1] = tm[:, 0] * hsv1[:, 1] + t[:, 0] * hsv2[:, 1]
        return np.where((hsv1[:, 1] != 0)[:, None], np_hsv_to_rgb(h), c1)
    if name == "VALUE":
        h = hsv1.copy()
        h[:, 2] = tm[:, 0] * hsv1[:, 2] + t[:, 0] * hsv2[:, 2]
        return np_hsv_to_rgb(h)
    raise KeyError(name)


# ------------------------------------------------------------------ Math node

ENUMS = {  # bpy type, property -> the dict that must hold exactly its identifiers
    ("ShaderNodeMath", "operation"): M.MATH_OPS,
    ("ShaderNodeVectorMath", "operation"): M.VECTOR_MATH_OPS,
    ("ShaderNodeMix", "blend_type"): C.BLEND,
    ("ShaderNodeMapRange", "interpolation_type"): M.MAP_RANGE,
    ("ShaderNodeClamp", "clamp_type"): M.CLAMP,
    ("ShaderNodeSeparateColor", "mode"): C.COMBSEP,
    ("ColorRamp", "interpolation"): C.RAMP_INTERP,
    ("ColorRamp", "color_mode"): C.RAMP_COLOR_MODE,
    ("ColorRamp", "hue_interpolation"): C.RAMP_HUE_INTERP,
}
BPY = importlib.util.find_spec("bpy") is not None


def test_ids_are_distinct():
    for table in ENUMS.values():
        assert len(set(table.values())) == len(table)
    assert len(M.MATH_OPS) == 41 and len(M.VECTOR_MATH_OPS) == 29 and len(C.BLEND) == 19


@pytest.mark.skipif(not BPY, reason="bpy (Blender as a Python module) is not installed")
def test_names_are_blenders_enum_identifiers():
    script = ("import bpy, json; print('JSON' + json.dumps({f'{t}.{p}': [e.identifier for e in "
              "getattr(bpy.types, t).bl_rna.properties[p].enum_items] for t, p in %r}))" % list(ENUMS))
    run = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    line = [ln for ln in run.stdout.splitlines() if ln.startswith("JSON")]
    assert line, run.stderr[-2000:]
    names = json.loads(line[0][4:])
    for (t, p), table in ENUMS.items():
        assert sorted(names[f"{t}.{p}"]) == sorted(table), (t, p)


def _math_grid(name):
    a, b, c = np.meshgrid(GRID, GRID, GRID_C, indexing="ij")
    op = M.MATH_OPS[name]
    got = np.array([M.math_op(op, x, y, z) for x, y, z in zip(a.ravel(), b.ravel(), c.ravel())])
    return a.ravel(), b.ravel(), c.ravel(), got


# ops whose floor() argument is rounded to float32 as Cycles computes it (ops_math doc)
F32_STEP_OPS = {"WRAP", "SNAP", "FLOORED_MODULO", "ROUND"}


@pytest.mark.parametrize("name", sorted(M.MATH_OPS))
def test_math_op_matches_cycles_formula(name):
    a, b, c, got = _math_grid(name)
    with np.errstate(all="ignore"):
        ref64 = ref_math(name, a, b, c, np.float64)
        ref32 = ref_math(name, a.astype(F32), b.astype(F32), c.astype(F32), F32).astype(np.float64)
    assert np.all(np.isfinite(got)), name
    rtol = 1e-7 if name in F32_STEP_OPS else 1e-13
    np.testing.assert_allclose(got, ref64, rtol=rtol, atol=rtol, err_msg=name)
    np.testing.assert_allclose(got, ref32, rtol=2e-6, atol=1e-6, err_msg=name)


MATH_EDGES = [
    ("DIVIDE", 1.0, 0.0, 0.0, 0.0), ("DIVIDE", -3.0, 0.0, 0.0, 0.0),
    ("POWER", -2.0, 0.5, 0.0, 0.0), ("POWER", -2.0, 3.0, 0.0, -8.0), ("POWER", -2.0, -2.0, 0.0, 0.25),
    ("POWER", 0.0, -1.0, 0.0, 0.0), ("POWER", 0.0, 0.0, 0.0, 1.0), ("POWER", -8.0, 1 / 3, 0.0, 0.0),
    ("POWER", -2.0, 3e9, 0.0, 0.0),          # x86 (int)3e9 = INT_MIN != 3e9 -> 0
    ("LOGARITHM", -1.0, 2.0, 0.0, 0.0), ("LOGARITHM", 8.0, 2.0, 0.0, 3.0),
    ("LOGARITHM", 8.0, 1.0, 0.0, 0.0), ("LOGARITHM", 8.0, -2.0, 0.0, 0.0), ("LOGARITHM", 0.0, 10.0, 0.0, 0.0),
    ("SQRT", -4.0, 0.0, 0.0, 0.0), ("SQRT", math.nan, 0.0, 0.0, 0.0),      # max(NaN, 0) = 0
    ("INVERSE_SQRT", 0.0, 0.0, 0.0, 0.0), ("INVERSE_SQRT", -1.0, 0.0, 0.0, 0.0),
    ("INVERSE_SQRT", 4.0, 0.0, 0.0, 0.5),
    ("ARCSINE", 2.0, 0.0, 0.0, math.pi / 2), ("ARCCOSINE", -3.0, 0.0, 0.0, math.pi),
    ("ARCTAN2", 0.0, 0.0, 0.0, 0.0), ("ARCTAN2", -0.0, -0.0, 0.0, 0.0),
    ("ARCTAN2", 1.0, 0.0, 0.0, math.pi / 2), ("ARCTAN2", 0.0, -1.0, 0.0, math.pi),
    ("SIGN", 0.0, 0.0, 0.0, 0.0), ("SIGN", -0.0, 0.0, 0.0, 0.0), ("SIGN", -3.0, 0.0, 0.0, -1.0),
    ("MODULO", -1.0, 3.0, 0.0, -1.0), ("MODULO", 5.0, 0.0, 0.0, 0.0),
    ("FLOORED_MODULO", -1.0, 3.0, 0.0, 2.0), ("FLOORED_MODULO", 5.0, 0.0, 0.0, 0.0),
    ("FLOORED_MODULO", 5.5, -2.0, 0.0, -0.5),
    ("WRAP", 5.0, 1.0, 1.0, 1.0), ("WRAP", 1.25, 1.0, 0.0, 0.25), ("WRAP", -0.25, 1.0, 0.0, 0.75),
    ("SNAP", 1.3, 0.5, 0.0, 1.0), ("SNAP", 1.3, 0.0, 0.0, 0.0),
    ("PINGPONG", 3.0, 0.0, 0.0, 0.0), ("PINGPONG", 1.25, 1.0, 0.0, 0.75),
    ("PINGPONG", 2.5, 1.0, 0.0, 0.5), ("PINGPONG", -0.25, 1.0, 0.0, 0.25),
    ("COMPARE", 1.0, 1.0 + 1e-8, 0.0, 1.0), ("COMPARE", 1.0, 1.001, 0.0, 0.0),
    ("COMPARE", 1.0, 1.5, 0.5, 1.0), ("COMPARE", 1.0, 1.5, 0.4, 0.0),
    ("ROUND", -1.5, 0.0, 0.0, -1.0), ("ROUND", 2.5, 0.0, 0.0, 3.0),
    ("TRUNC", -1.5, 0.0, 0.0, -1.0), ("TRUNC", 1.5, 0.0, 0.0, 1.0),
    ("SMOOTH_MIN", 1.0, 2.0, 0.0, 1.0), ("SMOOTH_MIN", 1.0, 1.0, 1.0, 1.0 - 1 / 6),
    ("SMOOTH_MAX", 1.0, 1.0, 1.0, 1.0 + 1 / 6),
    ("MINIMUM", math.nan, 1.0, 0.0, 1.0), ("MAXIMUM", 1.0, math.nan, 0.0, 1.0),
    ("EXPONENT", 0.0, 0.0, 0.0, 1.0), ("RADIANS", 180.0, 0.0, 0.0, math.pi),
    ("DEGREES", math.pi, 0.0, 0.0, 180.0), ("LESS_THAN", 1.0, 1.0, 0.0, 0.0),
]


@pytest.mark.parametrize("name,a,b,c,want", MATH_EDGES)
def test_math_edge_cases(name, a, b, c, want):
    assert M.math_op(M.MATH_OPS[name], a, b, c) == pytest.approx(want, rel=1e-12, abs=1e-15)


def test_float32_step_arguments_match_cycles():
    """Cycles' float32 quotient decides the step: SNAP(1, 0.1f) = 10 * 0.1f (float64 alone
    would give 9 * 0.1f); ROUND(0.49999997f) = 1 since 0.49999997f + 0.5f rounds to 1."""
    tenth = float(F32(0.1))
    assert np.floor(F32(1.0) / F32(tenth)) == 10.0 and math.floor(1.0 / tenth) == 9
    assert M.math_op(M.MATH_OPS["SNAP"], 1.0, tenth, 0.0) == 10 * tenth
    half_less = float(F32(0.49999997))
    assert np.floor(F32(half_less) + F32(0.5)) == 1.0
    assert M.math_op(M.MATH_OPS["ROUND"], half_less, 0.0, 0.0) == 1.0


def test_unknown_op_and_saturate():
    assert M.math_op(99, 1.0, 2.0, 3.0) == 0.0
    assert M.vector_math_op(99, 1.0, 2.0, 3.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 1.0) == (0.0, 0.0, 0.0, 0.0)
    assert [M.saturate(x) for x in (-1.0, 0.3, 2.0, math.nan)] == [0.0, 0.3, 1.0, 0.0]


# ---------------------------------------------------------- Vector Math node

def _vectors():
    rng = np.random.default_rng(7)
    a = rng.integers(-24, 25, (60, 3)) / 8.0
    b = rng.integers(-24, 25, (60, 3)) / 8.0
    c = rng.integers(-24, 25, (60, 3)) / 8.0
    a[:6] = 0.0                       # zero vectors (normalize, project onto 0)
    b[6:12] = 0.0
    b[12:18, 1] = 0.0                 # zero components (divide, snap, modulo)
    c[18:24] = b[18:24]               # wrap with max == min
    a[24:30] = (0.6, 0.0, -0.8)       # refraction: unit incidence on the +z normal
    b[24:30] = (0.0, 0.0, 2.0)
    s = np.resize([1 / 1.5, 1.5, 1.0, -0.5, 2.0, 0.0], 60)
    return a, b, c, s


@pytest.mark.parametrize("name", sorted(M.VECTOR_MATH_OPS))
def test_vector_math_op_matches_cycles_formula(name):
    a, b, c, s = _vectors()
    op = M.VECTOR_MATH_OPS[name]
    got = np.array([M.vector_math_op(op, *a[i], *b[i], *c[i], s[i]) for i in range(len(a))])
    with np.errstate(all="ignore"):
        vec, val = ref_vector(name, a, b, c, s[:, None])
    rtol = 1e-7 if name in ("SNAP", "WRAP") else 1e-12
    np.testing.assert_allclose(got[:, :3], vec, rtol=rtol, atol=1e-12, err_msg=name)
    np.testing.assert_allclose(got[:, 3], val, rtol=1e-12, atol=1e-12, err_msg=name)
    assert (op in M.VECTOR_MATH_VALUE_OPS) == (name in ("DOT_PRODUCT", "DISTANCE", "LENGTH"))


def test_vector_refract_is_snell_and_tir():
    op = M.VECTOR_MATH_OPS["REFRACT"]
    for theta in (0.0, 0.3, 0.7, 1.2):
        for eta in (1 / 1.5, 1.0, 1.5):
            x, y, z, _ = M.vector_math_op(op, math.sin(theta), 0.0, -math.cos(theta),
                                          0.0, 0.0, 3.0, 0, 0, 0, eta)
            if eta * math.sin(theta) > 1.0:
                assert (x, y, z) == (0.0, 0.0, 0.0)
            else:
                assert x == pytest.approx(eta * math.sin(theta), abs=1e-14)
                assert math.hypot(x, z) == pytest.approx(1.0, abs=1e-14) and z < 0


def test_vector_math_edge_cases():
    V = M.VECTOR_MATH_OPS
    assert M.vector_math_op(V["REFLECT"], 1, -1, 0, 0, 5, 0, 0, 0, 0, 1.0)[:3] == (1.0, 1.0, 0.0)
    assert M.vector_math_op(V["NORMALIZE"], 0, 0, 0, 0, 0, 0, 0, 0, 0, 1.0) == (0.0, 0.0, 0.0, 0.0)
    assert M.vector_math_op(V["PROJECT"], 1, 2, 3, 0, 0, 0, 0, 0, 0, 1.0) == (0.0, 0.0, 0.0, 0.0)
    assert M.vector_math_op(V["DIVIDE"], 1, 2, 3, 2, 0, -1, 0, 0, 0, 1.0)[:3] == (0.5, 0.0, -3.0)
    assert M.vector_math_op(V["POWER"], -2, -2, 4, 0.5, 2, 0.5, 0, 0, 0, 1.0)[:3] == (0.0, 4.0, 2.0)
    assert M.vector_math_op(V["WRAP"], 5, 1.25, -0.25, 1, 1, 1, 1, 0, 0, 1.0)[:3] == (1.0, 0.25, 0.75)
    assert M.vector_math_op(V["FACEFORWARD"], 1, 2, 3, 0, 0, 1, 0, 0, -1, 1.0)[:3] == (1.0, 2.0, 3.0)
    assert M.vector_math_op(V["FACEFORWARD"], 1, 2, 3, 0, 0, 1, 0, 0, 1, 1.0)[:3] == (-1.0, -2.0, -3.0)
    assert M.vector_math_op(V["LENGTH"], 3, 4, 12, 0, 0, 0, 0, 0, 0, 1.0) == (0.0, 0.0, 0.0, 13.0)


# ----------------------------------------------------------- Map Range, Clamp

def test_map_range_float_mode():
    L, S, SS, SR = (M.MAP_RANGE[k] for k in ("LINEAR", "STEPPED", "SMOOTHSTEP", "SMOOTHERSTEP"))
    mr = M.map_range
    assert mr(L, 0.25, 0.0, 1.0, 10.0, 20.0, 4.0, False) == 12.5
    assert mr(L, 2.0, 0.0, 1.0, 10.0, 20.0, 4.0, False) == 30.0
    assert mr(L, 2.0, 0.0, 1.0, 10.0, 20.0, 4.0, True) == 20.0
    assert mr(L, 2.0, 0.0, 1.0, 20.0, 10.0, 4.0, True) == 10.0       # tmin > tmax: RANGE clamp
    assert mr(L, -1.0, 0.0, 1.0, 20.0, 10.0, 4.0, True) == 20.0
    assert mr(L, 0.3, 1.0, 1.0, 2.0, 3.0, 4.0, False) == 0.0         # from_min == from_max
    assert mr(L, 0.3, 1.0, 1.0, 2.0, 3.0, 4.0, True) == 2.0          # ... then clamped
    assert mr(SS, 0.3, 1.0, 1.0, -3.0, -2.0, 4.0, True) == -2.0
    assert mr(S, 0.55, 0.0, 1.0, 0.0, 8.0, 4.0, False) == 4.0         # floor(2.75) / 4
    assert mr(S, 0.55, 0.0, 1.0, 3.0, 8.0, 0.0, False) == 3.0         # steps 0 -> factor 0
    assert mr(SS, 0.25, 0.0, 1.0, 0.0, 1.0, 4.0, False) == 0.15625
    assert mr(SS, 0.25, 1.0, 0.0, 0.0, 1.0, 4.0, False) == 0.84375    # reversed from-range
    assert mr(SS, 5.0, 0.0, 1.0, 0.0, 2.0, 4.0, False) == 2.0
    assert mr(SR, 0.25, 0.0, 1.0, 0.0, 1.0, 4.0, False) == 0.103515625


def test_map_range_smootherstep_reversed():
    SR = M.MAP_RANGE["SMOOTHERSTEP"]
    # reversed from-range maps 1 -> to_min, 0 -> to_max: at v = 0.75 the position is 0.25
    assert M.map_range(SR, 0.75, 1.0, 0.0, 0.0, 1.0, 4.0, False) == 0.103515625


def test_map_range_vector_mode():
    L, SS = M.MAP_RANGE["LINEAR"], M.MAP_RANGE["SMOOTHSTEP"]
    mv = M.map_range_vector
    assert mv(L, 0.3, 1.0, 1.0, 2.0, 3.0, 4.0, True) == 2.0           # safe_divide -> to_min
    assert mv(L, 2.0, 0.0, 1.0, 20.0, 10.0, 4.0, True) == 10.0
    assert mv(SS, 0.25, 0.0, 1.0, 0.0, 1.0, 4.0, True) == 0.15625
    assert mv(SS, 0.25, 1.0, 0.0, 0.0, 1.0, 4.0, False) == 0.84375     # factor 0.75
    assert mv(SS, 5.0, 0.0, 1.0, 0.0, 2.0, 4.0, True) == 2.0


def test_clamp_node():
    mm, rg = M.CLAMP["MINMAX"], M.CLAMP["RANGE"]
    assert M.clamp_node(mm, 5.0, 0.0, 1.0) == 1.0
    assert M.clamp_node(mm, 0.5, 1.0, 0.0) == 0.0                    # lo > hi gives hi
    assert M.clamp_node(rg, 0.5, 1.0, 0.0) == 0.5
    assert M.clamp_node(rg, 5.0, 1.0, 0.0) == 1.0
    assert M.clamp_node(rg, -5.0, 1.0, 0.0) == 0.0


# ------------------------------------------------------------------- Mix node

def _mix_inputs():
    rng = np.random.default_rng(11)
    c1 = rng.integers(-4, 13, (80, 3)) / 8.0          # negatives, 0 and > 1 included
    c2 = rng.integers(-4, 13, (80, 3)) / 8.0
    c2[:8] = c2[:8, :1]                               # grey blend colour (HUE / COLOR no-op)
    c1[8:16] = c1[8:16, :1]                           # grey base (SATURATION no-op)
    c2[16:24, 0] = 0.0                                # DIVIDE by zero
    t = np.resize([0.0, 0.25, 0.5, 1.0, 1.5, -0.5], 80)[:, None]
    return t, c1, c2


@pytest.mark.parametrize("name", sorted(C.BLEND))
def test_mix_blend_matches_cycles_formula(name):
    t, c1, c2 = _mix_inputs()
    op = C.BLEND[name]
    got = np.array([C.mix_blend(op, t[i, 0], *c1[i], *c2[i]) for i in range(len(t))])
    with np.errstate(all="ignore"):
        ref64 = ref_mix(name, t, c1, c2)
        ref32 = ref_mix(name, t.astype(F32), c1.astype(F32), c2.astype(F32)).astype(np.float64)
    np.testing.assert_allclose(got, ref64, rtol=1e-12, atol=1e-12, err_msg=name)
    np.testing.assert_allclose(got, ref32, rtol=2e-6, atol=1e-6, err_msg=name)


@pytest.mark.parametrize("name", sorted(C.BLEND))
def test_mix_factor_zero_is_identity_on_unit_colours(name):
    rng = np.random.default_rng(3)
    for c1, c2 in zip(rng.uniform(0, 1, (20, 3)), rng.uniform(0, 1, (20, 3))):
        np.testing.assert_allclose(C.mix_blend(C.BLEND[name], 0.0, *c1, *c2), c1, atol=1e-12)


def test_mix_hue_and_colour_known_values():
    assert C.mix_blend(C.BLEND["HUE"], 1.0, 1.0, 0.0, 0.0, 0.0, 0.5, 0.0) == pytest.approx((0.0, 1.0, 0.0))
    B = C.BLEND
    assert C.mix_blend(B["COLOR"], 1.0, 1.0, 0.0, 0.0, 0.0, 0.25, 0.25) == pytest.approx((0.0, 1.0, 1.0))
    assert C.mix_blend(B["VALUE"], 1.0, 1.0, 0.0, 0.0, 0.5, 0.5, 0.5) == pytest.approx((0.5, 0.0, 0.0))
    assert C.mix_blend(B["SATURATION"], 1.0, 1.0, 0.5, 0.5, 0.3, 0.3, 0.3) == pytest.approx((1.0, 1.0, 1.0))
    assert C.mix_blend(C.MIX_CLAMP, 0.3, -1.0, 0.5, 2.0, 0.0, 0.0, 0.0) == (0.0, 0.5, 1.0)


def test_mix_node_clamping_rules():
    MIX, ADD = C.BLEND["MIX"], C.BLEND["ADD"]
    a, b = (0.2, 0.4, 0.6), (1.0, 1.0, 1.0)
    # legacy MixRGB always clamps the factor
    assert C.mix_legacy(MIX, 1.5, *a, *b, False) == pytest.approx(b)
    assert C.mix_legacy(MIX, -1.0, *a, *b, False) == pytest.approx(a)
    assert C.mix_legacy(ADD, 1.0, *a, *b, True) == (1.0, 1.0, 1.0)
    assert C.mix_legacy(ADD, 1.0, *a, *b, False) == pytest.approx((1.2, 1.4, 1.6))
    # the Mix node clamps the factor only with clamp_factor
    assert C.mix_color(MIX, 1.5, *a, *b, False, False) == pytest.approx((1.4, 1.3, 1.2))
    assert C.mix_color(MIX, 1.5, *a, *b, True, False) == pytest.approx(b)
    assert C.mix_color(MIX, 1.5, *a, *b, False, True) == (1.0, 1.0, 1.0)
    assert C.mix_float(1.5, 2.0, 4.0, False) == 5.0 and C.mix_float(1.5, 2.0, 4.0, True) == 4.0
    assert C.mix_vector(0.5, 0.5, 0.5, 0, 0, 0, 2, 4, 6, True) == (1.0, 2.0, 3.0)
    assert C.mix_vector(-1.0, 0.5, 2.0, 0, 0, 0, 2, 4, 6, True) == (0.0, 2.0, 6.0)
    assert C.mix_vector(-1.0, 0.5, 2.0, 0, 0, 0, 2, 4, 6, False) == (-2.0, 2.0, 12.0)


# --------------------------------------------------------------- HSV and HSL

def _unit_colours():
    rng = np.random.default_rng(5)
    a = rng.uniform(0, 1, (300, 3))
    a[:20] = a[:20, :1]
    a[20:40, 1] = a[20:40, 0]
    corners = np.array([[i >> 2 & 1, i >> 1 & 1, i & 1] for i in range(8)], float)
    return np.vstack([a, corners])


def test_hsv_against_colour_science():
    rgb = _unit_colours()
    got = np.array([C.rgb_to_hsv(*c) for c in rgb])
    np.testing.assert_allclose(got, colour.RGB_to_HSV(rgb), atol=1e-12)
    np.testing.assert_allclose(got, np_rgb_to_hsv(rgb), atol=1e-14)
    back = np.array([C.hsv_to_rgb(*h) for h in got])
    np.testing.assert_allclose(back, rgb, atol=1e-12)                      # round trip
    hsv = np.random.default_rng(9).uniform(0, 1, (300, 3))
    np.testing.assert_allclose([C.hsv_to_rgb(*h) for h in hsv], colour.HSV_to_RGB(hsv), atol=1e-12)
    assert C.hsv_to_rgb(1.0, 0.5, 0.8) == C.hsv_to_rgb(0.0, 0.5, 0.8)


def test_hsl_against_colour_science():
    rgb = _unit_colours()
    got = np.array([C.rgb_to_hsl(*c) for c in rgb])
    np.testing.assert_allclose(got, colour.RGB_to_HSL(rgb), atol=1e-12)
    np.testing.assert_allclose([C.hsl_to_rgb(*h) for h in got], rgb, atol=1e-12)
    hsl = np.random.default_rng(10).uniform(0, 1, (300, 3))
    np.testing.assert_allclose([C.hsl_to_rgb(*h) for h in hsl], colour.HSL_to_RGB(hsl), atol=1e-12)


def test_separate_combine_color():
    for mode in C.COMBSEP.values():
        for c in _unit_colours()[::37]:
            x = C.separate_color(mode, *c)
            np.testing.assert_allclose(C.combine_color(mode, *x), c, atol=1e-12)
    assert C.separate_color(C.COMBSEP["RGB"], 0.1, 0.2, 0.3) == (0.1, 0.2, 0.3)
    assert C.separate_color(C.COMBSEP["HSV"], 0.0, 0.5, 1.0) == pytest.approx((7 / 12, 1.0, 1.0))


def test_hsv_adjust():
    third = 1.0 / 3.0
    assert C.hsv_adjust(0.5 + third, 1.0, 1.0, 1.0, 1.0, 0.0, 0.0) == pytest.approx((0.0, 1.0, 0.0))
    c = (0.2, 0.5, 0.9)
    assert C.hsv_adjust(0.5, 1.0, 1.0, 1.0, *c) == pytest.approx(c, abs=1e-12)
    assert C.hsv_adjust(0.9, 3.0, 2.0, 0.0, *c) == pytest.approx(c, abs=1e-15)   # fac 0
    assert C.hsv_adjust(0.5, 0.0, 1.0, 1.0, *c) == pytest.approx((0.9, 0.9, 0.9))
    assert C.hsv_adjust(0.5, 1.0, 2.0, 1.0, *c) == pytest.approx((0.4, 1.0, 1.8))
    # fac 2 extrapolates past the adjusted colour; negatives are clamped to 0
    assert C.hsv_adjust(0.5 + third, 1.0, 1.0, 2.0, 1.0, 0.0, 0.0) == pytest.approx((0.0, 2.0, 0.0))


def test_bright_contrast_gamma_invert():
    assert C.bright_contrast(0.5, 0.2, 0.8, 0.1, 0.5) == pytest.approx((0.6, 0.15, 1.05))
    assert C.bright_contrast(0.5, 0.2, 0.8, -1.0, 0.0) == (0.0, 0.0, 0.0)
    assert C.gamma_node(0.25, -0.5, 0.0, 0.5) == (0.5, -0.5, 0.0)
    assert C.gamma_node(0.25, -0.5, 0.0, 0.0) == (1.0, 1.0, 1.0)
    assert C.gamma_node(4.0, 0.5, 1.0, 2.0) == (16.0, 0.25, 1.0)
    assert C.invert_node(1.0, 0.25, 0.5, 2.0) == (0.75, 0.5, -1.0)
    assert C.invert_node(0.5, 0.25, 0.9, 2.0) == (0.5, 0.5, 0.5)


def test_luminance_is_blender_5_ocio_rgb_to_y():
    """rgb_to_y = Y row of inverse(aces_to_rec709 * inverse(Cycles' AP0->XYZ)), as
    ShaderManager::init_xyz_transforms builds it from Blender's config.ocio."""
    rec709_from_xyz = np.array([[3.2409699, -1.5373832, -0.4986108],       # config.ocio
                                [-0.9692436, 1.8759675, 0.0415551],        # Linear Rec.709
                                [0.0556301, -0.2039770, 1.0569715]])
    ap0 = colour.RGB_COLOURSPACES["ACES2065-1"]                            # OCIO builtin,
    cat = colour.adaptation.matrix_chromatic_adaptation_VonKries(          # exact
        colour.xy_to_XYZ(ap0.whitepoint), colour.xy_to_XYZ(np.array([0.3127, 0.3290])), "Bradford")
    ap0_to_xyz_ocio = cat @ colour.normalised_primary_matrix(ap0.primaries, ap0.whitepoint)
    ap0_to_xyz_cycles = np.array([[0.938280, -0.004451, 0.016628],         # scene/shader.cpp
                                  [0.337369, 0.729522, -0.066890],
                                  [0.001174, -0.003711, 1.091595]])
    xyz_to_rgb = rec709_from_xyz @ ap0_to_xyz_ocio @ np.linalg.inv(ap0_to_xyz_cycles)
    y = np.linalg.inv(xyz_to_rgb)[1]
    np.testing.assert_allclose(C.LUMA, y, atol=1e-10)
    cycles_render = (0.21263912320137024, 0.7151691317558289, 0.07219275832176208)   # bpy 5.0.1
    np.testing.assert_allclose(C.LUMA, cycles_render, atol=5e-8)
    for i, f in enumerate((C.rgb_to_bw, C.rgb_to_float_luminance)):
        assert f(1.0, 0.0, 0.0) == C.LUMA[0] and f(0.0, 1.0, 0.0) == C.LUMA[1]
        assert f(0.0, 0.0, 2.0) == 2 * C.LUMA[2]


# ------------------------------------------------------ Fresnel, Layer Weight

def snell_fresnel(cos_i, eta):
    """Unpolarised Fresnel from Snell's law (rs, rp), 1 under total internal reflection."""
    c = abs(cos_i)
    s2 = (1 - c * c) / (eta * eta)
    if s2 >= 1:
        return 1.0
    ct = math.sqrt(1 - s2)
    rs = (c - eta * ct) / (c + eta * ct)
    rp = (eta * c - ct) / (eta * c + ct)
    return 0.5 * (rs * rs + rp * rp)


def test_fresnel():
    for n in (1.1, 1.33, 1.5, 2.4):
        assert C.fresnel(n, 1.0, False) == pytest.approx(((n - 1) / (n + 1)) ** 2, rel=1e-13)
        assert C.fresnel(n, 0.0, False) == 1.0
        for cos in np.linspace(-1, 1, 41):
            assert C.fresnel(n, cos, False) == pytest.approx(snell_fresnel(cos, n), rel=1e-10, abs=1e-14)
            assert C.fresnel(n, cos, True) == pytest.approx(snell_fresnel(cos, 1 / n), rel=1e-10, abs=1e-14)
    assert C.fresnel(1.5, 0.3, True) == 1.0                       # inside glass: TIR
    assert C.fresnel(0.0, 1.0, False) == pytest.approx(((1e-5 - 1) / (1e-5 + 1)) ** 2)


def test_layer_weight():
    for cos in (-0.9, -0.2, 0.0, 0.3, 0.7, 1.0):
        fres, facing = C.layer_weight(0.5, cos, False)
        assert facing == 1.0 - abs(cos)
        assert C.layer_weight(0.25, cos, False)[1] == pytest.approx(1 - abs(cos) ** 0.5, abs=1e-15)
        assert C.layer_weight(0.75, cos, False)[1] == pytest.approx(1 - cos * cos, abs=1e-15)
        assert C.layer_weight(0.0, cos, False)[1] == 0.0                     # |cos|^0 = 1
        assert fres == pytest.approx(snell_fresnel(cos, 2.0), rel=1e-10)     # eta = 1 / (1 - 0.5)
        assert C.layer_weight(0.5, cos, True)[0] == pytest.approx(snell_fresnel(cos, 0.5), rel=1e-10)
    assert C.layer_weight(0.5, 1.0, False)[0] == pytest.approx(1 / 9, rel=1e-13)
    assert C.layer_weight(1.0, 0.5, False)[1] == pytest.approx(1 - 0.5 ** (0.5 / 1e-5))
    assert C.layer_weight(1.0, 1.0, False)[0] == pytest.approx(((1e5 - 1) / (1e5 + 1)) ** 2)


# ------------------------------------------------------------------ Color Ramp

XS = np.arange(C.TABLE_SIZE, dtype=F32) / F32(C.TABLE_SIZE - 1)      # i / 256 (Blender 5.0)
RED, GREEN = np.array([1.0, 0.0, 0.0, 1.0]), np.array([0.0, 1.0, 0.0, 0.5])
TWO = [[0.25, *RED], [0.625, *GREEN]]                              # on the grid: 64, 160


def test_ramp_constant():
    tab = C.ramp_table(TWO, "CONSTANT")
    want = np.where((XS >= F32(0.625))[:, None], GREEN, RED)        # stop at or left of x
    np.testing.assert_array_equal(tab, want.astype(F32))
    np.testing.assert_array_equal(tab[160], GREEN.astype(F32))      # x == stop: that stop
    np.testing.assert_array_equal(tab[159], RED.astype(F32))
    assert tab.shape == (257, 4) and tab.dtype == np.float32


@pytest.mark.parametrize("interp", ["LINEAR", "EASE"])
def test_ramp_linear_and_ease(interp):
    tab = C.ramp_table(TWO, interp)
    u = np.clip((XS.astype(np.float64) - 0.25) / (0.625 - 0.25), 0, 1)
    if interp == "EASE":
        u = u * u * (3 - 2 * u)
    want = RED + u[:, None] * (GREEN - RED)
    np.testing.assert_allclose(tab, want, atol=2e-7)


def test_ramp_bspline_and_cardinal_closed_forms():
    """Black -> white: white weight w(f), f = 1 - x, summed from key_curve_position_weights."""
    bw = [[0.0, 0, 0, 0, 1], [1.0, 1, 1, 1, 1]]
    f = 1.0 - XS.astype(np.float64)
    bs = f ** 3 / 3 - f ** 2 / 2 - f / 2 + 5 / 6
    fc = 0.71
    ca = (2 - 2 * fc) * f ** 3 + (3 * fc - 3) * f ** 2 - fc * f + 1
    tb, tc = C.ramp_table(bw, "B_SPLINE"), C.ramp_table(bw, "CARDINAL")
    np.testing.assert_allclose(tb[:-1, 0], bs[:-1], atol=1e-7)
    np.testing.assert_allclose(tc[:, 0], ca, atol=1e-7)
    assert tb[0, 0] == pytest.approx(1 / 6, abs=1e-7) and tb[-1, 0] == pytest.approx(5 / 6, abs=1e-7)
    assert tc[0, 0] == 0.0 and tc[-1, 0] == 1.0
    np.testing.assert_array_equal(tb[:, 3], 1.0)


def test_ramp_hsv_mode_hue_paths():
    rb = [[0.0, 1, 0, 0, 1], [1.0, 0, 0, 1, 1]]                # red (h 0) -> blue (h 2/3)
    near = C.ramp_table(rb, "LINEAR", "HSV", "NEAR")           # 1/3 of a turn back: magenta
    far = C.ramp_table(rb, "LINEAR", "HSV", "FAR")             # through yellow, green
    i = 128
    x = float(XS[i])
    h_near = (1 - x) * 1.0 + x * (2 / 3)                        # red as h = 1
    h_far = x * (2 / 3)
    np.testing.assert_allclose(near[i, :3], colour.HSV_to_RGB([h_near % 1, 1, 1]), atol=1e-6)
    np.testing.assert_allclose(far[i, :3], colour.HSV_to_RGB([h_far, 1, 1]), atol=1e-6)
    np.testing.assert_allclose(C.ramp_table(rb, "EASE", "HSV", "NEAR"), near)   # HSV: no ease


def test_ramp_single_stop_sorting_and_errors():
    np.testing.assert_array_equal(C.ramp_table([[0.3, 0.2, 0.4, 0.6, 0.8]], "B_SPLINE"),
                                  np.tile(F32([0.2, 0.4, 0.6, 0.8]), (257, 1)))
    np.testing.assert_array_equal(C.ramp_table(TWO[::-1], "LINEAR"), C.ramp_table(TWO, "LINEAR"))
    with pytest.raises(ValueError):
        C.ramp_table([], "LINEAR")
    with pytest.raises(ValueError):
        C.ramp_table(TWO, "SMOOTH")


BPY_SCRIPT = r"""
import json, sys, bpy, numpy as np
tex = bpy.data.textures.new("t", 'BLEND'); tex.use_color_ramp = True
ramp = tex.color_ramp; out = []
for c in json.loads(sys.stdin.read()):
    els = ramp.elements
    while len(els) > 1:
        els.remove(els[-1])
    els[0].position = c["el"][0][0]; els[0].color = c["el"][0][1:]
    for e in c["el"][1:]:
        els.new(e[0]).color = e[1:]
    ramp.interpolation = c["interp"]; ramp.color_mode = c["mode"]; ramp.hue_interpolation = c["hue"]
    xs = np.arange(257, dtype=np.float32) / np.float32(256)
    out.append([list(ramp.evaluate(float(x))) for x in xs])
print("JSON" + json.dumps(out))
"""


@pytest.mark.skipif(not BPY, reason="bpy (Blender as a Python module) is not installed")
def test_ramp_table_matches_blender_colorramp_evaluate():
    stops = [[[0.1, 0.9, 0.1, 0.05, 1.0], [0.35, 0.1, 0.8, 0.3, 0.5], [0.5, 0.2, 0.2, 0.9, 0.0],
              [0.8, 1.0, 0.7, 0.0, 1.0]],
             [[0.0, 0, 0, 0, 1], [1.0, 1, 1, 1, 1]],
             [[0.0, 1.0, 0.0, 0.0, 1.0], [1.0, 1.0, 0.0, 0.02, 1.0]]]
    cfg = [dict(el=e, interp=i, mode="RGB", hue="NEAR") for e in stops
           for i in ("EASE", "CARDINAL", "LINEAR", "B_SPLINE", "CONSTANT")]
    cfg += [dict(el=e, interp="LINEAR", mode=m, hue=h) for e in stops
            for m in ("HSV", "HSL") for h in ("NEAR", "FAR", "CW", "CCW")]
    run = subprocess.run([sys.executable, "-c", BPY_SCRIPT], input=json.dumps(cfg),
                         capture_output=True, text=True, timeout=120)
    line = [ln for ln in run.stdout.splitlines() if ln.startswith("JSON")]
    assert line, run.stderr[-2000:]
    ref = np.array(json.loads(line[0][4:]))
    for k, c in enumerate(cfg):
        np.testing.assert_allclose(C.ramp_table(c["el"], c["interp"], c["mode"], c["hue"]), ref[k],
                                   atol=2e-6, err_msg=str(c))


# ---------------------------------------------------------- table lookups

def test_ramp_lookup_interpolates_between_entries():
    tab = C.ramp_table([[0.0, 0.0, 1.0, 0.0, 0.0], [1.0, 1.0, 0.0, 0.5, 1.0]], "EASE")
    consts = np.concatenate([np.full(8, 7.0, F32), tab.ravel()])     # table at offset 8
    for i, w in ((0, 0.0), (17, 0.25), (100, 0.5), (255, 0.9)):
        t = (i + w) / 256
        got = C.ramp_lookup(consts, 8, t, True)
        np.testing.assert_allclose(got, (1 - w) * tab[i].astype(float) + w * tab[i + 1], atol=1e-12)
        np.testing.assert_array_equal(C.ramp_lookup(consts, 8, t, False), tab[i])
    np.testing.assert_array_equal(C.ramp_lookup(consts, 8, -3.0, True), tab[0])
    np.testing.assert_array_equal(C.ramp_lookup(consts, 8, 1.0, True), tab[256])
    np.testing.assert_array_equal(C.ramp_lookup(consts, 8, 4.0, True), tab[256])
    np.testing.assert_array_equal(C.ramp_lookup(consts, 8, math.nan, True), tab[0])


def _curve_consts():
    x = np.linspace(0.0, 1.0, C.TABLE_SIZE)
    return x, C.pack_table(np.stack([x * x, x, 1.0 - x], -1)).ravel()


def test_curve_lookup_extrapolates_the_end_segments():
    x, consts = _curve_consts()
    for t in (-1.0, -0.25, 0.0, 0.3, 1.0, 1.5, 2.0):
        got = C.curve_lookup(consts, 0, t, True)
        assert got[1] == pytest.approx(t, abs=1e-6)                          # identity extends
        assert got[3] == 1.0                                                  # packed alpha
        assert C.curve_lookup(consts, 0, t, False)[1] == pytest.approx(min(max(t, 0), 1), abs=1e-7)
    slope = (1.0 - (255 / 256) ** 2) * 256                                   # last segment of x^2
    assert C.curve_lookup(consts, 0, 1.5, True)[0] == pytest.approx(1 + 0.5 * slope, rel=1e-6)


def test_rgb_and_float_curves():
    x, consts = _curve_consts()
    tab = consts.reshape(-1, 4).astype(np.float64)
    col = (0.3, 0.8, 0.55)
    for lo, hi in ((0.0, 1.0), (-1.0, 3.0)):
        rel = [(c - lo) / (hi - lo) for c in col]
        want = [np.interp(rel[k], x, tab[:, k]) for k in range(3)]
        np.testing.assert_allclose(C.rgb_curves(consts, 0, 1.0, *col, lo, hi, True), want, atol=1e-7)
        half = C.rgb_curves(consts, 0, 0.5, *col, lo, hi, False)
        np.testing.assert_allclose(half, 0.5 * np.array(col) + 0.5 * np.array(want), atol=1e-7)
        want_f = np.interp(rel[0], x, x * x)
        assert C.float_curve(consts, 0, 1.0, 0.3, lo, hi, True) == pytest.approx(want_f, abs=2e-6)
    assert C.rgb_curves(consts, 0, 0.0, *col, 0.0, 1.0, True) == pytest.approx(col, abs=1e-15)
    assert C.float_curve(consts, 0, 1.0, 2.0, 0.0, 1.0, False) == pytest.approx(1.0, abs=1e-7)
    extrapolated = 1 + (1.0 - (255 / 256) ** 2) * 256
    assert C.float_curve(consts, 0, 1.0, 2.0, 0.0, 1.0, True) == pytest.approx(extrapolated, rel=1e-5)


def test_pack_table_layouts():
    assert C.pack_table(np.arange(4.0), size=4).tolist() == [[float(i)] * 4 for i in range(4)]
    assert C.pack_table(np.zeros((3, 3)), size=3)[:, 3].tolist() == [1.0, 1.0, 1.0]
    assert C.pack_table(np.ones((257, 4))).dtype == np.float32
    with pytest.raises(ValueError):
        C.pack_table(np.zeros((257, 2)))
    with pytest.raises(ValueError):
        C.pack_table(np.zeros((256, 3)))             # Blender 5.0 bakes 257 entries


# ------------------------------------------- Cycles itself (bpy 5.0.1, CPU kernel)

CYCLES_SCRIPT = r'''
import json, os, sys, tempfile
import bpy
import numpy as np

W = 64
jobs = json.loads(sys.stdin.read())
wanted = len(jobs)
jobs += [jobs[0]] * (8 - len(jobs))          # very small renders come back padded
bpy.ops.wm.read_factory_settings(use_empty=True)
sc = bpy.context.scene
sc.render.engine = "CYCLES"
cy = sc.cycles
cy.device, cy.samples, cy.use_denoising, cy.use_adaptive_sampling = "CPU", 1, False, False
cy.pixel_filter_type, cy.filter_width = "GAUSSIAN", 0.01
sc.render.resolution_x, sc.render.resolution_y, sc.render.resolution_percentage = W, len(jobs), 100
sc.view_settings.view_transform = "Standard"
sc.render.image_settings.file_format = "OPEN_EXR"
sc.render.image_settings.color_depth = "32"
cd = bpy.data.cameras.new("cam")
cd.type, cd.ortho_scale, cd.sensor_fit = "ORTHO", float(W), "HORIZONTAL"
cam = bpy.data.objects.new("cam", cd)
cam.location = (0.0, 0.0, 10.0)
sc.collection.objects.link(cam)
sc.camera = cam
mesh = bpy.data.meshes.new("strip")
mesh.from_pydata([(-W / 2, -0.5, 0), (W / 2, -0.5, 0), (W / 2, 0.5, 0), (-W / 2, 0.5, 0)], [], [(0, 1, 2, 3)])


def sock(coll, key):
    # a socket by identifier (unique), else by name
    for s_ in coll:
        if s_.identifier == key:
            return s_
    return coll[key]


def build(nt, job):
    N, L = nt.nodes, nt.links

    def math(op, x, b=0.0, c=0.0):
        m = N.new("ShaderNodeMath")
        m.operation = op
        L.new(x, m.inputs[0])
        m.inputs[1].default_value, m.inputs[2].default_value = b, c
        return m.outputs[0]

    tc, sp = N.new("ShaderNodeTexCoord"), N.new("ShaderNodeSeparateXYZ")
    L.new(tc.outputs["Object"], sp.inputs[0])
    col = math("FLOOR", math("ADD", sp.outputs[0], W / 2))           # pixel column, exact
    lo, hi = job["lo"], job["hi"]
    a = math("MULTIPLY_ADD", math("ADD", col, 0.5), (hi - lo) / W, lo)
    src = N.new("ShaderNodeCombineXYZ")
    L.new(a, src.inputs[0])
    L.new(math("MULTIPLY_ADD", math("SINE", math("MULTIPLY", a, 2.0)), 0.4, 0.5), src.inputs[1])
    L.new(math("MULTIPLY", math("POWER", a, 2.0), 0.25), src.inputs[2])
    S = src.outputs[0]
    kind, p = job["kind"], job.get("p", {})
    if kind == "source":
        return S
    if kind in ("math", "maprange", "clamp"):
        comb = N.new("ShaderNodeCombineXYZ")
        for k, q in enumerate(p["ops"]):
            if kind == "math":
                r = math(q[0], a, q[1], q[2])
            elif kind == "maprange":
                m = N.new("ShaderNodeMapRange")
                m.interpolation_type, m.clamp = q[0], q[6]
                L.new(a, m.inputs["Value"])
                for name, v in zip(("From Min", "From Max", "To Min", "To Max", "Steps"), q[1:6]):
                    sock(m.inputs, name).default_value = v
                r = m.outputs[0]
            else:
                m = N.new("ShaderNodeClamp")
                m.clamp_type = q[0]
                L.new(a, m.inputs["Value"])
                m.inputs["Min"].default_value, m.inputs["Max"].default_value = q[1], q[2]
                r = m.outputs[0]
            L.new(r, comb.inputs[k])
        return comb.outputs[0]
    typ = {"vmath": "ShaderNodeVectorMath", "mix": "ShaderNodeMix", "mixrgb": "ShaderNodeMixRGB",
           "hsv": "ShaderNodeHueSaturation", "bc": "ShaderNodeBrightContrast", "gamma": "ShaderNodeGamma",
           "invert": "ShaderNodeInvert", "sep": "ShaderNodeSeparateColor", "comb": "ShaderNodeCombineColor",
           "bw": "ShaderNodeRGBToBW", "ramp": "ShaderNodeValToRGB", "curves": "ShaderNodeRGBCurve"}[kind]
    m = N.new(typ)
    for attr, v in p.get("attrs", {}).items():
        setattr(m, attr, v)
    for name, v in p.get("inputs", {}).items():
        sock(m.inputs, name).default_value = v
    for name in p.get("link_s", []):
        L.new(S, sock(m.inputs, name))
    for name in p.get("link_a", []):
        L.new(a, sock(m.inputs, name))
    if kind == "ramp":
        els = m.color_ramp.elements
        while len(els) > 1:
            els.remove(els[-1])
        els[0].position, els[0].color = p["el"][0][0], p["el"][0][1:]
        for e in p["el"][1:]:
            els.new(e[0]).color = e[1:]
        for attr in ("interpolation", "color_mode", "hue_interpolation"):
            setattr(m.color_ramp, attr, p[attr])
    if kind == "curves":
        cm = m.mapping
        for ci, pts in p["curves"].items():
            for x, y in pts:
                cm.curves[int(ci)].points.new(x, y)
        cm.initialize()
        cm.update()
        xs = np.arange(257, dtype=np.float32) / np.float32(256)
        job["table"] = [[cm.evaluate(cm.curves[k], cm.evaluate(cm.curves[3], float(x))) for k in range(3)]
                        for x in xs]
        job["minmax"] = [min(cu.points[0].location[0] for cu in cm.curves),
                         max(cu.points[-1].location[0] for cu in cm.curves)]
    if kind == "sep":
        comb = N.new("ShaderNodeCombineXYZ")
        for k in range(3):
            L.new(m.outputs[k], comb.inputs[k])
        return comb.outputs[0]
    if kind == "comb":
        sx = N.new("ShaderNodeSeparateXYZ")
        L.new(S, sx.inputs[0])
        for k in range(3):
            L.new(sx.outputs[k], m.inputs[k])
    return sock(m.outputs, p["out"]) if "out" in p else m.outputs[0]


for j, job in enumerate(jobs):
    mat = bpy.data.materials.new(f"m{j}")
    mat.use_nodes = True
    nt = mat.node_tree
    nt.nodes.clear()
    em, mo = nt.nodes.new("ShaderNodeEmission"), nt.nodes.new("ShaderNodeOutputMaterial")
    em.inputs["Strength"].default_value = 1.0
    nt.links.new(build(nt, job), em.inputs["Color"])
    nt.links.new(em.outputs[0], mo.inputs["Surface"])
    me = mesh.copy()
    me.materials.append(mat)
    ob = bpy.data.objects.new(f"o{j}", me)
    ob.location = (0.0, -len(jobs) / 2 + 0.5 + j, 0.0)
    sc.collection.objects.link(ob)
path = os.path.join(tempfile.mkdtemp(), "r.exr")
sc.render.filepath = path
bpy.ops.render.render(write_still=True)
im = bpy.data.images.load(path)
px = np.array(im.pixels[:]).reshape(len(jobs), W, 4)[:, :, :3]
print("JSON" + json.dumps([{"px": px[j].tolist(), "table": job.get("table"), "minmax": job.get("minmax")}
                           for j, job in enumerate(jobs[:wanted])]))
'''
"""One Cycles render, one row per job: a strip of 64 pixels whose emission is the job's
node output, the input a = lo + (column + 0.5) (hi - lo) / 64 computed by Math nodes from
the object-space x (so every row of a column has the same input), and a source row
giving a and S = (a, 0.5 + 0.4 sin 2a, a^2 / 4) exactly as Cycles computed them (float32).
1 sample, a 0.01 px Gaussian filter: each pixel is the node output at its centre."""


def _cycles_jobs():
    mb = {"DIVIDE": (0.0, 0), "POWER": (2.5, 0), "LOGARITHM": (3.0, 0), "WRAP": (1.3, -0.6),
          "SNAP": (0.1, 0), "PINGPONG": (0.9, 0), "COMPARE": (1.0, 0.5), "SMOOTH_MIN": (0.5, 1.0),
          "SMOOTH_MAX": (0.5, 1.0), "ARCTAN2": (-0.5, 0), "MULTIPLY_ADD": (1.5, 0.25),
          "LESS_THAN": (0.3, 0), "GREATER_THAN": (0.3, 0)}
    specs = [[n, *mb.get(n, (0.7, 0.3))] for n in sorted(M.MATH_OPS)]
    specs += [["POWER", -2.0, 0], ["DIVIDE", -0.3, 0], ["ADD", 0.5, 0]]
    wide, unit = (-4.5, 4.5), (-0.3, 1.3)
    jobs = [("source", wide, {}), ("source", unit, {})]
    jobs += [("math", wide, dict(ops=specs[i:i + 3])) for i in range(0, len(specs), 3)]
    b3, c3 = [0.25, -0.5, 0.75], [0.5, 0.0, -0.25]
    for n in sorted(M.VECTOR_MATH_OPS):
        out = "Value" if M.VECTOR_MATH_OPS[n] in M.VECTOR_MATH_VALUE_OPS else "Vector"
        jobs.append(("vmath", unit, dict(attrs=dict(operation=n), out=out, link_s=["Vector"],
                                         inputs={"Vector_001": b3, "Vector_002": c3, "Scale": 0.8})))
    b_col = [0.2, 0.9, 0.4, 1.0]
    mixes = [(n, 0.7, False, False) for n in sorted(C.BLEND)]
    mixes += [("LINEAR_LIGHT", 1.4, True, True), ("LINEAR_LIGHT", 1.4, False, False),
              ("LINEAR_LIGHT", 1.4, True, False)]
    for n, fac, cf, cr in mixes:
        jobs.append(("mix", unit, dict(attrs=dict(data_type="RGBA", blend_type=n, clamp_factor=cf,
                                                  clamp_result=cr),
                                       out="Result_Color", link_s=["A_Color"],
                                       inputs={"Factor_Float": fac, "B_Color": b_col})))
    jobs.append(("mixrgb", unit, dict(attrs=dict(blend_type="ADD", use_clamp=True), link_s=["Color1"],
                                      inputs={"Fac": 1.4, "Color2": b_col})))
    jobs.append(("hsv", unit, dict(link_s=["Color"],
                                   inputs=dict(Hue=0.3, Saturation=1.4, Value=0.8, Fac=0.9))))
    jobs.append(("bc", unit, dict(link_s=["Color"], inputs=dict(Bright=0.1, Contrast=0.4))))
    jobs.append(("gamma", unit, dict(link_s=["Color"], inputs=dict(Gamma=2.2))))
    jobs.append(("invert", unit, dict(link_s=["Color"], inputs=dict(Fac=0.7))))
    for mode in ("HSV", "HSL"):
        jobs.append(("sep", unit, dict(attrs=dict(mode=mode), link_s=["Color"])))
        jobs.append(("comb", unit, dict(attrs=dict(mode=mode))))
    jobs.append(("bw", unit, dict(link_s=["Color"])))
    jobs.append(("maprange", unit, dict(ops=[["LINEAR", 0.1, 0.9, 2.0, -1.0, 4.0, True],
                                             ["STEPPED", 0.0, 1.0, 0.0, 1.0, 4.0, False],
                                             ["SMOOTHSTEP", 0.8, 0.2, 0.0, 2.0, 4.0, True]])))
    jobs.append(("maprange", unit, dict(ops=[["SMOOTHERSTEP", 0.2, 0.8, -1.0, 1.0, 4.0, False],
                                             ["LINEAR", 0.5, 0.5, 2.0, 3.0, 4.0, True],
                                             ["STEPPED", 0.0, 1.0, 1.0, 0.0, 3.0, True]])))
    jobs.append(("clamp", unit, dict(ops=[["MINMAX", 0.2, 0.7], ["RANGE", 0.7, 0.2], ["MINMAX", 0.7, 0.2]])))
    els = [[0.1, 0.9, 0.1, 0.05, 1.0], [0.35, 0.1, 0.8, 0.3, 0.5], [0.5, 0.2, 0.2, 0.9, 0.0],
           [0.8, 1.0, 0.7, 0.0, 1.0]]
    for interp, mode, hue in [("LINEAR", "RGB", "NEAR"), ("CONSTANT", "RGB", "NEAR"), ("EASE", "RGB", "NEAR"),
                              ("B_SPLINE", "RGB", "NEAR"), ("CARDINAL", "RGB", "NEAR"),
                              ("LINEAR", "HSV", "FAR"), ("CONSTANT", "HSL", "CW")]:
        jobs.append(("ramp", unit, dict(link_a=["Fac"], el=els, interpolation=interp, color_mode=mode,
                                        hue_interpolation=hue, out="Color")))
    jobs.append(("curves", unit, dict(link_s=["Color"], inputs=dict(Fac=0.8),
                                      curves={"3": [[0.3, 0.6]], "0": [[0.5, 0.2]],
                                              "2": [[0.7, 0.9], [0.2, 0.1]]})))
    return [dict(kind=k, lo=r[0], hi=r[1], p=p) for k, r, p in jobs]


def _f32(v):
    return [float(F32(x)) for x in v] if isinstance(v, (list, tuple)) else float(F32(v))


def _ours(job, S, res):
    """What ops_math / ops_color give for one job, per pixel (64, 3)."""
    k, p, a = job["kind"], job["p"], S[:, 0]
    inp = {n: _f32(v) for n, v in p.get("inputs", {}).items()}
    at = p.get("attrs", {})
    if k in ("math", "maprange", "clamp"):
        cols = []
        for q in p["ops"]:
            if k == "math":
                f = lambda x: M.math_op(M.MATH_OPS[q[0]], x, _f32(q[1]), _f32(q[2]))   # noqa: E731
            elif k == "maprange":
                f = lambda x: M.map_range(M.MAP_RANGE[q[0]], x, *_f32(q[1:6]), q[6])   # noqa: E731
            else:
                f = lambda x: M.clamp_node(M.CLAMP[q[0]], x, *_f32(q[1:3]))            # noqa: E731
            cols.append([f(x) for x in a])
        cols += [[0.0] * len(a)] * (3 - len(cols))
        return np.array(cols).T, len(p["ops"])
    if k == "vmath":
        op = M.VECTOR_MATH_OPS[at["operation"]]
        b, c = inp["Vector_001"], inp["Vector_002"]
        g = np.array([M.vector_math_op(op, *s, *b, *c, inp["Scale"]) for s in S])
        return (np.repeat(g[:, 3:], 3, 1) if op in M.VECTOR_MATH_VALUE_OPS else g[:, :3]), 3
    if k == "mix":
        return np.array([C.mix_color(C.BLEND[at["blend_type"]], inp["Factor_Float"], *s, *inp["B_Color"][:3],
                                     at["clamp_factor"], at["clamp_result"]) for s in S]), 3
    if k == "mixrgb":
        return np.array([C.mix_legacy(C.BLEND[at["blend_type"]], inp["Fac"], *s, *inp["Color2"][:3],
                                      at["use_clamp"]) for s in S]), 3
    if k == "ramp":
        tab = C.ramp_table(p["el"], p["interpolation"], p["color_mode"], p["hue_interpolation"]).ravel()
        return np.array([C.ramp_lookup(tab, 0, x, p["interpolation"] != "CONSTANT")[:3] for x in a]), 3
    if k == "curves":
        tab = C.pack_table(np.array(res["table"])).ravel()
        lo, hi = res["minmax"]
        return np.array([C.rgb_curves(tab, 0, inp["Fac"], *s, lo, hi, True) for s in S]), 3
    f = {"hsv": lambda s: C.hsv_adjust(inp["Hue"], inp["Saturation"], inp["Value"], inp["Fac"], *s),
         "bc": lambda s: C.bright_contrast(*s, inp["Bright"], inp["Contrast"]),
         "gamma": lambda s: C.gamma_node(*s, inp["Gamma"]),
         "invert": lambda s: C.invert_node(inp["Fac"], *s),
         "sep": lambda s: C.separate_color(C.COMBSEP[at.get("mode", "RGB")], *s),
         "comb": lambda s: C.combine_color(C.COMBSEP[at.get("mode", "RGB")], *s),
         "bw": lambda s: (C.rgb_to_bw(*s),) * 3}[k]
    return np.array([f(s) for s in S]), 3


@pytest.mark.blender
@pytest.mark.skipif(not BPY, reason="bpy (Blender as a Python module) is not installed")
def test_against_a_cycles_render():
    """Every Math and Vector Math op, every blend mode and the colour nodes, evaluated by
    Cycles' own (float32) SVM kernel, agree with these functions to float32 precision."""
    jobs = _cycles_jobs()
    run = subprocess.run([sys.executable, "-c", CYCLES_SCRIPT], input=json.dumps(jobs),
                         capture_output=True, text=True, timeout=300)
    line = [ln for ln in run.stdout.splitlines() if ln.startswith("JSON")]
    assert line, run.stderr[-2000:]
    res = json.loads(line[0][4:])
    src = {job["lo"]: np.array(r["px"]) for job, r in zip(jobs, res) if job["kind"] == "source"}
    np.testing.assert_allclose(src[-0.3][:, 0], -0.3 + (np.arange(64) + 0.5) * 0.025, atol=1e-6)
    for job, r in zip(jobs, res):
        if job["kind"] == "source":
            continue
        got, nch = _ours(job, src[job["lo"]], r)
        ref = np.array(r["px"])[:, :nch]
        np.testing.assert_allclose(got[:, :nch], ref, rtol=2e-6, atol=1e-6, err_msg=json.dumps(job)[:300])
