"""Math, Vector Math, Clamp and Map Range nodes as Cycles' SVM computes them.

Scalar numba functions (scalars in, tuples out, nothing allocated) for the shader
evaluator (svm.py). Values are unitless; trigonometric inputs and outputs are in
radians (RADIANS / DEGREES convert). The maths matches Cycles v5.0.0:

* ``intern/cycles/kernel/svm/math_util.h`` — ``svm_math``, ``svm_vector_math``;
* ``intern/cycles/util/math_base.h`` — safe_divide, safe_powf / compatible_powf,
  safe_logf, safe_sqrtf, inversesqrtf, safe_asinf / safe_acosf, safe_modulo,
  safe_floored_modulo, wrapf, pingpongf, smoothminf, compatible_atan2,
  compatible_signf, smoothstep, and ``min`` / ``max`` (``a < b ? a : b``);
* ``intern/cycles/util/math_float3.h`` — project, reflect, refract, faceforward,
  safe_normalize, wrap (safe_floored_fmod), safe_fmod;
* ``intern/cycles/kernel/svm/map_range.h`` and ``clamp.h``;
* ``intern/cycles/scene/shader_nodes.cpp`` — ``MathNode::expand`` turns the Math
  node's *Clamp* option into a Clamp node (MINMAX, 0..1) after it, and
  ``MapRangeNode::expand`` turns Map Range's *Clamp* into a Clamp node (RANGE,
  To Min..To Max) for every interpolation type.  Here ``saturate`` is the first
  and ``map_range(..., clamp)`` applies the second.

Ids: ``MATH_OPS`` / ``VECTOR_MATH_OPS`` map Blender's enum identifiers (bpy
``ShaderNodeMath.operation``, ``ShaderNodeVectorMath.operation``) to Cycles'
``NodeMathType`` / ``NodeVectorMathType`` numbers (kernel/svm/types.h).

Precision. Cycles evaluates in float32; these functions compute in float64. On
float32-representable inputs the results agree with a float32 evaluation to about
1e-6 relative — tests/test_shader_ops.py checks every op against a float32 numpy
evaluation of Cycles' formulas and against Cycles itself (a bpy 5.0.1 CPU render
whose pixels are node outputs: within 2e-6 relative + 1e-6 absolute) — except
where float32 itself is ill-conditioned:

* steps — where floor() takes a quotient or sum that Cycles computes in float32
  (SNAP, FLOORED_MODULO, WRAP, ROUND's a + 0.5, STEPPED Map Range, Vector SNAP /
  WRAP) that argument is rounded to float32 first, so exact-grid cases
  give Cycles' value: SNAP(1, 0.1f) is 1.0 as in Cycles (1 / 0.1f rounds to 10
  in float32), not float64's 0.9 (1 / 0.1f = 9.99999985). FLOOR, CEIL, FRACT,
  TRUNC, MODULO, LESS_THAN, GREATER_THAN, COMPARE and SIGN see the float64
  input itself: one within a float32 rounding of a step can fall on the other
  side of it than Cycles' float32 copy of that input would;
* overflow — float32 overflows at 3.4e38 (EXPONENT above 88.72, SINH / COSH
  above 89.4, large POWER): Cycles gives inf where these give a finite value;
* TANGENT near odd multiples of pi/2 and trigonometry of large arguments;
* constants: RADIANS / DEGREES use pi/180 in float64, Cycles M_PI_F/180 in
  float32 (1e-8 relative); COMPARE's minimum tolerance is FLT_EPSILON as in
  Cycles.

Cycles' integer cast in safe_powf (``b != (int)b``) is reproduced for x86:
out-of-range and NaN exponents convert to INT_MIN, so a negative base with
|b| >= 2^31 gives 0.

Version notes: Cycles 4.2 LTS computed ARCTAN2 as plain atan2f (atan2(-0, -0) =
-pi; 5.0 returns 0 whenever both are zero), POWER with base 0 as powf (0^-1 =
inf; 5.0: 0), and Vector WRAP / MODULO with the scalar wrapf / safe_modulo (the
same values). These functions follow 5.0.
"""
import math

import numba as nb
import numpy as np

from .._jit import INLINE

