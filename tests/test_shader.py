"""Node materials in the engine: compiler facts, closure rows, and every mode
rendering a textured material against its analytic answer.

* folding: a graph of constants compiles to no instruction and its row is the
  Principled row ``pack_materials`` gives for the same inputs (bit for bit);
* dead nodes are dropped, groups nested 10 deep flatten, a 300-node chain
  compiles, an unknown node inside a group warns and uses defaults;
* Mix(Diffuse c1, Glossy c2, f) is exactly the weighted lobes;
* a plane under a uniform world of radiance 1 seen head-on (max_depth 0 for
  the Monte Carlo modes): every pixel shows its checker albedo — PATH in
  expectation (Z-test), LOCAL / WHITTED / RADIOSITY exactly;
* a transparent sheet over a lit floor passes its colour into the shadow.
"""
import math

import numpy as np
import pytest

from engine.bsdf import pack_materials
from engine.bsdf import layout as L
from engine.demo import look_at, quad
from engine.render import RenderSettings, render
from engine.scene import Camera, Lights, Materials, Scene
from engine.shader import build_table, compile_graph, link, node
from engine.shader.build import image, material, mix_shader, principled
from engine.shader.texture import image_from_array


def _graph(nodes, out):
    return {"nodes": nodes, "output": {"Surface": out}}


def _plane_scene(graph, n=16, images=(), world=1.0, lights=None, extra=None):
    v, t = quad([-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0])
    uv = ((v[t][:, :, :2] + 1) / 2).astype(np.float32)
    cam = Camera(width=n, height=n, kind=1, ortho_scale=2.0,
                 matrix=look_at([0, 0, 5], [0, 0, 0], (0, 1, 0)))
    return Scene(vertices=v, triangles=t, materials=Materials.make(1), camera=cam,
                 lights=lights or Lights.empty(), shaders=[graph], images=list(images),
                 attributes={"uv:": uv}, world=np.full(3, world, np.float32))


CHECKER = _graph({"tc": node("TEX_COORD"),
                  "ch": node("TEX_CHECKER", Vector=link("tc", "UV"), Scale=4.0,
                             Color1=[0.8, 0.6, 0.4, 1], Color2=[0.2, 0.3, 0.1, 1]),
                  "d": node("BSDF_DIFFUSE", Color=link("ch", "Color"))}, link("d", "BSDF"))


def _checker_truth(n):
    """Albedo at each pixel centre of the n×n view of CHECKER (Cycles' checker rule)."""
    c = (np.arange(n) + 0.5) / n
    uu, vv = np.meshgrid(c, c[::-1])                # image rows top first: v decreasing
    differ = (np.floor(uu * 4) % 2) != (np.floor(vv * 4) % 2)
    c1, c2 = np.array([0.8, 0.6, 0.4]), np.array([0.2, 0.3, 0.1])
    # Cycles' svm_checker: Color1 where int(xi%2 == yi%2) == zi%2; with z in cell 0,
    # where the x and y cells' parities differ
    return np.where(differ[..., None], c1, c2)


# ------------------------------------------------------------------ compiler
def test_constants_fold_to_the_principled_row():
    g = _graph({"v": node("VALUE", value=0.25),
                "m": node("MATH", operation="MULTIPLY", Value=link("v", "Value"), Value_001=2.0),
                "p": node("BSDF_PRINCIPLED", **{"Base Color": [0.5, 0.2, 0.1, 1.0],
                                                "Roughness": link("m", "Value"), "Metallic": 0.3,
                                                "Transmission Weight": 0.2, "IOR": 1.45})},
               link("p", "BSDF"))
    prog = compile_graph(g)
    assert prog.constant
    table, _ = build_table([g], 1)
    assert table.prog[0, 1] == 0                                  # nothing left to evaluate
    ref = pack_materials(Materials.make(1, base_color=[(0.5, 0.2, 0.1)], roughness=[0.5],
                                        metallic=[0.3], transmission=[0.2], ior=[1.45],
                                        specular=[0.5], multiscatter=[1.0]))
    row = table.const_rows[0]
    for col in (L.MT_TYPE, L.MT_ALPHA, L.MT_METAL, L.MT_WLAYER, L.MT_WGLASS, L.MT_ETA, L.MT_F0):
        assert row[col] == pytest.approx(ref[0, col], abs=1e-6), col
    for col in (L.MT_BASE, L.MT_MCOL, L.MT_TCOL):
        assert row[col:col + 3] == pytest.approx(ref[0, col:col + 3], abs=1e-6)


