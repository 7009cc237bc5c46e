"""soft_shadows — three floating blockers, three kinds of soft light.

Left: under a 1.0 × 0.5 m rectangle AREA light.  Middle: under a POINT light of
radius 0.5 m.  Right: the shadow of a SUN of angular diameter 10° (the sun
lights the whole plane, so every blocker also throws a faint sun shadow toward
+x/+y).  The blockers float 0.5 m above the ground so the penumbrae are wide.
"""
import math

if __package__:
    from . import _common as C
else:
    import os
    import sys
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    import _common as C

BLOCKER_X = (-2.6, 0.0, 2.6)
BLOCKER_SIZE = 0.6
BLOCKER_Z = 0.5 + BLOCKER_SIZE / 2  # 0.5 m gap under each cube


def build(scene=None):
    scene = C.begin(scene, "soft_shadows")
    C.set_render(scene, 320, 240)
    C.set_world(scene, (0.02, 0.02, 0.025), 1.0)

    gv, gf = C.grid(1, 1, 9.0, 5.0)
    C.mesh_object(scene, "ground", gv, gf, [C.diffuse("ground", (0.8, 0.8, 0.8))])
    mat = C.diffuse("blocker", (0.6, 0.6, 0.6))
    bv, bf = C.box((BLOCKER_SIZE,) * 3)
    for name, x in zip(("blocker_area", "blocker_point", "blocker_sun"), BLOCKER_X):
        C.mesh_object(scene, name, bv, bf, [mat], location=(x, 0.0, BLOCKER_Z))

    C.light(scene, "AREA", "area", (BLOCKER_X[0], 0.0, 2.5), target=(BLOCKER_X[0], 0.0, 0.0),
            energy=40.0, shape="RECTANGLE", size=1.0, size_y=0.5)
    C.light(scene, "POINT", "point_r05", (BLOCKER_X[1], 0.0, 2.5), energy=160.0,
            shadow_soft_size=0.5)
    C.light(scene, "SUN", "sun_10deg", (BLOCKER_X[2], 0.0, 4.0),
            target=(BLOCKER_X[2] + 0.35, 0.45, 3.0), energy=1.5, angle=math.radians(10.0))

    C.camera(scene, (0.0, -6.5, 4.6), (0.0, 0.0, 0.3), lens=32.0)
    C.suggest_illum(scene, mode="DISTRIBUTED", samples=64)
    return C.finish(scene)


if __name__ == "__main__":
    C.main(build, "soft_shadows")
