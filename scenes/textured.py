"""textured — image textures, a normal map, an EXR, a colour attribute, car paint, alpha leaves.

A scene made the way users make textured scenes, every asset generated here
(nothing is committed; the images are written to a temporary folder, loaded
with ``bpy.data.images.load`` and packed into the file, so a saved .blend
renders after reopening with no folder beside it):

* floor: a 12 × 12 m quad, UV map 0..3 (REPEAT: 0.5 m checks), a 256² checker PNG (Pillow,
  sRGB) through Image Texture + UV Map into a Principled Base Color;
* normal-map tile: an upright 1.4 m panel turned 25° and leaning back 10°, a
  tangent-space normal map PNG (Non-Color, computed from a height field of 4 × 4
  round bumps with numpy) through a Normal Map node into a Principled Normal,
  raked by a point light from its side;
* sign: a 2.2 × 0.4 m emissive strip standing at the back whose Emission colour is a
  float EXR (OpenEXR; Blender's own EXR writer where that package is
  absent, as in Blender 3.4's Python): an HDR hue gradient, 0.1 to 3.6 W/(m² sr);
* colour cube: a 0.7 m box whose point-domain FLOAT_COLOR attribute ``Col``
  (``color_attributes``, ``foreach_set``) is its corner's position in the unit
  cube, through a Color Attribute node into a Diffuse BSDF;
* car-paint blob: a smooth bean-shaped sphere, Mix Shader(Diffuse deep red,
  Glossy roughness 0.1) with the factor from Layer Weight's Fresnel (blend 0.3);
* leaves: one mesh of five 0.95 m quads, an RGBA PNG leaf silhouette whose alpha
  is the Mix Shader factor between a Transparent BSDF and a Principled BSDF
  (base colour from the same image): alpha-cut shadows on the floor from the sun.

A sun (angle 0) and a point light (radius 0): delta lights, hard shadows; dim
uniform world; 160 × 120; render settings otherwise Blender's defaults.
"""
import math
import os
import shutil
import tempfile

import bpy
import numpy as np

if __package__:
    from . import _common as C
else:
    import sys
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    import _common as C

CHECKER_SIZE, CHECKS = 256, 8          # pixels, checks per side (the UV map repeats it 3 times)
NORMAL_SIZE, BUMPS = 256, 4
LEAF_SIZE = 128
EXR_W, EXR_H = 128, 16
UV_NAME, COLOR_NAME = "UVMap", "Col"
LEAF_QUADS = (  # (centre, (rx, ry, rz) degrees) of each 0.95 m leaf quad
    ((-2.25, -2.4, 0.95), (18.0, -10.0, 30.0)),
    ((-1.70, -2.85, 1.15), (-12.0, 14.0, -20.0)),
    ((-1.25, -2.35, 1.00), (25.0, 5.0, 75.0)),
    ((-1.95, -1.9, 1.25), (-8.0, -22.0, 140.0)),
    ((-1.35, -1.75, 0.85), (10.0, 18.0, 200.0)),
)
LEAF_SIZE_M = 0.95


# --------------------------------------------------------------------------- image data

