"""cornell_box — the Cornell box from its published measurements.

Geometry: the Cornell Program of Computer Graphics' measured data
(graphics.cornell.edu/online/box/data.html), in mm, converted to metres.
Published frame: y up, the camera at (278, 273, -800) looking along +z; seen from
it +x points LEFT (the red wall is at x ≈ 556).  Blender frame (Z up, camera
looking +Y): X = (556 - x) / 1000, Y = z / 1000, Z = y / 1000.  Mirroring x keeps
the frame right-handed (a bare y↔z swap would mirror the image, putting the red
wall on the right) and keeps the camera at X = 0.278, so the camera sits at
(0.278, -0.8, 0.273) m, lens 35 mm on a 25 mm sensor (fov 2·atan(12.5/35) = 39.3°).

Materials: Diffuse BSDF, white 0.73, red (0.63, 0.065, 0.05), green
(0.14, 0.45, 0.091).  Light: the published 130 × 105 mm luminaire as an AREA
light (rectangle) 1 mm below the ceiling, emitting down, radiance (17, 12, 4)
(the RGB value pbrt / Mitsuba scenes use), so P = 17 · π · A W with colour
(1, 12/17, 4/17).  Like every 5.0 light it is invisible to camera rays, so the
ceiling shows a dark patch where it hangs; the ``mesh_light`` variant shows the
luminaire.  See VARIANTS for the other forms.
"""
import math

import numpy as np

if __package__:
    from . import _common as C
else:
    import os
    import sys
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    import _common as C

# Published data, mm, published frame (x, y up, z away from the camera).
FLOOR = [(552.8, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 559.2), (549.6, 0.0, 559.2)]
CEILING = [(556.0, 548.8, 0.0), (556.0, 548.8, 559.2), (0.0, 548.8, 559.2), (0.0, 548.8, 0.0)]
BACK_WALL = [(549.6, 0.0, 559.2), (0.0, 0.0, 559.2), (0.0, 548.8, 559.2), (556.0, 548.8, 559.2)]
RIGHT_WALL = [(0.0, 0.0, 559.2), (0.0, 0.0, 0.0), (0.0, 548.8, 0.0), (0.0, 548.8, 559.2)]   # green
LEFT_WALL = [(552.8, 0.0, 0.0), (549.6, 0.0, 559.2), (556.0, 548.8, 559.2), (556.0, 548.8, 0.0)]  # red
LIGHT = [(343.0, 548.8, 227.0), (343.0, 548.8, 332.0), (213.0, 548.8, 332.0), (213.0, 548.8, 227.0)]
SHORT_BLOCK = [
    [(130.0, 165.0, 65.0), (82.0, 165.0, 225.0), (240.0, 165.0, 272.0), (290.0, 165.0, 114.0)],
    [(290.0, 0.0, 114.0), (290.0, 165.0, 114.0), (240.0, 165.0, 272.0), (240.0, 0.0, 272.0)],
    [(130.0, 0.0, 65.0), (130.0, 165.0, 65.0), (290.0, 165.0, 114.0), (290.0, 0.0, 114.0)],
    [(82.0, 0.0, 225.0), (82.0, 165.0, 225.0), (130.0, 165.0, 65.0), (130.0, 0.0, 65.0)],
    [(240.0, 0.0, 272.0), (240.0, 165.0, 272.0), (82.0, 165.0, 225.0), (82.0, 0.0, 225.0)],
]
TALL_BLOCK = [
    [(423.0, 330.0, 247.0), (265.0, 330.0, 296.0), (314.0, 330.0, 456.0), (472.0, 330.0, 406.0)],
    [(423.0, 0.0, 247.0), (423.0, 330.0, 247.0), (472.0, 330.0, 406.0), (472.0, 0.0, 406.0)],
    [(472.0, 0.0, 406.0), (472.0, 330.0, 406.0), (314.0, 330.0, 456.0), (314.0, 0.0, 456.0)],
    [(314.0, 0.0, 456.0), (314.0, 330.0, 456.0), (265.0, 330.0, 296.0), (265.0, 0.0, 296.0)],
    [(265.0, 0.0, 296.0), (265.0, 330.0, 296.0), (423.0, 330.0, 247.0), (423.0, 0.0, 247.0)],
]
CAMERA_PUBLISHED = (278.0, 273.0, -800.0)  # looking +z, up +y
LENS_MM, SENSOR_MM = 35.0, 25.0

WHITE = (0.73, 0.73, 0.73)
RED = (0.63, 0.065, 0.05)
GREEN = (0.14, 0.45, 0.091)
LIGHT_RADIANCE = (17.0, 12.0, 4.0)

