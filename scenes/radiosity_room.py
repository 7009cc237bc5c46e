"""radiosity_room — a closed room lit only through a window, by an area light outside.

Room 4 × 5 × 2.6 m (x ∈ [-2, 2], y ∈ [-2.5, 2.5], z ∈ [0, 2.6]); the +x wall has
a 1.6 × 1.2 m opening.  A 1.5 × 1.5 m AREA light outside, up and to the +x side,
shines in through it onto the floor; everything else is lit by diffuse
interreflection.  All surfaces Diffuse BSDF; the world is black.  Every wall's
normal faces into the room.
"""
import numpy as np

if __package__:
    from . import _common as C
else:
    import os
    import sys
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    import _common as C

X0, X1, Y0, Y1, H = -2.0, 2.0, -2.5, 2.5, 2.6
WIN_Y0, WIN_Y1, WIN_Z0, WIN_Z1 = -0.8, 0.8, 0.8, 2.0
LIGHT_LOCATION = (3.5, 0.0, 3.0)
LIGHT_TARGET = (0.5, 0.0, 0.0)   # the axis passes the window's middle (x = 2, z = 1.5)


def _walls():
    """(name, quads) of the room shell; each quad counter-clockwise seen from inside."""
    q = C.quad
    window_wall = [  # x = X1, seen from inside (looking +x): +y is to the left
        q((X1, Y1, 0), (X1, Y0, 0), (X1, Y0, WIN_Z0), (X1, Y1, WIN_Z0)),
        q((X1, Y1, WIN_Z1), (X1, Y0, WIN_Z1), (X1, Y0, H), (X1, Y1, H)),
        q((X1, Y1, WIN_Z0), (X1, WIN_Y1, WIN_Z0), (X1, WIN_Y1, WIN_Z1), (X1, Y1, WIN_Z1)),
        q((X1, WIN_Y0, WIN_Z0), (X1, Y0, WIN_Z0), (X1, Y0, WIN_Z1), (X1, WIN_Y0, WIN_Z1)),
    ]
    return [
        ("floor", [q((X0, Y0, 0), (X1, Y0, 0), (X1, Y1, 0), (X0, Y1, 0))]),
        ("ceiling", [q((X0, Y0, H), (X0, Y1, H), (X1, Y1, H), (X1, Y0, H))]),
        ("wall_back", [q((X0, Y1, 0), (X1, Y1, 0), (X1, Y1, H), (X0, Y1, H))]),
        ("wall_front", [q((X1, Y0, 0), (X0, Y0, 0), (X0, Y0, H), (X1, Y0, H))]),
        ("wall_left", [q((X0, Y0, 0), (X0, Y1, 0), (X0, Y1, H), (X0, Y0, H))]),
        ("wall_window", window_wall),
    ]


def build(scene=None):
    scene = C.begin(scene, "radiosity_room")
    C.set_render(scene, 320, 240)
    C.set_world(scene, (0.0, 0.0, 0.0), 0.0)

    mats = {"floor": C.diffuse("floor", (0.55, 0.4, 0.25)),
            "ceiling": C.diffuse("ceiling", (0.8, 0.8, 0.8)),
            "wall_left": C.diffuse("wall_blue", (0.35, 0.45, 0.7))}
    white = C.diffuse("wall_white", (0.75, 0.75, 0.72))
    for name, quads in _walls():
        verts = np.concatenate(quads)
        faces = [tuple(range(4 * i, 4 * i + 4)) for i in range(len(quads))]
        C.mesh_object(scene, name, verts, faces, [mats.get(name, white)])

    bv, bf = C.box((1.2, 0.8, 0.75), center=(0.2, 0.9, 0.375))
    C.mesh_object(scene, "table_block", bv, bf, [C.diffuse("block_red", (0.7, 0.2, 0.15))])
    bv, bf = C.box((0.6, 0.6, 1.8), center=(-1.55, 2.05, 0.9))
    C.mesh_object(scene, "cabinet", bv, bf, [C.diffuse("block_green", (0.25, 0.55, 0.3))])

    C.light(scene, "AREA", "window_light", LIGHT_LOCATION, target=LIGHT_TARGET, energy=400.0,
            shape="RECTANGLE", size=1.5, size_y=1.5)
    C.camera(scene, (-1.8, -2.3, 1.6), (1.2, 0.9, 0.9), lens=16.0)
    C.suggest_illum(scene, mode="RADIOSITY", patch_size=0.2)
    return C.finish(scene)


if __name__ == "__main__":
    C.main(build, "radiosity_room")
