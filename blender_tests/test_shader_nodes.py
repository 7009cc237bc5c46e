"""Every shader node against Cycles, pixel by pixel.

For each node family one scene: a grid of camera-facing planes (one per
operation / blend mode / variant), each showing ``Emission(node output)``,
rendered by Cycles and by illum (PATH, one sample per pixel, max_depth 0,
Gaussian filter 0.01 px: one centred sample) through ``bpy.ops.render``,
both as linear EXR.  Every plane is compared on its own pixels:
``max |illum - Cycles| <= 1e-4`` (2e-3 for filtered image textures).

Inputs are driven by the coordinates, the way users build it: Texture
Coordinate → Separate XYZ → Math.  The 0.01 px Gaussian still jitters a
sample by a few thousandths of a pixel, different in each renderer, which on
a steep ramp would differ by more than 1e-4 for a correct evaluator.  So the
driving coordinates are *quantized per pixel* (``floor(u · n)``, a plane of
n × n pixels): every pixel of a plane sees one exact input value in both
renderers, ``start + i · step`` for pixel column i (and row j for the second
input), whatever the sub-pixel jitter.  Nodes whose output is a continuous
geometric quantity (position, normals, incoming, UV, attributes) use gentle
ramps instead: small pixels in world units, UVs and attributes that vary
little per pixel.

Outputs that can be negative are shown with an offset added (Vector Math Add);
``emission/negative`` checks that negative emission renders as Cycles does.

Families (one render each): math, emission, vector_math, mix, mixrgb,
color_ramp, curves, color, sepcomb, clamp_map_range, checker_gradient_magic,
noise, voronoi, wave, brick_white_noise, geometry, tangent, texture_coordinate,
object_info, attributes, light_path, mapping, fresnel_layer_weight(_perspective),
image_sampling, image_formats, normal_map, bump, bump_noise, groups.

Variants that do not match yet are ``xfail(strict=True)`` with the reason
(``XFAIL``); on a failure both images, their difference and every plane's
error are kept under ``blender_tests/_failures/shader_nodes/``.
"""
import math
import pathlib
import time

import numpy as np
import pytest

bpy = pytest.importorskip("bpy", reason="bpy (Blender as a Python module) is not installed; "
                                        "pip install bpy==5.0.1 to run the shader node tests")

pytestmark = pytest.mark.blender

TOL = 1e-4              # per-pixel absolute agreement
TOL_FILTERED = 2e-3     # filtered (Linear / Cubic / Smart) image textures
# Texture Coordinate > Window changes by 1/W (≈ 0.013 here) per pixel: illum's one sample through
# the 0.01-px Gaussian filter lands up to ~0.015 px off the pixel centre (Cycles' first sample
# is centred), so the two agree to ~0.015/W ≈ 2e-4, not 1e-4 (measured 1.5e-4 and 2.1e-4)
TOL_WINDOW = 3e-4
FAILURES = pathlib.Path(__file__).resolve().parent / "_failures" / "shader_nodes"


# ==================================================================== scene building
def _new_material(name):
    m = bpy.data.materials.new(name)
    if bpy.app.version < (5, 0, 0):
        m.use_nodes = True
    nt = m.node_tree
    for n in list(nt.nodes):
        if n.type != "OUTPUT_MATERIAL":
            nt.nodes.remove(n)
    return m


def _sock(node, ident, outputs=True):
    """A node's socket by identifier (or by name), outputs or inputs."""
    socks = node.outputs if outputs else node.inputs
    for s in socks:
        if s.identifier == ident and s.enabled:
            return s
    for s in socks:
        if s.identifier == ident:
            return s
    return socks[ident]


class Mat:
    """One plane's material: node helpers and the pixel-quantized coordinates.

    ``qx(start, step)`` / ``qy(start, step)``: ``start + i · step`` where i is the
    pixel column / row (from the bottom) of the plane: the same value for the
    whole pixel in both renderers.
    """

    def __init__(self, name, n):
        self.mat = _new_material(name)
        self.nt = self.mat.node_tree
        self.n = n
        self._uv = None
        self._q = {}

    def node(self, kind, inputs=None, **props):
        nd = self.nt.nodes.new(kind)
        for k, v in props.items():
            setattr(nd, k, v)
        for k, v in (inputs or {}).items():
            self.put(v, _sock(nd, k, outputs=False))
        return nd

    def put(self, v, sock):
        """Link socket ``v`` into ``sock`` or set its default value."""
        if isinstance(v, bpy.types.NodeSocket):
            self.nt.links.new(v, sock)
        elif isinstance(v, bpy.types.Node):
            self.nt.links.new(v.outputs[0], sock)
        else:
            if isinstance(v, (tuple, list)) and len(v) == 3 and sock.type == "RGBA":
                v = (*v, 1.0)
            sock.default_value = v

    def out(self, nd, ident):
        return _sock(nd, ident)

    def uv(self):
        if self._uv is None:
            tc = self.node("ShaderNodeTexCoord")
            self._uv = self.node("ShaderNodeSeparateXYZ", {"Vector": tc.outputs["UV"]})
        return self._uv

    def _index(self, axis):
        """floor(uv[axis] · n): the pixel index along the axis."""
        key = ("i", axis)
        if key not in self._q:
            mul = self.math("MULTIPLY", self.uv().outputs[axis], float(self.n))
            self._q[key] = self.math("FLOOR", mul)
        return self._q[key]

    def q(self, axis, start, step):
        key = (axis, start, step)
        if key not in self._q:
            self._q[key] = self.math("MULTIPLY_ADD", self._index(axis), float(step), float(start))
        return self._q[key]

    def qx(self, start, step):
        return self.q(0, start, step)

    def qy(self, start, step):
        return self.q(1, start, step)

    def ql(self, start, step):
        """``start + (j · n + i) · step``: n² distinct values over the plane."""
        key = ("l", start, step)
        if key not in self._q:
            self._q[key] = self.math("MULTIPLY_ADD", self._index(1), float(step * self.n),
                                     self.qx(start, step))
        return self._q[key]

    def math(self, op, a, b=0.5, c=0.0, clamp=False):
        nd = self.node("ShaderNodeMath", operation=op, use_clamp=clamp)
        for s, v in zip(nd.inputs, (a, b, c)):
            self.put(v, s)
        return nd.outputs[0]

    def xyz(self, x, y, z):
        return self.node("ShaderNodeCombineXYZ", {"X": x, "Y": y, "Z": z}).outputs[0]

    def emit(self, sock, offset=0.0):
        """Emission(sock), plus ``offset`` on every channel (illum's Emission drops
        negative colours: see the ``emission/negative`` variant); ``sock`` may be a
        pair (colour, strength)."""
        strength = 1.0
        if isinstance(sock, tuple):
            sock, strength = sock
        if offset:
            sock = self.node("ShaderNodeVectorMath", {"Vector": sock,
                                                      "Vector_001": (offset,) * 3},
                             operation="ADD").outputs[0]
        em = self.node("ShaderNodeEmission")
        self.put(sock, em.inputs["Color"])
        self.put(strength, em.inputs["Strength"])
        out = next(n for n in self.nt.nodes if n.type == "OUTPUT_MATERIAL")
        self.nt.links.new(em.outputs[0], out.inputs["Surface"])


class Variant:
    """One plane: ``build(m) -> socket`` (or (colour, strength)) shown by Emission;
    ``make(family, k, material) -> object`` builds a special object instead of the
    cell's plane; ``setup(obj)`` edits the object after it is made (attributes);
    ``tol`` its tolerance."""

    def __init__(self, name, build, setup=None, tol=TOL, make=None, half=False):
        self.name, self.build, self.setup, self.tol, self.make = name, build, setup, tol, make
        self.half = half          # texels Cycles stores as half: one half ULP of slack


def _plane_mesh(name, half):
    me = bpy.data.meshes.new(name)
    me.from_pydata([(-half, -half, 0), (half, -half, 0), (half, half, 0), (-half, half, 0)], [],
                   [(0, 1, 2, 3)])
    me.update()
    uv = me.uv_layers.new(name="UVMap")
    uv.data.foreach_set("uv", np.array([0, 0, 1, 0, 1, 1, 0, 1], np.float32))
    return me


class Family:
    """A grid of planes (n × n pixels each, 1-pixel gaps) under an orthographic camera
    looking down -Z; ``px`` world units per pixel; ``camera(family, cam)`` may change
    the camera; ``offset`` is added to every colour shown (outputs that go negative)."""

    def __init__(self, name, variants, n=16, cols=None, px=0.01, camera=None, offset=0.0):
        self.name, self.variants, self.n, self.px = name, variants, n, px
        self.offset = offset
        self.cols = cols or max(1, int(math.ceil(math.sqrt(len(variants)))))
        self.rows = int(math.ceil(len(variants) / self.cols))
        self.camera = camera

    @property
    def size(self):
        return self.cols * (self.n + 1) + 1, self.rows * (self.n + 1) + 1

    def cell(self, k):
        """(x0, y0) pixel of variant k's top-left corner (image rows from the top)."""
        c, r = k % self.cols, k // self.cols
        return 1 + c * (self.n + 1), 1 + r * (self.n + 1)

    def centre(self, k):
        W, H = self.size
        x0, y0 = self.cell(k)
        return ((x0 + self.n / 2 - W / 2) * self.px, (H / 2 - y0 - self.n / 2) * self.px)

    def build(self):
        bpy.ops.wm.read_factory_settings(use_empty=True)
        import addon
        addon.register()
        sc = bpy.context.scene
        W, H = self.size
        sc.render.resolution_x, sc.render.resolution_y = W, H
        sc.render.resolution_percentage = 100
        half = self.n * self.px / 2
        for k, v in enumerate(self.variants):
            m = Mat(f"{self.name}:{v.name}", self.n)
            m.emit(v.build(m), self.offset)
            if v.make is not None:
                ob = v.make(self, k, m.mat)
            else:
                me = _plane_mesh(f"P{k}", half)
                me.materials.append(m.mat)
                ob = bpy.data.objects.new(f"P{k}", me)
                sc.collection.objects.link(ob)
                cx, cy = self.centre(k)
                ob.location = (cx, cy, 0.0)
            if v.setup is not None:
                v.setup(ob)
        cd = bpy.data.cameras.new("Cam")
        cd.type = "ORTHO"
        cd.ortho_scale = max(W, H) * self.px
        cam = bpy.data.objects.new("Cam", cd)
        cam.location = (0.0, 0.0, 1.0)
        sc.collection.objects.link(cam)
        sc.camera = cam
        if self.camera is not None:
            self.camera(self, cam)
        return sc

    def render(self):
        from reference.cycles import configure_cycles, render_bpy
        sc = self.build()
        t0 = time.perf_counter()
        configure_cycles(sc, 1)
        ref = render_bpy(sc)[..., :3].astype(np.float64)
        t1 = time.perf_counter()
        sc.render.engine = "ILLUM"
        s = sc.illum
        s.mode, s.samples, s.max_depth = "PATH", 1, 0
        s.filter_type, s.filter_width = "GAUSSIAN", 0.01
        got = render_bpy(sc)[..., :3].astype(np.float64)
        t2 = time.perf_counter()
        errs = {}
        for k, v in enumerate(self.variants):
            x0, y0 = self.cell(k)
            sl = (slice(y0, y0 + self.n), slice(x0, x0 + self.n))
            d = np.abs(got[sl] - ref[sl])
            if v.half:
                d = np.maximum(d - half_ulp(ref[sl] - self.offset), 0.0)
            d = np.where(np.isnan(d), np.inf, d)
            j = np.unravel_index(int(np.argmax(d)), d.shape)
            errs[v.name] = dict(err=float(d.max()), tol=v.tol, at=(int(j[1]), self.n - 1 - int(j[0])),
                                channel=int(j[2]), ref=ref[sl][j[0], j[1]].tolist(),
                                got=got[sl][j[0], j[1]].tolist())
        return dict(errs=errs, ref=ref, got=got, seconds=(t1 - t0, t2 - t1))


