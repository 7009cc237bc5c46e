"""One translator per node type: sockets, defaults, opcode and parameters.

``SPECS[type]`` is a ``NodeSpec``: the inputs in register order
``(identifier, kind, default)``, the outputs ``(identifier, kind)``, the opcode
the evaluator (svm.py) switches on, and ``param(params) -> (PARAM, EXTRA)``
turning the node's properties into the instruction's integers (``EXTRA`` may be
filled by ``tables(params) -> float32 array`` the compiler appends to the
constants: ramp and curve tables).

Kinds: F float, V vector, C colour, S closure.  A default that is a string
names what Cycles substitutes for an unlinked socket: ``"@N"`` the shading
normal, ``"@UV"`` the active UV map, ``"@GENERATED"`` generated coordinates,
``"@I"`` the incoming direction, ``"@P"`` the position.
"""
from dataclasses import dataclass, field

import numpy as np

# ---------------------------------------------------------------- opcodes
(OP_NOP, OP_MOVE, OP_CONVERT, OP_SD, OP_ATTR, OP_WMIX, OP_WSCALE, OP_BUMP_ENTER, OP_BUMP_EXIT,
 OP_CLAMP01,
 # converters
 OP_MATH, OP_VMATH, OP_MIX_FLOAT, OP_MIX_VECTOR, OP_MIX_COLOR, OP_MIXRGB, OP_RAMP, OP_CURVE_RGB,
 OP_CURVE_FLOAT, OP_MAP_RANGE, OP_CLAMP, OP_INVERT, OP_GAMMA, OP_BRIGHT, OP_HSV, OP_SEP_RGB,
 OP_COMB_RGB, OP_SEP_HSV, OP_COMB_HSV, OP_SEP_HSL, OP_COMB_HSL, OP_RGBTOBW, OP_MAPPING,
 OP_NORMAL_MAP, OP_BUMP, OP_FRESNEL, OP_LAYER_WEIGHT,
 # inputs
 OP_GEOMETRY, OP_TEXCOORD, OP_OBJINFO, OP_LIGHTPATH,
 # textures
 OP_TEX_IMAGE, OP_CHECKER, OP_GRADIENT, OP_NOISE, OP_VORONOI, OP_WAVE, OP_BRICK, OP_MAGIC,
 OP_WHITE_NOISE,
 # closures
 OP_CL_PRINCIPLED, OP_CL_DIFFUSE, OP_CL_GLOSSY, OP_CL_GLASS, OP_CL_REFRACTION, OP_CL_TRANSPARENT,
 OP_CL_TRANSLUCENT, OP_CL_SHEEN, OP_CL_EMISSION, OP_CL_HOLDOUT, OP_CL_BACKGROUND,
 # appended (opcodes above keep their numbers)
 OP_TEX_ENV, OP_TEX_SKY, OP_TANGENT) = range(64)

# OP_TANGENT param: radial about X / Y / Z of Generated, or the UV map's tangent; TANGENT_DEFAULT
# is the Geometry node's Tangent (radial about Z, dPdu without Generated): what Cycles links to an
# unlinked Tangent socket of a closure
TANGENT_RADIAL_X, TANGENT_RADIAL_Y, TANGENT_RADIAL_Z, TANGENT_UV, TANGENT_DEFAULT = 0, 1, 2, 3, 4

# OP_CONVERT kinds
CONV_C2F, CONV_V2F = 0, 1

# Light Path outputs
LIGHT_PATH_OUTPUTS = ("Is Camera Ray", "Is Shadow Ray", "Is Diffuse Ray", "Is Glossy Ray",
                      "Is Singular Ray", "Is Reflection Ray", "Is Transmission Ray",
                      "Is Volume Scatter Ray", "Ray Length", "Ray Depth", "Diffuse Depth",
                      "Glossy Depth", "Transparent Depth", "Transmission Depth")


@dataclass
class NodeSpec:
    op: int
    inputs: list                      # [(identifier, kind, default)]
    outputs: list                     # [(identifier, kind)]
    param: object = None              # params -> (PARAM, EXTRA); None: (0, 0)
    tables: object = None             # params -> float32 array appended to the constants
    pure: bool = True                 # output depends on its inputs only (foldable)
    closure: bool = False
    notes: list = field(default_factory=list)

    def input_index(self, ident):
        for i, s in enumerate(self.inputs):
            if s[0] == ident:
                return i
        return -1