# Cycles' NodeMathType (kernel/svm/types.h)
M_ADD, M_SUBTRACT, M_MULTIPLY, M_DIVIDE = 0, 1, 2, 3
M_SINE, M_COSINE, M_TANGENT, M_ARCSINE, M_ARCCOSINE, M_ARCTANGENT = 4, 5, 6, 7, 8, 9
M_POWER, M_LOGARITHM, M_MINIMUM, M_MAXIMUM, M_ROUND = 10, 11, 12, 13, 14
M_LESS_THAN, M_GREATER_THAN, M_MODULO, M_ABSOLUTE, M_ARCTAN2 = 15, 16, 17, 18, 19
M_FLOOR, M_CEIL, M_FRACT, M_SQRT, M_INV_SQRT, M_SIGN, M_EXPONENT = 20, 21, 22, 23, 24, 25, 26
M_RADIANS, M_DEGREES, M_SINH, M_COSH, M_TANH, M_TRUNC, M_SNAP = 27, 28, 29, 30, 31, 32, 33
M_WRAP, M_COMPARE, M_MULTIPLY_ADD, M_PINGPONG, M_SMOOTH_MIN = 34, 35, 36, 37, 38
M_SMOOTH_MAX, M_FLOORED_MODULO = 39, 40

MATH_OPS = {
    "ADD": M_ADD, "SUBTRACT": M_SUBTRACT, "MULTIPLY": M_MULTIPLY, "DIVIDE": M_DIVIDE,
    "MULTIPLY_ADD": M_MULTIPLY_ADD, "POWER": M_POWER, "LOGARITHM": M_LOGARITHM,
    "SQRT": M_SQRT, "INVERSE_SQRT": M_INV_SQRT, "ABSOLUTE": M_ABSOLUTE,
    "EXPONENT": M_EXPONENT, "MINIMUM": M_MINIMUM, "MAXIMUM": M_MAXIMUM,
    "LESS_THAN": M_LESS_THAN, "GREATER_THAN": M_GREATER_THAN, "SIGN": M_SIGN,
    "COMPARE": M_COMPARE, "SMOOTH_MIN": M_SMOOTH_MIN, "SMOOTH_MAX": M_SMOOTH_MAX,
    "ROUND": M_ROUND, "FLOOR": M_FLOOR, "CEIL": M_CEIL, "TRUNC": M_TRUNC,
    "FRACT": M_FRACT, "MODULO": M_MODULO, "FLOORED_MODULO": M_FLOORED_MODULO,
    "WRAP": M_WRAP, "SNAP": M_SNAP, "PINGPONG": M_PINGPONG, "SINE": M_SINE,
    "COSINE": M_COSINE, "TANGENT": M_TANGENT, "ARCSINE": M_ARCSINE,
    "ARCCOSINE": M_ARCCOSINE, "ARCTANGENT": M_ARCTANGENT, "ARCTAN2": M_ARCTAN2,
    "SINH": M_SINH, "COSH": M_COSH, "TANH": M_TANH, "RADIANS": M_RADIANS,
    "DEGREES": M_DEGREES,
}

# Cycles' NodeVectorMathType
V_ADD, V_SUBTRACT, V_MULTIPLY, V_DIVIDE = 0, 1, 2, 3
V_CROSS_PRODUCT, V_PROJECT, V_REFLECT, V_DOT_PRODUCT = 4, 5, 6, 7
V_DISTANCE, V_LENGTH, V_SCALE, V_NORMALIZE = 8, 9, 10, 11
V_SNAP, V_FLOOR, V_CEIL, V_MODULO, V_FRACTION, V_ABSOLUTE = 12, 13, 14, 15, 16, 17
V_MINIMUM, V_MAXIMUM, V_WRAP, V_SINE, V_COSINE, V_TANGENT = 18, 19, 20, 21, 22, 23
V_REFRACT, V_FACEFORWARD, V_MULTIPLY_ADD, V_POWER, V_SIGN = 24, 25, 26, 27, 28