def half_ulp(x):
    """The spacing of float16 values at |x| (2^-24 below the normal range)."""
    a = np.abs(np.asarray(x, np.float64))
    e = np.floor(np.log2(np.maximum(a, 2.0 ** -14)))
    return 2.0 ** (e - 10)


# ==================================================================== families
FAMILIES = {}


def family(name, **opts):
    def deco(fn):
        FAMILIES[name] = (fn, opts)
        return fn
    return deco


# ------------------------------------------------------------------ Math
MATH_OPS = ["ADD", "SUBTRACT", "MULTIPLY", "DIVIDE", "MULTIPLY_ADD", "POWER", "LOGARITHM", "SQRT",
            "INVERSE_SQRT", "ABSOLUTE", "EXPONENT", "MINIMUM", "MAXIMUM", "LESS_THAN",
            "GREATER_THAN", "SIGN", "COMPARE", "SMOOTH_MIN", "SMOOTH_MAX", "ROUND", "FLOOR", "CEIL",
            "TRUNC", "FRACT", "MODULO", "FLOORED_MODULO", "WRAP", "SNAP", "PINGPONG", "SINE",
            "COSINE", "TANGENT", "ARCSINE", "ARCCOSINE", "ARCTANGENT", "ARCTAN2", "SINH", "COSH",
            "TANH", "RADIANS", "DEGREES"]


def _math_variant(op, clamp=False):
    def build(m):
        a = m.qx(-2.0, 0.25)           # -2 .. 1.75, 0 included
        b = m.qy(-1.5, 0.25)           # -1.5 .. 2.25
        c = 0.5 if op != "WRAP" else -0.75
        if op in ("DEGREES",):
            a = m.qx(-0.125, 1 / 64)
        return m.math(op, a, b, c, clamp=clamp)
    return Variant(op + (" clamp" if clamp else ""), build)


@family("math", offset=16.0)
def math_family():
    vs = [_math_variant(op) for op in MATH_OPS]
    vs += [_math_variant(op, clamp=True) for op in ("ADD", "MULTIPLY", "SUBTRACT", "SINE")]
    return vs



# ------------------------------------------------------------------ Emission
@family("emission")
def emission_family():
    return [
        Variant("positive", lambda m: m.xyz(m.qx(0.0, 0.25), m.qy(0.0, 0.5), 2.0)),
        Variant("negative", lambda m: m.xyz(m.qx(-2.0, 0.25), m.qy(-1.0, 0.125), -0.5)),
        Variant("strength", lambda m: (m.xyz(m.qx(0.0, 0.25), 0.5, 1.0), m.qy(-0.5, 0.25))),
        Variant("float colour", lambda m: m.qx(0.0, 0.25)),
    ]


# ------------------------------------------------------------------ Vector Math
VMATH_OPS = ["ADD", "SUBTRACT", "MULTIPLY", "DIVIDE", "MULTIPLY_ADD", "CROSS_PRODUCT", "PROJECT",
             "REFLECT", "REFRACT", "FACEFORWARD", "DOT_PRODUCT", "DISTANCE", "LENGTH", "SCALE",
             "NORMALIZE", "SNAP", "FLOOR", "CEIL", "MODULO", "WRAP", "FRACTION", "ABSOLUTE",
             "POWER", "SIGN", "MINIMUM", "MAXIMUM", "SINE", "COSINE", "TANGENT"]


def _vmath_variant(op):
    def build(m):
        ax, ay = m.qx(-2.0, 0.25), m.qy(-1.5, 0.25)
        a = m.xyz(ax, ay, m.math("MULTIPLY_ADD", ax, -0.5, 0.75))
        b = m.xyz(m.qy(1.25, -0.125), m.qx(-0.5, 0.125), 0.75)
        nd = m.node("ShaderNodeVectorMath", {"Vector": a, "Vector_001": b,
                                             "Vector_002": (0.5, -0.25, 1.0),
                                             "Scale": m.qy(0.5, 0.0625)}, operation=op)
        return m.out(nd, "Value" if op in ("DOT_PRODUCT", "DISTANCE", "LENGTH") else "Vector")
    return Variant(op, build)


@family("vector_math", offset=32.0)
def vector_math_family():
    return [_vmath_variant(op) for op in VMATH_OPS]


# ------------------------------------------------------------------ Mix
BLENDS = ["MIX", "DARKEN", "MULTIPLY", "BURN", "LIGHTEN", "SCREEN", "DODGE", "ADD", "OVERLAY",
          "SOFT_LIGHT", "LINEAR_LIGHT", "DIFFERENCE", "EXCLUSION", "SUBTRACT", "DIVIDE", "HUE",
          "SATURATION", "VALUE", "COLOR"]


def _colour_a(m):
    return m.xyz(m.qx(0.0, 1 / 12), m.qy(0.0, 1 / 12), 0.3)           # 0 .. 1.25


def _colour_b(m):
    return m.xyz(m.qy(0.9, -0.05), 0.55, m.qx(0.05, 0.07))


def _mix_variant(name, data_type, blend="MIX", fac=None, clamp_factor=True, clamp_result=False,
                 non_uniform=False):
    def build(m):
        nd = m.node("ShaderNodeMix", data_type=data_type, blend_type=blend,
                    clamp_factor=clamp_factor, clamp_result=clamp_result)
        if data_type == "VECTOR":
            nd.factor_mode = "NON_UNIFORM" if non_uniform else "UNIFORM"
        f = fac(m) if fac is not None else 0.7
        if data_type == "FLOAT":
            m.put(f, _sock(nd, "Factor_Float", False))
            m.put(m.qy(-1.0, 0.25), _sock(nd, "A_Float", False))
            m.put(1.5, _sock(nd, "B_Float", False))
            return m.out(nd, "Result_Float")
        if data_type == "VECTOR":
            if non_uniform:
                m.put(m.xyz(m.qx(-0.25, 0.1), m.qy(1.25, -0.1), 0.4),
                      _sock(nd, "Factor_Vector", False))
            else:
                m.put(f, _sock(nd, "Factor_Float", False))
            m.put(m.xyz(m.qy(-1.0, 0.25), 0.5, m.qx(2.0, -0.2)), _sock(nd, "A_Vector", False))
            m.put((1.5, -0.5, 0.25), _sock(nd, "B_Vector", False))
            return m.out(nd, "Result_Vector")
        m.put(f, _sock(nd, "Factor_Float", False))
        m.put(_colour_a(m), _sock(nd, "A_Color", False))
        m.put(_colour_b(m), _sock(nd, "B_Color", False))
        return m.out(nd, "Result_Color")
    return Variant(name, build)


def _fac_ramp(m):
    return m.qx(-0.25, 0.1)            # -0.25 .. 1.25


@family("mix", offset=4.0)
def mix_family():
    vs = [_mix_variant("FLOAT", "FLOAT", fac=_fac_ramp),
          _mix_variant("FLOAT no clamp", "FLOAT", fac=_fac_ramp, clamp_factor=False),
          _mix_variant("VECTOR", "VECTOR", fac=_fac_ramp),
          _mix_variant("VECTOR no clamp", "VECTOR", fac=_fac_ramp, clamp_factor=False),
          _mix_variant("VECTOR non-uniform", "VECTOR", non_uniform=True),
          _mix_variant("VECTOR non-uniform no clamp", "VECTOR", non_uniform=True,
                       clamp_factor=False)]
    vs += [_mix_variant(b, "RGBA", b) for b in BLENDS]
    vs += [_mix_variant(f"{b} fac ramp", "RGBA", b, fac=_fac_ramp) for b in ("MIX", "ADD")]
    vs += [_mix_variant(f"{b} no clamp factor", "RGBA", b, fac=_fac_ramp, clamp_factor=False)
           for b in ("MIX", "ADD", "LINEAR_LIGHT")]
    vs += [_mix_variant(f"{b} clamp result", "RGBA", b, clamp_result=True)
           for b in ("ADD", "LINEAR_LIGHT", "SUBTRACT")]
    return vs


# ------------------------------------------------------------------ MixRGB (legacy)
HAS_MIXRGB = hasattr(bpy.types, "ShaderNodeMixRGB")


def _mixrgb_variant(blend, clamp=False, fac=None):
    def build(m):
        nd = m.node("ShaderNodeMixRGB", blend_type=blend, use_clamp=clamp)
        m.put(fac(m) if fac is not None else 0.7, nd.inputs["Fac"])
        m.put(_colour_a(m), nd.inputs["Color1"])
        m.put(_colour_b(m), nd.inputs["Color2"])
        return nd.outputs["Color"]
    return Variant(blend + (" clamp" if clamp else "") + (" fac ramp" if fac else ""), build)


@family("mixrgb", offset=4.0)
def mixrgb_family():
    vs = [_mixrgb_variant(b) for b in BLENDS]
    vs += [_mixrgb_variant(b, clamp=True) for b in ("ADD", "LINEAR_LIGHT", "SUBTRACT")]
    vs += [_mixrgb_variant(b, fac=_fac_ramp) for b in ("MIX", "ADD")]
    return vs


# ------------------------------------------------------------------ Color Ramp
def _ramp_variant(interp, mode="RGB", hue="NEAR"):
    def build(m):
        nd = m.node("ShaderNodeValToRGB")
        cr = nd.color_ramp
        cr.interpolation, cr.color_mode = interp, mode
        if mode != "RGB":
            cr.hue_interpolation = hue
        e = cr.elements
        e[0].position, e[0].color = 0.1, (0.9, 0.1, 0.2, 1.0)
        e[1].position, e[1].color = 0.85, (0.1, 0.3, 0.95, 0.4)
        mid = e.new(0.37)
        mid.color = (0.2, 0.95, 0.3, 0.8)
        last = e.new(0.62)
        last.color = (1.0, 0.8, 0.05, 0.1)
        m.put(m.ql(-0.1, 1.2 / 256 + 1e-4), nd.inputs["Fac"])
        return _rgb_alpha(m, nd)
    return Variant(f"{interp} {mode}" + (f" {hue}" if mode != "RGB" else ""), build)


