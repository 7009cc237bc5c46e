"""Render the catalogue's thumbnails with Cycles: ``python scenes/_make_thumbs.py [NAME ...]``.

Cycles on the CPU, 32 samples, denoising and adaptive sampling off, fitted into
160 × 120 (4:3 scenes at 160 × 120, square ones at 120 × 120), Standard view
transform, written to scenes/thumbs/NAME.png.  Thumbnails are Cycles renders, not
illum's.  A PNG over 30 KB is re-saved with a 256-colour palette (Pillow).
"""
import os
import sys

import bpy

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import catalogue  # noqa: E402

MAX_BYTES = 30 * 1024


def render_thumb(name, out_dir=os.path.join(HERE, "thumbs")):
    scene = catalogue.build(name)
    r = scene.render
    aspect = r.resolution_x / r.resolution_y
    r.resolution_x, r.resolution_y = (160, 120) if aspect > 1.2 else (120, 120)
    r.engine = "CYCLES"
    cy = scene.cycles
    cy.device = "CPU"
    cy.samples = 32
    cy.use_denoising = False
    cy.use_adaptive_sampling = False
    cy.seed = 0
    cy.max_bounces = cy.diffuse_bounces = 64 if name == "stiff_box" else 12
    scene.view_settings.view_transform = "Standard"
    r.image_settings.file_format = "PNG"
    r.image_settings.color_mode = "RGB"
    r.image_settings.compression = 100
    path = os.path.join(out_dir, name + ".png")
    os.makedirs(out_dir, exist_ok=True)
    r.filepath = path
    bpy.ops.render.render(write_still=True)
    if os.path.getsize(path) > MAX_BYTES:
        from PIL import Image
        Image.open(path).convert("RGB").quantize(256).save(path, optimize=True)
    return path


if __name__ == "__main__":
    for name in sys.argv[1:] or list(catalogue.SCENES):
        p = render_thumb(name)
        print(name, os.path.getsize(p), "bytes")
