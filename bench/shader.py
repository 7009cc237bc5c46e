"""Node materials and image textures (issue: shader nodes): PATH cost per sample,
texture memory, image export (bench/results/shader.json).

    .venv/bin/python bench/shader.py [--quick] [--runs N] [--only-export]

The scene is built with bpy as a user builds one: a smooth UV sphere on a
subdivided floor plane (both with the primitives' UV maps), a sun, a grey world,
a camera.  Four 2048² generated images whose pixels are set with
``foreach_set`` (8-bit RGBA; three sRGB colour images, one Non-Color image used
as a tangent-space normal map through a Normal Map node) feed a 40-node
material (Texture Coordinate, Mapping, four Image Textures, Normal Map, Bump,
Mix in several blend modes, Color Ramps, Math, Layer Weight, Fresnel, Hue/Sat,
Bright/Contrast, Map Range, Clamp, Noise, ... into a Principled BSDF).  The
untextured variant is the same geometry with one plain Principled BSDF of
constant inputs (a colour near the textured one's mean).

1. PATH time per sample: illum (``scene.render.engine = 'ILLUM'``,
   ``scene.illum.mode = 'PATH'``) and Cycles (CPU; denoising, adaptive sampling,
   clamping and light threshold off, per tests/make_cycles_refs.configure_cycles)
   at the same resolution, samples and bounces, both through
   ``bpy.ops.render.render()`` (scene sync / export included, as a user sees it).
   Each renderer renders each variant once at LO and once at HI samples to warm up
   (numba compile, kernel load), then RUNS times each; time per sample is the
   slope (median(t_HI) - median(t_LO)) / (HI - LO), so the per-render fixed cost
   (export, image reads, BVH, Cycles' sync and image upload) is not counted as
   sampling; that fixed cost is reported too, and so is median(t_HI) / HI.
   Target: illum's textured / untextured ratio <= Cycles'.
2. Texture memory: ``addon.export.export_scene`` of the textured scene, its
   ``shader_table().atlas.nbytes`` over the images' own pixel bytes
   (W·H·channels·bytes per channel as Blender stores them).  Target <= 1.1.
3. Export of four 4096² generated images: ``ImageTable`` reading all four
   (one fresh table per run), and the whole ``export_scene`` of a plane whose
   material uses them (atlas included: the Scene builds its shader table);
   median of 3 after one warm-up, and one cProfile'd run (its top lines go into
   the JSON: where the export time goes).  Target: export_scene <= 1 s.
4. Diagnostics (no target): the textured material's compiled program (instruction
   count and mix) and its cost per evaluation, ``engine.shader.svm.eval_at_points``
   at 100k random points of the mesh (min of 5).
"""
import argparse
import datetime
import json
import os
import pathlib
import platform
import statistics
import sys
import time
import warnings

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

import bpy  # noqa: E402

import addon  # noqa: E402
from addon.engine import LAST_RENDER  # noqa: E402
from addon.export import export_scene  # noqa: E402
from addon.export.image import ImageTable  # noqa: E402
from make_cycles_refs import configure_cycles  # noqa: E402

OUT = ROOT / "bench" / "results" / "shader.json"
WIDTH, HEIGHT = 128, 96
MAX_BOUNCES = 8
LO, HI = 2, 16                 # sample counts; time per sample = slope between them
TEX_SIZE = 2048
EXPORT_SIZE = 4096
TARGET_MEMORY = 1.1
TARGET_EXPORT_S = 1.0


