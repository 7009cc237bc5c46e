"""motion_blur — a cube crossing the view fast along +X; motion blur on.

Keyframes (linear): x = -1.5 m at frame 1, x = +1.5 m at frame 3: 1.5 m per frame
(three cube widths).
The scene renders frame 2 with shutter 0.5 frames (position CENTER: frames
1.75–2.25), i.e. the cube sweeps 0.75 m during the exposure.  A static sphere
behind it stays sharp.
"""

if __package__:
    from . import _common as C
else:
    import os
    import sys
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    import _common as C

X_START, X_END = -1.5, 1.5
FRAME_START, FRAME_END, FRAME_RENDER = 1, 3, 2
SHUTTER = 0.5


def build(scene=None):
    scene = C.begin(scene, "motion_blur")
    C.set_render(scene, 320, 240, FRAME_START, FRAME_END, FRAME_RENDER)
    C.set_world(scene, (0.2, 0.22, 0.25), 1.0)
    scene.render.use_motion_blur = True
    scene.render.motion_blur_shutter = SHUTTER

    gv, gf = C.grid(1, 1, 12.0, 8.0)
    C.mesh_object(scene, "ground", gv, gf, [C.diffuse("ground", (0.25, 0.25, 0.25))])
    sv, sf = C.uv_sphere(0.4, 32, 16)
    C.mesh_object(scene, "static_sphere", sv, sf, [C.principled("sphere", (0.2, 0.4, 0.8))],
                  smooth=True, location=(0.0, 1.2, 0.4))
    bv, bf = C.box((0.5, 0.5, 0.5))
    cube = C.mesh_object(scene, "moving_cube", bv, bf, [C.diffuse("cube", (0.9, 0.5, 0.1))],
                         location=(X_START, 0.0, 0.25))
    cube.keyframe_insert("location", index=0, frame=FRAME_START)
    cube.location.x = X_END
    cube.keyframe_insert("location", index=0, frame=FRAME_END)
    C.linear_keys(cube)

    C.light(scene, "SUN", "sun", (0.0, 0.0, 6.0), target=(0.4, 0.6, 5.0), energy=3.0, angle=0.0)
    C.camera(scene, (0.0, -4.5, 1.6), (0.0, 0.3, 0.35), lens=35.0)
    scene.frame_set(FRAME_RENDER)
    C.suggest_illum(scene, mode="DISTRIBUTED", samples=64)
    return C.finish(scene)


if __name__ == "__main__":
    C.main(build, "motion_blur")
