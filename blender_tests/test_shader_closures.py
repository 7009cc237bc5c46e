"""Every shader closure against Cycles, by the statistical contract test.

Each case is a bpy scene built the way users build one: a smooth UV sphere
(radius 0.6) just above a large floor (Diffuse BSDF, grey 0.5; a gap of 0.08
keeps the contact point out of the comparison), seen from above so that the
frame is floor and sphere (no noiseless sky against a silhouette),
with the closure under test on the sphere — its colour, roughness or factor
driven by a Checker texture (Generated coordinates) or an Image Texture (UV,
a PNG written by the test) where the closure has such an input.  Two lights:

* ``point``: one point light (radius 0: a delta light), black world; it
  casts the sphere's shadow onto the floor in view (a transparent sphere's
  coloured shadow is part of the check);
* ``world``: a uniform world (Background colour), no lamp.

The same scene renders with illum PATH (``scene.render.engine = "ILLUM"``,
``scene.illum.mode = "PATH"``: exported by the add-on, rendered by the engine
for its Variance pass) and with Cycles configured for comparability
(reference.cycles.configure_cycles: no denoising, no adaptive
sampling, no clamping, Filter Glossy 0, bounces as illum's; 8 seeds give the
per-pixel variance of Cycles' mean).  Both use Blackman-Harris 1.5 px.
engine.stattest.block_test compares 4×4 block means with both variances,
Šidák-corrected over the 108 tests of a 24×24 image, passing when ≥ 99.75 %
of the blocks (that is: all 36) pass.  Max bounces are small (2 unless a
case says otherwise; glass 6), the same for diffuse, glossy and
transmission, transparent 8 in both.  Deliberately wrong materials must fail
the same comparison (the power checks at the end).

Cases that disagree with Cycles are strict xfails whose reason gives the
measured error and its source (TERMINATOR and SUBSURFACE below; the sheen, the Principled
refraction tint and two transparency bugs of PATH were fixed): a fix turns them into XPASS, which fails
until the mark is removed.

On failure the renders are kept under tests/_failures/ (conftest keep_images).
"""
import math

import numpy as np
import pytest

bpy = pytest.importorskip("bpy", reason="needs Blender's bpy module (pip install -e '.[blender]')")

import addon_helpers as H  # noqa: E402
from reference.cycles import configure_cycles, render_bpy  # noqa: E402
from engine.render import available_modes  # noqa: E402
from engine.stattest import block_test  # noqa: E402

pytestmark = pytest.mark.skipif("PATH" not in available_modes(), reason="mode PATH is not built")

SIZE = 24
SEEDS = tuple(range(1, 9))
ILLUM_SAMPLES = 512
CYCLES_SAMPLES = 128            # per seed: 8 × 128 = 1024 in all
TRANSPARENT_BOUNCES = 8         # Cycles' default and illum's (options "transparent_bounces")
SPHERE_Z = 0.68                 # radius 0.6: 0.08 above the floor
POINT = dict(location=(-2.2, 0.4, 3.0), energy=600.0)
WORLD = (0.8, 0.9, 1.0)


# ------------------------------------------------------------------ scene
def write_png(path, a):
    """(H, W, 3|4) uint8 ``a`` (top row first) as an 8-bit PNG (pillow)."""
    from PIL import Image
    Image.fromarray(np.ascontiguousarray(a, np.uint8)).save(str(path))
    return str(path)


class Nodes:
    """A material's node tree with only its output, and helpers to wire it."""

    def __init__(self, name, tmp_path=None):
        self.mat = bpy.data.materials.new(name)
        if bpy.app.version < (5, 0, 0):
            self.mat.use_nodes = True
        self.nt = self.mat.node_tree
        for n in list(self.nt.nodes):
            if n.type != "OUTPUT_MATERIAL":
                self.nt.nodes.remove(n)
        self.out = next(n for n in self.nt.nodes if n.type == "OUTPUT_MATERIAL")
        self.tmp_path = tmp_path

    def new(self, kind, **inputs):
        n = self.nt.nodes.new(kind)
        for k, v in inputs.items():
            self.set(n, k, v)
        return n

    def set(self, node, socket, v):
        s = node.inputs[socket]
        if isinstance(v, tuple) and len(v) == 2 and not isinstance(v[0], (int, float)):
            self.nt.links.new(v[0].outputs[v[1]], s)         # (node, output name)
        elif isinstance(v, (tuple, list)) and len(v) == 3:
            s.default_value = (*v, 1.0)
        else:
            s.default_value = v

    def link(self, a, out_name, b, in_sock):
        self.nt.links.new(a.outputs[out_name], b.inputs[in_sock])

    def surface(self, node, out=0):
        self.nt.links.new(node.outputs[out], self.out.inputs["Surface"])
        return self.mat

    def checker(self, c1, c2, scale=3.0):
        """Checker texture on Generated coordinates (the unlinked default)."""
        return self.new("ShaderNodeTexChecker", Color1=c1, Color2=c2, Scale=scale)

    def image(self, seed=0, res=4):
        """Image Texture (UV, Linear, Repeat) of a random sRGB PNG written by the test."""
        rng = np.random.default_rng(seed)
        a = rng.integers(40, 250, (res, res, 3), dtype=np.uint8)
        img = bpy.data.images.load(write_png(self.tmp_path / f"tex{seed}.png", a))
        t = self.new("ShaderNodeTexImage")
        t.image = img
        return t


def sphere(mat):
    bpy.ops.mesh.primitive_uv_sphere_add(segments=32, ring_count=16, radius=0.6,
                                         location=(0.0, 0.0, SPHERE_Z))
    ob = bpy.context.active_object
    ob.name = "Sphere"
    bpy.ops.object.shade_smooth()
    if mat is not None:                 # None: no material slot (Cycles' default surface)
        ob.data.materials.append(mat)
    return ob


