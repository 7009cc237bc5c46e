"""large_mesh — a displaced height-field grid of 1,036,800 triangles; one sun.

720 × 720 quads (518,400 quads → 1,036,800 loop triangles) over 4 × 4 m,
z = a sum of sines; built from numpy with ``foreach_set`` (no per-vertex Python).
For BVH build / traversal cost and exporter throughput.
"""
import numpy as np

if __package__:
    from . import _common as C
else:
    import os
    import sys
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    import _common as C

N = 720  # quads per side: 2 N² = 1,036,800 triangles
SIZE = 4.0


def height(x, y):
    return (0.18 * np.sin(2.2 * x) * np.cos(1.7 * y) + 0.06 * np.sin(7.0 * x + 5.0 * y)
            + 0.02 * np.cos(23.0 * x - 17.0 * y))


def build(scene=None):
    scene = C.begin(scene, "large_mesh")
    C.set_render(scene, 320, 240)
    C.set_world(scene, (0.04, 0.05, 0.07), 1.0)
    verts, faces = C.grid(N, N, SIZE, SIZE, height)
    C.mesh_object(scene, "terrain", verts, faces,
                  [C.principled("terrain", (0.55, 0.5, 0.4), roughness=0.6)], smooth=True)
    C.light(scene, "SUN", "sun", (0.0, 0.0, 5.0), target=(0.8, 0.5, 4.3), energy=3.0, angle=0.0)
    C.camera(scene, (0.0, -4.2, 2.6), (0.0, 0.0, 0.0), lens=32.0)
    C.suggest_illum(scene, mode="LOCAL")
    return C.finish(scene)


if __name__ == "__main__":
    C.main(build, "large_mesh")