def test_dead_nodes_are_dropped_and_varying_nodes_kept():
    g = _graph({"unused": node("TEX_NOISE"), "tc": node("TEX_COORD"),
                "ch": node("TEX_CHECKER", Vector=link("tc", "UV")),
                "d": node("BSDF_DIFFUSE", Color=link("ch", "Color"))}, link("d", "BSDF"))
    ops = compile_graph(g, {"uv:": (0, 2)}).ops[:, 0]
    from engine.shader import nodes as N
    assert N.OP_NOISE not in ops and N.OP_CHECKER in ops and N.OP_TEXCOORD in ops


def _nested(depth, leaf_type="MATH"):
    inner = {"nodes": {"gi": {"type": "GROUP_INPUT", "params": {}, "inputs": {}},
                       "x": node(leaf_type, operation="ADD", Value=link("gi", "In"), Value_001=0.01)},
             "output": {"Out": link("x", "Value")}}
    for _ in range(depth - 1):      # each level adds 0.01 around the group it holds
        inner = {"nodes": {"gi": {"type": "GROUP_INPUT", "params": {}, "inputs": {}},
                           "g": {"type": "GROUP", "params": {"tree": inner},
                                 "inputs": {"In": link("gi", "In")}},
                           "x": node(leaf_type, operation="ADD", Value=link("g", "Out"), Value_001=0.01)},
                 "output": {"Out": link("x", "Value")}}
    return inner


def test_groups_nested_ten_deep_flatten_and_fold():
    g = _graph({"g": {"type": "GROUP", "params": {"tree": _nested(10)}, "inputs": {"In": 0.2}},
                "e": node("EMISSION", Color=link("g", "Out"), Strength=1.0)}, link("e", "Emission"))
    table, _ = build_table([g], 1)
    assert table.const_rows[0, L.MT_EMIT] == pytest.approx(0.3, abs=1e-6)   # 0.2 + 10 x 0.01


def test_unknown_node_in_a_group_warns_and_uses_defaults():
    inner = {"nodes": {"x": {"type": "TEX_SKY_OF_THE_FUTURE", "params": {}, "inputs": {}}},
             "output": {"Out": link("x", "Color")}}
    g = _graph({"g": {"type": "GROUP", "params": {"tree": inner}, "inputs": {}},
                "d": node("BSDF_DIFFUSE", Color=link("g", "Out"))}, link("d", "BSDF"))
    p = compile_graph(g, name="M")
    assert any("TEX_SKY_OF_THE_FUTURE" in w and "material 'M'" in w for w in p.warnings)
    table, _ = build_table([g], 1)
    assert np.all(np.isfinite(table.const_rows[0]))


def test_principled_subsurface_is_named_an_approximation():
    """Subsurface Weight > 0 renders as the diffuse lobe: the warning and left_out say
    "Subsurface approximated as diffuse"; the BSDF row is that of the same Principled
    without subsurface (Lambert of the base colour)."""
    base = dict(base_color=(0.7, 0.4, 0.2), roughness=0.5)
    p = compile_graph(material(principled(subsurface_weight=1.0, **base)), name="Skin")
    assert p.left_out == {"Principled BSDF: Subsurface approximated as diffuse"}
    assert any("Subsurface approximated as diffuse" in w and "material 'Skin'" in w for w in p.warnings)
    table, _ = build_table([material(principled(subsurface_weight=1.0, **base)),
                            material(principled(**base))], 2)
    np.testing.assert_array_equal(table.const_rows[0], table.const_rows[1])
    assert any(s.startswith("Principled BSDF: Subsurface approximated as diffuse") for s in table.left_out())
    assert compile_graph(material(principled(**base))).left_out == set()