def _rgb_alpha(m, nd):
    """Colour in R, G and Alpha in B (both outputs checked)."""
    sep = m.node("ShaderNodeSeparateXYZ", {"Vector": nd.outputs["Color"]})
    return m.xyz(sep.outputs["X"], sep.outputs["Y"],
                 m.math("MULTIPLY_ADD", nd.outputs["Alpha"], 1.0, sep.outputs["Z"]))


@family("color_ramp")
def ramp_family():
    vs = [_ramp_variant(i) for i in ("CONSTANT", "LINEAR", "EASE", "CARDINAL", "B_SPLINE")]
    vs += [_ramp_variant(i, mode, hue) for i in ("LINEAR", "CONSTANT")
           for mode in ("HSV", "HSL") for hue in ("NEAR", "FAR", "CW", "CCW")]
    return vs


# ------------------------------------------------------------------ curves
def _set_points(curve, pts):
    while len(curve.points) > len(pts):
        curve.points.remove(curve.points[-1])
    for k, (x, y) in enumerate(pts):
        if k < len(curve.points):
            curve.points[k].location = (x, y)
        else:
            curve.points.new(x, y)


def _curves_variant(name, kind, fac=1.0, extend="EXTRAPOLATED", wide=False):
    def build(m):
        nd = m.node({"RGB": "ShaderNodeRGBCurve", "VEC": "ShaderNodeVectorCurve",
                     "FLOAT": "ShaderNodeFloatCurve"}[kind])
        mp = nd.mapping
        mp.extend = extend
        cs = list(mp.curves)
        shapes = [[(0.0, 0.1), (0.3, 0.6), (1.0, 0.9)], [(0.0, 0.0), (0.5, 0.2), (1.0, 1.0)],
                  [(0.0, 0.8), (0.6, 0.3), (1.0, 0.5)], [(0.0, 0.05), (0.4, 0.55), (1.0, 0.95)]]
        if wide:
            shapes = [[(-1.0, -0.5), (0.0, 0.3), (1.0, 0.9)]] * 4
            mp.clip_min_x, mp.clip_min_y = -1.0, -1.0
            mp.use_clip = False
        for c, pts in zip(cs, shapes):
            _set_points(c, pts)
        mp.update()
        if kind == "FLOAT":
            m.put(m.ql(-0.2, 1.4 / 256), nd.inputs["Value"])
            m.put(fac, nd.inputs["Factor"])
            return nd.outputs["Value"]
        v = m.xyz(m.qx(-0.2, 0.09), m.qy(-0.2, 0.09), m.ql(-0.1, 1.3 / 256))
        m.put(fac, nd.inputs["Fac"])
        m.put(v, nd.inputs["Color" if kind == "RGB" else "Vector"])
        return nd.outputs[0]
    return Variant(name, build)


@family("curves", offset=2.0)
def curves_family():
    return [_curves_variant("RGB Curves", "RGB"),
            _curves_variant("RGB Curves fac 0.6", "RGB", fac=0.6),
            _curves_variant("RGB Curves extend horizontal", "RGB", extend="HORIZONTAL"),
            _curves_variant("Vector Curves", "VEC"),
            _curves_variant("Vector Curves wide", "VEC", wide=True),
            _curves_variant("Float Curve", "FLOAT"),
            _curves_variant("Float Curve fac 0.3", "FLOAT", fac=0.3),
            _curves_variant("Float Curve extend horizontal", "FLOAT", extend="HORIZONTAL")]


# ------------------------------------------------------------------ colour nodes
def _col(m, lo=0.0, step=1 / 12, z=0.35):
    return m.xyz(m.qx(lo, step), m.qy(lo, step), z)


@family("color", offset=2.0)
def color_family():
    def invert(m):
        return m.node("ShaderNodeInvert", {"Fac": m.qy(-0.25, 0.1), "Color": _col(m)}).outputs[0]

    def gamma(m):
        return m.node("ShaderNodeGamma", {"Color": m.xyz(m.qx(-0.25, 0.1), 0.5, 1.3),
                                          "Gamma": m.qy(0.0, 0.2)}).outputs[0]

    def bright(m):
        return m.node("ShaderNodeBrightContrast", {"Color": m.xyz(m.ql(0.0, 1.2 / 256), 0.4, 0.9),
                                                   "Bright": m.qx(-0.5, 0.0625),
                                                   "Contrast": m.qy(-0.5, 0.1)}).outputs[0]

    def hsv(m):
        return m.node("ShaderNodeHueSaturation", {"Hue": m.qx(0.0, 1 / 15), "Saturation":
                                                  m.qy(0.0, 0.125), "Value": 1.2, "Fac": 0.9,
                                                  "Color": (0.8, 0.3, 0.15)}).outputs[0]

    def hsv2(m):
        return m.node("ShaderNodeHueSaturation", {"Hue": 0.3, "Saturation": 0.7,
                                                  "Value": m.qy(0.5, 0.05), "Fac": m.qx(0.0, 1 / 15),
                                                  "Color": _col(m)}).outputs[0]

    def bw(m):
        return m.node("ShaderNodeRGBToBW", {"Color": _col(m, 0.0, 0.1)}).outputs[0]

    def rgb(m):
        nd = m.node("ShaderNodeRGB")
        nd.outputs[0].default_value = (0.25, 0.5, 0.875, 1.0)
        return nd.outputs[0]

    def value(m):
        nd = m.node("ShaderNodeValue")
        nd.outputs[0].default_value = 0.6180339
        return m.xyz(nd.outputs[0], m.math("MULTIPLY", nd.outputs[0], m.qx(0.0, 0.125)), 0.0)

    def c2f(m):      # a colour into a float socket: luminance
        return m.math("ADD", _col(m, 0.0, 0.1), 0.0)

    def v2f(m):      # a vector into a float socket: average
        return m.math("ADD", m.xyz(m.qx(0.0, 0.1), m.qy(0.0, 0.1), 0.7), 0.0)

    return [Variant("Invert", invert), Variant("Gamma", gamma), Variant("Bright Contrast", bright),
            Variant("Hue Saturation Value", hsv), Variant("Hue Saturation Value fac", hsv2),
            Variant("RGB to BW", bw), Variant("RGB", rgb), Variant("Value", value),
            Variant("colour to float", c2f), Variant("vector to float", v2f)]


def _sepcomb_variant(kind, mode):
    def build(m):
        if kind == "combine":
            nd = m.node("ShaderNodeCombineColor", {"Red": m.qx(0.0, 1 / 16), "Green": m.qy(0.0, 1 / 15),
                                                   "Blue": 0.8}, mode=mode)
            return nd.outputs[0]
        nd = m.node("ShaderNodeSeparateColor", {"Color": m.xyz(m.qx(0.0, 1 / 12), m.qy(0.0, 1 / 15),
                                                               0.45)}, mode=mode)
        return m.xyz(nd.outputs[0], nd.outputs[1], nd.outputs[2])
    return Variant(f"{kind} {mode}", build)


@family("sepcomb", offset=1.0)
def sepcomb_family():
    vs = [_sepcomb_variant(k, mode) for k in ("separate", "combine") for mode in ("RGB", "HSV", "HSL")]

    def sepxyz(m):
        nd = m.node("ShaderNodeSeparateXYZ", {"Vector": m.xyz(m.qx(-1.0, 0.125), m.qy(0.5, 0.1), -0.25)})
        return m.xyz(nd.outputs["Z"], nd.outputs["X"], nd.outputs["Y"])
    vs.append(Variant("separate combine XYZ", sepxyz))
    return vs


# ------------------------------------------------------------------ Clamp, Map Range
def _clamp_variant(kind):
    def build(m):
        return m.node("ShaderNodeClamp", {"Value": m.ql(-1.0, 3 / 256), "Min": m.qy(-0.5, 0.1),
                                          "Max": 0.6}, clamp_type=kind).outputs[0]
    return Variant(kind, build)


def _map_range_variant(interp, clamp, vector=False, reverse=False):
    def build(m):
        nd = m.node("ShaderNodeMapRange", data_type="FLOAT_VECTOR" if vector else "FLOAT",
                    interpolation_type=interp, clamp=clamp)
        lo, hi = (0.8, 0.1) if reverse else (0.1, 0.8)
        if vector:
            m.put(m.xyz(m.ql(-0.2, 1.4 / 256), m.qx(0.0, 1 / 16), m.qy(-0.5, 0.125)),
                  _sock(nd, "Vector", False))
            m.put((lo, 0.0, 0.25), _sock(nd, "From_Min_FLOAT3", False))
            m.put((hi, 1.0, 0.75), _sock(nd, "From_Max_FLOAT3", False))
            m.put((-0.5, 0.2, 1.0), _sock(nd, "To_Min_FLOAT3", False))
            m.put((1.5, 0.9, -1.0), _sock(nd, "To_Max_FLOAT3", False))
            m.put((4.0, 3.0, 5.0), _sock(nd, "Steps_FLOAT3", False))
            return m.out(nd, "Vector")
        m.put(m.ql(-0.2, 1.4 / 256), nd.inputs["Value"])
        m.put(lo, nd.inputs["From Min"])
        m.put(hi, nd.inputs["From Max"])
        m.put(-0.5, nd.inputs["To Min"])
        m.put(1.5, nd.inputs["To Max"])
        m.put(4.0, _sock(nd, "Steps", False))
        return m.out(nd, "Result")
    return Variant(f"{'vector ' if vector else ''}{interp}{' clamp' if clamp else ''}"
                   f"{' reversed' if reverse else ''}", build)


@family("clamp_map_range", offset=8.0)
def clamp_map_range_family():
    vs = [_clamp_variant(k) for k in ("MINMAX", "RANGE")]
    vs += [_map_range_variant(i, c) for i in ("LINEAR", "STEPPED", "SMOOTHSTEP", "SMOOTHERSTEP")
           for c in (False, True)]
    vs += [_map_range_variant(i, True, reverse=True) for i in ("LINEAR", "SMOOTHSTEP")]
    vs += [_map_range_variant(i, c, vector=True) for i in ("LINEAR", "STEPPED", "SMOOTHSTEP",
                                                           "SMOOTHERSTEP") for c in (False, True)]
    return vs



# ------------------------------------------------------------------ procedural textures
def _tex_vec(m, z=0.37):
    """A texture Vector: x -1.25 .. 1.56, y -0.9 .. 2.1, constant z (dyadic steps: exact)."""
    return m.xyz(m.qx(-1.25, 0.1875), m.qy(-0.90625, 0.203125), z)


