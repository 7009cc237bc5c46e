"""smooth_vs_flat — the same UV sphere and torus, flat-shaded (left) and smooth (right).

Coarse meshes (UV sphere 24 × 12, torus 24 × 12) so that flat facets, Gouraud
interpolation (Mach bands, lost highlights) and Phong-interpolated normals look
clearly different.  One point light; a ground plane.
"""
import math

if __package__:
    from . import _common as C
else:
    import os
    import sys
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    import _common as C


def build(scene=None):
    scene = C.begin(scene, "smooth_vs_flat")
    C.set_render(scene, 320, 240)
    C.set_world(scene, (0.03, 0.03, 0.03), 1.0)

    gv, gf = C.grid(1, 1, 8.0, 8.0)
    C.mesh_object(scene, "ground", gv, gf, [C.diffuse("ground", (0.5, 0.5, 0.5))])

    sphere_mat = C.principled("sphere", (0.75, 0.2, 0.15), roughness=0.25)
    torus_mat = C.principled("torus", (0.15, 0.35, 0.8), roughness=0.25)
    sv, sf = C.uv_sphere(0.5, 24, 12)
    tv, tf = C.torus(0.42, 0.17, 24, 12)
    for side, x, smooth in (("flat", -0.8, False), ("smooth", 0.8, True)):
        C.mesh_object(scene, f"sphere_{side}", sv, sf, [sphere_mat], smooth=smooth,
                      location=(x, 0.7, 0.5))
        t = C.mesh_object(scene, f"torus_{side}", tv, tf, [torus_mat], smooth=smooth,
                          location=(x, -0.7, 0.45))
        t.rotation_euler = (math.radians(50.0), 0.0, 0.0)

    C.light(scene, "POINT", "point", (2.0, -3.0, 4.0), energy=800.0, shadow_soft_size=0.0)
    C.camera(scene, (0.0, -4.4, 2.6), (0.0, 0.05, 0.4), lens=38.0)
    C.suggest_illum(scene, mode="LOCAL", shading="AUTO")
    return C.finish(scene)


if __name__ == "__main__":
    C.main(build, "smooth_vs_flat")