def floor():
    n = Nodes("floor")
    d = n.new("ShaderNodeBsdfDiffuse", Color=(0.5, 0.5, 0.5), Roughness=0.0)
    ob = H.plane("Floor", size=40.0)
    ob.data.materials.append(n.surface(d))
    return ob


def build(case, lighting, tmp_path):
    """The bpy scene of ``case`` under ``lighting`` ("point" | "world") in the current file."""
    sc = bpy.context.scene
    r = sc.render
    r.resolution_x = r.resolution_y = SIZE
    r.resolution_percentage = 100
    H.camera(location=(0.0, -2.4, 2.6), rotation=(math.radians(50.0), 0.0, 0.0), lens=50.0)
    floor()
    ob = sphere(case["material"](Nodes(case["name"], tmp_path)))
    if "terminator_offset" in case:     # Cycles' object Shadow Terminator › Geometry Offset
        ob.shadow_terminator_geometry_offset = case["terminator_offset"]
    if lighting == "point":
        H.light("POINT", location=POINT["location"], energy=POINT["energy"], shadow_soft_size=0.0)
    else:
        H.world(WORLD)
    return sc


# ------------------------------------------------------------------ renders
def bounces(case):
    """Max bounces (the case's "bounces", default 2) for every lobe kind, as both renderers take them."""
    b = case.get("bounces", 2)
    return dict(max_bounces=b, diffuse_bounces=b, glossy_bounces=b, transmission_bounces=b)


def render_cycles(sc, case):
    """Cycles' mean over SEEDS and the per-pixel variance of that mean."""
    imgs = []
    for s in SEEDS:
        configure_cycles(sc, case.get("cycles_samples", CYCLES_SAMPLES), seed=s,
                         filter="BLACKMAN_HARRIS", filter_width=1.5, **bounces(case))
        sc.cycles.transparent_max_bounces = TRANSPARENT_BOUNCES
        imgs.append(render_bpy(sc))
    st = np.stack(imgs).astype(np.float64)
    return st.mean(axis=0), st[..., :3].var(axis=0, ddof=1) / len(SEEDS)


def render_illum(sc, case, samples=None):
    """illum PATH as the add-on runs it (scene.illum settings, export_scene), with its film."""
    import engine
    from addon.engine import make_render_settings
    from addon.export import export_scene
    from addon.properties import settings_dict
    sc.render.engine = "ILLUM"
    s = sc.illum
    s.mode = "PATH"
    s.samples = samples or case.get("illum_samples", ILLUM_SAMPLES)
    s.seed = 1
    s.filter_type, s.filter_width = "BLACKMAN_HARRIS", 1.5
    b = bounces(case)
    s.max_depth = b["max_bounces"]
    s.diffuse_bounces, s.glossy_bounces, s.transmission_bounces = \
        b["diffuse_bounces"], b["glossy_bounces"], b["transmission_bounces"]
    bpy.context.view_layer.update()
    scene = export_scene(bpy.context.evaluated_depsgraph_get())
    return engine.render(scene, make_render_settings(engine, settings_dict(s)))


def compare(case, lighting, tmp_path, keep_images=None, illum_material=None):
    """Cycles and illum renders of ``case`` and their block test; ``illum_material``
    (a builder like the cases') replaces the sphere's material for illum only."""
    sc = build(case, lighting, tmp_path)
    ref, var = render_cycles(sc, case)
    if illum_material is not None:
        bpy.data.objects["Sphere"].data.materials[0] = illum_material(Nodes("wrong", tmp_path))
    out = render_illum(sc, case)
    if keep_images is not None:
        keep_images(f"{case['name']}_{lighting}", out.image, ref)
    res = block_test(out.image, out.passes["Variance"], ref, var, k=4)
    return res, out, ref, var


# ------------------------------------------------------------------ cases
CASES = {}

SUBSURFACE = ("Subsurface approximated as diffuse (closure.py): Cycles' random-walk BSSRDF "
              "(radius (1, 0.2, 0.1) x 0.05 m on the 0.6 m sphere, base 0.8) against illum's Lambert "
              "base: on the sphere illum/Cycles = 1.016 / 1.022 / 1.027 (R / G / B, +- 0.004) under "
              "the world, 91.7 % of the blocks pass, worst |z| 4.5 (the point light's case passes: "
              "1.016 / 1.008 / 1.018 +- 0.005, |z| 3.6; test_subsurface_approximation_error)")

# Known disagreements, each measured with this file's settings (mean of the
# image illum/Cycles − 1, worst block |z|) and traced to its source.
TERMINATOR = ("Cycles' Shadow Terminator Geometry Offset (object setting, default 0.1: shadow rays "
              "near the terminator of a smooth-shaded mesh start from the smoothed surface, so light "
              "reaches shading points whose facet faces away from it) is not modelled by illum.  "
              "Lambert hardly sees it; the sheen's grazing-light lobe does: under the point light "
              "97.2 % of the blocks pass (worst |z| 4.9; velvet 94.4 %, |z| 7.7), Cycles' direct "
              "light at the sphere's terminator 2-3x illum's; with the offset 0 (the sheen cases) "
              "all pass")
# The sheen cases set Cycles' terminator offset to 0 (TERMINATOR above); sheen_terminator keeps it.
NO_TERMINATOR = dict(terminator_offset=0.0)


def case(name, lights=("point", "world"), xfail=None, **kw):
    """Register a material builder ``f(nodes) -> material``; xfail: {lighting: reason};
    kw: "bounces", "illum_samples" / "cycles_samples" to override the counts, and
    "terminator_offset" (the sphere's Cycles Shadow Terminator Geometry Offset)."""
    def deco(f):
        CASES[name] = dict(name=name, material=f, lights=lights, xfail=xfail or {}, **kw)
        return f
    return deco