def checker_pixels():
    """(H, W, 3) uint8 sRGB checker, rows top-down as in the file."""
    k = (np.arange(CHECKER_SIZE) * CHECKS // CHECKER_SIZE)
    odd = (k[:, None] + k[None, :]) % 2 == 1
    light, dark = np.array([225, 218, 200], np.uint8), np.array([46, 52, 70], np.uint8)
    return np.where(odd[..., None], dark, light).astype(np.uint8)


def height_field(n=NORMAL_SIZE, bumps=BUMPS):
    """h(u, v) on an n × n grid of texel centres (row 0 is v ≈ 0): cos² bumps, one per cell."""
    t = (np.arange(n) + 0.5) / n
    cell = (t * bumps) % 1.0 - 0.5                       # -0.5..0.5 inside each cell
    d = np.hypot(cell[None, :], cell[:, None]) / 0.42    # [v, u]
    return np.where(d < 1.0, np.cos(0.5 * np.pi * np.minimum(d, 1.0)) ** 2, 0.0)


def normal_map_pixels(strength=0.08):
    """(H, W, 3) uint8 tangent-space normal map of ``height_field`` (rows top-down).

    n = normalize(−∂h/∂u, −∂h/∂v, 1/s) in (tangent, bitangent, normal) = (+u, +v, N),
    encoded (n + 1) / 2 as OpenGL-style normal maps (Blender's convention).
    """
    h = height_field()
    n = h.shape[0]
    dh_dv, dh_du = np.gradient(h, 1.0 / n)               # axis 0 is v, axis 1 is u
    nrm = np.stack([-dh_du * strength, -dh_dv * strength, np.ones_like(h)], axis=-1)
    nrm /= np.linalg.norm(nrm, axis=-1, keepdims=True)
    px = np.round((nrm * 0.5 + 0.5) * 255.0).astype(np.uint8)
    return px[::-1].copy()                               # file rows top-down (v = 1 first)


def leaf_pixels(n=LEAF_SIZE, ss=4):
    """(H, W, 4) uint8 RGBA leaf: straight alpha (4 × 4 supersampled edge), green everywhere
    (no dark fringe where alpha is fractional), a light midrib and side veins."""
    t = (np.arange(n * ss) + 0.5) / (n * ss)
    u, v = t[None, :], t[:, None]                        # v up (row 0 = v ≈ 0 here)
    s = np.clip((v - 0.08) / 0.86, 0.0, 1.0)             # 0 at the stem end, 1 at the tip
    half = 0.36 * np.sin(np.pi * s) ** 0.75 * (1.0 - 0.25 * s)
    blade = (np.abs(u - 0.5) < half) & (v > 0.08) & (v < 0.94)
    stem = (np.abs(u - 0.5) < 0.018) & (v > 0.0) & (v <= 0.1)
    inside = (blade | stem).astype(np.float64)
    alpha = inside.reshape(n, ss, n, ss).mean(axis=(1, 3))
    uc, vc = (np.arange(n) + 0.5)[None, :] / n, (np.arange(n) + 0.5)[:, None] / n
    mid = np.broadcast_to(np.abs(uc - 0.5) < 0.012, (n, n))
    side = (np.abs(((vc - 0.9 * np.abs(uc - 0.5)) * 9.0) % 1.0 - 0.5) < 0.07) & (np.abs(uc - 0.5) > 0.02)
    rgb = np.empty((n, n, 3))
    rgb[:] = (62, 128, 38)
    rgb[side] = (84, 150, 52)
    rgb[mid] = (150, 190, 90)
    px = np.concatenate([rgb, alpha[..., None] * 255.0], axis=-1)
    return np.round(px[::-1]).astype(np.uint8)           # file rows top-down


def gradient_exr_pixels():
    """(H, W, 3) float32 linear HDR gradient, rows top-down: hue along u (red → blue),
    brightness 0.1 → 3 exponentially along u and ±20 % along v."""
    u = (np.arange(EXR_W) + 0.5) / EXR_W
    v = (np.arange(EXR_H) + 0.5) / EXR_H
    hue = 4.0 * u[None, :]                               # red → yellow → green → cyan → blue
    rgb = np.stack([np.clip(np.abs(hue - 3.0) - 1.0, 0, 1), np.clip(2.0 - np.abs(hue - 2.0), 0, 1),
                    np.clip(2.0 - np.abs(hue - 4.0), 0, 1)], axis=-1)
    level = 0.1 * 30.0 ** u[None, :] * (0.8 + 0.4 * v[:, None])
    px = rgb * level[..., None] + 0.02
    return px[::-1].astype(np.float32)


# --------------------------------------------------------------------------- image files

def _write_png_with_blender(path, px):
    """Save (H, W, C) uint8 top-down pixels with Blender's PNG writer (a Python
    without Pillow); byte images round-trip exactly."""
    h, w, c = px.shape
    img = bpy.data.images.new("_illum_tmp", w, h, alpha=(c == 4))
    rgba = np.ones((h, w, 4), np.float32)
    rgba[..., :c] = px / 255.0
    img.pixels.foreach_set(np.ascontiguousarray(rgba[::-1]).ravel())
    img.filepath_raw = path
    img.file_format = "PNG"
    img.save()
    bpy.data.images.remove(img)


def write_png(path, px):
    try:
        from PIL import Image
    except ImportError:
        return _write_png_with_blender(path, px)
    Image.fromarray(px, "RGBA" if px.shape[2] == 4 else "RGB").save(path)


def _write_exr_with_blender(path, px):
    """Blender's own EXR writer (Pythons without the OpenEXR package: Blender
    3.4's): a float image saved raw with Image.save (no view transform)."""
    h, w, c = px.shape
    img = bpy.data.images.new("_exr_tmp", w, h, alpha=True, float_buffer=True)
    img.colorspace_settings.name = "Linear" if bpy.app.version < (4, 0, 0) else "Linear Rec.709"
    rgba = np.ones((h, w, 4), np.float32)
    rgba[..., :c] = px[::-1]                  # Blender's rows are bottom-up
    img.pixels.foreach_set(rgba.ravel())
    img.filepath_raw = path
    img.file_format = "OPEN_EXR"
    img.save()
    bpy.data.images.remove(img)


def write_exr(path, px):
    try:
        import OpenEXR
    except ImportError:
        return _write_exr_with_blender(path, px)
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    with OpenEXR.File(header, {"RGB": np.ascontiguousarray(px, np.float32)}) as f:
        f.write(path)


def packed_image(folder, filename, px, colorspace=None):
    """Write ``px`` to folder/filename, load it as a user would and pack it into the file."""
    path = os.path.join(folder, filename)
    (write_exr if filename.endswith(".exr") else write_png)(path, px)
    img = bpy.data.images.load(path, check_existing=False)
    img.name = filename
    if colorspace is not None:
        img.colorspace_settings.name = colorspace
    img.pack()
    img.filepath_raw = "//textures/" + filename   # where Blender's "Unpack" would write it
    return img


# --------------------------------------------------------------------------- meshes

def set_uvs(obj, uv):
    """A UV map ``UVMap`` from (loops, 2) values in loop order."""
    me = obj.data
    layer = me.uv_layers.new(name=UV_NAME)
    layer.data.foreach_set("uv", np.ascontiguousarray(uv, np.float32).ravel())
    return obj


def blob_mesh(radius=0.6):
    """A bean-shaped smooth sphere: a UV sphere stretched along x with a dent on top."""
    verts, faces = C.uv_sphere(radius, 48, 24)
    x, y, z = verts.T / radius
    r = 1.0 + 0.12 * (x * x - y * y) - 0.10 * np.exp(-((x - 0.2) ** 2 + y * y) * 3.0) * (z > 0)
    v = verts * r[:, None] * np.array([1.3, 0.9, 0.85])
    return v, faces


# --------------------------------------------------------------------------- materials

def checker_floor_material(img):
    mat, nt, out = C._material("checker_floor", (0.5, 0.5, 0.5))
    uv = nt.nodes.new("ShaderNodeUVMap")
    uv.uv_map = UV_NAME
    tex = nt.nodes.new("ShaderNodeTexImage")
    tex.image = img
    bsdf = nt.nodes.new("ShaderNodeBsdfPrincipled")
    bsdf.inputs["Roughness"].default_value = 0.6
    nt.links.new(uv.outputs["UV"], tex.inputs["Vector"])
    nt.links.new(tex.outputs["Color"], bsdf.inputs["Base Color"])
    nt.links.new(bsdf.outputs[0], out.inputs["Surface"])
    return mat


def normal_map_material(img):
    mat, nt, out = C._material("normal_tile", (0.7, 0.7, 0.72))
    tex = nt.nodes.new("ShaderNodeTexImage")
    tex.image = img
    nmap = nt.nodes.new("ShaderNodeNormalMap")
    nmap.space, nmap.uv_map = "TANGENT", UV_NAME
    bsdf = nt.nodes.new("ShaderNodeBsdfPrincipled")
    bsdf.inputs["Base Color"].default_value = (0.45, 0.45, 0.5, 1.0)
    bsdf.inputs["Roughness"].default_value = 0.35
    nt.links.new(tex.outputs["Color"], nmap.inputs["Color"])
    nt.links.new(nmap.outputs["Normal"], bsdf.inputs["Normal"])
    nt.links.new(bsdf.outputs[0], out.inputs["Surface"])
    return mat


def exr_sign_material(img):
    mat, nt, out = C._material("exr_sign", (1.0, 0.5, 0.2))
    tex = nt.nodes.new("ShaderNodeTexImage")
    tex.image = img
    em = nt.nodes.new("ShaderNodeEmission")
    em.inputs["Strength"].default_value = 1.0
    nt.links.new(tex.outputs["Color"], em.inputs["Color"])
    nt.links.new(em.outputs[0], out.inputs["Surface"])
    return mat


def color_attribute_material():
    mat, nt, out = C._material("color_attribute", (0.5, 0.5, 0.5))
    col = nt.nodes.new("ShaderNodeVertexColor")
    col.layer_name = COLOR_NAME
    bsdf = nt.nodes.new("ShaderNodeBsdfDiffuse")
    nt.links.new(col.outputs["Color"], bsdf.inputs["Color"])
    nt.links.new(bsdf.outputs[0], out.inputs["Surface"])
    return mat


def car_paint_material():
    mat, nt, out = C._material("car_paint", (0.5, 0.02, 0.03))
    base = nt.nodes.new("ShaderNodeBsdfDiffuse")
    base.inputs["Color"].default_value = (0.5, 0.02, 0.03, 1.0)
    coat = nt.nodes.new("ShaderNodeBsdfGlossy")
    coat.inputs["Color"].default_value = (1.0, 1.0, 1.0, 1.0)
    coat.inputs["Roughness"].default_value = 0.1
    try:
        coat.distribution = "GGX"
    except TypeError:
        pass
    lw = nt.nodes.new("ShaderNodeLayerWeight")
    lw.inputs["Blend"].default_value = 0.3
    mix = nt.nodes.new("ShaderNodeMixShader")
    nt.links.new(lw.outputs["Fresnel"], mix.inputs[0])
    nt.links.new(base.outputs[0], mix.inputs[1])
    nt.links.new(coat.outputs[0], mix.inputs[2])
    nt.links.new(mix.outputs[0], out.inputs["Surface"])
    return mat


def leaf_material(img):
    mat, nt, out = C._material("leaf", (0.1, 0.3, 0.05))
    tex = nt.nodes.new("ShaderNodeTexImage")
    tex.image = img
    clear = nt.nodes.new("ShaderNodeBsdfTransparent")
    bsdf = nt.nodes.new("ShaderNodeBsdfPrincipled")
    bsdf.inputs["Roughness"].default_value = 0.5
    mix = nt.nodes.new("ShaderNodeMixShader")
    nt.links.new(tex.outputs["Color"], bsdf.inputs["Base Color"])
    nt.links.new(tex.outputs["Alpha"], mix.inputs[0])
    nt.links.new(clear.outputs[0], mix.inputs[1])
    nt.links.new(bsdf.outputs[0], mix.inputs[2])
    nt.links.new(mix.outputs[0], out.inputs["Surface"])
    return mat


# --------------------------------------------------------------------------- scene

def _leaf_quads():
    from mathutils import Euler, Vector
    h = LEAF_SIZE_M / 2
    corners = [Vector((-h, -h, 0.0)), Vector((h, -h, 0.0)), Vector((h, h, 0.0)), Vector((-h, h, 0.0))]
    verts = []
    for centre, rot in LEAF_QUADS:
        m = Euler([math.radians(a) for a in rot]).to_matrix()
        verts += [tuple(Vector(centre) + m @ c) for c in corners]
    faces = np.arange(4 * len(LEAF_QUADS)).reshape(-1, 4)
    uv = np.tile([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]], (len(LEAF_QUADS), 1))
    return np.array(verts), faces, uv