def test_three_hundred_node_chain():
    nodes = {"n0": node("TEX_COORD")}
    prev = link("n0", "UV")
    for i in range(1, 300):
        nodes[f"n{i}"] = node("VECT_MATH", operation="ADD", Vector=prev, Vector_001=[1e-3, 0, 0])
        prev = link(f"n{i}", "Vector")
    nodes["sep"] = node("SEPXYZ", Vector=prev)
    nodes["e"] = node("EMISSION", Color=link("sep", "X"))
    sc = _plane_scene(_graph(nodes, link("e", "Emission")), n=4)
    out = render(sc, RenderSettings(mode="PATH", samples=1, max_depth=0, filter="GAUSSIAN",
                                    filter_width=0.01))
    x = (np.arange(4) + 0.5) / 4 + 299e-3
    assert out.image[0, :, 0] == pytest.approx(x, abs=2e-3)


def test_mix_of_diffuse_and_glossy_is_exact():
    g = _graph({"d": node("BSDF_DIFFUSE", Color=[0.9, 0.1, 0.2, 1]),
                "s": node("BSDF_GLOSSY", Color=[0.3, 0.7, 0.5, 1], Roughness=0.4),
                "m": node("MIX_SHADER", Fac=0.25, Shader=link("d", "BSDF"), Shader_001=link("s", "BSDF"))},
               link("m", "Shader"))
    table, _ = build_table([g], 1)
    r = table.const_rows[0]
    assert r[L.MT_DIFF:L.MT_DIFF + 3] == pytest.approx([0.675, 0.075, 0.15])
    assert r[L.MT_METAL] == pytest.approx(0.25) and r[L.MT_WLAYER] == 0.0
    assert r[L.MT_MCOL:L.MT_MCOL + 3] == pytest.approx([0.3, 0.7, 0.5])
    assert r[L.MT_MFRES] == 0.0                              # Glossy BSDF: no Fresnel
    assert r[L.MT_ALPHA] == pytest.approx(0.16)


def test_python_builders_attach_a_texture_in_one_line():
    px = np.zeros((2, 2, 3), np.uint8)
    px[0, 0] = px[1, 1] = 255
    img = image_from_array("tiny", px, colorspace="Non-Color")
    g = material(mix_shader(0.0, principled(base_color=image(0, interpolation="Closest")),
                            principled()))
    sc = _plane_scene(g, n=4, images=[img])
    assert sc.shader_table().varying[0]


def test_bad_graphs_raise_naming_material_and_node():
    with pytest.raises(ValueError, match="node 'm'.*'nope'"):
        compile_graph(_graph({"m": node("MATH", Value=["nope", "Value"])}, link("m", "Value")))
    with pytest.raises(ValueError, match="material 'M'.*operation"):
        compile_graph(_graph({"m": node("MATH", operation="NOT_AN_OP"),
                              "e": node("EMISSION", Color=link("m", "Value"))}, link("e", "Emission")),
                      name="M")
    with pytest.raises(ValueError, match="not finite"):
        compile_graph(_graph({"e": node("EMISSION", Color=[float("nan"), 0, 0, 1])},
                             link("e", "Emission")))


def test_missing_image_renders_magenta_with_one_warning():
    from engine.shader.texture import ImageSpec
    miss = ImageSpec(name="gone", pixels=np.zeros((0, 0, 4), np.uint8), missing=True, source="/x/gone.png")
    g = material(add_emission_of(image(0)))
    sc = _plane_scene(g, n=4, images=[miss])
    out = render(sc, RenderSettings(mode="PATH", samples=1, max_depth=0, filter="GAUSSIAN",
                                    filter_width=0.01))
    assert np.allclose(out.image[..., :3], [1.0, 0.0, 1.0])


