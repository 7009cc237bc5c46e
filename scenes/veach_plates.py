"""veach_plates — Veach's multiple-importance-sampling plates (thesis, 1997, fig. 9.2).

Four glossy metal plates, smooth (front) to rough (back), each tilted so that
the camera sees in it the reflection of a row of four spherical emitters of
radii 0.03, 0.1, 0.3 and 0.9 m.  The emitters are emissive UV-sphere meshes
(as converted research scenes have them, not lamp objects), each of the same
power: strength ∝ 1 / r² (1111, 100, 11.1, 1.23 for Veach's 100 at r = 0.1).
Light sampling wins on the rough plates and the small lights, BSDF sampling on
the smooth plates and the large lights; MIS must get every cell right.
A dark floor and wall behind, a dim uniform world; render settings are
Blender's defaults (the file's own Cycles settings).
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

RADII = (0.03, 0.1, 0.3, 0.9)
LIGHT_X = (-3.75, -1.25, 1.25, 3.75)
LIGHT_AT = (0.0, 1.5, 3.2)              # the row's centre (x varies)
ROUGHNESS = (0.05, 0.12, 0.25, 0.45)    # Principled metal, smooth (front) to rough (back)
CAMERA = (0.0, -11.0, 4.2)
TARGET = (0.0, -1.5, 0.9)
PLATES = ((-3.2, 0.15), (-2.2, 0.55), (-1.2, 1.0), (-0.2, 1.5))   # (y, z) centres
PLATE_W, PLATE_D = 9.0, 0.8


def _plate(center, normal):
    """A thin rectangle (W × D) centred at ``center`` with unit ``normal``; long side along x."""
    c = np.asarray(center, np.float64)
    n = np.asarray(normal, np.float64)
    u = np.array([1.0, 0.0, 0.0])
    v = np.cross(n, u)
    v /= np.linalg.norm(v)
    hw, hd = PLATE_W / 2, PLATE_D / 2
    verts = np.array([c - hw * u - hd * v, c + hw * u - hd * v, c + hw * u + hd * v, c - hw * u + hd * v])
    face = (0, 1, 2, 3) if np.dot(np.cross(verts[1] - verts[0], verts[2] - verts[0]), n) > 0 else (0, 3, 2, 1)
    return verts, [face]


def build(scene=None, width=320, height=240):
    scene = C.begin(scene, "veach_plates")
    C.set_render(scene, width, height)
    C.set_world(scene, (0.01, 0.01, 0.01), 1.0)

    fv, ff = C.grid(1, 1, 30.0, 30.0)
    C.mesh_object(scene, "floor", fv + np.array([0.0, 6.0, -0.5]), ff, [C.diffuse("floor", (0.2, 0.2, 0.2))])
    wv = np.array([[-15.0, 6.0, -0.5], [15.0, 6.0, -0.5], [15.0, 6.0, 12.0], [-15.0, 6.0, 12.0]])
    C.mesh_object(scene, "wall", wv, [(0, 3, 2, 1)], [C.diffuse("wall", (0.2, 0.2, 0.2))])

    cam = np.asarray(CAMERA)
    light_c = np.asarray(LIGHT_AT)
    for i, ((y, z), r) in enumerate(zip(PLATES, ROUGHNESS)):
        p = np.array([0.0, y, z])
        a = (cam - p) / np.linalg.norm(cam - p)
        b = (light_c - p) / np.linalg.norm(light_c - p)
        n = (a + b) / np.linalg.norm(a + b)              # mirror the camera onto the light row
        v, f = _plate(p, n)
        C.mesh_object(scene, f"plate{i}", v, f,
                      [C.principled(f"plate{i}", (0.35, 0.35, 0.35), roughness=r, metallic=1.0)])

    sv, sf = C.uv_sphere(1.0, 24, 12)
    for i, (x, r) in enumerate(zip(LIGHT_X, RADII)):
        C.mesh_object(scene, f"light{i}", sv * r, sf,
                      [C.emission(f"light{i}", (1.0, 1.0, 1.0), 100.0 * (0.1 / r) ** 2)],
                      smooth=True, location=(x, LIGHT_AT[1], LIGHT_AT[2]))

    C.camera(scene, CAMERA, TARGET, lens=38.0)
    C.suggest_illum(scene, mode="PATH", samples=64)
    return C.finish(scene)


if __name__ == "__main__":
    C.main(build, "veach_plates")