def build(scene=None):
    scene = C.begin(scene, "textured")
    C.set_render(scene, 160, 120)
    C.set_world(scene, (0.04, 0.045, 0.06), 1.0)

    folder = tempfile.mkdtemp(prefix="illum_textured_")
    try:
        checker = packed_image(folder, "checker.png", checker_pixels())
        normal = packed_image(folder, "bumps_normal.png", normal_map_pixels(), "Non-Color")
        leaf = packed_image(folder, "leaf.png", leaf_pixels())
        gradient = packed_image(folder, "gradient.exr", gradient_exr_pixels())
    finally:
        shutil.rmtree(folder, ignore_errors=True)

    quad_uv = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])

    fv, ff = C.grid(1, 1, 12.0, 12.0)
    floor = C.mesh_object(scene, "floor", fv, ff, [checker_floor_material(checker)])
    set_uvs(floor, quad_uv * 3.0)

    tv = C.quad((-0.7, 0.0, 0.0), (0.7, 0.0, 0.0), (0.7, 0.0, 1.4), (-0.7, 0.0, 1.4))
    tile = C.mesh_object(scene, "normal_tile", tv, np.array([[0, 1, 2, 3]]),
                         [normal_map_material(normal)], location=(1.5, 1.0, 0.02))
    tile.rotation_euler = (math.radians(-10.0), 0.0, math.radians(25.0))
    set_uvs(tile, quad_uv)

    sv = C.quad((-1.1, 0.0, 0.0), (1.1, 0.0, 0.0), (1.1, 0.0, 0.4), (-1.1, 0.0, 0.4))
    sign = C.mesh_object(scene, "exr_sign", sv, np.array([[0, 1, 2, 3]]),
                         [exr_sign_material(gradient)], location=(-0.05, 3.0, 0.0))
    set_uvs(sign, quad_uv)

    bv, bf = C.box((0.7, 0.7, 0.7), center=(0.0, 0.0, 0.35))
    cube = C.mesh_object(scene, "color_cube", bv, bf, [color_attribute_material()],
                         location=(0.25, -0.9, 0.0))
    cube.rotation_euler = (0.0, 0.0, math.radians(30.0))
    attr = cube.data.color_attributes.new(COLOR_NAME, "FLOAT_COLOR", "POINT")
    rgba = np.concatenate([(bv - bv.min(axis=0)) / 0.7, np.ones((8, 1))], axis=1)
    attr.data.foreach_set("color", rgba.astype(np.float32).ravel())

    blob_v, blob_f = blob_mesh()
    C.mesh_object(scene, "car_paint_blob", blob_v, blob_f, [car_paint_material()], smooth=True,
                  location=(-1.6, 1.3, 0.55))

    lv, lf, luv = _leaf_quads()
    leaves = C.mesh_object(scene, "leaves", lv, lf, [leaf_material(leaf)])
    set_uvs(leaves, luv)

    C.light(scene, "SUN", "sun", (0.0, 0.0, 5.0), target=(0.25, 0.45, -1.0 + 5.0), energy=3.0,
            angle=0.0)
    C.light(scene, "POINT", "point_side", (3.4, -0.4, 1.3), energy=250.0, color=(1.0, 0.95, 0.9),
            shadow_soft_size=0.0)

    C.camera(scene, (0.3, -6.6, 3.6), (-0.1, 0.6, 0.0), lens=32.0)
    C.suggest_illum(scene, mode="PATH")
    return C.finish(scene)


if __name__ == "__main__":
    C.main(build, "textured")