# ------------------------------------------------------------------ images
def _pattern(size, kind, seed):
    """(size, size, 4) float32 pixels in [0, 1], multiples of 1/255 (an 8-bit image)."""
    rng = np.random.default_rng(seed)
    t = (np.arange(size, dtype=np.float32) + 0.5) / size
    x, y = np.meshgrid(t, t)
    grain = rng.random((size, size), dtype=np.float32)
    if kind == "normal":                     # tangent-space bumps: n = (-dh/dx, -dh/dy, 1)
        f = 2 * np.pi * 12
        dx = -0.35 * np.cos(f * x) * np.sin(f * y)
        dy = -0.35 * np.sin(f * x) * np.cos(f * y)
        inv = 1.0 / np.sqrt(dx * dx + dy * dy + 1.0)
        rgb = np.stack([dx * inv, dy * inv, inv], -1) * 0.5 + 0.5
    elif kind == "albedo":
        tile = ((np.floor(x * 16) + np.floor(y * 16)) % 2).astype(np.float32)
        rgb = np.stack([0.55 + 0.3 * tile, 0.35 + 0.2 * np.sin(9 * x), 0.2 + 0.15 * grain], -1)
    elif kind == "detail":
        s = 0.5 + 0.5 * np.sin(2 * np.pi * (7 * x + 3 * y) + 4 * grain)
        rgb = np.stack([s, 0.6 * s + 0.4 * grain, 1 - s], -1)
    else:                                    # "rough": roughness / height in all channels
        s = 0.5 + 0.35 * np.sin(2 * np.pi * 5 * x) * np.cos(2 * np.pi * 4 * y) + 0.15 * (grain - 0.5)
        rgb = np.repeat(s[..., None], 3, -1)
    px = np.concatenate([rgb, np.ones((size, size, 1), np.float32)], -1)
    return (np.round(np.clip(px, 0, 1) * 255) / 255).astype(np.float32)


def make_image(name, size, kind, seed, non_color=False):
    """A generated 8-bit RGBA image with its pixels set through foreach_set."""
    img = bpy.data.images.new(name, size, size, alpha=True)
    if non_color:
        img.colorspace_settings.name = "Non-Color"
    img.pixels.foreach_set(_pattern(size, kind, seed).ravel())
    img.update()
    return img


def own_bytes(img):
    """W·H·channels·bytes per channel as Blender stores the image."""
    w, h = img.size
    return int(w * h * img.channels * (4 if img.is_float else 1))