def _subsurface(n):
    p = n.new("ShaderNodeBsdfPrincipled", Roughness=0.5, **{"Base Color": (0.8, 0.8, 0.8),
                                                           "Subsurface Weight": 1.0})
    assert tuple(p.inputs["Subsurface Radius"].default_value) == pytest.approx((1.0, 0.2, 0.1))
    assert p.inputs["Subsurface Scale"].default_value == pytest.approx(0.05)
    assert p.subsurface_method == "RANDOM_WALK"
    return p


@case("principled_rough")
def _(n):
    """Dielectric Principled, roughness 0.4 (Multiscatter GGX, the default), checker base colour."""
    p = n.new("ShaderNodeBsdfPrincipled", Roughness=0.4)
    n.set(p, "Base Color", (n.checker((0.8, 0.25, 0.1), (0.1, 0.3, 0.8)), "Color"))
    return n.surface(p)


@case("principled_diffuse_rough")
def _(n):
    """Principled BSDF with Diffuse Roughness 0.7 (4.3+: the base's Oren–Nayar under the
    specular layer), roughness 0.3, a saturated base colour."""
    p = n.new("ShaderNodeBsdfPrincipled", Roughness=0.3)
    n.set(p, "Base Color", (0.2, 0.5, 0.9))
    n.set(p, "Diffuse Roughness", 0.7)
    return n.surface(p)


@case("principled_smooth")
def _(n):
    """Dielectric Principled, roughness 0 (a delta specular layer), image base colour."""
    p = n.new("ShaderNodeBsdfPrincipled", Roughness=0.0)
    n.set(p, "Base Color", (n.image(1), "Color"))
    return n.surface(p)


@case("principled_metal")
def _(n):
    """Metallic 1, gold, roughness from a checker (0.25 / 0.6)."""
    p = n.new("ShaderNodeBsdfPrincipled", Metallic=1.0, **{"Base Color": (0.95, 0.7, 0.3)})
    c = n.checker((0.25, 0.25, 0.25), (0.6, 0.6, 0.6))
    n.set(p, "Roughness", (c, "Color"))
    return n.surface(p)


@case("principled_transmission", bounces=6)
def _(n):
    """Transmission 1, roughness 0, IOR 1.45, a coloured base (refraction tint)."""
    p = n.new("ShaderNodeBsdfPrincipled", Roughness=0.0, IOR=1.45,
              **{"Transmission Weight": 1.0, "Base Color": (0.9, 0.55, 0.3)})
    return n.surface(p)


@case("principled_glass_tint", lights=("world",), bounces=6)
def _(n):
    """Specular Tint (1, 0.4, 0.1) on a rough Principled glass (transmission 1, roughness 0.2,
    IOR 1.5, pale base): the reflection's Fresnel F0 · tint rising to white at grazing and the
    refraction taking 1 − that (Cycles' generalised Schlick with the tint as reflection tint)."""
    p = n.new("ShaderNodeBsdfPrincipled", Roughness=0.2, IOR=1.5,
              **{"Transmission Weight": 1.0, "Base Color": (0.95, 0.95, 0.9),
                 "Specular Tint": (1.0, 0.4, 0.1)})
    return n.surface(p)


def _bumped_coated(n, coat_normal_linked=False):
    """A dark red base bumped by a Noise texture (Bump strength 0.6) under a glossy coat (weight 1,
    roughness 0.05): its Coat Normal unlinked (Cycles: the smooth shading normal) or linked to
    the bump as well."""
    p = n.new("ShaderNodeBsdfPrincipled", Roughness=0.5, **{"Base Color": (0.5, 0.06, 0.04),
                                                           "Coat Weight": 1.0, "Coat Roughness": 0.05})
    nz = n.new("ShaderNodeTexNoise", Scale=6.0, Detail=2.0)
    b = n.new("ShaderNodeBump", Strength=0.6)
    n.link(nz, "Fac", b, "Height")
    n.link(b, "Normal", p, "Normal")
    if coat_normal_linked:
        n.link(b, "Normal", p, "Coat Normal")
    return n.surface(p)


@case("principled_coat_bumped_base")
def _(n):
    """A bumped base under a smooth coat: the coat shades with its own (unlinked: the shading)
    normal, not the base's bumped one (Cycles' LINK_NORMAL default of Coat Normal).  This
    comparison cannot tell the two apart (the fine bump averages out in the 4x4 blocks: the coat
    bumped with the base passed too, |z| 2.09 under the point light); principled_coat_normal is
    the case with the power."""
    return _bumped_coated(n)


def _coat_with_normal(n, linked=True):
    """A rough dark-blue base under a glossy coat (roughness 0.1) whose Coat Normal is a
    tangent-space Normal Map of a constant colour (0.75, 0.5, 0.9): the coat's normal tilted
    along the UV tangent, the base's not (``linked=False``: the coat on the shading normal)."""
    p = n.new("ShaderNodeBsdfPrincipled", Roughness=0.6, **{"Base Color": (0.05, 0.08, 0.3),
                                                           "Coat Weight": 1.0, "Coat Roughness": 0.1})
    if linked:
        nm = n.new("ShaderNodeNormalMap", Strength=1.0)
        nm.inputs["Color"].default_value = (0.75, 0.5, 0.9, 1.0)
        nm.uv_map = "UVMap"
        n.link(nm, "Normal", p, "Coat Normal")
    return n.surface(p)