def _tex_variant(name, kind, props=None, inputs=None, show=("Color",), vec=None):
    """Texture node ``kind`` with ``props``; shows its outputs ``show`` (a colour / vector output
    as RGB; up to three float outputs as R, G, B; "a.X" is component X of output a)."""
    def build(m):
        nd = m.node(kind, **(props or {}))
        m.put(vec(m) if vec is not None else _tex_vec(m), _sock(nd, "Vector", False))
        for k, v in (inputs or {}).items():
            m.put(v(m) if callable(v) else v, _sock(nd, k, False))
        if len(show) == 1 and "." not in show[0]:
            return m.out(nd, show[0])
        chans = []
        for sname in show:
            if "." in sname:
                o, c = sname.split(".")
                sep = m.node("ShaderNodeSeparateXYZ", {"Vector": m.out(nd, o)})
                chans.append(sep.outputs[c])
            else:
                chans.append(m.out(nd, sname))
        chans += [0.0] * (3 - len(chans))
        return m.xyz(*chans)
    return Variant(name, build)


@family("checker_gradient_magic", offset=1.0)
def checker_gradient_magic_family():
    vs = [_tex_variant("checker", "ShaderNodeTexChecker",
                       inputs={"Color1": (0.9, 0.2, 0.1, 1.0), "Color2": (0.1, 0.3, 0.8, 1.0),
                               "Scale": 1.7}, show=("Color",)),
          _tex_variant("checker fac", "ShaderNodeTexChecker", inputs={"Scale": 3.1},
                       show=("Fac", "Color.X"))]
    vs += [_tex_variant(f"gradient {g}", "ShaderNodeTexGradient", {"gradient_type": g},
                        show=("Fac", "Color.Y"))
           for g in ("LINEAR", "QUADRATIC", "EASING", "DIAGONAL", "SPHERICAL",
                     "QUADRATIC_SPHERE", "RADIAL")]
    vs += [_tex_variant(f"magic depth {d}", "ShaderNodeTexMagic", {"turbulence_depth": d},
                        inputs={"Scale": 2.3, "Distortion": 1.7}, show=("Color",))
           for d in (0, 2, 5)]
    vs.append(_tex_variant("magic fac", "ShaderNodeTexMagic", {"turbulence_depth": 3},
                           inputs={"Scale": 1.1, "Distortion": -0.6}, show=("Fac",)))
    return vs


NOISE_TYPES = ("FBM", "MULTIFRACTAL", "RIDGED_MULTIFRACTAL", "HYBRID_MULTIFRACTAL", "HETERO_TERRAIN")


def _noise_variant(ntype, dims, normalize=True, distortion=0.0, detail=2.5):
    inputs = {"Scale": 1.9, "Detail": detail, "Roughness": 0.55, "Lacunarity": 2.1,
              "Distortion": distortion, "W": lambda m: m.qy(-0.7, 0.1)}
    if ntype != "FBM":
        inputs.update({"Offset": 0.3, "Gain": 1.4})
    return _tex_variant(f"{ntype} {dims}" + ("" if normalize else " unnormalized")
                        + (f" distortion {distortion}" if distortion else ""),
                        "ShaderNodeTexNoise", {"noise_dimensions": dims, "noise_type": ntype,
                                               "normalize": normalize},
                        inputs=inputs, show=("Fac", "Color.X", "Color.Z"))


@family("noise", offset=1.0)
def noise_family():
    vs = [_noise_variant("FBM", d) for d in ("1D", "2D", "3D", "4D")]
    vs += [_noise_variant(t, "3D") for t in NOISE_TYPES[1:]]
    vs += [_noise_variant(t, "2D") for t in NOISE_TYPES[1:]]
    vs += [_noise_variant("FBM", "3D", normalize=False), _noise_variant("FBM", "3D", distortion=0.8),
           _noise_variant("FBM", "4D", distortion=0.5, detail=0.0)]
    return vs


def _voronoi_variant(feature, metric="EUCLIDEAN", dims="3D", normalize=False, show=None, **inp):
    inputs = {"Scale": 2.2, "Randomness": 0.85, "W": lambda m: m.qy(-0.3, 0.15),
              "Smoothness": 0.6, "Exponent": 1.3, "Detail": 1.5, "Roughness": 0.6,
              "Lacunarity": 2.2}
    inputs.update(inp)
    if show is None:
        show = {"DISTANCE_TO_EDGE": ("Distance",), "N_SPHERE_RADIUS": ("Radius",)}.get(
            feature, ("Distance", "Color.Y", "Position.X"))
    return _tex_variant(f"{feature} {metric} {dims}" + (" normalized" if normalize else ""),
                        "ShaderNodeTexVoronoi", {"voronoi_dimensions": dims, "feature": feature,
                                                 "distance": metric, "normalize": normalize},
                        inputs=inputs, show=show)


@family("voronoi", offset=4.0)
def voronoi_family():
    vs = [_voronoi_variant(f, mt) for f in ("F1", "F2", "SMOOTH_F1")
          for mt in ("EUCLIDEAN", "MANHATTAN", "CHEBYCHEV", "MINKOWSKI")]
    vs += [_voronoi_variant(f) for f in ("DISTANCE_TO_EDGE", "N_SPHERE_RADIUS")]
    vs += [_voronoi_variant("F1", dims=d) for d in ("1D", "2D", "4D")]
    vs += [_voronoi_variant(f, dims=d) for f in ("F2", "SMOOTH_F1", "DISTANCE_TO_EDGE",
                                                 "N_SPHERE_RADIUS") for d in ("2D", "4D")]
    vs += [_voronoi_variant("F1", normalize=True), _voronoi_variant("F1", Detail=0.0),
           _voronoi_variant("F1", show=("Color",))]
    return vs


def _wave_variant(kind, direction, profile="SIN", **inp):
    props = {"wave_type": kind, "wave_profile": profile,
             ("bands_direction" if kind == "BANDS" else "rings_direction"): direction}
    inputs = {"Scale": 1.3, "Distortion": 0.0, "Detail": 2.0, "Detail Scale": 1.0,
              "Detail Roughness": 0.5, "Phase Offset": 0.4}
    inputs.update(inp)
    tag = " ".join(f"{k.split()[0].lower()} {v}" for k, v in inp.items())
    return _tex_variant(f"{kind} {direction} {profile}" + (f" {tag}" if tag else ""),
                        "ShaderNodeTexWave", props, inputs=inputs, show=("Fac", "Color.Y"))


@family("wave", offset=1.0)
def wave_family():
    vs = [_wave_variant("BANDS", d) for d in ("X", "Y", "Z", "DIAGONAL")]
    vs += [_wave_variant("RINGS", d) for d in ("X", "Y", "Z", "SPHERICAL")]
    vs += [_wave_variant("BANDS", "DIAGONAL", p) for p in ("SAW", "TRI")]
    vs += [_wave_variant("RINGS", "SPHERICAL", p) for p in ("SAW", "TRI")]
    vs += [_wave_variant("BANDS", "X", Distortion=1.5),
           _wave_variant("RINGS", "SPHERICAL", "TRI", Distortion=2.0, Detail=3.5)]
    return vs


def _brick_variant(name, props=None, **inp):
    inputs = {"Color1": (0.8, 0.3, 0.1, 1.0), "Color2": (0.2, 0.6, 0.3, 1.0),
              "Mortar": (0.05, 0.05, 0.4, 1.0), "Scale": 1.6, "Mortar Size": 0.08,
              "Mortar Smooth": 0.0, "Bias": 0.0, "Brick Width": 0.6, "Row Height": 0.3}
    inputs.update(inp)
    p = {"offset": 0.5, "offset_frequency": 2, "squash": 1.0, "squash_frequency": 2}
    p.update(props or {})
    return _tex_variant(name, "ShaderNodeTexBrick", p, inputs=inputs, show=("Color",))


@family("brick_white_noise", offset=1.0)
def brick_white_noise_family():
    vs = [_brick_variant("brick"),
          _brick_variant("brick offset squash", {"offset": 0.3, "offset_frequency": 3,
                                                 "squash": 1.6, "squash_frequency": 2}),
          _brick_variant("brick mortar smooth bias", **{"Mortar Smooth": 0.4, "Bias": 0.3,
                                                        "Mortar Size": 0.12}),
          _tex_variant("brick fac", "ShaderNodeTexBrick", inputs={"Scale": 2.0},
                       show=("Fac", "Color.X"))]
    vs += [_tex_variant(f"white noise {d}", "ShaderNodeTexWhiteNoise", {"noise_dimensions": d},
                        inputs={"W": lambda m: m.qy(-1.5, 0.25)}, show=("Value", "Color.X", "Color.Z"))
           for d in ("1D", "2D", "3D", "4D")]
    return vs



# ------------------------------------------------------------------ geometry helpers
MARGIN = 0.25       # a tilted plane overhangs its cell by this many pixels (gap centres stay clear)


def tilted_plane(tilt=0.0, axis="X", z=0.0, flip=False, smooth=None, uv=None, spin_uv=0.0,
                 spin=0.0, scale=1.0):
    """``make`` callback: a plane covering the cell (+ MARGIN px) seen through the camera,
    rotated by ``tilt`` radians about ``axis`` (X or Y), at height z, flipped (back face
    to the camera) when ``flip``; ``smooth``: per-corner normals (4, 3) for a smooth
    shaded plane; ``uv``: (4, 2) corner UVs of "UVMap" (default the unit square, which
    the pixel quantizer reads); ``spin_uv``: a second UV map "Spun", the unit square
    turned by that many radians about its centre (a tangent frame not along the
    plane's edges); ``spin``: a turn about Z by a multiple of 90
    degrees, after the tilt; ``scale``: the object's (uniform) scale, the mesh shrunk to
    match."""
    def make(fam, k, mat):
        h = (fam.n / 2 + MARGIN) * fam.px / scale
        hx, hy = h, h
        if axis == "X":
            hy = h / math.cos(tilt)
        else:
            hx = h / math.cos(tilt)
        me = bpy.data.meshes.new(f"P{k}")
        me.from_pydata([(-hx, -hy, 0), (hx, -hy, 0), (hx, hy, 0), (-hx, hy, 0)], [], [(0, 1, 2, 3)])
        me.update()
        base = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], np.float64)
        cuv = base if uv is None else np.asarray(uv, np.float64)
        me.uv_layers.new(name="UVMap").data.foreach_set("uv", cuv.astype(np.float32).ravel())
        if spin_uv:
            c, s_ = math.cos(spin_uv), math.sin(spin_uv)
            suv = (base - 0.5) @ np.array([[c, s_], [-s_, c]]) + 0.5
            me.uv_layers.new(name="Spun").data.foreach_set("uv", suv.astype(np.float32).ravel())
        if smooth is not None:
            me.polygons.foreach_set("use_smooth", [True])
            me.normals_split_custom_set([tuple(map(float, v)) for v in smooth])
        me.materials.append(mat)
        ob = bpy.data.objects.new(f"P{k}", me)
        bpy.context.scene.collection.objects.link(ob)
        cx, cy = fam.centre(k)
        ob.location = (cx, cy, z)
        rx = tilt if axis == "X" else 0.0
        ry = tilt if axis == "Y" else 0.0
        if flip:
            rx += math.pi
        ob.rotation_euler = (rx, ry, spin)
        ob.scale = (scale, scale, scale)
        return ob
    return make