# ------------------------------------------------------------------ materials
def _use_nodes(idblock):
    """use_nodes = True (deprecated in 5.0, where it is already on; needed in 4.x)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        idblock.use_nodes = True


def textured_material(images):
    """A 40-node material: four Image Textures (one a normal map) into a Principled BSDF."""
    albedo, detail, rough, normal = images
    mat = bpy.data.materials.new("textured")
    _use_nodes(mat)
    nt = mat.node_tree
    nt.nodes.clear()
    N, L = nt.nodes, nt.links

    def node(t, **attrs):
        n = N.new(t)
        for k, v in attrs.items():
            setattr(n, k, v)
        return n

    def math(op, a, b=None, c=None):
        m = node("ShaderNodeMath", operation=op)
        for i, v in enumerate((a, b, c)):
            if v is None:
                continue
            if isinstance(v, (int, float)):
                m.inputs[i].default_value = v
            else:
                L.new(v, m.inputs[i])
        return m.outputs[0]

    def mix(blend, fac, a, b, data_type="RGBA"):
        m = node("ShaderNodeMix", data_type=data_type, blend_type=blend)
        kind = {"RGBA": "Color", "FLOAT": "Float"}[data_type]
        ins = {s.identifier: s for s in m.inputs}
        for sock, v in (("Factor_Float", fac), (f"A_{kind}", a), (f"B_{kind}", b)):
            if isinstance(v, (int, float)):
                ins[sock].default_value = v
            elif isinstance(v, tuple):
                ins[sock].default_value = v
            else:
                L.new(v, ins[sock])
        outs = {s.identifier: s for s in m.outputs}
        return outs[f"Result_{kind}"]

    def tex(img, vec):
        t = node("ShaderNodeTexImage", image=img, interpolation="Linear")
        L.new(vec, t.inputs["Vector"])
        return t

    def ramp(fac, stops):
        r = node("ShaderNodeValToRGB")
        els = r.color_ramp.elements
        els[0].position, els[0].color = stops[0][0], stops[0][1]
        els[1].position, els[1].color = stops[-1][0], stops[-1][1]
        for pos, col in stops[1:-1]:
            els.new(pos).color = col
        L.new(fac, r.inputs["Fac"])
        return r

    tc = node("ShaderNodeTexCoord")                                          # 1
    uv = node("ShaderNodeUVMap", uv_map="UVMap")                             # 2
    m1 = node("ShaderNodeMapping")                                           # 3
    m1.inputs["Scale"].default_value = (2.0, 2.0, 1.0)
    L.new(tc.outputs["UV"], m1.inputs["Vector"])
    m2 = node("ShaderNodeMapping")                                           # 4
    m2.inputs["Scale"].default_value = (5.0, 5.0, 1.0)
    m2.inputs["Rotation"].default_value = (0.0, 0.0, 0.6)
    L.new(uv.outputs["UV"], m2.inputs["Vector"])
    t_alb = tex(albedo, m1.outputs["Vector"])                                # 5
    t_det = tex(detail, m2.outputs["Vector"])                                # 6
    t_rgh = tex(rough, m1.outputs["Vector"])                                 # 7
    t_nrm = tex(normal, m1.outputs["Vector"])                                # 8
    noise = node("ShaderNodeTexNoise")                                       # 9
    noise.inputs["Scale"].default_value = 6.0
    noise.inputs["Detail"].default_value = 2.0
    L.new(m1.outputs["Vector"], noise.inputs["Vector"])
    tint = node("ShaderNodeRGB")                                             # 10
    tint.outputs[0].default_value = (0.9, 0.75, 0.6, 1.0)
    amount = node("ShaderNodeValue")                                         # 11
    amount.outputs[0].default_value = 0.35
    c1 = mix("MULTIPLY", amount.outputs[0], t_alb.outputs["Color"], t_det.outputs["Color"])  # 12
    c2 = mix("OVERLAY", 0.4, c1, tint.outputs[0])                            # 13
    hs = node("ShaderNodeHueSaturation")                                     # 14
    hs.inputs["Saturation"].default_value = 0.85
    L.new(c2, hs.inputs["Color"])
    bc = node("ShaderNodeBrightContrast")                                    # 15
    bc.inputs["Contrast"].default_value = 0.1
    L.new(hs.outputs[0], bc.inputs["Color"])
    gm = node("ShaderNodeGamma")                                             # 16
    gm.inputs["Gamma"].default_value = 1.1
    L.new(bc.outputs[0], gm.inputs["Color"])
    lw = node("ShaderNodeLayerWeight")                                       # 17
    lw.inputs["Blend"].default_value = 0.3
    dirt = ramp(noise.outputs["Fac"], [(0.35, (0.25, 0.2, 0.15, 1)), (0.65, (1, 1, 1, 1))])  # 18
    c3 = mix("MULTIPLY", 0.6, gm.outputs[0], dirt.outputs["Color"])          # 19
    c4 = mix("SCREEN", lw.outputs["Facing"], c3, (0.8, 0.8, 0.85, 1.0))      # 20
    inv = node("ShaderNodeInvert")                                           # 21
    inv.inputs["Fac"].default_value = 0.05
    L.new(c4, inv.inputs["Color"])
    sep = node("ShaderNodeSeparateColor")                                    # 22
    L.new(inv.outputs[0], sep.inputs["Color"])
    r_boost = math("MULTIPLY", sep.outputs[0], 1.05)                         # 23
    comb = node("ShaderNodeCombineColor")                                    # 24
    L.new(r_boost, comb.inputs[0])
    L.new(sep.outputs[1], comb.inputs[1])
    L.new(sep.outputs[2], comb.inputs[2])
    # roughness: texture -> grey -> map range -> ramp, modulated by noise
    bw = node("ShaderNodeRGBToBW")                                           # 25
    L.new(t_rgh.outputs["Color"], bw.inputs["Color"])
    mr = node("ShaderNodeMapRange")                                          # 26
    mr.inputs["To Min"].default_value = 0.15
    mr.inputs["To Max"].default_value = 0.85
    L.new(bw.outputs[0], mr.inputs["Value"])
    rr = ramp(mr.outputs[0], [(0.0, (0.1, 0.1, 0.1, 1)), (0.5, (0.45, 0.45, 0.45, 1)),
                              (1.0, (0.9, 0.9, 0.9, 1))])                    # 27
    r1 = math("MULTIPLY_ADD", noise.outputs["Fac"], 0.2, rr.outputs["Color"])  # 28
    r2 = math("POWER", r1, 1.2)                                              # 29
    cl = node("ShaderNodeClamp")                                             # 30
    cl.inputs["Min"].default_value = 0.05
    cl.inputs["Max"].default_value = 0.95
    L.new(r2, cl.inputs["Value"])
    # specular: Fresnel and layer weight
    fr = node("ShaderNodeFresnel")                                           # 31
    fr.inputs["IOR"].default_value = 1.45
    s1 = math("ADD", fr.outputs[0], lw.outputs["Fresnel"])                   # 32
    s2 = mix("MIX", 0.5, s1, 0.5, data_type="FLOAT")                         # 33
    # metallic from the detail texture's alpha-free grey
    met = math("GREATER_THAN", sep.outputs[2], 0.8)                          # 34
    met2 = math("MULTIPLY", met, 0.3)                                        # 35
    # normals: normal map, then bump from the roughness texture's height
    nm = node("ShaderNodeNormalMap", space="TANGENT", uv_map="UVMap")        # 36
    nm.inputs["Strength"].default_value = 0.8
    L.new(t_nrm.outputs["Color"], nm.inputs["Color"])
    bump = node("ShaderNodeBump")                                            # 37
    bump.inputs["Strength"].default_value = 0.3
    bump.inputs["Distance"].default_value = 0.02
    L.new(bw.outputs[0], bump.inputs["Height"])
    L.new(nm.outputs["Normal"], bump.inputs["Normal"])
    bsdf = node("ShaderNodeBsdfPrincipled")                                  # 38
    L.new(comb.outputs[0], bsdf.inputs["Base Color"])
    L.new(cl.outputs[0], bsdf.inputs["Roughness"])
    L.new(met2, bsdf.inputs["Metallic"])
    L.new(s2, bsdf.inputs["Specular IOR Level"])
    L.new(bump.outputs["Normal"], bsdf.inputs["Normal"])
    ior = math("MULTIPLY_ADD", sep.outputs[1], 0.1, 1.4)                     # 39
    L.new(ior, bsdf.inputs["IOR"])
    out = node("ShaderNodeOutputMaterial")                                   # 40
    L.new(bsdf.outputs[0], out.inputs["Surface"])
    return mat, len(N)


def plain_material():
    mat = bpy.data.materials.new("plain")
    _use_nodes(mat)
    nt = mat.node_tree
    nt.nodes.clear()
    bsdf = nt.nodes.new("ShaderNodeBsdfPrincipled")
    bsdf.inputs["Base Color"].default_value = (0.55, 0.42, 0.3, 1.0)
    bsdf.inputs["Roughness"].default_value = 0.5
    bsdf.inputs["Metallic"].default_value = 0.0
    out = nt.nodes.new("ShaderNodeOutputMaterial")
    nt.links.new(bsdf.outputs[0], out.inputs["Surface"])
    return mat


# ------------------------------------------------------------------ scene
def build_scene():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.resolution_x, scene.render.resolution_y = WIDTH, HEIGHT
    scene.render.resolution_percentage = 100
    world = bpy.data.worlds.new("world")
    _use_nodes(world)
    world.node_tree.nodes["Background"].inputs["Color"].default_value = (0.3, 0.35, 0.4, 1.0)
    scene.world = world
    bpy.ops.mesh.primitive_plane_add(size=8.0, location=(0.0, 0.0, 0.0))
    floor = bpy.context.active_object
    bpy.ops.object.mode_set(mode="EDIT")
    bpy.ops.mesh.subdivide(number_cuts=15)
    bpy.ops.object.mode_set(mode="OBJECT")
    bpy.ops.mesh.primitive_uv_sphere_add(segments=64, ring_count=32, radius=1.0, location=(0.0, 0.0, 1.0))
    ball = bpy.context.active_object
    bpy.ops.object.shade_smooth()
    bpy.ops.object.light_add(type="SUN", location=(3.0, -3.0, 6.0), rotation=(0.6, 0.2, 0.8))
    bpy.context.active_object.data.energy = 3.0
    bpy.ops.object.camera_add(location=(0.0, -5.5, 2.6), rotation=(1.25, 0.0, 0.0))
    scene.camera = bpy.context.active_object
    return scene, [floor, ball]


def set_material(objects, mat):
    for ob in objects:
        ob.data.materials.clear()
        ob.data.materials.append(mat)


# ------------------------------------------------------------------ timing
def configure_illum(scene, spp):
    scene.render.engine = "ILLUM"
    s = scene.illum
    s.mode = "PATH"
    s.samples = spp
    s.max_depth = MAX_BOUNCES
    s.diffuse_bounces = s.glossy_bounces = s.transmission_bounces = MAX_BOUNCES
    s.noise_threshold = 0.0
    s.path_clamp = 0.0
    s.time_limit = 0.0
    s.filter_type, s.filter_width = "BLACKMAN_HARRIS", 1.5


def render_once(scene, renderer, spp):
    if renderer == "illum":
        configure_illum(scene, spp)
    else:
        configure_cycles(scene, spp, MAX_BOUNCES, 0, WIDTH, HEIGHT, filter_width=1.5,
                         filter_type="BLACKMAN_HARRIS")
    t0 = time.perf_counter()
    bpy.ops.render.render()
    dt = time.perf_counter() - t0
    extra = {}
    if renderer == "illum":
        st = LAST_RENDER.get("stats", {})
        if st.get("mode", "PATH") != "PATH" or int(st.get("samples", spp)) != spp:
            raise RuntimeError(f"illum rendered {st.get('mode')} at {st.get('samples')} spp, "
                               f"not PATH at {spp}")
        extra = {"timings": {k: float(v) for k, v in (st.get("timings") or {}).items()
                             if isinstance(v, (int, float))},
                 "warnings": LAST_RENDER.get("warnings", [])}
    return dt, extra


def time_variant(scene, renderer, runs):
    """{lo/hi: median and all times, per_sample slope, fixed cost}."""
    render_once(scene, renderer, LO)            # warm-up: numba compile / kernels, both counts
    render_once(scene, renderer, HI)
    t_lo, t_hi, ex = [], [], {}
    for _ in range(runs):                       # interleaved: load drift hits both alike
        t_lo.append(render_once(scene, renderer, LO)[0])
        dt, ex = render_once(scene, renderer, HI)
        t_hi.append(dt)
    m_lo, m_hi = statistics.median(t_lo), statistics.median(t_hi)
    per = (m_hi - m_lo) / (HI - LO)
    return {"lo_spp": LO, "hi_spp": HI, "lo_seconds_median": m_lo, "hi_seconds_median": m_hi,
            "lo_seconds_all": t_lo, "hi_seconds_all": t_hi,
            "seconds_per_sample": per, "fixed_seconds": m_lo - LO * per,
            "hi_wall_per_sample": m_hi / HI, **({"illum_hi_run": ex} if ex else {})}


def render_section(scene, objects, tex_mat, plain, runs):
    res = {}
    for variant, mat in (("untextured", plain), ("textured", tex_mat)):
        set_material(objects, mat)
        for renderer in ("cycles", "illum"):
            r = time_variant(scene, renderer, runs)
            res.setdefault(renderer, {})[variant] = r
            print(f"  {renderer:6s} {variant:10s} {r['seconds_per_sample'] * 1e3:8.2f} ms/sample "
                  f"(fixed {r['fixed_seconds']:.3f} s; {HI} spp wall {r['hi_seconds_median']:.3f} s)",
                  flush=True)
    for renderer in ("cycles", "illum"):
        t, u = res[renderer]["textured"], res[renderer]["untextured"]
        res[renderer]["ratio_textured_over_untextured"] = t["seconds_per_sample"] / u["seconds_per_sample"]
        res[renderer]["ratio_wall_hi"] = t["hi_seconds_median"] / u["hi_seconds_median"]
    ri, rc = (res[r]["ratio_textured_over_untextured"] for r in ("illum", "cycles"))
    res["target"] = "illum textured/untextured time per sample <= Cycles'"
    res["met"] = bool(ri <= rc)
    return res


def memory_section(images):
    dg = bpy.context.evaluated_depsgraph_get()
    dg.update()
    sc = export_scene(dg)
    atlas = sc.shader_table().atlas
    own = sum(own_bytes(i) for i in images)
    return {"atlas_nbytes": int(atlas.nbytes), "atlas_parts": {k: int(getattr(atlas, k).nbytes)
                                                              for k in ("u8", "u16", "f32", "info")},
            "images_own_bytes": own, "images": [
                {"name": i.name, "size": list(i.size), "channels": i.channels, "is_float": i.is_float,
                 "colorspace": i.colorspace_settings.name} for i in images],
            "ratio": atlas.nbytes / own, "target": TARGET_MEMORY, "met": atlas.nbytes / own <= TARGET_MEMORY,
            "export_warnings": list(sc.warnings)}


def shader_eval_section(n_points=100_000):
    """Diagnostics: the textured material's program and its cost per evaluation
    (engine.shader.svm.eval_at_points at random points of the exported mesh; min of 5)."""
    from engine.shader import nodes as NN
    from engine.shader import svm
    sc = export_scene(bpy.context.evaluated_depsgraph_get())
    tab = sc.shader_table()
    names = {v: k[3:] for k, v in vars(NN).items() if k.startswith("OP_") and isinstance(v, int)}
    m = int(np.flatnonzero(tab.varying)[0])
    o0, n = int(tab.prog[m, 0]), int(tab.prog[m, 1])
    mix = {}
    for op in tab.ops[o0:o0 + n, 0]:
        mix[names.get(int(op), str(op))] = mix.get(names.get(int(op), str(op)), 0) + 1
    rng = np.random.default_rng(0)
    tris = sc.triangles
    prims = rng.integers(0, len(tris), n_points).astype(np.int64)
    us, vs = rng.random(n_points) * 0.5, rng.random(n_points) * 0.5
    normals = np.ascontiguousarray(np.asarray(sc.face_normals())[prims], np.float64)
    mats = np.full(n_points, m, np.int64)
    rows = np.zeros((n_points, tab.const_rows.shape[1]))
    a = (tab.data, mats, prims, us, vs, sc.vertices, tris, normals, rows)
    svm.eval_at_points(tab.data, mats[:8], prims[:8], us[:8], vs[:8], sc.vertices, tris, normals[:8],
                       rows[:8])                                     # compile / load
    best = float("inf")
    for _ in range(5):
        t0 = time.perf_counter()
        svm.eval_at_points(*a)
        best = min(best, time.perf_counter() - t0)
    return {"instructions": n, "registers": int(tab.prog[m, 3]), "instruction_mix": mix,
            "eval_microseconds": best / n_points * 1e6, "points": n_points}


def export_section(runs=3):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    t0 = time.perf_counter()
    big = [make_image(f"big{k}", EXPORT_SIZE, kind, 10 + k, non_color=(kind == "normal"))
           for k, kind in enumerate(("albedo", "detail", "rough", "normal"))]
    t_make = time.perf_counter() - t0
    mat = bpy.data.materials.new("four")
    _use_nodes(mat)
    nt = mat.node_tree
    bsdf = nt.nodes["Principled BSDF"]
    t = [nt.nodes.new("ShaderNodeTexImage") for _ in big]
    for node, img in zip(t, big):
        node.image = img
    nt.links.new(t[0].outputs["Color"], bsdf.inputs["Base Color"])
    nt.links.new(t[1].outputs["Color"], bsdf.inputs["Emission Color"])
    nt.links.new(t[2].outputs["Color"], bsdf.inputs["Roughness"])
    nm = nt.nodes.new("ShaderNodeNormalMap")
    nt.links.new(t[3].outputs["Color"], nm.inputs["Color"])
    nt.links.new(nm.outputs["Normal"], bsdf.inputs["Normal"])
    bpy.ops.mesh.primitive_plane_add(size=2.0)
    bpy.context.active_object.data.materials.append(mat)
    bpy.ops.object.camera_add(location=(0.0, 0.0, 3.0))
    scene.camera = bpy.context.active_object
    dg = bpy.context.evaluated_depsgraph_get()
    dg.update()

    def table():
        tb = ImageTable()
        for img in big:
            tb.index(img)
        return tb.specs()

    def whole():
        sc = export_scene(dg)
        return sc.shader_table().atlas

    out = {"images": len(big), "size": EXPORT_SIZE, "pixel_bytes": sum(own_bytes(i) for i in big),
           "make_images_seconds": t_make}
    for name, fn in (("image_table", table), ("export_scene", whole)):
        fn()                                     # warm-up
        ts = []
        for _ in range(runs):
            t0 = time.perf_counter()
            fn()
            ts.append(time.perf_counter() - t0)
        out[name] = {"seconds_median": statistics.median(ts), "seconds_all": ts}
    # where export_scene's time goes (one profiled run)
    import cProfile
    import pstats
    import io
    pr = cProfile.Profile()
    pr.enable()
    whole()
    pr.disable()
    s = io.StringIO()
    pstats.Stats(pr, stream=s).sort_stats("tottime").print_stats(8)
    out["export_scene_profile_top"] = [ln for ln in s.getvalue().splitlines() if ln.strip()][-9:]
    out["target_seconds"] = TARGET_EXPORT_S
    out["met"] = out["export_scene"]["seconds_median"] <= TARGET_EXPORT_S
    for img in big:
        bpy.data.images.remove(img)
    return out


def machine_info():
    import numba
    cpu = next((ln.split(":", 1)[1].strip() for ln in open("/proc/cpuinfo")
                if ln.startswith("model name")), platform.processor())
    return dict(platform=platform.platform(), cpu=cpu, cores=os.cpu_count(),
                numba_threads=numba.get_num_threads(), load_average=list(os.getloadavg())), \
        dict(python=platform.python_version(), numpy=np.__version__, numba=numba.__version__,
             blender=bpy.app.version_string)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--quick", action="store_true", help="3 runs instead of --runs")
    ap.add_argument("--note", default="", help="machine note recorded in the JSON (e.g. 'loaded')")
    ap.add_argument("-o", "--output", default=str(OUT))
    ap.add_argument("--only-export", action="store_true",
                    help="rerun the export section alone and replace it in the existing JSON")
    a = ap.parse_args(argv)
    runs = 3 if a.quick else a.runs
    load0 = list(os.getloadavg())
    if a.only_export:
        res = json.loads(pathlib.Path(a.output).read_text())
        addon.register()
        export = export_section(runs)
        machine, _versions = machine_info()
        export["date"] = datetime.datetime.now().isoformat(timespec="seconds")
        export["load_average"] = [load0, list(os.getloadavg())]
        export["note"] = a.note
        res["export"] = export
        res["summary"].update(export_seconds=export["export_scene"]["seconds_median"],
                              image_table_seconds=export["image_table"]["seconds_median"],
                              export_met=export["met"])
        pathlib.Path(a.output).write_text(json.dumps(res, indent=2))
        print(f"export 4x{EXPORT_SIZE}²: export_scene {export['export_scene']['seconds_median']:.3f} s "
              f"(target <= {TARGET_EXPORT_S} s: {'met' if export['met'] else 'MISSED'}), ImageTable "
              f"{export['image_table']['seconds_median']:.3f} s")
        return

    scene, objects = build_scene()
    addon.register()
    images = [make_image(f"tex_{kind}", TEX_SIZE, kind, k, non_color=(kind == "normal"))
              for k, kind in enumerate(("albedo", "detail", "rough", "normal"))]
    tex_mat, n_nodes = textured_material(images)
    plain = plain_material()
    print(f"textured material: {n_nodes} nodes; {WIDTH}x{HEIGHT}, {MAX_BOUNCES} bounces, "
          f"{LO}/{HI} spp, {runs} runs", flush=True)

    rendering = render_section(scene, objects, tex_mat, plain, runs)
    set_material(objects, tex_mat)
    memory = memory_section(images)
    print(f"  texture memory: atlas {memory['atlas_nbytes'] / 2**20:.2f} MiB / images "
          f"{memory['images_own_bytes'] / 2**20:.2f} MiB = {memory['ratio']:.4f}", flush=True)
    shader_eval = shader_eval_section()
    print(f"  textured material: {shader_eval['instructions']} instructions "
          f"({shader_eval['instruction_mix'].get('MOVE', 0)} MOVE), "
          f"{shader_eval['eval_microseconds']:.2f} us per evaluation", flush=True)
    export = export_section()
    print(f"  export 4x{EXPORT_SIZE}²: ImageTable {export['image_table']['seconds_median']:.3f} s, "
          f"export_scene {export['export_scene']['seconds_median']:.3f} s", flush=True)

    machine, versions = machine_info()
    machine["load_average_start"] = load0
    if a.note:
        machine["note"] = a.note
    ri = rendering["illum"]["ratio_textured_over_untextured"]
    rc = rendering["cycles"]["ratio_textured_over_untextured"]
    res = dict(
        benchmark="node materials: PATH textured/untextured cost per sample vs Cycles; "
                  "texture memory; export of four 4096² images",
        date=datetime.datetime.now().isoformat(timespec="seconds"),
        machine=machine, versions=versions,
        scene=dict(width=WIDTH, height=HEIGHT, max_bounces=MAX_BOUNCES, lo_spp=LO, hi_spp=HI, runs=runs,
                   textures=f"4 x {TEX_SIZE}² 8-bit RGBA generated (foreach_set), one Non-Color normal map",
                   material_nodes=n_nodes, geometry="UV sphere 64x32 (smooth) on a 16x16 subdivided plane",
                   filter="Blackman-Harris 1.5 px"),
        rendering=rendering, texture_memory=memory, export=export, shader_eval=shader_eval,
        summary=dict(illum_ratio=ri, cycles_ratio=rc, ratio_met=rendering["met"],
                     memory_ratio=memory["ratio"], memory_met=memory["met"],
                     export_seconds=export["export_scene"]["seconds_median"],
                     image_table_seconds=export["image_table"]["seconds_median"],
                     export_met=export["met"]),
    )
    pathlib.Path(a.output).parent.mkdir(parents=True, exist_ok=True)
    pathlib.Path(a.output).write_text(json.dumps(res, indent=2))

    rows = [("PATH s/sample, untextured", rendering["illum"]["untextured"]["seconds_per_sample"],
             rendering["cycles"]["untextured"]["seconds_per_sample"], ""),
            ("PATH s/sample, textured", rendering["illum"]["textured"]["seconds_per_sample"],
             rendering["cycles"]["textured"]["seconds_per_sample"], ""),
            ("ratio textured/untextured", ri, rc, f"illum <= Cycles: {'met' if rendering['met'] else 'MISSED'}"),
            ("texture memory / pixel bytes", memory["ratio"], None,
             f"<= {TARGET_MEMORY}: {'met' if memory['met'] else 'MISSED'}"),
            (f"export 4x{EXPORT_SIZE}² (export_scene)", export["export_scene"]["seconds_median"], None,
             f"<= {TARGET_EXPORT_S} s: {'met' if export['met'] else 'MISSED'}"),
            ("  of which ImageTable", export["image_table"]["seconds_median"], None, "")]
    print(f"\n{'':34s} {'illum':>10s} {'Cycles':>10s}  target")
    for name, i, c, t in rows:
        print(f"{name:34s} {i:10.4f} {'' if c is None else f'{c:10.4f}':>10s}  {t}")
    print("wrote", a.output)


if __name__ == "__main__":
    main()