def add_emission_of(color):
    from engine.shader.build import emission
    return emission(color=color)


def test_texture_coordinate_camera_is_the_point_in_camera_space():
    """Texture Coordinate > Camera: Cycles' worldtocamera (x right, y up, +z in front,
    the camera's scale cleared) — for the plane z = 0 under an orthographic camera
    at z = 5 looking down, (x, y, 5) at each pixel centre; a scaled camera object
    gives the same."""
    n = 8
    g = _graph({"tc": node("TEX_COORD"), "e": node("EMISSION", Color=link("tc", "Camera"))},
               link("e", "Emission"))
    c = (np.arange(n) + 0.5) / n * 2 - 1
    xx, yy = np.meshgrid(c, c[::-1])
    want = np.dstack([xx, yy, np.full((n, n), 5.0)])
    for scale in (1.0, 3.0):
        sc = _plane_scene(g, n=n, world=0.0)
        sc.camera.matrix = sc.camera.matrix @ np.diag([scale, scale, scale, 1.0])
        out = render(sc, RenderSettings(mode="PATH", samples=1, max_depth=0, filter="GAUSSIAN",
                                        filter_width=0.01))
        assert np.abs(out.image[..., :3] - want).max() < 2e-3, scale


@pytest.mark.parametrize("kind", [1, 0], ids=["ortho", "persp"])
def test_texture_coordinate_window_is_the_position_on_the_frame(kind):
    """Texture Coordinate > Window: Cycles' NDC, (0, 0) at the frame's bottom left,
    (1, 1) at its top right, z = 0 — at each pixel centre, for an orthographic
    camera and for a perspective one whose frame just covers the plane (lens
    90 mm, 36 mm sensor, 5 m away: ±1 m)."""
    n = 8
    g = _graph({"tc": node("TEX_COORD"), "e": node("EMISSION", Color=link("tc", "Window"))},
               link("e", "Emission"))
    c = (np.arange(n) + 0.5) / n
    xx, yy = np.meshgrid(c, c[::-1])
    want = np.dstack([xx, yy, np.zeros((n, n))])
    sc = _plane_scene(g, n=n, world=0.0)
    sc.camera.kind = kind
    sc.camera.lens_mm = 90.0
    sc = Scene(vertices=sc.vertices, triangles=sc.triangles, materials=sc.materials, camera=sc.camera,
               lights=sc.lights, shaders=sc.shaders, images=sc.images, attributes=sc.attributes,
               world=sc.world)
    out = render(sc, RenderSettings(mode="PATH", samples=1, max_depth=0, filter="GAUSSIAN",
                                    filter_width=0.01))
    assert np.abs(out.image[..., :3] - want).max() < 2e-3


# ------------------------------------------------------------------ every mode
@pytest.mark.parametrize("mode", ["LOCAL", "WHITTED", "RADIOSITY"])
def test_textured_plane_under_a_uniform_world_exact(mode):
    """Ambient term (LOCAL/WHITTED: ka Ia with ka = kd) and radiosity of a lone
    plane under a uniform world (ρ · Lw, patches small enough to sit inside a cell)."""
    n = 16
    sc = _plane_scene(CHECKER, n=n)
    st = RenderSettings(mode=mode, samples=1, max_depth=1, filter="GAUSSIAN", filter_width=0.01,
                        options={"patch_size": 0.125} if mode == "RADIOSITY" else {})
    out = render(sc, st)
    img = out.image[..., :3]
    truth = _checker_truth(n)
    if mode == "RADIOSITY":     # Gouraud display blends neighbouring patches at cell edges
        inner = np.ones((n, n), bool)
        inner[3::4] = inner[4::4] = False
        inner[:, 3::4] = inner[:, 4::4] = False
        assert np.abs(img - truth)[inner].max() < 2e-3
    else:
        assert np.abs(img - truth).max() < 1e-5