VECTOR_MATH_OPS = {
    "ADD": V_ADD, "SUBTRACT": V_SUBTRACT, "MULTIPLY": V_MULTIPLY, "DIVIDE": V_DIVIDE,
    "MULTIPLY_ADD": V_MULTIPLY_ADD, "CROSS_PRODUCT": V_CROSS_PRODUCT,
    "PROJECT": V_PROJECT, "REFLECT": V_REFLECT, "REFRACT": V_REFRACT,
    "FACEFORWARD": V_FACEFORWARD, "DOT_PRODUCT": V_DOT_PRODUCT, "DISTANCE": V_DISTANCE,
    "LENGTH": V_LENGTH, "SCALE": V_SCALE, "NORMALIZE": V_NORMALIZE, "SNAP": V_SNAP,
    "FLOOR": V_FLOOR, "CEIL": V_CEIL, "MODULO": V_MODULO, "WRAP": V_WRAP,
    "FRACTION": V_FRACTION, "ABSOLUTE": V_ABSOLUTE, "POWER": V_POWER, "SIGN": V_SIGN,
    "MINIMUM": V_MINIMUM, "MAXIMUM": V_MAXIMUM, "SINE": V_SINE, "COSINE": V_COSINE,
    "TANGENT": V_TANGENT,
}
# Ops whose result is the Value output (their Vector output is 0 here).
VECTOR_MATH_VALUE_OPS = frozenset({V_DOT_PRODUCT, V_DISTANCE, V_LENGTH})

MAP_LINEAR, MAP_STEPPED, MAP_SMOOTHSTEP, MAP_SMOOTHERSTEP = 0, 1, 2, 3
MAP_RANGE = {"LINEAR": MAP_LINEAR, "STEPPED": MAP_STEPPED,
             "SMOOTHSTEP": MAP_SMOOTHSTEP, "SMOOTHERSTEP": MAP_SMOOTHERSTEP}
CLAMP_MINMAX, CLAMP_RANGE = 0, 1
CLAMP = {"MINMAX": CLAMP_MINMAX, "RANGE": CLAMP_RANGE}

FLT_EPSILON = 1.1920928955078125e-07     # 2^-23, C's FLT_EPSILON (COMPARE)
_INT_MIN = -2147483648.0
_DEG2RAD = math.pi / 180.0
_RAD2DEG = 180.0 / math.pi


# --- Cycles' scalar helpers (util/math_base.h) -------------------------------------

@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def cmin(a, b):
    """Cycles' min(float, float): ``a < b ? a : b`` (a NaN ``a`` gives ``b``)."""
    return a if a < b else b


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def cmax(a, b):
    """Cycles' max(float, float): ``a > b ? a : b``."""
    return a if a > b else b


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def fminf(a, b):
    """C's fminf: a NaN argument loses."""
    if a != a:
        return b
    if b != b:
        return a
    return a if a < b else b


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def fmaxf(a, b):
    """C's fmaxf: a NaN argument loses."""
    if a != a:
        return b
    if b != b:
        return a
    return a if a > b else b


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def clampf(a, lo, hi):
    """Cycles' clamp: min(max(a, lo), hi) (NaN -> lo; lo > hi -> hi)."""
    return cmin(cmax(a, lo), hi)


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def saturate(a):
    """clamp(a, 0, 1): the Math node's Clamp option, Cycles' saturatef."""
    return cmin(cmax(a, 0.0), 1.0)


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def f32(x):
    """x rounded to float32 (what Cycles stores), returned as float64."""
    return np.float64(np.float32(x))


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def safe_divide(a, b):
    return a / b if b != 0.0 else 0.0


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _float_to_int(b):
    """C's (int)b as x86 computes it: truncation, INT_MIN when out of range or NaN."""
    t = np.trunc(b)
    if t >= -2147483648.0 and t <= 2147483647.0:
        return t
    return _INT_MIN


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def compatible_powf(x, y):
    if y == 0.0:
        return 1.0          # x^0 = 1, 0^0 included
    if x == 0.0:
        return 0.0
    return x ** y


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def safe_powf(a, b):
    if a < 0.0 and b != _float_to_int(b):
        return 0.0
    return compatible_powf(a, b)


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def safe_logf(a, b):
    if a <= 0.0 or b <= 0.0:
        return 0.0
    return safe_divide(math.log(a), math.log(b))


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def safe_sqrtf(a):
    return math.sqrt(cmax(a, 0.0))


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def inversesqrtf(a):
    return 1.0 / math.sqrt(a) if a > 0.0 else 0.0


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def safe_modulo(a, b):
    return np.fmod(a, b) if b != 0.0 else 0.0


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def safe_floored_modulo(a, b):
    return a - np.floor(f32(a / b)) * b if b != 0.0 else 0.0


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def wrapf(value, vmax, vmin):
    rng = vmax - vmin
    return value - rng * np.floor(f32((value - vmin) / rng)) if rng != 0.0 else vmin


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def pingpongf(a, b):
    if b == 0.0:
        return 0.0
    q = (a - b) / (b * 2.0)         # continuous in q: float64 throughout
    return abs((q - np.floor(q)) * b * 2.0 - b)


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def smoothminf(a, b, k):
    if k != 0.0:
        h = fmaxf(k - abs(a - b), 0.0) / k
        return fminf(a, b) - h * h * h * k * (1.0 / 6.0)
    return fminf(a, b)


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def compatible_atan2(y, x):
    return 0.0 if (x == 0.0 and y == 0.0) else math.atan2(y, x)


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def compatible_signf(f):
    if f == 0.0:
        return 0.0
    return -1.0 if f < 0.0 else 1.0


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def smoothstep(edge0, edge1, x):
    if x < edge0:
        return 0.0
    if x >= edge1:
        return 1.0
    t = (x - edge0) / (edge1 - edge0)
    return (3.0 - 2.0 * t) * (t * t)


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _smootherstep(edge0, edge1, x):
    t = clampf(safe_divide(x - edge0, edge1 - edge0), 0.0, 1.0)
    return t * t * t * (t * (t * 6.0 - 15.0) + 10.0)