def big_triangle(size_cells=40.0, depth=-0.5):
    """``make`` callback: one triangle so large that the cell sees a small part of it
    (its Parametric / barycentric coordinates then vary gently), behind the other planes."""
    def make(fam, k, mat):
        cx, cy = fam.centre(k)
        L = size_cells * fam.n * fam.px
        me = bpy.data.meshes.new(f"T{k}")
        # the cell centre sits at barycentrics (0.3, 0.45, 0.25) of the triangle
        a, b, c = np.array([-0.3 * L, -0.4 * L]), np.array([0.7 * L, -0.2 * L]), np.array([0.1 * L, 0.8 * L])
        p = 0.3 * a + 0.45 * b + 0.25 * c
        vs = [(*(q - p), 0.0) for q in (a, b, c)]
        me.from_pydata(vs, [], [(0, 1, 2)])
        me.update()
        me.uv_layers.new(name="UVMap")
        me.materials.append(mat)
        ob = bpy.data.objects.new(f"T{k}", me)
        bpy.context.scene.collection.objects.link(ob)
        ob.location = (cx, cy, depth)
        return ob
    return make


def _geo(m, out):
    return m.node("ShaderNodeNewGeometry").outputs[out]


def _smooth_normals(amp=0.05):
    n = np.array([[-amp, -amp, 1.0], [amp, -0.5 * amp, 1.0], [0.7 * amp, amp, 1.0], [-amp, 0.3 * amp, 1.0]])
    return n / np.linalg.norm(n, axis=1, keepdims=True)


@family("geometry", n=24, px=0.001, offset=1.0)
def geometry_family():
    t = math.radians
    return [
        Variant("Position", lambda m: _geo(m, "Position")),
        Variant("Position tilted", lambda m: _geo(m, "Position"), make=tilted_plane(t(35))),
        Variant("Normal tilted", lambda m: _geo(m, "Normal"), make=tilted_plane(t(35))),
        Variant("Normal tilted Y", lambda m: _geo(m, "Normal"), make=tilted_plane(t(-50), "Y")),
        Variant("Normal smooth", lambda m: _geo(m, "Normal"),
                make=tilted_plane(t(20), smooth=_smooth_normals())),
        Variant("True Normal smooth", lambda m: _geo(m, "True Normal"),
                make=tilted_plane(t(20), smooth=_smooth_normals())),
        Variant("Incoming", lambda m: _geo(m, "Incoming"), make=tilted_plane(t(40))),
        Variant("Parametric", lambda m: _geo(m, "Parametric"), make=big_triangle()),
        Variant("Backfacing front", lambda m: _geo(m, "Backfacing")),
        Variant("Backfacing back", lambda m: _geo(m, "Backfacing"), make=tilted_plane(flip=True)),
        Variant("Normal back", lambda m: _geo(m, "Normal"), make=tilted_plane(t(25), flip=True)),
        Variant("True Normal back", lambda m: _geo(m, "True Normal"),
                make=tilted_plane(t(25), flip=True, smooth=_smooth_normals())),
    ]


def _texcoord(m, out):
    return m.node("ShaderNodeTexCoord").outputs[out]


def _texcoord_from_empty(m):
    """Texture Coordinate > Object with its Object set: coordinates in that object's space."""
    em = bpy.data.objects.get("Coords") or bpy.data.objects.new("Coords", None)
    if em.name not in bpy.context.scene.collection.objects:
        bpy.context.scene.collection.objects.link(em)
    em.location = (0.3, -0.2, 0.5)
    em.rotation_euler = (0.3, -0.5, 1.1)
    em.scale = (0.5, 0.8, 1.25)
    return m.node("ShaderNodeTexCoord", object=em).outputs["Object"]


def _gen_texspace(ob):
    me = ob.data
    me.use_auto_texspace = False
    me.texspace_location = (0.01, -0.02, 0.03)
    me.texspace_size = (0.8, 1.1, 0.9)


def _quantized(m, sock, n):
    """floor(sock · n + 1/4) per component: a coordinate checked to 1 / n, free of jitter
    (at pixel centres sock · n is k + 1/2 across a plane of n pixels, or a constant k / 2)."""
    sep = m.node("ShaderNodeSeparateXYZ", {"Vector": sock})
    return m.xyz(*[m.math("FLOOR", m.math("MULTIPLY_ADD", sep.outputs[c], float(n), 0.25))
                   for c in "XYZ"])


def _gentle_uv(ob, lo=(0.3, 0.6), span=0.02, name="UVMap"):
    me = ob.data
    uv = me.uv_layers.get(name) or me.uv_layers.new(name=name)
    base = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], np.float64)
    uv.data.foreach_set("uv", (np.array(lo) + span * base).astype(np.float32).ravel())


@family("texture_coordinate", n=24, px=0.001, offset=1.0)
def texcoord_family():
    t = math.radians
    return [
        Variant("Generated texspace", lambda m: _texcoord(m, "Generated"), setup=_gen_texspace),
        Variant("Generated auto", lambda m: _quantized(m, _texcoord(m, "Generated"), 24)),
        Variant("Normal", lambda m: _texcoord(m, "Normal"), make=tilted_plane(t(30))),
        Variant("Normal rotated object", lambda m: _texcoord(m, "Normal"),
                make=tilted_plane(t(30), spin=t(90))),
        Variant("UV", lambda m: _texcoord(m, "UV"), setup=_gentle_uv),
        Variant("Object", lambda m: _texcoord(m, "Object")),
        Variant("Object rotated scaled", lambda m: _texcoord(m, "Object"),
                make=tilted_plane(spin=math.radians(90), scale=1.5)),
        Variant("Reflection", lambda m: _texcoord(m, "Reflection"), make=tilted_plane(t(30))),
        Variant("Reflection Y", lambda m: _texcoord(m, "Reflection"), make=tilted_plane(t(-40), "Y")),
        Variant("Object from an Empty", _texcoord_from_empty),
        Variant("Camera", lambda m: _texcoord(m, "Camera")),
        Variant("Window", lambda m: _texcoord(m, "Window"), tol=TOL_WINDOW),
    ]


def _offset_texspace(make):
    """``make`` with one loose vertex added far off the plane (object space): the mesh's
    Generated coordinates then span a small corner of the box on the plane, away from the
    radial tangents' axis where their direction turns fast."""
    def wrapped(fam, k, mat):
        ob = make(fam, k, mat)
        me = ob.data
        h = fam.n * fam.px
        me.vertices.add(1)
        me.vertices[-1].co = (-9.0 * h, -6.0 * h, 4.0 * h)
        me.update()
        return ob
    return wrapped


def _tangent_node(direction, axis="Z", uv_map=""):
    def build(m):
        nd = m.node("ShaderNodeTangent")
        nd.direction_type = direction
        if direction == "RADIAL":
            nd.axis = axis
        else:
            nd.uv_map = uv_map
        return nd.outputs["Tangent"]
    return build


@family("tangent", n=24, px=0.001, offset=1.0)
def tangent_family():
    """The Geometry node's Tangent (Cycles' primitive_tangent: radial about Z of Generated) and the
    Tangent node (radial about X / Y / Z, UV map), on tilted and turned planes."""
    t = math.radians
    ts = lambda *a, **kw: _offset_texspace(tilted_plane(*a, **kw))   # noqa: E731
    return [
        Variant("Geometry Tangent", lambda m: _geo(m, "Tangent"), make=ts(t(35))),
        Variant("Geometry Tangent turned", lambda m: _geo(m, "Tangent"), make=ts(t(-50), "Y", spin=t(90))),
        Variant("Geometry Tangent scaled", lambda m: _geo(m, "Tangent"), make=ts(t(20), scale=1.5)),
        Variant("Radial X", _tangent_node("RADIAL", "X"), make=ts(t(35))),
        Variant("Radial Y", _tangent_node("RADIAL", "Y"), make=ts(t(-30), "Y")),
        Variant("Radial Z", _tangent_node("RADIAL", "Z"), make=ts(t(25), spin=t(180))),
        Variant("UV Map", _tangent_node("UV_MAP", uv_map="UVMap"), make=ts(t(30))),
        Variant("UV Map spun", _tangent_node("UV_MAP", uv_map="Spun"), make=ts(t(-20), "Y", spin_uv=0.7)),
    ]


def _set_obj(color=None, pass_index=0):
    def setup(ob):
        if color is not None:
            ob.color = color
        ob.pass_index = pass_index
    return setup


def _vertex_instances(fam, k, mat):
    """Variant k's cell as four instances of one small plane, made by vertex
    instancing (a parent mesh of four loose vertices, Instancing › Vertices):
    Cycles gives each instance its own Object Info (location, random) and its
    own object space; the add-on exports them as instances of one prototype."""
    sc = bpy.context.scene
    q = fam.n * fam.px / 4                      # a quadrant's half size
    me = _plane_mesh(f"I{k}", 0.9 * q)          # pixel centres stay 0.1 px inside its edges
    me.materials.append(mat)
    child = bpy.data.objects.new(f"I{k}", me)
    pm = bpy.data.meshes.new(f"V{k}")
    pm.from_pydata([(-q, -q, 0), (q, -q, 0), (q, q, 0), (-q, q, 0)], [], [])
    parent = bpy.data.objects.new(f"V{k}", pm)
    sc.collection.objects.link(parent)
    sc.collection.objects.link(child)
    cx, cy = fam.centre(k)
    parent.location = (cx, cy, 0.0)
    parent.instance_type = "VERTS"
    child.parent = parent
    return parent


@family("object_info", offset=1.0)
def object_info_family():
    def oi(out):
        return lambda m: m.node("ShaderNodeObjectInfo").outputs[out]

    def all3(m):
        nd = m.node("ShaderNodeObjectInfo")
        return m.xyz(nd.outputs["Alpha"], nd.outputs["Random"],
                     m.math("MULTIPLY", nd.outputs["Object Index"], 0.1))
    return [
        Variant("Location", oi("Location")),
        Variant("Color", oi("Color"), setup=_set_obj((0.2, 0.7, 0.35, 0.6))),
        Variant("Alpha Random Index", all3, setup=_set_obj((0.9, 0.1, 0.4, 0.25), 7)),
        Variant("Random", oi("Random")),
        Variant("Material Index", oi("Material Index")),
        # per instance: its own random, location and object space (not its prototype's)
        Variant("Random (vertex instances)", oi("Random"), make=_vertex_instances),
        Variant("Location (vertex instances)", oi("Location"), make=_vertex_instances),
        Variant("Object coordinates (vertex instances)",
                lambda m: m.node("ShaderNodeTexCoord").outputs["Object"], make=_vertex_instances),
    ]



