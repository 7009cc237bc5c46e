"""stiff_box — a closed 1 m box seen from inside; every surface reflects 99 %.

All six walls are Diffuse BSDF with albedo 0.99 ("stiff": the radiosity system
(I − ρF) B = E has spectral radius 0.99, so Jacobi / Gauss–Seidel need hundreds
of sweeps and a path tracer needs long paths).  The only source is a 0.1 × 0.1 m
emissive patch (radiance EMIT_RADIANCE) in the middle of the ceiling, coplanar
with it (the ceiling is four quads framing the patch).  By energy balance the
mean wall radiosity is ≈ π L a / (A (1 − ρ)) = 0.52 L for patch area a = 0.01 m²
and wall area A ≈ 6 m².  The camera sits inside, near the front wall.
"""
import numpy as np

if __package__:
    from . import _common as C
else:
    import os
    import sys
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    import _common as C

SIZE = 1.0
ALBEDO = 0.99
PATCH = 0.1
EMIT_RADIANCE = 3.0


def build(scene=None):
    scene = C.begin(scene, "stiff_box")
    C.set_render(scene, 256, 256)
    C.set_world(scene, (0.0, 0.0, 0.0), 0.0)

    h, p, top = SIZE / 2, PATCH / 2, SIZE
    wall = C.diffuse("wall_099", (ALBEDO,) * 3)
    bv, bf = C.box((SIZE, SIZE, SIZE), center=(0.0, 0.0, SIZE / 2), inward=True)
    bf = bf[[0, 2, 3, 4, 5]]  # every face but the ceiling (+z, index 1)
    C.mesh_object(scene, "box", bv, bf, [wall])

    q = C.quad  # ceiling quads, counter-clockwise seen from below (normal -z)
    ceiling = [q((-h, -h, top), (-h, h, top), (-p, h, top), (-p, -h, top)),
               q((p, -h, top), (p, h, top), (h, h, top), (h, -h, top)),
               q((-p, -h, top), (-p, -p, top), (p, -p, top), (p, -h, top)),
               q((-p, p, top), (-p, h, top), (p, h, top), (p, p, top))]
    verts = np.concatenate(ceiling)
    C.mesh_object(scene, "ceiling", verts, [tuple(range(4 * i, 4 * i + 4)) for i in range(4)],
                  [wall])
    patch = q((-p, -p, top), (-p, p, top), (p, p, top), (p, -p, top))
    C.mesh_object(scene, "emitter", patch, [(0, 1, 2, 3)],
                  [C.emission("emitter", (1.0, 1.0, 1.0), EMIT_RADIANCE)])

    C.camera(scene, (0.0, -0.45, 0.5), (0.0, 0.5, 0.5), lens=14.0)
    C.suggest_illum(scene, mode="RADIOSITY", patch_size=0.05, max_depth=64)
    return C.finish(scene)


if __name__ == "__main__":
    C.main(build, "stiff_box")