COAT_NORMAL = ("A linked Coat Normal tilted ~32 degrees by a tangent-space Normal Map: illum's coat "
               "lobe about its own normal, bent as Cycles' ensure_valid_specular_reflection bends it, "
               "gets most of the way (97.2 % of the blocks pass, worst |z| 6.0, mean RGB 1.007; the coat "
               "on the shading normal instead: 72.2 %, |z| 19; before the bend: 83.3 %, |z| 12.3); the "
               "rest is not found yet (not the Normal Map, which the node oracle matches)")


@case("principled_coat_normal", lights=("point",), xfail={"point": COAT_NORMAL})
def _(n):
    """A linked Coat Normal: the coat's highlight about its own (tilted) normal, the base's light
    about the shading normal."""
    return _coat_with_normal(n)


@case("principled_alpha")
def _(n):
    """Alpha from a checker (0.3 / 0.8): partly transparent, and its partial shadow."""
    p = n.new("ShaderNodeBsdfPrincipled", Roughness=0.5, **{"Base Color": (0.2, 0.6, 0.3)})
    c = n.checker((0.3, 0.3, 0.3), (0.8, 0.8, 0.8))
    n.set(p, "Alpha", (c, "Color"))
    return n.surface(p)


@case("principled_emission")
def _(n):
    """Principled with emission (checker colour × strength 2) on a rough dielectric base."""
    p = n.new("ShaderNodeBsdfPrincipled", Roughness=0.5, **{"Base Color": (0.3, 0.3, 0.6),
                                                           "Emission Strength": 2.0})
    n.set(p, "Emission Color", (n.checker((1.0, 0.6, 0.2), (0.2, 0.2, 0.2)), "Color"))
    return n.surface(p)


@case("principled_coat")
def _(n):
    """Coat Weight 1 (Coat Roughness 0.03, Coat IOR 1.5: the defaults) over a coloured
    rough dielectric base: the coat's sharp highlight, its albedo scaling of the base."""
    p = n.new("ShaderNodeBsdfPrincipled", Roughness=0.4, **{"Base Color": (0.8, 0.25, 0.1),
                                                           "Coat Weight": 1.0})
    return n.surface(p)


@case("principled_coat_rough")
def _(n):
    """A rough coat (0.3, IOR 1.6) whose weight is a checker (0.35 / 1.0) over a blue
    rough base: a textured Coat Weight."""
    p = n.new("ShaderNodeBsdfPrincipled", Roughness=0.5, **{"Base Color": (0.1, 0.3, 0.8),
                                                           "Coat Roughness": 0.3, "Coat IOR": 1.6})
    n.set(p, "Coat Weight", (n.checker((0.35, 0.35, 0.35), (1.0, 1.0, 1.0)), "Color"))
    return n.surface(p)


@case("principled_coat_tint_metal")
def _(n):
    """A tinted coat (Coat Tint (0.9, 0.45, 0.3), roughness 0.1) over a rough silver
    metal: the coat's absorption tint^(1/cosθt) on the metal's reflection."""
    p = n.new("ShaderNodeBsdfPrincipled", Metallic=1.0, Roughness=0.35,
              **{"Base Color": (0.9, 0.9, 0.9), "Coat Weight": 1.0, "Coat Roughness": 0.1,
                 "Coat Tint": (0.9, 0.45, 0.3)})
    return n.surface(p)


@case("principled_specular_tint")
def _(n):
    """Specular Tint from a checker ((1, 0.35, 0.05) / (0.1, 0.5, 1)) on a rough dielectric
    (roughness 0.3) over a dark base: the layer's F0 times the tint, white at grazing, and the
    base below it layered by the tinted albedo (more light where the tint takes it away)."""
    p = n.new("ShaderNodeBsdfPrincipled", Roughness=0.3, **{"Base Color": (0.08, 0.08, 0.08)})
    n.set(p, "Specular Tint", (n.checker((1.0, 0.35, 0.05), (0.1, 0.5, 1.0)), "Color"))
    return n.surface(p)


@case("principled_specular_tint_smooth", lights=("world",))
def _(n):
    """Specular Tint (0.2, 0.6, 1.0) with Specular IOR Level 0.8 on a smooth (delta) dielectric
    over a grey base: the tinted Fresnel of an ideal mirror layer, and the base under it dimmed
    by the largest channel of the layer's albedo (Cycles' closure_layering_weight; layering
    each channel by its own albedo instead was measured at 78 % of the blocks, |z| 14.7)."""
    p = n.new("ShaderNodeBsdfPrincipled", Roughness=0.0, **{"Base Color": (0.4, 0.4, 0.4),
                                                           "Specular Tint": (0.2, 0.6, 1.0),
                                                           "Specular IOR Level": 0.8})
    return n.surface(p)


@case("principled_metal_tint", lights=("world",))
def _(n):
    """A rough metal (roughness 0.35) with Specular Tint (1, 0.45, 0.15): Cycles' F82-tint
    edge colour over a pale base (F0 (0.95, 0.9, 0.85)); its point-light case passed too
    (worst |z| 2.6) and was left out for time."""
    p = n.new("ShaderNodeBsdfPrincipled", Metallic=1.0, Roughness=0.35,
              **{"Base Color": (0.95, 0.9, 0.85), "Specular Tint": (1.0, 0.45, 0.15)})
    return n.surface(p)


@case("principled_anisotropic")
def _(n):
    """A brushed metal: Principled Anisotropic 0.9, Anisotropic Rotation 0.15, roughness 0.3
    (Multiscatter GGX) about the default tangent (the Geometry node's: radial about Z of
    Generated, circles round the sphere's axis): α_x = r² / sqrt(1 − 0.9 · 0.9) along the
    rotated tangent, α_y = r² · sqrt(0.19)."""
    p = n.new("ShaderNodeBsdfPrincipled", Metallic=1.0, Roughness=0.3,
              **{"Base Color": (0.9, 0.75, 0.5), "Anisotropic": 0.9, "Anisotropic Rotation": 0.15})
    return n.surface(p)


