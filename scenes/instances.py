"""instances — 10,000 instances of one small cube (vertex instancing); one sun.

A point-only mesh of 100 × 100 vertices (``instancer``, instance_type 'VERTS')
parents a 12-triangle cube; the depsgraph yields 10,000 entries in
``object_instances`` with ``is_instance`` True, all sharing one mesh datablock
(the parented original itself is not rendered).  Heights follow a wave so the
field is not flat.  For instance export and two-level BVH work.
"""
import numpy as np

if __package__:
    from . import _common as C
else:
    import os
    import sys
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    import _common as C

N = 100          # instances per side
SPACING = 0.06   # m between instance centres
CUBE = 0.035     # cube edge, m


def build(scene=None):
    scene = C.begin(scene, "instances")
    C.set_render(scene, 320, 240)
    C.set_world(scene, (0.05, 0.06, 0.08), 1.0)

    gv, gf = C.grid(1, 1, 10.0, 10.0)
    C.mesh_object(scene, "ground", gv, gf, [C.diffuse("ground", (0.5, 0.5, 0.5))])

    c = (np.arange(N) - (N - 1) / 2) * SPACING
    X, Y = np.meshgrid(c, c)
    Z = CUBE / 2 + 0.12 * (1.0 + np.sin(3.0 * X) * np.cos(2.5 * Y))
    instancer = C.vertex_instancer(scene, "instancer", np.stack([X, Y, Z], -1).reshape(-1, 3))

    bv, bf = C.box((CUBE, CUBE, CUBE))
    cube = C.mesh_object(scene, "cube", bv, bf, [C.principled("cube", (0.8, 0.45, 0.15),
                                                              roughness=0.4)])
    cube.parent = instancer

    C.light(scene, "SUN", "sun", (0.0, 0.0, 5.0), target=(0.5, 0.7, 4.2), energy=3.0, angle=0.0)
    C.camera(scene, (0.0, -5.2, 3.6), (0.0, 0.0, 0.0), lens=45.0)
    C.suggest_illum(scene, mode="LOCAL")
    return C.finish(scene)


if __name__ == "__main__":
    C.main(build, "instances")