# --- Math node ---------------------------------------------------------------------

@nb.njit(cache=True, error_model="numpy")
def math_op(op, a, b, c):
    """Cycles' svm_math(op, a, b, c): ``op`` is a MATH_OPS id; 0 for an unknown op."""
    if op == M_ADD:
        return a + b
    if op == M_SUBTRACT:
        return a - b
    if op == M_MULTIPLY:
        return a * b
    if op == M_DIVIDE:
        return safe_divide(a, b)
    if op == M_POWER:
        return safe_powf(a, b)
    if op == M_LOGARITHM:
        return safe_logf(a, b)
    if op == M_SQRT:
        return safe_sqrtf(a)
    if op == M_INV_SQRT:
        return inversesqrtf(a)
    if op == M_ABSOLUTE:
        return abs(a)
    if op == M_RADIANS:
        return a * _DEG2RAD
    if op == M_DEGREES:
        return a * _RAD2DEG
    if op == M_MINIMUM:
        return fminf(a, b)
    if op == M_MAXIMUM:
        return fmaxf(a, b)
    if op == M_LESS_THAN:
        return 1.0 if a < b else 0.0
    if op == M_GREATER_THAN:
        return 1.0 if a > b else 0.0
    if op == M_ROUND:
        return np.floor(f32(a + 0.5))
    if op == M_FLOOR:
        return np.floor(a)
    if op == M_CEIL:
        return np.ceil(a)
    if op == M_FRACT:
        return a - np.floor(a)
    if op == M_MODULO:
        return safe_modulo(a, b)
    if op == M_FLOORED_MODULO:
        return safe_floored_modulo(a, b)
    if op == M_TRUNC:
        return np.floor(a) if a >= 0.0 else np.ceil(a)
    if op == M_SNAP:
        return np.floor(f32(safe_divide(a, b))) * b
    if op == M_WRAP:
        return wrapf(a, b, c)
    if op == M_PINGPONG:
        return pingpongf(a, b)
    if op == M_SINE:
        return math.sin(a)
    if op == M_COSINE:
        return math.cos(a)
    if op == M_TANGENT:
        return math.tan(a)
    if op == M_SINH:
        return math.sinh(a)
    if op == M_COSH:
        return math.cosh(a)
    if op == M_TANH:
        return math.tanh(a)
    if op == M_ARCSINE:
        return math.asin(clampf(a, -1.0, 1.0))
    if op == M_ARCCOSINE:
        return math.acos(clampf(a, -1.0, 1.0))
    if op == M_ARCTANGENT:
        return math.atan(a)
    if op == M_ARCTAN2:
        return compatible_atan2(a, b)
    if op == M_SIGN:
        return compatible_signf(a)
    if op == M_EXPONENT:
        return math.exp(a)
    if op == M_COMPARE:
        return 1.0 if (a == b or abs(a - b) <= fmaxf(c, FLT_EPSILON)) else 0.0
    if op == M_MULTIPLY_ADD:
        return a * b + c
    if op == M_SMOOTH_MIN:
        return smoothminf(a, b, c)
    if op == M_SMOOTH_MAX:
        return -smoothminf(-a, -b, c)
    return 0.0