@case("glossy_anisotropic_uv")
def _(n):
    """Glossy BSDF (Multiscatter GGX) with Anisotropy −0.6 along the UV map's tangent (Tangent
    node, UV Map: the sphere's meridians), roughness 0.45, a checker colour: α_x = r²/(1 − 0.6)
    across the UV tangent, α_y = r² · 0.4."""
    g = n.new("ShaderNodeBsdfGlossy", Roughness=0.45, Anisotropy=-0.6)
    n.set(g, "Color", (n.checker((0.9, 0.6, 0.3), (0.4, 0.7, 0.9)), "Color"))
    t = n.new("ShaderNodeTangent")
    t.direction_type = "UV_MAP"
    t.uv_map = "UVMap"
    n.link(t, "Tangent", g, "Tangent")
    return n.surface(g)


@case("principled_coat_ggx_rough", lights=("world",))
def _(n):
    """A very rough coat (0.8) on a Principled with the single-scatter GGX distribution over a
    bright base: Cycles energy-compensates the coat whatever the distribution (its setup calls
    microfacet_ggx_preserve_energy), and so does illum; without it the coat's albedo estimate
    would be 0.041 instead of 0.024 at normal incidence (tables), ~2 % more light on the base."""
    p = n.new("ShaderNodeBsdfPrincipled", Roughness=0.5, **{"Base Color": (0.85, 0.85, 0.8),
                                                           "Coat Weight": 1.0, "Coat Roughness": 0.8})
    p.distribution = "GGX"
    return n.surface(p)


@case("principled_coat_emission")
def _(n):
    """A coated emitter (Coat Weight 1, tint (1, 0.6, 0.4), strength 2): Cycles 5.0.1 attenuates
    the Principled's emission by the coat per view direction, by its albedo and tint where a
    camera ray or a continuing path sees it, by the tint alone in next-event estimation (a
    light's shader runs without closures, bug #158969), and so does illum (measured before:
    emission at normal incidence everywhere, +3..6 % of the image, |z| 120; albedo scaling in
    NEE too, -0.3..-0.8 %, |z| 6.5)."""
    p = n.new("ShaderNodeBsdfPrincipled", Roughness=0.5, **{"Base Color": (0.3, 0.3, 0.6),
                                                           "Emission Color": (1.0, 0.8, 0.5),
                                                           "Emission Strength": 2.0,
                                                           "Coat Weight": 1.0,
                                                           "Coat Tint": (1.0, 0.6, 0.4)})
    return n.surface(p)


@case("diffuse")
def _(n):
    """Diffuse BSDF (Lambert, roughness 0), image colour."""
    d = n.new("ShaderNodeBsdfDiffuse", Roughness=0.0)
    n.set(d, "Color", (n.image(2), "Color"))
    return n.surface(d)


@case("diffuse_rough")
def _(n):
    """Diffuse BSDF, roughness 0.8 (Cycles' Oren–Nayar with its multiple-scattering
    term, which depends on the colour: a saturated one)."""
    d = n.new("ShaderNodeBsdfDiffuse", Roughness=0.8, Color=(0.9, 0.4, 0.1))
    return n.surface(d)


@case("glossy_ggx")
def _(n):
    """Glossy BSDF, GGX (single scatter), roughness 0.3, checker colour (no Fresnel in Cycles)."""
    g = n.new("ShaderNodeBsdfGlossy", Roughness=0.3)
    g.distribution = "GGX"
    n.set(g, "Color", (n.checker((0.9, 0.6, 0.3), (0.4, 0.7, 0.9)), "Color"))
    return n.surface(g)


@case("glossy_multiscatter")
def _(n):
    """Glossy BSDF with its default Multiscatter GGX, roughness 0.8, a saturated tint (the
    energy compensation of a constant Fresnel: F_ss = the colour)."""
    g = n.new("ShaderNodeBsdfGlossy", Roughness=0.8, Color=(0.9, 0.3, 0.05))
    g.distribution = "MULTI_GGX"
    return n.surface(g)


@case("glass_sharp", bounces=6)
def _(n):
    """Glass BSDF, roughness 0, IOR 1.5, coloured."""
    g = n.new("ShaderNodeBsdfGlass", Roughness=0.0, IOR=1.5, Color=(0.7, 0.9, 1.0))
    return n.surface(g)


@case("glass_rough", bounces=6)
def _(n):
    """Glass BSDF, GGX (single scatter), roughness 0.3, IOR 1.5, coloured."""
    g = n.new("ShaderNodeBsdfGlass", Roughness=0.3, IOR=1.5, Color=(1.0, 0.8, 0.6))
    g.distribution = "GGX"
    return n.surface(g)


@case("glass_rough_multiscatter", bounces=6)
def _(n):
    """Glass BSDF with its default Multiscatter GGX, roughness 0.5, IOR 1.5."""
    g = n.new("ShaderNodeBsdfGlass", Roughness=0.5, IOR=1.5, Color=(1.0, 1.0, 1.0))
    g.distribution = "MULTI_GGX"
    return n.surface(g)


@case("glass_rough_multiscatter_tinted", bounces=6)
def _(n):
    """Glass BSDF, Multiscatter GGX, roughness 0.4, IOR 1.45, tinted (the compensation's
    darkening with F_ss = the tint)."""
    g = n.new("ShaderNodeBsdfGlass", Roughness=0.4, IOR=1.45, Color=(0.9, 0.6, 0.3))
    g.distribution = "MULTI_GGX"
    return n.surface(g)


@case("transparent")
def _(n):
    """Transparent BSDF, coloured: the sphere's colour over what is behind, and its coloured shadow."""
    t = n.new("ShaderNodeBsdfTransparent", Color=(0.9, 0.5, 0.3))
    return n.surface(t)


