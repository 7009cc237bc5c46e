"""spheres — a mirror sphere and a glass sphere (IOR 1.5) over a checker floor.

The checker is a 12 × 12 subdivided plane whose faces alternate between two
Diffuse materials (material_index), so no texture is needed.  Mirror: Glossy
BSDF, roughness 0.  Glass: Glass BSDF, IOR 1.5, roughness 0.  Two point lights
(radius 0) and a sun (angle 0, a delta light); dim uniform world.
The Whitted scene: ideal reflection, refraction and hard shadows.
"""
import numpy as np

if __package__:
    from . import _common as C
else:
    import os
    import sys
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    import _common as C

RADIUS = 0.6
MIRROR_CENTRE = (-0.75, 0.25, RADIUS)
GLASS_CENTRE = (0.75, -0.25, RADIUS)


def build(scene=None):
    scene = C.begin(scene, "spheres")
    C.set_render(scene, 320, 240)
    C.set_world(scene, (0.05, 0.055, 0.07), 1.0)

    n = 12
    verts, faces = C.grid(n, n, 6.0, 6.0)
    i, j = np.meshgrid(np.arange(n), np.arange(n))
    checker = ((i + j) % 2).ravel()
    C.mesh_object(scene, "floor", verts, faces,
                  materials=[C.diffuse("checker_light", (0.8, 0.8, 0.8)),
                             C.diffuse("checker_dark", (0.1, 0.1, 0.1))],
                  material_index=checker)

    sv, sf = C.uv_sphere(RADIUS, 64, 32)
    C.mesh_object(scene, "mirror_sphere", sv, sf, [C.glossy("mirror", (0.9, 0.9, 0.9), 0.0)],
                  smooth=True, location=MIRROR_CENTRE)
    C.mesh_object(scene, "glass_sphere", sv, sf, [C.glass("glass", (1.0, 1.0, 1.0), 1.5, 0.0)],
                  smooth=True, location=GLASS_CENTRE)

    C.light(scene, "POINT", "point_key", (2.0, -2.5, 3.0), energy=400.0, shadow_soft_size=0.0)
    C.light(scene, "POINT", "point_fill", (-3.0, -1.0, 2.0), energy=120.0,
            color=(0.9, 0.95, 1.0), shadow_soft_size=0.0)
    C.light(scene, "SUN", "sun", (0.0, 0.0, 5.0), target=(0.6, 1.0, 0.0), energy=1.0, angle=0.0)

    C.camera(scene, (0.0, -4.6, 1.9), (0.0, 0.0, 0.45), lens=40.0)
    C.suggest_illum(scene, mode="WHITTED", max_depth=8)
    return C.finish(scene)


if __name__ == "__main__":
    C.main(build, "spheres")