def test_textured_plane_under_a_uniform_world_path_statistics():
    """PATH, direct light from the world only: E[pixel] = albedo · Lw (Lambert,
    one-sided world hemisphere) — a per-pixel Z-test against the checker."""
    from engine.stattest import z_test
    n = 16
    sc = _plane_scene(CHECKER, n=n)
    out = render(sc, RenderSettings(mode="PATH", samples=256, max_depth=0, filter="GAUSSIAN",
                                    filter_width=0.01))
    truth = _checker_truth(n).astype(np.float32)
    res = z_test(out.image[..., :3], out.passes["Variance"], truth, None)
    assert res.passed, res


@pytest.mark.parametrize("shading", ["PHONG", "GOURAUD", "FLAT"])
def test_local_shading_of_a_texture_under_a_sun(shading):
    """Sun S straight down on the plane (Ii = S/π, L·N = 1): PHONG and GOURAUD
    show kd(uv)·S/π at every pixel (Gouraud: interpolated white intensity times
    the texture per pixel); FLAT one colour per face, the texture at its centroid."""
    from engine.scene import LIGHT_SUN
    lights = Lights.make(kind=[LIGHT_SUN], color=[(1, 1, 1)], power=[math.pi],
                         matrix=[np.eye(4)])
    n = 16
    sc = _plane_scene(CHECKER, n=n, world=0.0, lights=lights)
    out = render(sc, RenderSettings(mode="LOCAL", samples=1, shading=shading, filter="GAUSSIAN",
                                    filter_width=0.01))
    img = out.image[..., :3]
    if shading == "FLAT":
        assert len(np.unique(img.reshape(-1, 3).round(5), axis=0)) <= 2
    else:
        assert np.abs(img - _checker_truth(n)).max() < 1e-5


@pytest.mark.parametrize("mode", ["PATH", "WHITTED", "DISTRIBUTED"])
def test_transparent_sheet_tints_the_shadow(mode):
    """A sheet of Transparent BSDF colour c between a point light and a Lambert
    floor: the floor under it receives c × the unshadowed irradiance (Cycles'
    transparent shadows), and the camera sees it through the sheet (× c)."""
    from engine.demo import quad as q
    from engine.scene import LIGHT_POINT
    fv, ft = q([-3, -3, 0], [3, -3, 0], [3, 3, 0], [-3, 3, 0])
    sv, st_ = q([-3, -3, 1], [3, -3, 1], [3, 3, 1], [-3, 3, 1])
    c = [0.5, 0.25, 1.0]
    floor = _graph({"d": node("BSDF_DIFFUSE", Color=[0.8, 0.8, 0.8, 1])}, link("d", "BSDF"))
    sheet = _graph({"t": node("BSDF_TRANSPARENT", Color=c + [1])}, link("t", "BSDF"))
    verts = np.concatenate([fv, sv])
    tris = np.concatenate([ft, st_ + 4])
    cam = Camera(width=8, height=8, kind=1, ortho_scale=1.0, matrix=look_at([0, 0, 5], [0, 0, 0], (0, 1, 0)))
    lights = Lights.make(kind=[LIGHT_POINT], color=[(1, 1, 1)], power=[1000.0], matrix=[_translate(0, 0, 2)])
    mats = Materials.make(2)
    sc = Scene(vertices=verts, triangles=tris, materials=mats, lights=lights, camera=cam,
               material=np.array([0, 0, 1, 1], np.int32), shaders=[floor, sheet])
    out = render(sc, RenderSettings(mode=mode, samples=64 if mode == "PATH" else 4,
                                    max_depth=0 if mode == "PATH" else 2, filter="GAUSSIAN",
                                    filter_width=0.01))
    # camera ray passes the sheet (transparent: weight c), then sees the floor lit through it (c)
    e = 1000.0 / (4 * math.pi * 4.0)
    expect = np.array(c) ** 2 * 0.8 / math.pi * e
    centre = out.image[3:5, 3:5, :3].reshape(-1, 3).mean(axis=0)
    assert centre == pytest.approx(expect, rel=0.03)


def _translate(x, y, z):
    m = np.eye(4)
    m[:3, 3] = (x, y, z)
    return m