# ------------------------------------------------------------------ attributes, UV maps
def _colour_attribute(name="Col", domain="CORNER", dtype="FLOAT_COLOR", base=(0.3, 0.55, 0.2, 0.7),
                      span=0.02, render=False):
    def setup(ob):
        me = ob.data
        a = me.color_attributes.new(name, dtype, domain)
        n = len(me.loops) if domain == "CORNER" else len(me.vertices)
        k = np.arange(n)[:, None]
        vals = np.array(base)[None, :] + span * np.array([[1.0, -0.5, 0.7, -1.0]]) * (k / max(n - 1, 1))
        a.data.foreach_set("color", vals.astype(np.float32).ravel())
        if render:
            me.color_attributes.render_color_index = me.color_attributes.find(name)
            me.color_attributes.active_color_name = name
    return setup


def _float_attribute(name, domain="POINT", kind="FLOAT", base=0.4, span=0.02):
    def setup(ob):
        me = ob.data
        a = me.attributes.new(name, kind, domain)
        n = len(a.data)
        k = np.arange(n, dtype=np.float64) / max(n - 1, 1)
        if kind == "FLOAT":
            a.data.foreach_set("value", (base + span * k).astype(np.float32))
        else:
            v = np.stack([base + span * k, base - span * k, 0.5 * base + span * k * k], axis=1)
            a.data.foreach_set("vector", v.astype(np.float32).ravel())
    return setup


def _both(*fns):
    def setup(ob):
        for f in fns:
            f(ob)
    return setup


def _attr_node(out, name, attribute_type="GEOMETRY"):
    return lambda m: m.node("ShaderNodeAttribute", attribute_name=name,
                            attribute_type=attribute_type).outputs[out]


def _attr_rgb_alpha(name):
    def build(m):
        nd = m.node("ShaderNodeAttribute", attribute_name=name)
        sep = m.node("ShaderNodeSeparateXYZ", {"Vector": nd.outputs["Color"]})
        return m.xyz(sep.outputs["X"], nd.outputs["Fac"], nd.outputs["Alpha"])
    return build


def _vcol(name, out="Color"):
    return lambda m: m.node("ShaderNodeVertexColor", layer_name=name).outputs[out]


def _uvmap(name):
    return lambda m: m.node("ShaderNodeUVMap", uv_map=name).outputs["UV"]


def _two_uvs(active_render_second=False):
    def setup(ob):
        _gentle_uv(ob, (0.3, 0.6), 0.02, "UVMap")
        _gentle_uv(ob, (0.75, 0.15), 0.015, "Second")
        if active_render_second:
            ob.data.uv_layers["Second"].active_render = True
    return setup


@family("attributes", n=24, offset=1.0)
def attributes_family():
    corner = _colour_attribute()
    return [
        Variant("Color Attribute corner float", _vcol("Col"), setup=corner),
        Variant("Color Attribute alpha", _vcol("Col", "Alpha"), setup=corner),
        Variant("Color Attribute point byte", _vcol("Byte"),
                setup=_colour_attribute("Byte", "POINT", "BYTE_COLOR", (0.6, 0.2, 0.45, 0.5))),
        Variant("Color Attribute default", _vcol(""),
                setup=_both(_colour_attribute("A", base=(0.1, 0.2, 0.3, 1.0)),
                            _colour_attribute("B", base=(0.7, 0.5, 0.25, 1.0), render=True))),
        Variant("Attribute colour Color Fac Alpha", _attr_rgb_alpha("Col"), setup=corner),
        Variant("Attribute colour Vector", _attr_node("Vector", "Col"), setup=corner),
        Variant("Attribute float Fac", _attr_node("Fac", "height"), setup=_float_attribute("height")),
        Variant("Attribute float Color", _attr_node("Color", "height"),
                setup=_float_attribute("height")),
        Variant("Attribute vector", _attr_node("Vector", "vec"),
                setup=_float_attribute("vec", "CORNER", "FLOAT_VECTOR")),
        Variant("Attribute face float", _attr_node("Fac", "fvalue"),
                setup=_float_attribute("fvalue", "FACE", base=0.35)),
        Variant("Attribute UV map", _attr_node("Vector", "Second"), setup=_two_uvs()),
        Variant("Attribute missing", _attr_node("Color", "nothing")),
        Variant("UV Map second", _uvmap("Second"), setup=_two_uvs()),
        Variant("UV Map first", _uvmap("UVMap"), setup=_two_uvs()),
        Variant("UV Map default render", _uvmap(""), setup=_two_uvs(True)),
        Variant("Texture Coordinate UV render", lambda m: _texcoord(m, "UV"), setup=_two_uvs(True)),
    ]


# ------------------------------------------------------------------ Light Path
def _light_path(*outs):
    def build(m):
        nd = m.node("ShaderNodeLightPath")
        ch = [nd.outputs[o] for o in outs] + [0.0] * (3 - len(outs))
        return m.xyz(*ch)
    return build


@family("light_path", n=16, px=0.002)
def light_path_family():
    t = math.radians
    return [
        Variant("camera shadow diffuse", _light_path("Is Camera Ray", "Is Shadow Ray", "Is Diffuse Ray")),
        Variant("glossy singular reflection", _light_path("Is Glossy Ray", "Is Singular Ray",
                                                          "Is Reflection Ray")),
        Variant("transmission volume", _light_path("Is Transmission Ray", "Is Volume Scatter Ray")),
        Variant("depths", _light_path("Ray Depth", "Diffuse Depth", "Glossy Depth")),
        Variant("transparent transmission depth", _light_path("Transparent Depth",
                                                              "Transmission Depth")),
        Variant("Ray Length", _light_path("Ray Length")),
        Variant("Ray Length low", _light_path("Ray Length"), make=tilted_plane(z=-0.3)),
        Variant("Ray Length tilted", _light_path("Ray Length"), make=tilted_plane(t(30), z=0.1)),
    ]


# ------------------------------------------------------------------ Mapping
def _mapping_variant(kind, loc=(0.3, -0.2, 0.1), rot=(0.4, -0.7, 1.1), scale=(1.3, 0.6, -0.8)):
    def build(m):
        v = m.xyz(m.qx(-1.0, 0.125), m.qy(-0.75, 0.1), 0.45)
        nd = m.node("ShaderNodeMapping", vector_type=kind)
        m.put(v, nd.inputs["Vector"])
        if kind in ("POINT", "TEXTURE"):
            m.put(loc, nd.inputs["Location"])
        m.put(rot, nd.inputs["Rotation"])
        m.put(scale, nd.inputs["Scale"])
        return nd.outputs[0]
    return Variant(kind, build)


@family("mapping", offset=4.0)
def mapping_family():
    vs = [_mapping_variant(k) for k in ("POINT", "TEXTURE", "VECTOR", "NORMAL")]
    vs += [Variant(v.name + " zero scale", v.build) for v in
           [_mapping_variant(k, scale=(1.0, 0.0, 2.0)) for k in ("TEXTURE", "NORMAL")]]
    return vs


# ------------------------------------------------------------------ Fresnel, Layer Weight
def _qnormal(m):
    """A unit normal from the coordinates: normalize(x, y, 1), x, y in -1.5 .. 1.5."""
    v = m.xyz(m.qx(-1.5, 0.2), m.qy(-1.5, 0.2), 1.0)
    return m.node("ShaderNodeVectorMath", {"Vector": v}, operation="NORMALIZE").outputs[0]


def _fresnel(ior, normal=True):
    def build(m):
        nd = m.node("ShaderNodeFresnel", {"IOR": ior if not callable(ior) else ior(m)})
        if normal:
            m.put(_qnormal(m), nd.inputs["Normal"])
        return nd.outputs[0]
    return build


def _layer_weight(blend, normal=True):
    def build(m):
        nd = m.node("ShaderNodeLayerWeight", {"Blend": blend if not callable(blend) else blend(m)})
        if normal:
            m.put(_qnormal(m), nd.inputs["Normal"])
        return m.xyz(nd.outputs["Fresnel"], nd.outputs["Facing"], 0.0)
    return build


def _fresnel_variants():
    t = math.radians
    vs = [Variant(f"Fresnel IOR {i}", _fresnel(i)) for i in (1.1, 1.45, 2.5, 0.7)]
    vs.append(Variant("Fresnel IOR ramp", _fresnel(lambda m: m.ql(0.5, 2.5 / 256), normal=False),
                      make=tilted_plane(t(50))))
    vs += [Variant(f"Layer Weight blend {b}", _layer_weight(b)) for b in (0.1, 0.5, 0.8)]
    vs.append(Variant("Layer Weight blend ramp", _layer_weight(lambda m: m.ql(-0.1, 1.2 / 256), False),
                      make=tilted_plane(t(60))))
    for a in (20, 45, 70):
        vs.append(Variant(f"Fresnel tilted {a}", _fresnel(1.45, False), make=tilted_plane(t(a))))
        vs.append(Variant(f"Layer Weight tilted {a}", _layer_weight(0.35, False),
                          make=tilted_plane(t(a))))
    vs.append(Variant("Fresnel back face", _fresnel(1.45, False), make=tilted_plane(t(40), flip=True)))
    vs.append(Variant("Layer Weight back face", _layer_weight(0.3, False),
                      make=tilted_plane(t(40), flip=True)))
    vs.append(Variant("Fresnel back face normal", _fresnel(1.45), make=tilted_plane(flip=True)))
    return vs


@family("fresnel_layer_weight")
def fresnel_family():
    return _fresnel_variants()


def _perspective(fam, cam, height=20.0):
    W, H = fam.size
    cd = cam.data
    cd.type = "PERSP"
    cd.sensor_fit = "AUTO"
    cd.angle = 2.0 * math.atan(max(W, H) * fam.px / 2.0 / height)
    cd.clip_end = 1000.0
    cam.location = (0.0, 0.0, height)


@family("fresnel_layer_weight_perspective", n=16, px=0.02, camera=_perspective, offset=1.0)
def fresnel_persp_family():
    t = math.radians
    vs = []
    for a in (0, 30, 60, 75):
        vs.append(Variant(f"Fresnel tilted {a}", _fresnel(1.45, False), make=tilted_plane(t(a))))
        vs.append(Variant(f"Layer Weight tilted {a}", _layer_weight(0.35, False),
                          make=tilted_plane(t(a))))
    vs.append(Variant("Incoming", lambda m: m.node("ShaderNodeNewGeometry").outputs["Incoming"],
                      make=tilted_plane(t(30))))
    vs.append(Variant("Window", lambda m: _texcoord(m, "Window"), make=tilted_plane(t(30)), tol=TOL_WINDOW))
    return vs



