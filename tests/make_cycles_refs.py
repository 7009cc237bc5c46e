"""Render the Cycles references of tests/test_path_cycles.py (needs bpy).

    .venv/bin/python tests/make_cycles_refs.py [NAME ...]

For every case: build the scene in bpy (scenes/_common helpers), configure
Cycles for comparability (shared/CYCLES.md: CPU, denoising and adaptive
sampling off, no clamping, blur_glossy 0, light threshold 0, the test's pixel
filter, max bounces as the test), render SEEDS seeds of SAMPLES spp to 32-bit
EXR, and store the mean, the per-pixel variance of the mean (spread over the
seeds / SEEDS) and the camera / light world matrices in tests/data/cycles/NAME.npz.
"""
import os
import pathlib
import sys
import tempfile
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

import bpy  # noqa: E402

from scenes import _common as C  # noqa: E402
import test_path_cycles as T  # noqa: E402

SAMPLES = 256
SEEDS = 4


def configure_cycles(scene, samples, max_bounces, seed, width, height, filter_width=0.01,
                     filter_type="GAUSSIAN", diffuse=None, glossy=None, transmission=None):
    """Cycles settings for a fair comparison (shared/CYCLES.md)."""
    scene.render.engine = "CYCLES"
    scene.render.resolution_x, scene.render.resolution_y = width, height
    scene.render.resolution_percentage = 100
    c = scene.cycles
    c.device = "CPU"
    c.samples = samples
    c.use_adaptive_sampling = False
    c.use_denoising = False
    c.sample_clamp_direct = 0.0
    c.sample_clamp_indirect = 0.0
    c.blur_glossy = 0.0
    c.light_sampling_threshold = 0.0
    c.max_bounces = max_bounces
    c.diffuse_bounces = max_bounces if diffuse is None else diffuse
    c.glossy_bounces = max_bounces if glossy is None else glossy
    c.transmission_bounces = max_bounces if transmission is None else transmission
    c.transparent_max_bounces = 8
    c.volume_bounces = 0
    c.caustics_reflective = True
    c.caustics_refractive = True
    c.seed = seed
    c.pixel_filter_type = filter_type
    c.filter_width = filter_width
    scene.render.filter_size = filter_width
    scene.view_settings.view_transform = "Standard"
    scene.render.image_settings.file_format = "OPEN_EXR"
    scene.render.image_settings.color_depth = "32"
    scene.render.film_transparent = False


def render_exr(scene):
    """Render and read the EXR back: (H, W, 4) float32, top row first."""
    fd, path = tempfile.mkstemp(suffix=".exr")
    os.close(fd)
    scene.render.filepath = path
    bpy.ops.render.render(write_still=True)
    img = bpy.data.images.load(path)
    a = np.array(img.pixels[:], np.float32).reshape(img.size[1], img.size[0], 4)[::-1]
    bpy.data.images.remove(img)
    os.remove(path)
    return np.ascontiguousarray(a)


def build_case(name):
    case = T.CASES[name]
    scene = C.begin(None, name)
    C.set_render(scene, T.SIZE, T.SIZE)
    if "world" in case:
        C.set_world(scene, (case["world"],) * 3, 1.0)
    else:
        C.set_world(scene, (0.0, 0.0, 0.0), 0.0)
    white = C.diffuse("white", (0.8, 0.8, 0.8))
    C.mesh_object(scene, "plane", T.PLANE, [(0, 1, 2, 3)], materials=[white])
    bv, bt = T.cube_geometry()
    C.mesh_object(scene, "cube", bv, [tuple(t) for t in bt], materials=[white])
    light_obj = None
    if "emission" in case:
        em = C.emission("emit", (1.0, 1.0, 1.0), case["emission"])
        C.mesh_object(scene, "emitter", T.EMITTER, [(0, 1, 2, 3)], materials=[em])
    if "light" in case:
        kind, loc, target, energy, props = case["light"]
        props = {k: v for k, v in props.items() if k != "use_soft_falloff" or
                 hasattr(bpy.types.PointLight, "use_soft_falloff")}
        light_obj = C.light(scene, kind, "lamp", loc, target, energy=energy, **props)
    C.camera(scene, T.CAM_EYE, T.CAM_TARGET, lens=50.0, sensor=36.0)
    bpy.context.view_layer.update()
    return scene, light_obj


def make(name):
    scene, light_obj = build_case(name)
    imgs = []
    t0 = time.time()
    for seed in range(SEEDS):
        configure_cycles(scene, SAMPLES, T.MAX_BOUNCES, seed, T.SIZE, T.SIZE,
                         filter_type=T.FILTER[0], filter_width=T.FILTER[1])
        imgs.append(render_exr(scene)[..., :3].astype(np.float64))
    imgs = np.stack(imgs)
    out = dict(mean=imgs.mean(0).astype(np.float32),
               var=(imgs.var(0, ddof=1) / SEEDS).astype(np.float32),
               camera_matrix=np.array(scene.camera.matrix_world, np.float64),
               samples=SAMPLES * SEEDS, blender=bpy.app.version_string)
    if light_obj is not None:
        out["light_matrix"] = np.array(light_obj.matrix_world, np.float64)
    T.DATA.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(T.DATA / f"{name}.npz", **out)
    print(f"{name}: mean {imgs.mean():.4f} in {time.time() - t0:.1f} s")


if __name__ == "__main__":
    for n in (sys.argv[1:] or list(T.CASES)):
        make(n)
