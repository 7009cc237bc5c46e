"""spotlight — a spot whose cone falls entirely inside ONE big ground triangle.

The ground is a 20 × 20 m square of exactly two triangles split along the
diagonal y = x.  The spot (30° cone, blend 0.15) hangs at SPOT_LOCATION and aims
at SPOT_TARGET, so its whole footprint lies in the triangle below the diagonal,
more than 5 m from every edge.  No vertex is lit: Gouraud shading (light at the
vertices, colour interpolated) shows a dark ground; Phong shading (normals
interpolated, light per pixel) shows the spot.  The ground has a glossy
specular term so the Phong highlight shows too.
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

HALF = 10.0
GROUND_VERTS = np.array([(-HALF, -HALF, 0.0), (HALF, -HALF, 0.0), (HALF, HALF, 0.0),
                         (-HALF, HALF, 0.0)])
GROUND_TRIS = np.array([(0, 1, 2), (0, 2, 3)])
SPOT_LOCATION = (3.5, -5.5, 2.5)
SPOT_TARGET = (4.5, -4.5, 0.0)
SPOT_SIZE = math.radians(30.0)


def build(scene=None):
    scene = C.begin(scene, "spotlight")
    C.set_render(scene, 320, 240)
    C.set_world(scene, (0.02, 0.02, 0.02), 1.0)

    C.mesh_object(scene, "ground", GROUND_VERTS, GROUND_TRIS,
                  materials=[C.principled("ground", (0.8, 0.8, 0.8), roughness=0.3,
                                          specular=0.5)], smooth=True)
    C.light(scene, "SPOT", "spot", SPOT_LOCATION, target=SPOT_TARGET, energy=400.0,
            spot_size=SPOT_SIZE, spot_blend=0.15, shadow_soft_size=0.0)
    C.camera(scene, (0.0, -12.0, 7.0), (2.0, -2.5, 0.0), lens=30.0)
    C.suggest_illum(scene, mode="LOCAL", shading="PHONG")
    return C.finish(scene)


if __name__ == "__main__":
    C.main(build, "spotlight")