def _enum(table_name, key, default):
    """params -> (id of params[key] in ops table ``table_name``, 0)."""
    def f(params):
        from . import ops_color, ops_math, ops_procedural  # noqa: F401  (tables live there)
        mod, tab = table_name.split(".")
        table = getattr({"ops_math": ops_math, "ops_color": ops_color,
                         "ops_procedural": ops_procedural}[mod], tab)
        name = str(params.get(key, default))
        if name not in table:
            raise ValueError(f"{key} {name!r}: expected one of {sorted(table)}")
        return table[name], 0
    return f


F, V, C, S = "F", "V", "C", "S"
GREY = (0.8, 0.8, 0.8)
WHITE = (1.0, 1.0, 1.0)
ZERO3 = (0.0, 0.0, 0.0)


def _math_param(p):
    op, _ = _enum("ops_math.MATH_OPS", "operation", "ADD")(p)
    return op, int(bool(p.get("use_clamp", False)))


def _mix_param(p):
    blend, _ = _enum("ops_color.BLEND", "blend_type", "MIX")(p)
    flags = int(bool(p.get("clamp_factor", True))) | (int(bool(p.get("clamp_result", False))) << 1) \
        | (int(p.get("factor_mode", "UNIFORM") == "NON_UNIFORM") << 2)
    return blend, flags


def _mixrgb_param(p):
    blend, _ = _enum("ops_color.BLEND", "blend_type", "MIX")(p)
    return blend, int(bool(p.get("use_clamp", False))) << 1 | 1


def _ramp_tables(p):
    from .ops_color import ramp_table
    els = p.get("elements") or [[0.0, 0, 0, 0, 1], [1.0, 1, 1, 1, 1]]
    return ramp_table(els, p.get("interpolation", "LINEAR"), p.get("color_mode", "RGB"),
                      p.get("hue_interpolation", "NEAR"))


def _ramp_param(p):
    return int(p.get("interpolation", "LINEAR") != "CONSTANT"), 0


def _curve_tables(p):
    """[min_x, max_x] then the (TABLE_SIZE, 4) lookup table (ops_color.pack_table).

    ``p["table"]``: what Cycles' kernel looks up, TABLE_SIZE rows sampled at
    x_i = min_x + i / (TABLE_SIZE - 1) (max_x - min_x): RGB / Vector Curves
    rows of 3 (RGB: R(C(x)), G(C(x)), B(C(x))), Float Curve one float per row;
    ``p["range"]`` = [min_x, max_x] (addon/export/shader.py ``_curves``).
    Without a table: the identity over [0, 1]."""
    from .ops_color import TABLE_SIZE, pack_table
    lo, hi = p.get("range", (0.0, 1.0))
    tab = p.get("table")
    if tab is None:
        tab = np.linspace(lo, hi, TABLE_SIZE)
    tab = np.asarray(tab, np.float64)
    if tab.ndim == 2 and tab.shape[1] == 1:
        tab = tab[:, 0]
    return np.concatenate([np.asarray([lo, hi], np.float32), pack_table(tab).reshape(-1)])


def _curve_param(p):
    return int(bool(p.get("extrapolate", True))), 0


def _map_range_param(p):
    kind, _ = _enum("ops_math.MAP_RANGE", "interpolation_type", "LINEAR")(p)
    dt = str(p.get("data_type", "FLOAT"))
    if dt not in ("FLOAT", "FLOAT_VECTOR"):
        raise ValueError(f"data_type {dt!r}: expected one of ['FLOAT', 'FLOAT_VECTOR']")
    return kind | (int(dt == "FLOAT_VECTOR") << 4), int(bool(p.get("clamp", True)))


def _image_param(p):
    from .texture import EXTENSION, INTERPOLATION
    interp = INTERPOLATION.get(str(p.get("interpolation", "Linear")))
    ext = EXTENSION.get(str(p.get("extension", "REPEAT")))
    if interp is None:
        raise ValueError(f"interpolation {p.get('interpolation')!r}: expected one of {sorted(INTERPOLATION)}")
    if ext is None:
        raise ValueError(f"extension {p.get('extension')!r}: expected one of {sorted(EXTENSION)}")
    return interp | (ext << 4) | (int(p.get("alpha_output", 1)) << 8), int(p.get("image", -1))