@case("transparent_partial", bounces=1)
def _(n):
    """Mix(Transparent, Diffuse) by a checker factor: a partial, patterned shadow."""
    t = n.new("ShaderNodeBsdfTransparent", Color=(1.0, 1.0, 1.0))
    d = n.new("ShaderNodeBsdfDiffuse", Color=(0.8, 0.3, 0.2), Roughness=0.0)
    m = n.new("ShaderNodeMixShader")
    n.link(n.checker((0.15, 0.15, 0.15), (0.85, 0.85, 0.85)), "Fac", m, 0)
    n.link(t, "BSDF", m, 1)
    n.link(d, "BSDF", m, 2)
    return n.surface(m)


@case("transparent_direct", bounces=0)
def _(n):
    """Transparent BSDF, coloured, with max bounces 0 (direct light only): a camera ray
    still passes through and so does a path after its last bounce (Cycles)."""
    t = n.new("ShaderNodeBsdfTransparent", Color=(0.9, 0.5, 0.3))
    return n.surface(t)


@case("emission")
def _(n):
    """Emission shader, checker colour, strength 3 (a mesh light for the floor)."""
    e = n.new("ShaderNodeEmission", Strength=3.0)
    n.set(e, "Color", (n.checker((1.0, 0.7, 0.3), (0.3, 0.5, 1.0)), "Color"))
    return n.surface(e)


@case("car_paint")
def _(n):
    """Mix(Diffuse, Glossy 0.2 GGX, Layer Weight Facing, blend 0.3): the classic car paint."""
    d = n.new("ShaderNodeBsdfDiffuse", Color=(0.6, 0.05, 0.05), Roughness=0.0)
    g = n.new("ShaderNodeBsdfGlossy", Roughness=0.2, Color=(1.0, 1.0, 1.0))
    g.distribution = "GGX"
    lw = n.new("ShaderNodeLayerWeight", Blend=0.3)
    m = n.new("ShaderNodeMixShader")
    n.link(lw, "Facing", m, 0)
    n.link(d, "BSDF", m, 1)
    n.link(g, "BSDF", m, 2)
    return n.surface(m)


@case("mix_fresnel")
def _(n):
    """Mix(Diffuse image, Glossy 0.3 GGX) by a Fresnel (IOR 1.5) factor."""
    d = n.new("ShaderNodeBsdfDiffuse", Roughness=0.0)
    n.set(d, "Color", (n.image(3), "Color"))
    g = n.new("ShaderNodeBsdfGlossy", Roughness=0.3, Color=(1.0, 1.0, 1.0))
    g.distribution = "GGX"
    f = n.new("ShaderNodeFresnel", IOR=1.5)
    m = n.new("ShaderNodeMixShader")
    n.link(f, "Fac", m, 0)
    n.link(d, "BSDF", m, 1)
    n.link(g, "BSDF", m, 2)
    return n.surface(m)


@case("add_shader")
def _(n):
    """Add(Diffuse 0.5 checker, Glossy 0.4 GGX grey 0.3)."""
    d = n.new("ShaderNodeBsdfDiffuse", Roughness=0.0)
    n.set(d, "Color", (n.checker((0.5, 0.3, 0.1), (0.1, 0.3, 0.5)), "Color"))
    g = n.new("ShaderNodeBsdfGlossy", Roughness=0.4, Color=(0.3, 0.3, 0.3))
    g.distribution = "GGX"
    a = n.new("ShaderNodeAddShader")
    n.link(d, "BSDF", a, 0)
    n.link(g, "BSDF", a, 1)
    return n.surface(a)


@case("translucent")
def _(n):
    """Translucent BSDF (diffuse transmission), coloured."""
    t = n.new("ShaderNodeBsdfTranslucent", Color=(0.8, 0.7, 0.4))
    return n.surface(t)


@case("principled_subsurface", xfail={"world": SUBSURFACE})
def _(n):
    """Principled BSDF with Subsurface Weight 1 at the default radius (1, 0.2, 0.1) and
    scale (0.05 m): Cycles' random walk; illum approximates it as the diffuse lobe."""
    return n.surface(_subsurface(n))


@case("no_material", lights=("point",))
def _(n):
    """No material at all: Cycles' default surface (a Principled BSDF with its defaults).
    illum's former fallback, a Diffuse BSDF of 0.8, fails this comparison (86 % of the
    blocks pass, worst |z| 37: no specular layer)."""
    return None


def _sheen_05(n):
    s = n.new("ShaderNodeBsdfSheen", Roughness=0.5, Color=(0.9, 0.9, 0.9))
    return n.surface(s)


@case("sheen", **NO_TERMINATOR)
def _(n):
    """Sheen BSDF (Cycles' microfiber model), roughness 0.5, over nothing."""
    return _sheen_05(n)


@case("sheen_terminator", lights=("point",), xfail={"point": TERMINATOR})
def _(n):
    """The sheen case with Cycles' default Shadow Terminator Geometry Offset (0.1)."""
    return _sheen_05(n)


@case("sheen_ashikhmin", **NO_TERMINATOR)
def _(n):
    """Sheen BSDF with the Ashikhmin distribution (Blender 3.x Velvet), roughness 0.4, coloured."""
    s = n.new("ShaderNodeBsdfSheen", Roughness=0.4, Color=(0.9, 0.6, 0.4))
    s.distribution = "ASHIKHMIN"
    return n.surface(s)


@case("sheen_textured", **NO_TERMINATOR)
def _(n):
    """Microfiber Sheen BSDF, roughness 0.8, colour from a checker."""
    s = n.new("ShaderNodeBsdfSheen", Roughness=0.8)
    n.set(s, "Color", (n.checker((0.9, 0.5, 0.2), (0.2, 0.6, 0.9)), "Color"))
    return n.surface(s)