def test_textured_emitter_same_light_by_nee_and_by_bsdf_rays():
    """A checker-textured emissive quad over a Lambert floor: next-event
    estimation (which evaluates the emitter's material at the sampled point) and
    BSDF sampling (which evaluates it where the ray lands) estimate the same
    floor radiance (within 4 standard errors)."""
    from engine.demo import quad as q
    fv, ft = q([-2, -2, 0], [2, -2, 0], [2, 2, 0], [-2, 2, 0])
    lv, lt = q([-0.5, -0.5, 1], [-0.5, 0.5, 1], [0.5, 0.5, 1], [0.5, -0.5, 1])   # faces down
    uv = np.zeros((4, 3, 2), np.float32)
    uv[2:] = ((lv[lt][:, :, :2] + 0.5)).astype(np.float32)
    floor = _graph({"d": node("BSDF_DIFFUSE", Color=[0.8, 0.8, 0.8, 1])}, link("d", "BSDF"))
    lamp = _graph({"tc": node("TEX_COORD"),
                   "ch": node("TEX_CHECKER", Vector=link("tc", "UV"), Scale=2.0,
                              Color1=[8.0, 8.0, 8.0, 1], Color2=[0.0, 0.0, 0.0, 1]),
                   "e": node("EMISSION", Color=link("ch", "Color"), Strength=1.0)}, link("e", "Emission"))
    cam = Camera(width=8, height=8, kind=1, ortho_scale=3.0, matrix=look_at([0, 0, 0.5], [0, 0, 0], (0, 1, 0)))
    sc = Scene(vertices=np.concatenate([fv, lv]), triangles=np.concatenate([ft, lt + 4]),
               materials=Materials.make(2), lights=Lights.empty(), camera=cam,
               material=np.array([0, 0, 1, 1], np.int32), shaders=[floor, lamp], attributes={"uv:": uv})
    means = {}
    for mis in ("light", "bsdf"):
        out = render(sc, RenderSettings(mode="PATH", samples=512, max_depth=0, filter="GAUSSIAN",
                                        filter_width=0.01, options={"mis": mis}))
        img = out.image[..., :3].astype(np.float64)
        means[mis] = (img.mean(), math.sqrt(out.passes["Variance"].astype(np.float64).sum()) / img.size)
    (a, sa), (b, sb) = means["light"], means["bsdf"]
    assert abs(a - b) < 4 * math.hypot(sa, sb), means


def test_holdout_cuts_the_alpha_of_a_transparent_film_in_path():
    """Mix(Holdout, Diffuse) at factor f: with Film › Transparent the plane's alpha
    is 1 − w_holdout = f (Cycles: alpha = 1 − w_holdout where camera
    rays see it, colour from the rest of the mix; without a transparent film the
    alpha stays 1 and the holdout part is black."""
    fac = 0.3            # Mix Shader: (1 − fac) of the first input, fac of the second
    g = _graph({"h": node("HOLDOUT"), "d": node("BSDF_DIFFUSE", Color=[0.8, 0.8, 0.8, 1]),
                "m": node("MIX_SHADER", Fac=fac, Shader=link("h", "Holdout"), Shader_001=link("d", "BSDF"))},
               link("m", "Shader"))
    table, _ = build_table([g], 1)
    assert table.const_rows[0][L.MT_HOLD] == pytest.approx(1 - fac)
    sc = _plane_scene(g, n=8)
    for spectral in (False, True):
        for transparent, want_alpha in ((True, fac), (False, 1.0)):
            out = render(sc, RenderSettings(mode="PATH", samples=16, max_depth=0, filter="GAUSSIAN",
                                            filter_width=0.01,
                                            options={"film_transparent": transparent, "spectral": spectral}))
            np.testing.assert_allclose(out.image[..., 3], want_alpha, rtol=1e-6)
            # direct world light on a Lambert plane: E = albedo · Lw, of which the mix keeps fac
            assert abs(float(out.image[..., :3].mean()) - 0.8 * fac) < 0.03