ENV_PROJECTION = ("EQUIRECTANGULAR", "MIRROR_BALL")


def _env_param(p):
    """Environment Texture: the image lookup's PARAM (interpolation, REPEAT, alpha) with
    the projection in bit 9."""
    proj = str(p.get("projection", "EQUIRECTANGULAR"))
    if proj not in ENV_PROJECTION:
        raise ValueError(f"projection {proj!r}: expected one of {list(ENV_PROJECTION)}")
    q = dict(p)
    q["extension"] = "REPEAT"                 # Cycles' EnvironmentTextureNode: always periodic
    param, image = _image_param(q)
    return param | (ENV_PROJECTION.index(proj) << 9), image


def _sky_param(p):
    from ..sky import SKY_ALIASES, SKY_TYPES
    t = str(p.get("sky_type", "MULTIPLE_SCATTERING"))
    t = SKY_ALIASES.get(t, t)
    if t not in SKY_TYPES:
        raise ValueError(f"sky_type {t!r}: expected one of {list(SKY_TYPES)}")
    return SKY_TYPES.index(t), 0


def _sky_tables(p):
    from ..sky import sky_table
    return sky_table(p)


def _const(key, allowed, shift=0):
    def f(p):
        v = str(p.get(key, allowed[0]))
        if v not in allowed:
            raise ValueError(f"{key} {v!r}: expected one of {list(allowed)}")
        return allowed.index(v), 0
    return f


TEX_VEC = ("Vector", V, "@GENERATED")
PRINCIPLED_INPUTS = [
    ("Base Color", C, GREY), ("Metallic", F, 0.0), ("Roughness", F, 0.5), ("IOR", F, 1.5),
    ("Alpha", F, 1.0), ("Normal", V, "@N"), ("Specular IOR Level", F, 0.5),
    ("Specular Tint", C, WHITE), ("Transmission Weight", F, 0.0), ("Emission Color", C, WHITE),
    ("Emission Strength", F, 0.0), ("Coat Weight", F, 0.0), ("Sheen Weight", F, 0.0),
    ("Subsurface Weight", F, 0.0), ("Anisotropic", F, 0.0), ("Coat Roughness", F, 0.03),
    ("Coat IOR", F, 1.5), ("Coat Tint", C, WHITE), ("Sheen Roughness", F, 0.5),
    ("Sheen Tint", C, WHITE), ("Weight", F, 1.0), ("Diffuse Roughness", F, 0.0),
    ("Anisotropic Rotation", F, 0.0), ("Tangent", V, "@T"), ("Coat Normal", V, "@N")]
# inputs the closure models only approximately or not at all: warn when set
PRINCIPLED_LEFT_OUT = {"Subsurface Weight": 0.0}