# Variants, all diffuse-only (every surface a Diffuse BSDF):
VARIANTS = {
    "default": "AREA light (rectangle, 130 x 105 mm) 1 mm below a whole ceiling, emitting "
               "down, radiance (17, 12, 4); the published camera",
    "mesh_light": "no lamp: the luminaire is an emissive quad (radiance (17, 12, 4)) filling an "
                  "opening in the ceiling, as published; every surface is a diffuse patch "
                  "(for RADIOSITY and diffuse-only GI comparisons)",
    "white": "as default with a white light of radiance (12, 12, 12)",
    "empty": "as default without the two blocks: the bare box",
}


def to_blender(points_mm):
    """Published (x, y up, z) mm -> Blender (X, Y, Z up) metres; a rotation (det +1)."""
    p = np.asarray(points_mm, dtype=np.float64)
    return np.stack([556.0 - p[..., 0], p[..., 2], p[..., 1]], axis=-1) / 1000.0


def _quads_object(scene, name, quads_mm, material):
    quads = [to_blender(q) for q in quads_mm]
    verts = np.concatenate(quads)
    faces = [tuple(range(4 * i, 4 * i + 4)) for i in range(len(quads))]
    return C.mesh_object(scene, name, verts, faces, materials=[material])


def _ceiling_with_opening():
    """The ceiling as four quads framing the luminaire's opening (published frame, mm)."""
    x0, x1, z0, z1 = 213.0, 343.0, 227.0, 332.0
    y = 548.8
    return [
        [(556.0, y, 0.0), (556.0, y, z0), (0.0, y, z0), (0.0, y, 0.0)],
        [(556.0, y, z1), (556.0, y, 559.2), (0.0, y, 559.2), (0.0, y, z1)],
        [(556.0, y, z0), (556.0, y, z1), (x1, y, z1), (x1, y, z0)],
        [(x0, y, z0), (x0, y, z1), (0.0, y, z1), (0.0, y, z0)],
    ]


def light_area_m2():
    """Area of the published luminaire, m²."""
    return 0.130 * 0.105


def build(scene=None, variant="default"):
    """Build the Cornell box (``variant`` a key of VARIANTS) and return the scene."""
    if variant not in VARIANTS:
        raise ValueError(f"unknown cornell_box variant {variant!r}; one of {sorted(VARIANTS)}")
    scene = C.begin(scene, "cornell_box")
    C.set_render(scene, 256, 256)
    C.set_world(scene, (0.0, 0.0, 0.0), 0.0)

    white = C.diffuse("cbox_white", WHITE)
    red = C.diffuse("cbox_red", RED)
    green = C.diffuse("cbox_green", GREEN)

    _quads_object(scene, "floor", [FLOOR], white)
    ceiling = _ceiling_with_opening() if variant == "mesh_light" else [CEILING]
    _quads_object(scene, "ceiling", ceiling, white)
    _quads_object(scene, "back_wall", [BACK_WALL], white)
    _quads_object(scene, "left_wall_red", [LEFT_WALL], red)
    _quads_object(scene, "right_wall_green", [RIGHT_WALL], green)
    if variant != "empty":
        _quads_object(scene, "short_block", SHORT_BLOCK, white)
        _quads_object(scene, "tall_block", TALL_BLOCK, white)

    radiance = (12.0, 12.0, 12.0) if variant == "white" else LIGHT_RADIANCE
    peak = max(radiance)
    if variant == "mesh_light":
        # The published light polygon winds to face down (into the room), like the walls:
        # every published polygon's normal points into the box.
        _quads_object(scene, "light", [LIGHT],
                      C.emission("cbox_light", [c / peak for c in radiance], peak))
    else:
        centre = to_blender(LIGHT).mean(axis=0)
        centre[2] -= 0.001  # 1 mm below the ceiling plane
        # AREA radiance L = P / (π A)  (CYCLES.md), so P = L π A.
        lamp = C.light(scene, "AREA", "light", tuple(centre), energy=peak * math.pi * light_area_m2(),
                       color=[c / peak for c in radiance], shape="RECTANGLE",
                       size=0.130, size_y=0.105)
        lamp.rotation_euler = (0.0, 0.0, 0.0)  # local -Z is world -Z: emits down
        # Left invisible to camera rays (the 5.0 default, CYCLES.md); the mesh_light
        # variant is the one where the camera sees the luminaire.

    cam_pos = to_blender(CAMERA_PUBLISHED)
    C.camera(scene, tuple(cam_pos), tuple(cam_pos + np.array([0.0, 1.0, 0.0])),
             lens=LENS_MM, sensor=SENSOR_MM)
    C.suggest_illum(scene, mode="RADIOSITY" if variant == "mesh_light" else "PATH",
                    samples=64, max_depth=8, patch_size=0.05)
    return C.finish(scene)


if __name__ == "__main__":
    C.main(build, "cornell_box")
