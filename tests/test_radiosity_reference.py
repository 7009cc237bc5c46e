"""Make the Cycles reference of the Cornell box for the radiosity tests.

Run with bpy available:  python tests/test_radiosity_reference.py [--spp 1024] [--size 64]
Writes tests/data/cycles/cornell_radiosity.npz holding both the Cycles image
(linear RGB, top row first) and the scene as arrays (world-space triangles,
per-face material colours, the area lamp, the camera), so the engine side of
the test needs no bpy.  Cycles: diffuse only, max/diffuse bounces 128,
no denoising, no adaptive sampling, no clamping, GAUSSIAN 0.01 px filter
(pixel-centre samples); the lamp is hidden from the camera (the engine has
no lamp geometry).
"""
import argparse
import os
import pathlib
import sys
import tempfile
import time

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
OUT = HERE / "data" / "cycles" / "cornell_radiosity.npz"


def make(spp=1024, size=64, out=OUT, variant="default"):
    import bpy
    sys.path.insert(0, str(HERE.parent / "scenes"))
    import cornell_box
    scene = cornell_box.build(variant=variant)
    scene.render.engine = "CYCLES"
    r = scene.render
    r.resolution_x = r.resolution_y = size
    r.resolution_percentage = 100
    c = scene.cycles
    c.device = "CPU"
    c.samples = spp
    c.use_adaptive_sampling = False
    c.use_denoising = False
    c.sample_clamp_direct = 0.0
    c.sample_clamp_indirect = 0.0
    c.max_bounces = c.diffuse_bounces = 128
    c.glossy_bounces = c.transmission_bounces = c.transparent_max_bounces = 0
    c.pixel_filter_type = "GAUSSIAN"
    c.filter_width = 0.01
    c.seed = 0
    r.film_transparent = False
    scene.view_settings.view_transform = "Standard"
    tris, mats, colors = [], [], []
    lamp = None
    for ob in scene.objects:
        if ob.type == "MESH":
            me = ob.data
            me.calc_loop_triangles()
            mw = np.array(ob.matrix_world)
            v = np.array([mw[:3, :3] @ np.array(vv.co) + mw[:3, 3] for vv in me.vertices])
            for lt in me.loop_triangles:
                tris.append(v[list(lt.vertices)])
                mat = ob.material_slots[lt.material_index].material
                node = [n for n in mat.node_tree.nodes if n.type in ("BSDF_DIFFUSE", "EMISSION")][0]
                col = np.array(node.inputs["Color"].default_value[:3])
                emit = node.type == "EMISSION"
                strength = node.inputs["Strength"].default_value if emit else 0.0
                colors.append(np.concatenate([col * (not emit), col * strength]))
        elif ob.type == "LIGHT":
            lamp = ob
            if hasattr(ob, "visible_camera"):
                ob.visible_camera = False
    cam = scene.camera
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "ref.exr")
        r.image_settings.file_format = "OPEN_EXR"
        r.image_settings.color_depth = "32"
        r.filepath = path
        t0 = time.perf_counter()
        bpy.ops.render.render(write_still=True)
        seconds = time.perf_counter() - t0
        img = bpy.data.images.load(path)
        px = np.array(img.pixels[:], np.float32).reshape(size, size, 4)[::-1, :, :3]
    ld = lamp.data if lamp is not None else None
    np.savez_compressed(
        out, image=px, seconds=seconds, spp=spp, tris=np.array(tris, np.float64),
        face_rho=np.array(colors)[:, :3], face_emit=np.array(colors)[:, 3:],
        cam_matrix=np.array(cam.matrix_world), lens=cam.data.lens, sensor=cam.data.sensor_width,
        lamp_matrix=np.array(lamp.matrix_world) if lamp else np.eye(4),
        lamp_energy=ld.energy if ld else 0.0, lamp_color=np.array(ld.color) if ld else np.zeros(3),
        lamp_size=(ld.size, ld.size_y) if ld else (0, 0), blender=bpy.app.version_string,
        variant=variant)
    return out


def engine_scene(ref, width=None, height=None):
    """The reference's scene as an engine.Scene (one material per distinct colour)."""
    from engine.scene import AREA_RECTANGLE, Camera, Lights, Materials, Scene
    tris = ref["tris"]
    key = np.concatenate([ref["face_rho"], ref["face_emit"]], axis=1)
    uniq, mat = np.unique(np.round(key, 6), axis=0, return_inverse=True)
    T = tris.shape[0]
    verts = tris.reshape(-1, 3).astype(np.float32)
    triangles = np.arange(3 * T, dtype=np.int32).reshape(T, 3)
    materials = Materials.make(base_color=uniq[:, :3], emission=uniq[:, 3:],
                               roughness=np.ones(len(uniq)), specular=np.zeros(len(uniq)))
    if float(ref["lamp_energy"]) > 0:
        lights = Lights.make(["AREA"], power=[float(ref["lamp_energy"])],
                             color=[ref["lamp_color"]], matrix=[ref["lamp_matrix"]],
                             shape=[AREA_RECTANGLE], size_x=[ref["lamp_size"][0]],
                             size_y=[ref["lamp_size"][1]])
    else:
        lights = Lights.empty()
    h, w = ref["image"].shape[:2]
    cam = Camera(width=width or w, height=height or h, matrix=ref["cam_matrix"],
                 lens_mm=float(ref["lens"]), sensor_width=float(ref["sensor"]),
                 clip_start=0.01, clip_end=100.0)
    return Scene(vertices=verts, triangles=triangles, material=mat.reshape(-1).astype(np.int32),
                 materials=materials, lights=lights, camera=cam, name="cornell_ref")


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--spp", type=int, default=1024)
    ap.add_argument("--size", type=int, default=64)
    ap.add_argument("--out", default=str(OUT))
    a = ap.parse_args()
    print(make(a.spp, a.size, a.out))
