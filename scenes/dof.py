"""dof — a row of seven spheres receding from the camera; depth of field on.

The camera (50 mm, f/1.4, aperture radius 17.9 mm) focuses on the middle sphere
(``dof.focus_object``, 3.4 m away), so the nearest (1.7 m) and farthest (5.2 m)
spheres blur: circles of confusion of about 0.5 and 0.2 mm on the 36 mm sensor.  Checker floor.
"""
import numpy as np

if __package__:
    from . import _common as C
else:
    import os
    import sys
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    import _common as C

N_SPHERES = 7
RADIUS = 0.2
FOCUS_INDEX = N_SPHERES // 2


def sphere_centre(i):
    return (-0.3 + 0.12 * i, 0.6 * i, RADIUS)


def build(scene=None):
    scene = C.begin(scene, "dof")
    C.set_render(scene, 320, 240)
    C.set_world(scene, (0.25, 0.3, 0.4), 1.0)

    n = 16
    verts, faces = C.grid(n, n, 8.0, 8.0)
    i, j = np.meshgrid(np.arange(n), np.arange(n))
    C.mesh_object(scene, "floor", verts, faces,
                  materials=[C.diffuse("checker_light", (0.75, 0.75, 0.75)),
                             C.diffuse("checker_dark", (0.15, 0.15, 0.15))],
                  material_index=((i + j) % 2).ravel())

    sv, sf = C.uv_sphere(RADIUS, 48, 24)
    hues = [(0.8, 0.2, 0.15), (0.85, 0.55, 0.1), (0.7, 0.75, 0.1), (0.2, 0.7, 0.25),
            (0.1, 0.55, 0.75), (0.25, 0.3, 0.85), (0.6, 0.25, 0.75)]
    spheres = [C.mesh_object(scene, f"sphere_{k}", sv, sf,
                             [C.principled(f"sphere_{k}", hues[k % len(hues)], roughness=0.35)],
                             smooth=True, location=sphere_centre(k))
               for k in range(N_SPHERES)]

    C.light(scene, "SUN", "sun", (0.0, 0.0, 6.0), target=(-0.5, 0.8, 5.0), energy=3.0,
            angle=0.0)
    cam = C.camera(scene, (0.3, -1.6, 0.4), sphere_centre(FOCUS_INDEX), lens=50.0)
    cam.data.dof.use_dof = True
    cam.data.dof.aperture_fstop = 1.4
    cam.data.dof.focus_object = spheres[FOCUS_INDEX]
    C.suggest_illum(scene, mode="DISTRIBUTED", samples=64)
    return C.finish(scene)


if __name__ == "__main__":
    C.main(build, "dof")