# ------------------------------------------------------------------ images
_IMAGE_DIR = []


def image_dir():
    if not _IMAGE_DIR:
        import tempfile
        _IMAGE_DIR.append(pathlib.Path(tempfile.mkdtemp(prefix="illum_shader_nodes_")))
    return _IMAGE_DIR[0]


def _pixels(w=8, h=6, seed=3, alpha=True):
    """(h, w, 4) values in [0, 1], top row first: colours and an alpha with 0 and 1 in it."""
    rng = np.random.default_rng(seed)
    a = rng.random((h, w, 4))
    a[..., 3] = np.where(rng.random((h, w)) < 0.2, 1.0, a[..., 3])
    a[0, 0, 3], a[1, 2, 3], a[2, 5, 3] = 0.0, 1.0, 0.0
    if not alpha:
        a[..., 3] = 1.0
    return a


def write_png8(path, a):
    from PIL import Image
    Image.fromarray(np.round(a * 255).astype(np.uint8), "RGBA" if a.shape[2] == 4 else "RGB").save(path)
    return str(path)


def write_png16(path, a):
    import png
    h, w, c = a.shape
    rows = np.round(a * 65535).astype(np.uint16).reshape(h, w * c)
    with open(path, "wb") as f:
        png.Writer(w, h, greyscale=False, alpha=c == 4, bitdepth=16).write(f, rows.tolist())
    return str(path)


def write_exr(path, a, half=False):
    import OpenEXR
    dt = np.float16 if half else np.float32
    chans = {c: np.ascontiguousarray(a[..., i]).astype(dt) for i, c in enumerate("RGBA"[:a.shape[2]])}
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    with OpenEXR.File(header, chans) as f:
        f.write(str(path))
    return str(path)


_IMAGES = {}


def image(kind, colorspace=None, alpha_mode=None):
    """A bpy image of a file written here: png8, png16, exr, exr_half, normal (normal map)."""
    key = (kind, colorspace, alpha_mode)
    if key in _IMAGES:
        try:
            _IMAGES[key].name
            return _IMAGES[key]
        except ReferenceError:
            pass
    d = image_dir()
    if kind == "normal":
        n = 16
        y, x = np.mgrid[0:n, 0:n] / (n - 1.0)
        v = np.stack([0.35 * np.sin(3 * x + 1), 0.3 * np.cos(2.5 * y), np.ones_like(x)], axis=2)
        v /= np.linalg.norm(v, axis=2, keepdims=True)
        path = write_png8(d / "normal.png", np.concatenate([0.5 * v + 0.5, np.ones((n, n, 1))], axis=2))
    elif kind == "png8":
        path = write_png8(d / "img8.png", _pixels())
    elif kind == "png16":
        path = write_png16(d / "img16.png", _pixels(seed=5))
    elif kind in ("exr", "exr_half"):
        a = _pixels(seed=7)
        a[..., :3] = a[..., :3] * 2.5 - 0.3          # HDR and negative values
        a[..., :3] *= a[..., 3:]                      # EXR: premultiplied
        path = write_exr(d / f"{kind}.exr", a, half=kind == "exr_half")
    else:
        raise ValueError(kind)
    img = bpy.data.images.load(path, check_existing=False)
    if colorspace:
        img.colorspace_settings.name = colorspace
    if alpha_mode:
        img.alpha_mode = alpha_mode
    _IMAGES[key] = img
    return img


def _uv_grid(m, w=8, h=6):
    """UVs that never land within 1/16 texel of a texel edge: x·w = (-71 + 18 i) / 16,
    y·h = (-53 + 14 j) / 16 (odd numerators); -0.55 .. 1.55 and -0.55 .. 1.6."""
    return m.xyz(m.qx(-71 / 16 / w, 18 / 16 / w), m.qy(-53 / 16 / h, 14 / 16 / h), 0.0)


def _image_variant(name, kind="png8", interp="Closest", ext="REPEAT", colorspace=None,
                   alpha_mode=None, use_alpha=False, tol=None, half=False):
    def build(m):
        nd = m.node("ShaderNodeTexImage", interpolation=interp, extension=ext)
        nd.image = image(kind, colorspace, alpha_mode)
        m.put(_uv_grid(m), nd.inputs["Vector"])
        if use_alpha:
            return _rgb_alpha(m, nd)
        return nd.outputs["Color"]
    if tol is None:
        tol = TOL if interp == "Closest" else TOL_FILTERED
    return Variant(name, build, tol=tol, half=half)


@family("image_sampling", n=16, offset=1.0)
def image_sampling_family():
    return [_image_variant(f"{i} {e}", interp=i, ext=e)
            for i in ("Closest", "Linear", "Cubic", "Smart")
            for e in ("REPEAT", "EXTEND", "CLIP", "MIRROR")]


@family("image_formats", n=16, offset=1.0)
def image_formats_family():
    vs = []
    for kind in ("png8", "png16"):
        for cs in ("sRGB", "Non-Color"):
            for am in ("STRAIGHT", "PREMUL", "CHANNEL_PACKED", "NONE"):
                for ua in (False, True):
                    vs.append(_image_variant(f"{kind} {cs} {am}" + (" alpha" if ua else ""),
                                             kind, colorspace=cs, alpha_mode=am, use_alpha=ua))
    for kind in ("exr", "exr_half"):
        for cs in ("Linear Rec.709", "Non-Color"):
            for am in ("STRAIGHT", "PREMUL", "CHANNEL_PACKED", "NONE"):
                for ua in (False, True):
                    vs.append(_image_variant(f"{kind} {cs} {am}" + (" alpha" if ua else ""),
                                             kind, colorspace=cs, alpha_mode=am, use_alpha=ua))
    vs += [_image_variant(f"{kind} Linear alpha", kind, "Linear", colorspace=cs, use_alpha=True)
           for kind, cs in (("png8", "sRGB"), ("png16", "sRGB"), ("exr", "Linear Rec.709"))]
    return vs


@family("image_colorspaces", n=16, offset=1.0)
def image_colorspaces_family():
    """Colour spaces that are a matrix (+ a transfer) from scene linear: Cycles converts
    their texels at load with OCIO, illum with the matrix the add-on measures from
    Blender's config (addon/export/colorspace.py).  Cycles stores 8/16-bit and half
    images converted as half floats, truncating (5.0's float_to_half_image); illum
    does the same, but a texel whose float32 value differs in its last bits (OCIO's
    own float arithmetic and fast power) can truncate to the neighbouring half: those
    variants allow one half ULP of the value (``half``; measured: at most one ULP,
    on 12 of 256 pixels for ACEScg, 88 for Display P3).  Float32 images are compared
    at TOL (measured 4.8e-7)."""
    vs = [_image_variant(f"{kind} {cs}", kind, colorspace=cs, half=True)
          for kind in ("png8", "png16") for cs in ("ACEScg", "Linear Rec.2020", "Display P3",
                                                    "Rec.1886")]
    vs += [_image_variant(f"{kind} {cs}", kind, colorspace=cs, half=kind == "exr_half")
           for kind in ("exr", "exr_half") for cs in ("ACEScg", "Linear Rec.2020")]
    vs += [_image_variant(f"png8 {cs} alpha", "png8", colorspace=cs, use_alpha=True, half=True)
           for cs in ("ACEScg", "Display P3")]
    vs += [_image_variant(f"png8 {cs} NONE", "png8", colorspace=cs, alpha_mode="NONE", half=True)
           for cs in ("ACEScg", "Linear CIE-XYZ D65")]
    vs += [_image_variant(f"png8 {cs} {i}", "png8", i, colorspace=cs)
           for cs in ("ACEScg", "Display P3") for i in ("Linear", "Cubic")]
    return vs


# ------------------------------------------------------------------ Normal Map, Bump
DOT_WITH = (0.3, -0.5, 0.81)


def _dot(m, v, w=DOT_WITH):
    return m.node("ShaderNodeVectorMath", {"Vector": v, "Vector_001": w},
                  operation="DOT_PRODUCT").outputs["Value"]


def _normal_map(space="TANGENT", strength=1.0, show="dot", colour="image", uv_map="Spun"):
    def build(m):
        if colour == "image":
            tex = m.node("ShaderNodeTexImage", interpolation="Closest")
            tex.image = image("normal", "Non-Color")
            m.put(m.xyz(m.qx(1 / 32, 1 / 16), m.qy(1 / 32, 1 / 16), 0.0), tex.inputs["Vector"])
            col = tex.outputs["Color"]
        else:
            col = m.xyz(m.qx(0.1, 0.05), m.qy(0.15, 0.045), 0.9)
        nd = m.node("ShaderNodeNormalMap", {"Strength": strength, "Color": col}, space=space)
        if space == "TANGENT":
            nd.uv_map = uv_map
        return _dot(m, nd.outputs[0]) if show == "dot" else nd.outputs[0]
    return build


@family("normal_map", n=16, offset=1.0)
def normal_map_family():
    t = math.radians
    vs = []
    for space in ("TANGENT", "OBJECT", "WORLD", "BLENDER_OBJECT", "BLENDER_WORLD"):
        vs.append(Variant(f"{space}", _normal_map(space), make=tilted_plane(t(25), spin_uv=t(30))))
        vs.append(Variant(f"{space} vector", _normal_map(space, show="vector"),
                          make=tilted_plane(t(25), spin=t(90), spin_uv=t(30))))
    vs += [Variant(f"TANGENT strength {s}", _normal_map(strength=s, uv_map="UVMap"),
                   make=tilted_plane(t(-35), "Y")) for s in (0.0, 0.5, 2.0)]
    vs.append(Variant("TANGENT colour input", _normal_map(colour="coords", show="vector"),
                      make=tilted_plane(t(30), spin_uv=t(-60))))
    vs.append(Variant("TANGENT smooth", _normal_map(show="vector"),
                      make=tilted_plane(t(15), smooth=_smooth_normals(0.05), spin_uv=t(45))))
    vs.append(Variant("TANGENT back face", _normal_map(show="vector"),
                      make=tilted_plane(t(25), flip=True, spin_uv=t(30))))
    vs.append(Variant("TANGENT default UV map", _normal_map(show="vector", uv_map=""),
                      make=tilted_plane(t(25), spin_uv=t(30))))
    vs.append(Variant("OBJECT back face", _normal_map("OBJECT", show="vector"),
                      make=tilted_plane(t(25), flip=True)))
    return vs


def _position_height(m, k=(3.0, -2.0, 0.5)):
    pos = m.node("ShaderNodeNewGeometry").outputs["Position"]
    return _dot(m, pos, k)


