"""Render an ``engine.Scene`` with Cycles, configured for comparability.

The reverse of the exporter: the scene's arrays become one bpy mesh (with
per-face materials, smooth flags and custom corner normals), lights, camera
and world, and Cycles renders it with the settings shared/CYCLES.md lists for
a fair comparison (denoising off, adaptive sampling off, no clamping, no
glossy filter, bounces as asked, pixel filter as asked, Standard view, 32-bit
EXR read back linear).  Renders with several seeds give the per-pixel
variance of the mean, which the statistical tests need.

Results are cached under ``.cache/cycles/`` by a hash of the scene arrays,
the settings and Blender's version, so a reference renders once.

Material mapping (what Cycles sees of a Materials row):
* emission > 0 adds an Emission shader (strength 1, colour = emission);
* metallic = transmission = specular = 0 → Diffuse BSDF (exact Lambert);
* otherwise a Principled BSDF with base colour, roughness, metallic, IOR,
  Specular IOR Level = specular, Transmission Weight = transmission,
  distribution GGX (single scatter), or Multiscatter GGX where the row's
  ``multiscatter`` is 1 (illum compensates its metal and specular lobes as
  Cycles does; see engine/bsdf/principled.py).
"""
from __future__ import annotations

import hashlib
import json
import os
import pathlib
import tempfile

import numpy as np

CACHE = pathlib.Path(__file__).resolve().parents[1] / ".cache" / "cycles"

_LIGHT_TYPE = {0: None, 1: "SUN", 2: "POINT", 3: "SPOT", 4: "AREA"}
_AREA_SHAPE = {0: "SQUARE", 1: "RECTANGLE", 2: "DISK", 3: "ELLIPSE"}


def blender_version() -> str:
    import bpy
    return bpy.app.version_string


def scene_key(scene, **settings) -> str:
    """A content hash of everything Cycles would see, plus settings and Blender's version."""
    import bpy
    scene = scene.flattened() if getattr(scene, "instances", None) is not None else scene
    h = hashlib.sha256()
    for a in (scene.vertices, scene.triangles, scene.material, scene.smooth, scene.world,
              scene.normals if scene.normals is not None else np.zeros(0)):
        h.update(np.ascontiguousarray(a).tobytes())
    m, lt, c = scene.materials, scene.lights, scene.camera
    ms = getattr(m, "multiscatter", None)
    # only where used, so that single-scatter scenes keep their cached references
    extra = (ms,) if ms is not None and np.any(ms > 0) else ()
    for a in (m.base_color, m.roughness, m.metallic, m.specular, m.transmission, m.ior, m.emission,
              *extra, lt.kind, lt.color, lt.power, lt.matrix, lt.radius, lt.soft_falloff, lt.spot_size,
              lt.spot_blend, lt.angle, lt.shape, lt.size_x, lt.size_y, lt.spread):
        h.update(np.ascontiguousarray(a).tobytes())
    cam = {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in vars(c).items()}
    h.update(json.dumps(cam, sort_keys=True, default=str).encode())
    h.update(json.dumps(settings, sort_keys=True, default=str).encode())
    h.update(bpy.app.version_string.encode())
    return h.hexdigest()[:24]


def _use_nodes(idblock):
    # 5.0 deprecates use_nodes (node trees become the only way) but still needs it set.
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        idblock.use_nodes = True


def _material(bpy, name, row):
    mat = bpy.data.materials.new(name)
    _use_nodes(mat)
    nt = mat.node_tree
    for n in list(nt.nodes):
        nt.nodes.remove(n)
    out = nt.nodes.new("ShaderNodeOutputMaterial")
    base, rough, metal, spec, trans, ior, emis, ms = row
    if metal == 0 and trans == 0 and spec == 0:
        bsdf = nt.nodes.new("ShaderNodeBsdfDiffuse")
        bsdf.inputs["Color"].default_value = (*base, 1.0)
        bsdf.inputs["Roughness"].default_value = 0.0
    else:
        bsdf = nt.nodes.new("ShaderNodeBsdfPrincipled")
        bsdf.distribution = "MULTI_GGX" if ms > 0.5 else "GGX"
        bsdf.inputs["Base Color"].default_value = (*base, 1.0)
        bsdf.inputs["Roughness"].default_value = float(rough)
        bsdf.inputs["Metallic"].default_value = float(metal)
        bsdf.inputs["IOR"].default_value = float(ior)
        bsdf.inputs["Specular IOR Level"].default_value = float(spec)
        bsdf.inputs["Transmission Weight"].default_value = float(trans)
    shader = bsdf.outputs[0]
    if np.any(np.asarray(emis) > 0):
        em = nt.nodes.new("ShaderNodeEmission")
        em.inputs["Color"].default_value = (*emis, 1.0)
        em.inputs["Strength"].default_value = 1.0
        add = nt.nodes.new("ShaderNodeAddShader")
        nt.links.new(shader, add.inputs[0])
        nt.links.new(em.outputs[0], add.inputs[1])
        shader = add.outputs[0]
    nt.links.new(shader, out.inputs["Surface"])
    return mat