def _principled_sheen_base(n):
    return n.new("ShaderNodeBsdfPrincipled", Roughness=0.4, **{"Base Color": (0.1, 0.25, 0.6)})


@case("principled_sheen", **NO_TERMINATOR)
def _(n):
    """Principled with Sheen Weight 1, Sheen Roughness 0.5, an orange Sheen Tint over a blue
    base: the sheen lobe on top, the base and specular scaled by Cycles' albedo layering."""
    p = _principled_sheen_base(n)
    n.set(p, "Sheen Weight", 1.0)
    n.set(p, "Sheen Roughness", 0.5)
    n.set(p, "Sheen Tint", (1.0, 0.55, 0.2))
    return n.surface(p)


@case("principled_sheen_coat", **NO_TERMINATOR)
def _(n):
    """Sheen and Coat on one Principled (a varnished velvet-like finish): Cycles builds the
    sheen first, so the coat sits under it — its reflection dimmed by the sheen's layering
    factor, and the base under both (sheen + S(μ)·(coat + g(μ)·base))."""
    p = _principled_sheen_base(n)
    n.set(p, "Sheen Weight", 0.8)
    n.set(p, "Sheen Roughness", 0.4)
    n.set(p, "Sheen Tint", (1.0, 0.7, 0.4))
    n.set(p, "Coat Weight", 1.0)
    n.set(p, "Coat Roughness", 0.15)
    n.set(p, "Coat Tint", (0.9, 0.95, 0.7))
    return n.surface(p)


def _params():
    out = []
    for name, c in CASES.items():
        for light in c["lights"]:
            marks = ()
            if light in c["xfail"]:
                marks = (pytest.mark.xfail(strict=True, reason=c["xfail"][light]),)
            out.append(pytest.param(name, light, marks=marks, id=f"{name}-{light}"))
    return out


@pytest.mark.parametrize("name, lighting", _params())
def test_closure_matches_cycles(name, lighting, empty_scene, tmp_path, keep_images):
    res, out, ref, _var = compare(CASES[name], lighting, tmp_path, keep_images)
    ratio = out.image[..., :3].mean(axis=(0, 1)) / np.maximum(ref[..., :3].mean(axis=(0, 1)), 1e-12)
    print(f"\n{name}-{lighting}: illum/Cycles mean RGB {np.round(ratio, 4)}; {res}")   # pytest -s
    assert res.passed, str(res)


def sphere_pixels(size=SIZE):
    """(size, size) bool: pixels whose whole filter footprint (±1.5 px) sees the sphere,
    from the camera of ``build`` (pinhole, lens 50 mm, sensor 36 mm, 50° down)."""
    a = math.radians(50.0)
    rot = np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])
    oc = np.array([0.0, -2.4, 2.6]) - np.array([0.0, 0.0, SPHERE_Z])
    inside = np.ones((size, size), bool)
    for dy in np.linspace(-1.5, 1.5, 4):
        for dx in np.linspace(-1.5, 1.5, 4):
            j, i = np.meshgrid(np.arange(size) + 0.5 + dx, np.arange(size) + 0.5 + dy)
            d = np.stack([j / size - 0.5, 0.5 - i / size, np.full(j.shape, -50.0 / 36.0)], -1) @ rot.T
            d /= np.linalg.norm(d, axis=-1, keepdims=True)
            b = (d * oc).sum(-1)
            inside &= b * b - (oc @ oc - 0.36) > 0
    return inside


@pytest.mark.parametrize("lighting, low, high", [("point", 0.99, 1.04), ("world", 0.99, 1.04)])
def test_subsurface_approximation_error(lighting, low, high, empty_scene, tmp_path):
    """Subsurface approximated as diffuse, measured: the sphere's mean illum / Cycles per
    channel (its standard error from both variances).  Measured with this file's settings:
    point 1.016 / 1.008 / 1.018 (± 0.005), world 1.016 / 1.022 / 1.027 (± 0.004) — the
    random walk loses a little light (mostly red, the longest radius) that Lambert keeps.
    The band 0.99..1.04 is those numbers ± 3 standard errors, rounded out: the error of the
    approximation at the default scale stays a few %."""
    res, out, ref, var = compare(CASES["principled_subsurface"], lighting, tmp_path)
    m = sphere_pixels()
    assert m.sum() >= 60
    v = out.passes["Variance"]
    v = v[..., :3] if v.ndim == 3 else np.repeat(v[..., None], 3, -1)
    a, b = out.image[..., :3][m].mean(axis=0), ref[..., :3][m].mean(axis=0)
    se = a / b * np.sqrt(v[m].sum(axis=0) / a ** 2 + var[m].sum(axis=0) / b ** 2) / m.sum()
    ratio = a / b
    assert np.all(ratio > low) and np.all(ratio < high), f"illum / Cycles {ratio} +- {se}"


# ------------------------------------------------------------------ power
def _glossy_with_fresnel(n):
    """The glossy_ggx sphere as a Principled metal: the same colour, but Schlick Fresnel."""
    p = n.new("ShaderNodeBsdfPrincipled", Metallic=1.0, Roughness=0.3)
    p.distribution = "GGX"
    n.set(p, "Base Color", (n.checker((0.9, 0.6, 0.3), (0.4, 0.7, 0.9)), "Color"))
    return n.surface(p)


def _car_paint_fresnel_output(n):
    """The car paint mixed by Layer Weight's Fresnel output instead of Facing."""
    d = n.new("ShaderNodeBsdfDiffuse", Color=(0.6, 0.05, 0.05), Roughness=0.0)
    g = n.new("ShaderNodeBsdfGlossy", Roughness=0.2, Color=(1.0, 1.0, 1.0))
    g.distribution = "GGX"
    lw = n.new("ShaderNodeLayerWeight", Blend=0.3)
    m = n.new("ShaderNodeMixShader")
    n.link(lw, "Fresnel", m, 0)
    n.link(d, "BSDF", m, 1)
    n.link(g, "BSDF", m, 2)
    return n.surface(m)