# --- Vector Math node --------------------------------------------------------------

@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _safe_normalize(x, y, z):
    t = math.sqrt(x * x + y * y + z * z)
    if t != 0.0:
        s = 1.0 / t
        return x * s, y * s, z * s
    return x, y, z


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _safe_fmod(a, b):
    return 0.0 if b == 0.0 else np.fmod(a, b)


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _wrap3(value, vmax, vmin):
    """util/math_float3.h wrap(): safe_floored_fmod(value - min, max - min) + min."""
    a = value - vmin
    b = vmax - vmin
    return (0.0 if b == 0.0 else a - np.floor(f32(a / b)) * b) + vmin


@nb.njit(cache=True, error_model="numpy")
def vector_math_op(op, ax, ay, az, bx, by, bz, cx, cy, cz, s):
    """Cycles' svm_vector_math: returns (x, y, z, value).

    ``s`` is the Scale input (SCALE's factor, REFRACT's IOR). DOT_PRODUCT, DISTANCE and
    LENGTH set only ``value`` (vector 0); the other ops set only the vector (value 0).
    """
    x = 0.0
    y = 0.0
    z = 0.0
    v = 0.0
    if op == V_ADD:
        x, y, z = ax + bx, ay + by, az + bz
    elif op == V_SUBTRACT:
        x, y, z = ax - bx, ay - by, az - bz
    elif op == V_MULTIPLY:
        x, y, z = ax * bx, ay * by, az * bz
    elif op == V_DIVIDE:
        x, y, z = safe_divide(ax, bx), safe_divide(ay, by), safe_divide(az, bz)
    elif op == V_CROSS_PRODUCT:
        x, y, z = ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx
    elif op == V_PROJECT:
        lsq = bx * bx + by * by + bz * bz
        if lsq != 0.0:
            k = (ax * bx + ay * by + az * bz) / lsq
            x, y, z = k * bx, k * by, k * bz
    elif op == V_REFLECT:
        nx, ny, nz = _safe_normalize(bx, by, bz)
        d = ax * nx + ay * ny + az * nz
        x, y, z = ax - 2.0 * nx * d, ay - 2.0 * ny * d, az - 2.0 * nz * d
    elif op == V_REFRACT:
        nx, ny, nz = _safe_normalize(bx, by, bz)
        d = nx * ax + ny * ay + nz * az
        k = 1.0 - s * s * (1.0 - d * d)
        if not k < 0.0:
            m = s * d + math.sqrt(k)
            x, y, z = s * ax - m * nx, s * ay - m * ny, s * az - m * nz
    elif op == V_FACEFORWARD:
        if cx * bx + cy * by + cz * bz < 0.0:
            x, y, z = ax, ay, az
        else:
            x, y, z = -ax, -ay, -az
    elif op == V_MULTIPLY_ADD:
        x, y, z = ax * bx + cx, ay * by + cy, az * bz + cz
    elif op == V_DOT_PRODUCT:
        v = ax * bx + ay * by + az * bz
    elif op == V_DISTANCE:
        dx, dy, dz = ax - bx, ay - by, az - bz
        v = math.sqrt(dx * dx + dy * dy + dz * dz)
    elif op == V_LENGTH:
        v = math.sqrt(ax * ax + ay * ay + az * az)
    elif op == V_SCALE:
        x, y, z = ax * s, ay * s, az * s
    elif op == V_NORMALIZE:
        x, y, z = _safe_normalize(ax, ay, az)
    elif op == V_SNAP:
        x = np.floor(f32(safe_divide(ax, bx))) * bx
        y = np.floor(f32(safe_divide(ay, by))) * by
        z = np.floor(f32(safe_divide(az, bz))) * bz
    elif op == V_FLOOR:
        x, y, z = np.floor(ax), np.floor(ay), np.floor(az)
    elif op == V_CEIL:
        x, y, z = np.ceil(ax), np.ceil(ay), np.ceil(az)
    elif op == V_MODULO:
        x, y, z = _safe_fmod(ax, bx), _safe_fmod(ay, by), _safe_fmod(az, bz)
    elif op == V_WRAP:
        x, y, z = _wrap3(ax, bx, cx), _wrap3(ay, by, cy), _wrap3(az, bz, cz)
    elif op == V_FRACTION:
        x, y, z = ax - np.floor(ax), ay - np.floor(ay), az - np.floor(az)
    elif op == V_ABSOLUTE:
        x, y, z = abs(ax), abs(ay), abs(az)
    elif op == V_POWER:
        x, y, z = safe_powf(ax, bx), safe_powf(ay, by), safe_powf(az, bz)
    elif op == V_SIGN:
        x, y, z = compatible_signf(ax), compatible_signf(ay), compatible_signf(az)
    elif op == V_MINIMUM:
        x, y, z = cmin(ax, bx), cmin(ay, by), cmin(az, bz)
    elif op == V_MAXIMUM:
        x, y, z = cmax(ax, bx), cmax(ay, by), cmax(az, bz)
    elif op == V_SINE:
        x, y, z = math.sin(ax), math.sin(ay), math.sin(az)
    elif op == V_COSINE:
        x, y, z = math.cos(ax), math.cos(ay), math.cos(az)
    elif op == V_TANGENT:
        x, y, z = math.tan(ax), math.tan(ay), math.tan(az)
    return x, y, z, v