def scene_to_bpy(scene, bscene=None):
    """Build ``scene`` into a fresh bpy scene (the current data is reset).
    Instances are flattened (Scene.flattened()): one mesh, as for every scene."""
    import bpy
    from mathutils import Matrix
    if getattr(scene, "instances", None) is not None:
        scene = scene.flattened()
    if bscene is None:
        bpy.ops.wm.read_factory_settings(use_empty=True)
        bscene = bpy.context.scene
    # --- mesh -------------------------------------------------------------
    me = bpy.data.meshes.new(scene.name)
    V, T = scene.vertices.shape[0], scene.triangles.shape[0]
    me.vertices.add(V)
    me.vertices.foreach_set("co", scene.vertices.astype(np.float32).ravel())
    me.loops.add(3 * T)
    me.loops.foreach_set("vertex_index", scene.triangles.astype(np.int32).ravel())
    me.polygons.add(T)
    me.polygons.foreach_set("loop_start", np.arange(0, 3 * T, 3, dtype=np.int32))
    me.polygons.foreach_set("material_index", scene.material.astype(np.int32))
    me.polygons.foreach_set("use_smooth", scene.smooth.astype(bool))
    me.update(calc_edges=True)
    me.validate(clean_customdata=False)
    if scene.normals is not None and scene.smooth.any():
        n = scene.shading_normals().reshape(-1, 3)
        me.normals_split_custom_set([tuple(x) for x in n])
    m = scene.materials
    for i in range(m.count):
        row = (tuple(map(float, m.base_color[i])), m.roughness[i], m.metallic[i], m.specular[i],
               m.transmission[i], m.ior[i], tuple(map(float, m.emission[i])),
               float(m.multiscatter[i]) if getattr(m, "multiscatter", None) is not None else 0.0)
        me.materials.append(_material(bpy, m.names[i], row))
    obj = bpy.data.objects.new(scene.name, me)
    bscene.collection.objects.link(obj)
    # --- lights -----------------------------------------------------------
    lt = scene.lights
    ambient = np.zeros(3)
    for i in range(lt.count):
        kind = _LIGHT_TYPE[int(lt.kind[i])]
        if kind is None:            # AMBIENT: Cycles has none; it adds to the world colour
            ambient += lt.color[i] * lt.power[i]
            continue
        ld = bpy.data.lights.new(lt.names[i], kind)
        ld.color = tuple(map(float, lt.color[i]))
        ld.energy = float(lt.power[i])
        if kind in ("POINT", "SPOT"):
            ld.shadow_soft_size = float(lt.radius[i])
            if hasattr(ld, "use_soft_falloff"):
                ld.use_soft_falloff = bool(lt.soft_falloff[i])
        if kind == "SPOT":
            ld.spot_size = float(lt.spot_size[i])
            ld.spot_blend = float(lt.spot_blend[i])
        if kind == "SUN":
            ld.angle = float(lt.angle[i])
        if kind == "AREA":
            ld.shape = _AREA_SHAPE[int(lt.shape[i])]
            ld.size = float(lt.size_x[i])
            ld.size_y = float(lt.size_y[i])
            ld.spread = float(lt.spread[i])
        lo = bpy.data.objects.new(lt.names[i], ld)
        lo.matrix_world = Matrix(lt.matrix[i].tolist())
        bscene.collection.objects.link(lo)
    # --- world ------------------------------------------------------------
    world = bpy.data.worlds.new("World")
    _use_nodes(world)
    bg = world.node_tree.nodes.get("Background") or world.node_tree.nodes.new("ShaderNodeBackground")
    bg.inputs["Color"].default_value = (*map(float, scene.world + ambient), 1.0)
    bg.inputs["Strength"].default_value = 1.0
    bscene.world = world
    # --- camera -----------------------------------------------------------
    c = scene.camera
    cd = bpy.data.cameras.new("Camera")
    cd.type = "ORTHO" if c.kind == 1 else "PERSP"
    cd.lens = c.lens_mm
    cd.sensor_width, cd.sensor_height, cd.sensor_fit = c.sensor_width, c.sensor_height, c.sensor_fit
    cd.ortho_scale = c.ortho_scale
    cd.shift_x, cd.shift_y = c.shift_x, c.shift_y
    cd.clip_start, cd.clip_end = c.clip_start, c.clip_end
    if c.aperture_radius > 0:
        cd.dof.use_dof = True
        cd.dof.aperture_fstop = c.lens_mm * 1e-3 / (2.0 * c.aperture_radius)
        cd.dof.focus_distance = c.focus_distance
        cd.dof.aperture_blades = int(c.aperture_blades)
        cd.dof.aperture_rotation = c.aperture_rotation
        cd.dof.aperture_ratio = c.aperture_ratio
    co = bpy.data.objects.new("Camera", cd)
    co.matrix_world = Matrix(np.asarray(c.matrix).tolist())
    bscene.collection.objects.link(co)
    bscene.camera = co
    r = bscene.render
    r.resolution_x, r.resolution_y, r.resolution_percentage = c.width, c.height, 100
    r.pixel_aspect_x, r.pixel_aspect_y = c.pixel_aspect, 1.0
    if tuple(c.border) != (0.0, 0.0, 1.0, 1.0):
        r.use_border = True
        r.border_min_x, r.border_min_y, r.border_max_x, r.border_max_y = c.border
    if scene.has_motion:
        raise ValueError("cycles_reference: scenes with object or instance motion are not converted "
                         "(build them in bpy)")
    return bscene