SPECS = {
    # ------------------------------------------------------------ values
    "VALUE": NodeSpec(OP_NOP, [], [("Value", F)]),
    "RGB": NodeSpec(OP_NOP, [], [("Color", C)]),
    # ------------------------------------------------------------ converters
    "MATH": NodeSpec(OP_MATH, [("Value", F, 0.5), ("Value_001", F, 0.5), ("Value_002", F, 0.0)],
                     [("Value", F)], _math_param),
    "VECT_MATH": NodeSpec(OP_VMATH, [("Vector", V, ZERO3), ("Vector_001", V, ZERO3),
                                     ("Vector_002", V, ZERO3), ("Scale", F, 1.0)],
                          [("Vector", V), ("Value", F)], _enum("ops_math.VECTOR_MATH_OPS", "operation", "ADD")),
    "MIX": NodeSpec(OP_MIX_COLOR, [("Factor_Float", F, 0.5), ("Factor_Vector", V, (0.5, 0.5, 0.5)),
                                   ("A_Float", F, 0.0), ("B_Float", F, 0.0), ("A_Vector", V, ZERO3),
                                   ("B_Vector", V, ZERO3), ("A_Color", C, (0.5, 0.5, 0.5)),
                                   ("B_Color", C, (0.5, 0.5, 0.5))],
                    [("Result_Float", F), ("Result_Vector", V), ("Result_Color", C)], _mix_param),
    "MIX_RGB": NodeSpec(OP_MIXRGB, [("Fac", F, 0.5), ("Color1", C, (0.5, 0.5, 0.5)),
                                    ("Color2", C, (0.5, 0.5, 0.5))], [("Color", C)], _mixrgb_param),
    "VALTORGB": NodeSpec(OP_RAMP, [("Fac", F, 0.5)], [("Color", C), ("Alpha", F)], _ramp_param,
                         _ramp_tables),
    "CURVE_RGB": NodeSpec(OP_CURVE_RGB, [("Fac", F, 1.0), ("Color", C, WHITE)], [("Color", C)],
                          _curve_param, _curve_tables),
    "CURVE_VEC": NodeSpec(OP_CURVE_RGB, [("Fac", F, 1.0), ("Vector", V, ZERO3)], [("Vector", V)],
                          _curve_param, _curve_tables),
    "CURVE_FLOAT": NodeSpec(OP_CURVE_FLOAT, [("Factor", F, 1.0), ("Value", F, 1.0)], [("Value", F)],
                            _curve_param, _curve_tables),
    "MAP_RANGE": NodeSpec(OP_MAP_RANGE, [("Value", F, 1.0), ("From Min", F, 0.0), ("From Max", F, 1.0),
                                         ("To Min", F, 0.0), ("To Max", F, 1.0), ("Steps", F, 4.0),
                                         ("Vector", V, ZERO3), ("From_Min_FLOAT3", V, ZERO3),
                                         ("From_Max_FLOAT3", V, WHITE), ("To_Min_FLOAT3", V, ZERO3),
                                         ("To_Max_FLOAT3", V, WHITE),
                                         ("Steps_FLOAT3", V, (4.0, 4.0, 4.0))],
                          [("Result", F), ("Vector", V)], _map_range_param),
    "CLAMP": NodeSpec(OP_CLAMP, [("Value", F, 1.0), ("Min", F, 0.0), ("Max", F, 1.0)], [("Result", F)],
                      _enum("ops_math.CLAMP", "clamp_type", "MINMAX")),
    "INVERT": NodeSpec(OP_INVERT, [("Fac", F, 1.0), ("Color", C, ZERO3)], [("Color", C)]),
    "GAMMA": NodeSpec(OP_GAMMA, [("Color", C, WHITE), ("Gamma", F, 1.0)], [("Color", C)]),
    "BRIGHTCONTRAST": NodeSpec(OP_BRIGHT, [("Color", C, WHITE), ("Bright", F, 0.0), ("Contrast", F, 0.0)],
                               [("Color", C)]),
    "HUE_SAT": NodeSpec(OP_HSV, [("Hue", F, 0.5), ("Saturation", F, 1.0), ("Value", F, 1.0),
                                 ("Fac", F, 1.0), ("Color", C, GREY)], [("Color", C)]),
    "SEPRGB": NodeSpec(OP_SEP_RGB, [("Image", C, GREY)], [("R", F), ("G", F), ("B", F)]),
    "COMBRGB": NodeSpec(OP_COMB_RGB, [("R", F, 0.0), ("G", F, 0.0), ("B", F, 0.0)], [("Image", C)]),
    "SEPXYZ": NodeSpec(OP_SEP_RGB, [("Vector", V, ZERO3)], [("X", F), ("Y", F), ("Z", F)]),
    "COMBXYZ": NodeSpec(OP_COMB_RGB, [("X", F, 0.0), ("Y", F, 0.0), ("Z", F, 0.0)], [("Vector", V)]),
    "SEPHSV": NodeSpec(OP_SEP_RGB, [("Color", C, GREY)], [("H", F), ("S", F), ("V", F)],
                       lambda p: (1, 0)),
    "COMBHSV": NodeSpec(OP_COMB_RGB, [("H", F, 0.0), ("S", F, 0.0), ("V", F, 0.0)], [("Color", C)],
                        lambda p: (1, 0)),
    "SEPARATE_COLOR": NodeSpec(OP_SEP_RGB, [("Color", C, GREY)], [("Red", F), ("Green", F), ("Blue", F)],
                               _const("mode", ("RGB", "HSV", "HSL"))),
    "COMBINE_COLOR": NodeSpec(OP_COMB_RGB, [("Red", F, 0.0), ("Green", F, 0.0), ("Blue", F, 0.0)],
                              [("Color", C)], _const("mode", ("RGB", "HSV", "HSL"))),
    "RGBTOBW": NodeSpec(OP_RGBTOBW, [("Color", C, (0.5, 0.5, 0.5))], [("Val", F)]),
    "MAPPING": NodeSpec(OP_MAPPING, [("Vector", V, ZERO3), ("Location", V, ZERO3), ("Rotation", V, ZERO3),
                                     ("Scale", V, WHITE)], [("Vector", V)],
                        _const("vector_type", ("POINT", "TEXTURE", "VECTOR", "NORMAL"))),
    "FRESNEL": NodeSpec(OP_FRESNEL, [("IOR", F, 1.5), ("Normal", V, "@N")], [("Fac", F)], pure=False),
    "LAYER_WEIGHT": NodeSpec(OP_LAYER_WEIGHT, [("Blend", F, 0.5), ("Normal", V, "@N")],
                             [("Fresnel", F), ("Facing", F)], pure=False),
    "NORMAL_MAP": NodeSpec(OP_NORMAL_MAP, [("Strength", F, 1.0), ("Color", C, (0.5, 0.5, 1.0))],
                           [("Normal", V)], _const("space", ("TANGENT", "OBJECT", "WORLD",
                                                             "BLENDER_OBJECT", "BLENDER_WORLD")),
                           pure=False),
    "BUMP": NodeSpec(OP_BUMP, [("Strength", F, 1.0), ("Distance", F, 1.0), ("Filter Width", F, 0.1),
                               ("Height", F, 1.0), ("Normal", V, "@N")], [("Normal", V)],
                     lambda p: (int(bool(p.get("invert", False))), 0), pure=False),
    # ------------------------------------------------------------ inputs
    "NEW_GEOMETRY": NodeSpec(OP_GEOMETRY, [], [("Position", V), ("Normal", V), ("Tangent", V),
                                               ("True Normal", V), ("Incoming", V), ("Parametric", V),
                                               ("Backfacing", F), ("Pointiness", F),
                                               ("Random Per Island", F)], pure=False),
    # Cycles' svm_node_tangent: radial about an axis of Generated, or the UV map's tangent
    "TANGENT": NodeSpec(OP_TANGENT, [], [("Tangent", V)],
                        lambda p: (TANGENT_UV if p.get("direction_type", "RADIAL") == "UV_MAP" else
                                   {"X": 0, "Y": 1, "Z": 2}.get(p.get("axis", "Z"), 2), 0), pure=False),
    "TEX_COORD": NodeSpec(OP_TEXCOORD, [], [("Generated", V), ("Normal", V), ("UV", V), ("Object", V),
                                            ("Camera", V), ("Window", V), ("Reflection", V)], pure=False),
    "UVMAP": NodeSpec(OP_ATTR, [], [("UV", V)], pure=False),
    "ATTRIBUTE": NodeSpec(OP_ATTR, [], [("Color", C), ("Vector", V), ("Fac", F), ("Alpha", F)], pure=False),
    "VERTEX_COLOR": NodeSpec(OP_ATTR, [], [("Color", C), ("Alpha", F)], pure=False),
    "OBJECT_INFO": NodeSpec(OP_OBJINFO, [], [("Location", V), ("Color", C), ("Alpha", F),
                                             ("Object Index", F), ("Material Index", F), ("Random", F)],
                            pure=False),
    "LIGHT_PATH": NodeSpec(OP_LIGHTPATH, [], [(n, F) for n in LIGHT_PATH_OUTPUTS], pure=False),
    # ------------------------------------------------------------ textures
    "TEX_IMAGE": NodeSpec(OP_TEX_IMAGE, [("Vector", V, "@UV")], [("Color", C), ("Alpha", F)],
                          _image_param, pure=False),
    # Cycles' LINK_POSITION default: the hit position, in a world the ray direction
    "TEX_ENVIRONMENT": NodeSpec(OP_TEX_ENV, [("Vector", V, "@P")], [("Color", C), ("Alpha", F)],
                                _env_param, pure=False),
    # Sky Texture: the table (engine/sky.py sky_table: the precomputed sky image and the
    # sun disc's parameters) goes to the constants; the Vector defaults to the world
    # direction, as Cycles' LINK_TEXTURE_GENERATED gives in a world
    "TEX_SKY": NodeSpec(OP_TEX_SKY, [("Vector", V, "@P")], [("Color", C)], _sky_param,
                        _sky_tables, pure=False),
    "TEX_CHECKER": NodeSpec(OP_CHECKER, [TEX_VEC, ("Color1", C, GREY), ("Color2", C, (0.2, 0.2, 0.2)),
                                         ("Scale", F, 5.0)], [("Color", C), ("Fac", F)]),
    "TEX_GRADIENT": NodeSpec(OP_GRADIENT, [TEX_VEC], [("Color", C), ("Fac", F)],
                             _enum("ops_procedural.GRADIENT", "gradient_type", "LINEAR")),
    "TEX_NOISE": NodeSpec(OP_NOISE, [TEX_VEC, ("W", F, 0.0), ("Scale", F, 5.0), ("Detail", F, 2.0),
                                     ("Roughness", F, 0.5), ("Lacunarity", F, 2.0), ("Offset", F, 0.0),
                                     ("Gain", F, 1.0), ("Distortion", F, 0.0)],
                          [("Fac", F), ("Color", C)],
                          lambda p: (int(str(p.get("noise_dimensions", "3D"))[0]),
                                     _enum("ops_procedural.NOISE_TYPES", "noise_type", "FBM")(p)[0]
                                     | (int(bool(p.get("normalize", True))) << 8)
                                     | (int(not p.get("color_output", True)) << 9))),
    "TEX_WHITE_NOISE": NodeSpec(OP_WHITE_NOISE, [TEX_VEC, ("W", F, 0.0)], [("Value", F), ("Color", C)],
                                lambda p: (int(str(p.get("noise_dimensions", "3D"))[0]), 0)),
    "TEX_VORONOI": NodeSpec(OP_VORONOI, [TEX_VEC, ("W", F, 0.0), ("Scale", F, 5.0), ("Detail", F, 0.0),
                                         ("Roughness", F, 0.5), ("Lacunarity", F, 2.0),
                                         ("Smoothness", F, 1.0), ("Exponent", F, 0.5),
                                         ("Randomness", F, 1.0)],
                            [("Distance", F), ("Color", C), ("Position", V), ("W", F), ("Radius", F)],
                            lambda p: (int(str(p.get("voronoi_dimensions", "3D"))[0]),
                                       _enum("ops_procedural.VORONOI_FEATURES", "feature", "F1")(p)[0]
                                       | (_enum("ops_procedural.VORONOI_METRICS", "distance", "EUCLIDEAN")(p)[0] << 8)
                                       | (int(bool(p.get("normalize", False))) << 16))),
    "TEX_WAVE": NodeSpec(OP_WAVE, [TEX_VEC, ("Scale", F, 5.0), ("Distortion", F, 0.0), ("Detail", F, 2.0),
                                   ("Detail Scale", F, 1.0), ("Detail Roughness", F, 0.5),
                                   ("Phase Offset", F, 0.0)], [("Color", C), ("Fac", F)],
                         lambda p: (_enum("ops_procedural.WAVE_TYPES", "wave_type", "BANDS")(p)[0],
                                    _enum("ops_procedural.WAVE_BANDS_DIRECTIONS", "bands_direction", "X")(p)[0]
                                    | (_enum("ops_procedural.WAVE_RINGS_DIRECTIONS", "rings_direction", "X")(p)[0] << 8)
                                    | (_enum("ops_procedural.WAVE_PROFILES", "wave_profile", "SIN")(p)[0] << 16))),
    "TEX_BRICK": NodeSpec(OP_BRICK, [TEX_VEC, ("Color1", C, GREY), ("Color2", C, (0.2, 0.2, 0.2)),
                                     ("Mortar", C, ZERO3), ("Scale", F, 5.0), ("Mortar Size", F, 0.02),
                                     ("Mortar Smooth", F, 0.0), ("Bias", F, 0.0), ("Brick Width", F, 0.5),
                                     ("Row Height", F, 0.25)], [("Color", C), ("Fac", F)],
                          lambda p: (int(p.get("offset_frequency", 2)) | (int(p.get("squash_frequency", 2)) << 8),
                                     0),
                          lambda p: np.asarray([p.get("offset", 0.5), p.get("squash", 1.0)], np.float32)),
    "TEX_MAGIC": NodeSpec(OP_MAGIC, [TEX_VEC, ("Scale", F, 5.0), ("Distortion", F, 1.0)],
                          [("Color", C), ("Fac", F)], lambda p: (int(p.get("turbulence_depth", 2)), 0)),
    # ------------------------------------------------------------ closures
    "BSDF_PRINCIPLED": NodeSpec(OP_CL_PRINCIPLED, PRINCIPLED_INPUTS, [("BSDF", S)],
                                lambda p: (int(p.get("distribution", "MULTI_GGX") == "MULTI_GGX"), 0),
                                closure=True),
    "BSDF_DIFFUSE": NodeSpec(OP_CL_DIFFUSE, [("Color", C, GREY), ("Roughness", F, 0.0),
                                            ("Normal", V, "@N")], [("BSDF", S)], closure=True),
    "BSDF_GLOSSY": NodeSpec(OP_CL_GLOSSY, [("Color", C, GREY), ("Roughness", F, 0.5),
                                          ("Normal", V, "@N"), ("Anisotropy", F, 0.0), ("Rotation", F, 0.0),
                                          ("Tangent", V, "@T")], [("BSDF", S)],
                            lambda p: (int(p.get("distribution", "MULTI_GGX") == "MULTI_GGX"), 0),
                            closure=True),
    "BSDF_GLASS": NodeSpec(OP_CL_GLASS, [("Color", C, WHITE), ("Roughness", F, 0.0), ("IOR", F, 1.5),
                                        ("Normal", V, "@N")], [("BSDF", S)],
                           lambda p: (int(p.get("distribution", "MULTI_GGX") == "MULTI_GGX"), 0),
                           closure=True),
    "BSDF_REFRACTION": NodeSpec(OP_CL_REFRACTION, [("Color", C, WHITE), ("Roughness", F, 0.0),
                                                  ("IOR", F, 1.45), ("Normal", V, "@N")], [("BSDF", S)],
                                closure=True),
    "BSDF_TRANSPARENT": NodeSpec(OP_CL_TRANSPARENT, [("Color", C, WHITE)], [("BSDF", S)], closure=True),
    "BSDF_TRANSLUCENT": NodeSpec(OP_CL_TRANSLUCENT, [("Color", C, GREY), ("Normal", V, "@N")],
                                 [("BSDF", S)], closure=True),
    # distribution: 0 microfiber (Cycles' Sheen, LTC), 1 Ashikhmin velvet
    "BSDF_SHEEN": NodeSpec(OP_CL_SHEEN, [("Color", C, GREY), ("Roughness", F, 0.5), ("Normal", V, "@N")],
                           [("BSDF", S)], _const("distribution", ("MICROFIBER", "ASHIKHMIN")),
                           closure=True),
    # Blender 3.x Velvet BSDF: Ashikhmin velvet, Sigma = the roughness
    "BSDF_VELVET": NodeSpec(OP_CL_SHEEN, [("Color", C, GREY), ("Sigma", F, 1.0), ("Normal", V, "@N")],
                            [("BSDF", S)], lambda p: (1, 0), closure=True),
    "EMISSION": NodeSpec(OP_CL_EMISSION, [("Color", C, WHITE), ("Strength", F, 1.0)], [("Emission", S)],
                         closure=True),
    "BACKGROUND": NodeSpec(OP_CL_BACKGROUND, [("Color", C, GREY), ("Strength", F, 1.0)],
                           [("Background", S)], closure=True),
    "HOLDOUT": NodeSpec(OP_CL_HOLDOUT, [], [("Holdout", S)], closure=True),
    "MIX_SHADER": NodeSpec(OP_WMIX, [("Fac", F, 0.5)], [("Shader", S)], closure=True),
    "ADD_SHADER": NodeSpec(OP_NOP, [], [("Shader", S)], closure=True),
}
SPECS["BSDF_ANISOTROPIC"] = SPECS["BSDF_GLOSSY"]
SPECS["SEPARATE_XYZ"] = SPECS["SEPXYZ"]
SPECS["COMBINE_XYZ"] = SPECS["COMBXYZ"]


def spec_of(type_):
    return SPECS.get(type_)