def _coat_left_out(n):
    """The principled_coat sphere without its coat (what illum rendered before)."""
    p = n.new("ShaderNodeBsdfPrincipled", Roughness=0.4, **{"Base Color": (0.8, 0.25, 0.1)})
    return n.surface(p)


def _coat_tint_without_depth(n):
    """The coat_tint_metal sphere with the Coat Tint folded into the metal's colour (a
    white coat): the tint at optical depth 1 everywhere instead of 1/cosθt."""
    p = n.new("ShaderNodeBsdfPrincipled", Metallic=1.0, Roughness=0.35,
              **{"Base Color": (0.81, 0.405, 0.27), "Coat Weight": 1.0, "Coat Roughness": 0.1})
    return n.surface(p)


def _metal_tint_left_out(n):
    """The principled_metal_tint sphere without its Specular Tint (what illum rendered before)."""
    p = n.new("ShaderNodeBsdfPrincipled", Metallic=1.0, Roughness=0.35,
              **{"Base Color": (0.95, 0.9, 0.85)})
    return n.surface(p)


def _specular_tint_as_colour(n):
    """The principled_specular_tint_smooth sphere with the tint folded into a constant
    coloured reflection (Glossy of F0 · tint over the base: no white grazing edge)."""
    p = n.new("ShaderNodeBsdfPrincipled", Roughness=0.0, **{"Base Color": (0.4, 0.4, 0.4),
                                                           "Specular IOR Level": 0.0})
    g = n.new("ShaderNodeBsdfGlossy", Roughness=0.0, Color=(0.2, 0.6, 1.0))
    f = n.new("ShaderNodeFresnel", IOR=1.5)
    m = n.new("ShaderNodeMixShader")
    n.link(f, "Fac", m, 0)
    n.link(p, "BSDF", m, 1)
    n.link(g, "BSDF", m, 2)
    return n.surface(m)


def _glass_tint_left_out(n):
    """The principled_glass_tint sphere without its Specular Tint (what illum rendered before)."""
    p = n.new("ShaderNodeBsdfPrincipled", Roughness=0.2, IOR=1.5,
              **{"Transmission Weight": 1.0, "Base Color": (0.95, 0.95, 0.9)})
    return n.surface(p)


def _coat_normal_left_out(n):
    """The principled_coat_normal sphere with its Coat Normal left out (what illum rendered before)."""
    return _coat_with_normal(n, linked=False)


def _anisotropy_left_out(n):
    """The principled_anisotropic sphere isotropic (what illum rendered before)."""
    p = n.new("ShaderNodeBsdfPrincipled", Metallic=1.0, Roughness=0.3, **{"Base Color": (0.9, 0.75, 0.5)})
    return n.surface(p)


def _anisotropy_unrotated(n):
    """The principled_anisotropic sphere with its Anisotropic Rotation left out."""
    p = n.new("ShaderNodeBsdfPrincipled", Metallic=1.0, Roughness=0.3,
              **{"Base Color": (0.9, 0.75, 0.5), "Anisotropic": 0.9})
    return n.surface(p)


def _sheen_added_not_layered(n):
    """The principled_sheen sphere as Add(Principled without sheen, Sheen BSDF of the tint):
    the same sheen lobe, but the base is not dimmed under it (no albedo layering)."""
    p = _principled_sheen_base(n)
    s = n.new("ShaderNodeBsdfSheen", Roughness=0.5, Color=(1.0, 0.55, 0.2))
    a = n.new("ShaderNodeAddShader")
    n.link(p, "BSDF", a, 0)
    n.link(s, "BSDF", a, 1)
    return n.surface(a)


@pytest.mark.parametrize("name, lighting, wrong", [
    ("glossy_ggx", "world", _glossy_with_fresnel),
    ("car_paint", "world", _car_paint_fresnel_output),
    ("principled_coat", "world", _coat_left_out),
    ("principled_coat_tint_metal", "world", _coat_tint_without_depth),
    ("principled_sheen", "world", _sheen_added_not_layered),
    ("principled_metal_tint", "world", _metal_tint_left_out),
    ("principled_specular_tint_smooth", "world", _specular_tint_as_colour),
    ("principled_glass_tint", "world", _glass_tint_left_out),
    ("principled_coat_normal", "point", _coat_normal_left_out),
    ("principled_anisotropic", "point", _anisotropy_left_out),
    ("principled_anisotropic", "point", _anisotropy_unrotated),
], ids=["glossy-with-fresnel", "layer-weight-fresnel-for-facing", "coat-left-out",
        "coat-tint-without-depth", "sheen-not-layered", "metal-tint-left-out",
        "specular-tint-as-colour", "glass-tint-left-out", "coat-normal-left-out", "anisotropy-left-out", "anisotropy-unrotated"])
def test_a_wrong_closure_fails(name, lighting, wrong, empty_scene, tmp_path):
    """The comparison has the power to see a plausible mistake: Fresnel on Glossy
    (which Cycles' Glossy BSDF does not have: Schlick brightens the grazing
    reflections of the world, 75 % of the blocks pass, |z| 8), the wrong
    Layer Weight output (|z| 90), or a Principled sheen added over the base
    instead of layered (the base not dimmed by the sheen's albedo)."""
    res, *_ = compare(CASES[name], lighting, tmp_path, illum_material=wrong)
    print(f"\n{name}-{lighting} with {wrong.__name__}: {res}")     # pytest -s
    assert not res.passed, f"a wrong closure went unnoticed: {res}"