# --- Map Range and Clamp -----------------------------------------------------------

@nb.njit(cache=True, error_model="numpy")
def clamp_node(kind, v, lo, hi):
    """Cycles' svm_node_clamp: RANGE swaps lo and hi when lo > hi; MINMAX does not
    (lo > hi then gives hi)."""
    if kind == CLAMP_RANGE and lo > hi:
        return clampf(v, hi, lo)
    return clampf(v, lo, hi)


@nb.njit(cache=True, error_model="numpy")
def map_range(kind, v, fmin, fmax, tmin, tmax, steps, clamp):
    """Map Range in float mode (svm_node_map_range), then, when ``clamp``, the Clamp
    node (RANGE, tmin..tmax) that MapRangeNode::expand inserts — for every ``kind``.

    From Min == From Max gives 0 before the clamp (so a clamped node gives the
    To Min..To Max bound nearest 0).
    """
    if fmax != fmin:
        if kind == MAP_STEPPED:
            f = (v - fmin) / (fmax - fmin)
            f = np.floor(f32(f * (steps + 1.0))) / steps if steps > 0.0 else 0.0
        elif kind == MAP_SMOOTHSTEP:
            f = 1.0 - smoothstep(fmax, fmin, v) if fmin > fmax else smoothstep(fmin, fmax, v)
        elif kind == MAP_SMOOTHERSTEP:
            f = 1.0 - _smootherstep(fmax, fmin, v) if fmin > fmax else _smootherstep(fmin, fmax, v)
        else:
            f = (v - fmin) / (fmax - fmin)
        result = tmin + f * (tmax - tmin)
    else:
        result = 0.0
    if clamp:
        return clamp_node(CLAMP_RANGE, result, tmin, tmax)
    return result


@nb.njit(cache=True, error_model="numpy")
def map_range_vector(kind, v, fmin, fmax, tmin, tmax, steps, clamp):
    """One component of Map Range in vector mode (svm_node_vector_map_range); call it
    per component. Unlike float mode: safe_divide (From Min == From Max -> factor 0,
    result To Min), its own smoothstep on the clamped factor, and ``clamp`` only for
    LINEAR and STEPPED."""
    f = safe_divide(v - fmin, fmax - fmin)
    if kind == MAP_STEPPED:
        f = np.floor(f32(f * (steps + 1.0))) / steps if steps > 0.0 else 0.0
    elif kind == MAP_SMOOTHSTEP:
        f = clampf(f, 0.0, 1.0)
        f = (3.0 - 2.0 * f) * (f * f)
    elif kind == MAP_SMOOTHERSTEP:
        f = clampf(f, 0.0, 1.0)
        f = f * f * f * (f * (f * 6.0 - 15.0) + 10.0)
    result = tmin + f * (tmax - tmin)
    if clamp and (kind == MAP_LINEAR or kind == MAP_STEPPED):
        return clampf(result, tmax, tmin) if tmin > tmax else clampf(result, tmin, tmax)
    return result