def configure_cycles(bscene, samples, seed=0, max_bounces=12, diffuse_bounces=None, glossy_bounces=None,
                     transmission_bounces=None, filter="GAUSSIAN", filter_width=0.01, threads=0):
    """Cycles settings for a comparable render (shared/CYCLES.md, "Film and sampling")."""
    bscene.render.engine = "CYCLES"
    cy = bscene.cycles
    cy.device = "CPU"
    cy.samples = int(samples)
    cy.use_denoising = False
    cy.use_adaptive_sampling = False
    cy.sample_clamp_direct = 0.0
    cy.sample_clamp_indirect = 0.0
    cy.blur_glossy = 0.0
    cy.caustics_reflective = True
    cy.caustics_refractive = True
    cy.max_bounces = int(max_bounces)
    cy.diffuse_bounces = int(max_bounces if diffuse_bounces is None else diffuse_bounces)
    cy.glossy_bounces = int(max_bounces if glossy_bounces is None else glossy_bounces)
    cy.transmission_bounces = int(max_bounces if transmission_bounces is None else transmission_bounces)
    cy.transparent_max_bounces = int(max_bounces)
    cy.seed = int(seed)
    cy.use_animated_seed = False
    cy.pixel_filter_type = filter
    cy.filter_width = float(filter_width)
    bscene.view_settings.view_transform = "Standard"
    bscene.view_settings.exposure = 0.0
    bscene.view_settings.look = "None"
    if hasattr(bscene.cycles, "film_exposure"):
        bscene.cycles.film_exposure = 1.0
    r = bscene.render
    r.threads_mode = "FIXED" if threads else "AUTO"
    if threads:
        r.threads = int(threads)
    r.image_settings.file_format = "OPEN_EXR"
    r.image_settings.color_depth = "32"
    r.image_settings.color_mode = "RGBA"
    r.film_transparent = False


def render_bpy(bscene, path=None):
    """Render the configured bpy scene with write_still and read the EXR back: (H,W,4) float32, top row first."""
    import bpy
    from engine.imageio import read_exr
    tmp = None
    if path is None:
        tmp = tempfile.mkdtemp(prefix="illum_cycles_")
        path = os.path.join(tmp, "render.exr")
    bscene.render.filepath = path
    bpy.ops.render.render(write_still=True, scene=bscene.name)
    img, _ = read_exr(path)          # OpenEXR stores the top row first; Blender writes it so
    if tmp:
        os.remove(path)
        os.rmdir(tmp)
    return img