def _bump(height="linear", strength=1.0, distance=0.1, invert=False, normal=None, show="dot",
          fw=None, scale=3.0):
    def build(m):
        nd = m.node("ShaderNodeBump", invert=invert)
        if height == "linear":
            h = _position_height(m)
        elif height == "noise":
            tc = m.node("ShaderNodeTexCoord").outputs["Object"]
            h = m.node("ShaderNodeTexNoise", {"Vector": tc, "Scale": scale, "Detail": 0.0}).outputs["Fac"]
        else:                                   # a gentle quadratic: |P|^2 in object space
            tc = m.node("ShaderNodeTexCoord").outputs["Object"]
            h = m.node("ShaderNodeVectorMath", {"Vector": tc, "Vector_001": tc},
                       operation="DOT_PRODUCT").outputs["Value"]
        m.put(h, nd.inputs["Height"])
        m.put(strength, nd.inputs["Strength"])
        m.put(distance, nd.inputs["Distance"])
        if fw is not None:
            m.put(fw, nd.inputs["Filter Width"])
        if normal is not None:
            m.put(normal(m), nd.inputs["Normal"])
        return _dot(m, nd.outputs[0]) if show == "dot" else nd.outputs[0]
    return build


@family("bump", n=16, px=0.003, offset=1.0)
def bump_family():
    t = math.radians
    return [
        Variant("linear", _bump()),
        Variant("linear vector", _bump(show="vector")),
        Variant("linear tilted", _bump(show="vector"), make=tilted_plane(t(30))),
        Variant("linear strength 0.4", _bump(strength=0.4)),
        Variant("linear invert", _bump(invert=True, show="vector")),
        Variant("linear distance -0.3", _bump(distance=-0.3)),
        Variant("linear normal input", _bump(normal=_qnormal, show="vector")),
        Variant("linear back face", _bump(show="vector"), make=tilted_plane(t(20), flip=True)),
        Variant("quadratic", _bump("quadratic", distance=1.0, show="vector")),
        Variant("quadratic tilted", _bump("quadratic", distance=0.5, show="vector"),
                make=tilted_plane(t(20))),
        Variant("quadratic far", _bump("quadratic", distance=1.0, show="vector"),
                make=tilted_plane(z=-2.0)),
    ]


@family("bump_noise", n=16, px=0.005, offset=1.0)
def bump_noise_family():
    """A procedural height: its finite differences are float32-noisy in Cycles, so the
    offsets are a whole pixel (Filter Width 1) and the texture gentle."""
    return [Variant("noise filter width 1", _bump("noise", distance=0.1, show="vector", fw=1.0,
                                                   scale=1.0)),
            Variant("noise filter width 0.5", _bump("noise", distance=0.1, fw=0.5, scale=1.0))]


# ------------------------------------------------------------------ groups, reroutes, muting
def _group_tree(name, inner=None, op="MULTIPLY", b=2.0):
    """A node group: (Value, Colour) in → (Math op(Value, b) [or an inner group], Colour) out."""
    g = bpy.data.node_groups.new(name, "ShaderNodeTree")
    g.interface.new_socket("In", in_out="INPUT", socket_type="NodeSocketFloat")
    g.interface.new_socket("Col", in_out="INPUT", socket_type="NodeSocketColor")
    g.interface.new_socket("Out", in_out="OUTPUT", socket_type="NodeSocketFloat")
    g.interface.new_socket("ColOut", in_out="OUTPUT", socket_type="NodeSocketColor")
    gi, go = g.nodes.new("NodeGroupInput"), g.nodes.new("NodeGroupOutput")
    if inner is None:
        n = g.nodes.new("ShaderNodeMath")
        n.operation = op
        n.inputs[1].default_value = b
        g.links.new(gi.outputs[0], n.inputs[0])
        g.links.new(n.outputs[0], go.inputs[0])
        inv = g.nodes.new("ShaderNodeInvert")
        g.links.new(gi.outputs[1], inv.inputs["Color"])
        g.links.new(inv.outputs[0], go.inputs[1])
    else:
        n = g.nodes.new("ShaderNodeGroup")
        n.node_tree = inner
        add = g.nodes.new("ShaderNodeMath")
        add.operation = "ADD"
        add.inputs[1].default_value = 0.25
        g.links.new(gi.outputs[0], add.inputs[0])
        g.links.new(add.outputs[0], n.inputs[0])
        g.links.new(gi.outputs[1], n.inputs[1])
        g.links.new(n.outputs[0], go.inputs[0])
        g.links.new(n.outputs[1], go.inputs[1])
    return g


def _nested(m):
    g3 = bpy.data.node_groups.get("G3") or _group_tree("G3")
    g2 = bpy.data.node_groups.get("G2") or _group_tree("G2", g3)
    g1 = bpy.data.node_groups.get("G1") or _group_tree("G1", g2)
    nd = m.node("ShaderNodeGroup")
    nd.node_tree = g1
    m.put(m.qx(-1.0, 0.125), nd.inputs[0])
    m.put(m.xyz(m.qy(0.0, 0.0625), 0.3, 0.8), nd.inputs[1])
    sep = m.node("ShaderNodeSeparateXYZ", {"Vector": nd.outputs[1]})
    return m.xyz(nd.outputs[0], sep.outputs["X"], sep.outputs["Z"])


def _nested_default(m):
    """The group's unlinked inputs take the group node's own socket values."""
    g1 = bpy.data.node_groups.get("G1") or _group_tree("G1", _group_tree("G2", _group_tree("G3")))
    nd = m.node("ShaderNodeGroup")
    nd.node_tree = g1
    nd.inputs[0].default_value = 0.7
    nd.inputs[1].default_value = (0.2, 0.5, 0.9, 1.0)
    return m.xyz(nd.outputs[0], m.math("ADD", m.qx(0.0, 0.1), 0.0), 0.0)


def _reroutes(m):
    a = m.qx(-1.0, 0.125)
    r1 = m.node("NodeReroute")
    m.put(a, r1.inputs[0])
    r2 = m.node("NodeReroute")
    m.nt.links.new(r1.outputs[0], r2.inputs[0])
    x = m.math("SINE", r2.outputs[0])
    r3 = m.node("NodeReroute")
    m.nt.links.new(m.xyz(x, r1.outputs[0], m.qy(0.0, 0.1)), r3.inputs[0])
    return r3.outputs[0]


def _muted(kind):
    def build(m):
        a = m.qx(-1.0, 0.125)
        if kind == "math":              # a muted Math passes its first input through
            nd = m.node("ShaderNodeMath", operation="SINE")
            m.put(a, nd.inputs[0])
            nd.mute = True
            return m.xyz(nd.outputs[0], m.qy(0.0, 0.1), 0.0)
        if kind == "unlinked":          # muted, first input unlinked: the Emission keeps its own value
            nd = m.node("ShaderNodeMath", operation="ADD")
            nd.inputs[0].default_value = 0.7
            nd.mute = True
            return nd.outputs[0]
        if kind == "mix":               # a muted Mix passes A through
            nd = m.node("ShaderNodeMix", data_type="RGBA")
            m.put(_colour_a(m), _sock(nd, "A_Color", False))
            m.put((0.1, 0.9, 0.1), _sock(nd, "B_Color", False))
            nd.mute = True
            return m.out(nd, "Result_Color")
        if kind == "link":              # a muted link: the input shows its own value
            nd = m.node("ShaderNodeMath", operation="ADD")
            m.put(a, nd.inputs[0])
            nd.inputs[1].default_value = 0.5
            link = m.nt.links.new(m.qy(0.0, 0.1), nd.inputs[1])
            link.is_muted = True
            return nd.outputs[0]
        raise ValueError(kind)
    return build


@family("groups", offset=2.0)
def groups_family():
    return [Variant("nested 3 deep", _nested), Variant("nested defaults", _nested_default),
            Variant("reroutes", _reroutes), Variant("muted Math", _muted("math")),
            Variant("muted Math unlinked", _muted("unlinked")), Variant("muted Mix", _muted("mix")),
            Variant("muted link", _muted("link"))]


# ==================================================================== tests
_HALF_ZERO = ("Cycles 5.0's CPU half-float decoder reads a half 0 as 2^-15 (Blender bug #152763): "
              "an alpha-0 texel of a half EXR has alpha 3.05e-5 and, with the Alpha output "
              "linked, colour (2^-15 / 2^-15) = 1; illum decodes halves exactly "
              "(engine/shader/texture.py, on purpose)")
XFAIL = {
    ("image_formats", "exr_half Linear Rec.709 STRAIGHT alpha"): _HALF_ZERO,
    ("image_formats", "exr_half Linear Rec.709 PREMUL alpha"): _HALF_ZERO,
    # converted 8-bit images are stored as half: the same 5.0 decoder bug at alpha-0 texels
    ("image_colorspaces", "png8 ACEScg alpha"): _HALF_ZERO,
    ("image_colorspaces", "png8 Display P3 alpha"): _HALF_ZERO,
}


def _cases():
    out = []
    for fam, (fn, opts) in FAMILIES.items():
        for v in fn():
            reason = XFAIL.get((fam, v.name))
            marks = [pytest.mark.xfail(strict=True, reason=reason)] if reason else []
            out.append(pytest.param(fam, v.name, id=f"{fam}/{v.name}", marks=marks))
    return out


_RESULTS = {}


def family_result(name):
    if name not in _RESULTS:
        fn, opts = FAMILIES[name]
        _RESULTS[name] = Family(name, fn(), **opts).render()
    return _RESULTS[name]


def _keep(name, res):
    """Both renders, their difference and every plane's error, once per family."""
    if res.get("kept"):
        return
    res["kept"] = True
    from engine.imageio import write_exr
    FAILURES.mkdir(parents=True, exist_ok=True)
    with open(FAILURES / f"{name}_errors.txt", "w") as f:
        for v, e in res["errs"].items():
            f.write(f"{v}: {e['err']:.3g} (tol {e['tol']:g}) at {e['at']} ch {e['channel']}: "
                    f"Cycles {e['ref']} illum {e['got']}\n")
    write_exr(str(FAILURES / f"{name}_cycles.exr"), res["ref"].astype(np.float32))
    write_exr(str(FAILURES / f"{name}_illum.exr"), res["got"].astype(np.float32))
    write_exr(str(FAILURES / f"{name}_diff.exr"), np.abs(res["got"] - res["ref"]).astype(np.float32))


@pytest.mark.parametrize("fam,variant", _cases())
def test_node_matches_cycles(fam, variant):
    res = family_result(fam)
    e = res["errs"][variant]
    if not e["err"] <= e["tol"] and (fam, variant) not in XFAIL:
        _keep(fam, res)
    assert e["err"] <= e["tol"], (
        f"{fam}/{variant}: max |illum - Cycles| = {e['err']:.3g} > {e['tol']:g} at plane pixel "
        f"{e['at']} channel {e['channel']}: Cycles {e['ref']}, illum {e['got']}")