def needs_source(scene):
    """True where ``scene_to_bpy`` cannot rebuild the scene: node materials
    (graphs, images, corner attributes) or a world program (an environment, a
    gradient: scene_to_bpy writes one uniform colour) — Cycles must render the original."""
    if getattr(scene, "world_varies", False):
        return True
    return getattr(scene, "shaders", None) is not None and any(g is not None for g in scene.shaders) \
        and (bool(getattr(scene, "images", None)) or bool(getattr(scene, "attributes", None))
             or scene.shader_table().any_varying)


def _source_scene(source, width, height):
    """The bpy scene of a .blend or a scenes/*.py builder at the given resolution."""
    import bpy
    from addon.loader import _run_builder
    ext = os.path.splitext(source)[1].lower()
    if ext == ".blend":
        bpy.ops.wm.open_mainfile(filepath=os.path.abspath(source))
        bscene = bpy.context.scene
    else:
        bscene = _run_builder(source)
    r = bscene.render
    r.resolution_x, r.resolution_y, r.resolution_percentage = int(width), int(height), 100
    return bscene


def render_cycles(scene, samples=64, seeds=(0,), cache=True, source=None, **settings):
    """Cycles' image of ``scene``: (mean (H,W,4), variance of the mean (H,W,3) or None for one seed, seconds).

    Each seed is a full render of ``samples``; with several seeds the
    variance of the mean is estimated from their spread.  ``settings`` go to
    ``configure_cycles`` (max_bounces, diffuse_bounces, filter, ...).
    source: the .blend or builder ``scene`` was exported from; where the scene
    has node materials (``needs_source``) Cycles renders that file itself at
    the exported resolution (cached by the file's bytes), since rebuilding it
    from the engine's arrays would drop the node trees and images.
    """
    if source is not None and needs_source(scene):
        return _render_source(scene, source, samples, seeds, cache, settings)
    if needs_source(scene):
        raise ValueError("cycles_reference: the scene has node materials or a world program; pass "
                         "source= (the .blend or builder it came from) so that Cycles renders the original")
    key = scene_key(scene, samples=samples, seeds=list(seeds), **settings)
    made = []

    def once():                       # one bpy scene for every seed, built only when not cached
        if not made:
            made.append(scene_to_bpy(scene))
        return made[0]
    return _seeded(once, samples, seeds, CACHE / f"{key}.npz", cache, settings)


def _seeded(make_bscene, samples, seeds, f, cache, settings):
    """Render ``make_bscene()`` once per seed (configure_cycles), mean and variance
    of the mean, cached in ``f``: (mean, var or None, seconds per render)."""
    import time
    if cache and f.exists():
        d = np.load(f)
        return d["mean"], (d["var"] if d["var"].size else None), float(d["seconds"])
    images, seconds = [], 0.0
    for sd in seeds:
        bscene = make_bscene()
        configure_cycles(bscene, samples, seed=sd, **settings)
        t0 = time.perf_counter()
        images.append(render_bpy(bscene))
        seconds += time.perf_counter() - t0
    stack = np.stack(images)
    mean = stack.mean(axis=0).astype(np.float32)
    var = (stack[..., :3].var(axis=0, ddof=1) / len(seeds)).astype(np.float32) if len(seeds) > 1 else None
    if cache:
        CACHE.mkdir(parents=True, exist_ok=True)
        from engine.imageio import atomic_path
        with atomic_path(f) as tmp:        # a killed reference render leaves no truncated cache
            np.savez_compressed(tmp, mean=mean, var=var if var is not None else np.zeros(0), seconds=seconds)
    return mean, var, seconds / len(seeds)


def _render_source(scene, source, samples, seeds, cache, settings):
    import hashlib
    import json
    w, h = scene.camera.width, scene.camera.height
    files = [source]
    if source.endswith(".py"):                          # builders import _common beside them
        common = os.path.join(os.path.dirname(source), "_common.py")
        files += [common] if os.path.exists(common) else []
    digest = hashlib.sha256()
    for fn in files:
        with open(fn, "rb") as fh:
            digest.update(fh.read())
    digest.update(json.dumps([w, h, samples, list(seeds), settings, blender_version()],
                             sort_keys=True, default=str).encode())
    return _seeded(lambda: _source_scene(source, w, h), samples, seeds,
                   CACHE / f"source_{digest.hexdigest()[:24]}.npz", cache, settings)
