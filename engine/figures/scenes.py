"""Small array-built scenes the chapter's figures and their tests share."""
import numpy as np

from ..demo import box, join_parts, look_at, quad, uv_sphere
from ..scene import Camera, Lights, Materials, Scene


def whitted_scene(width=64, height=48):
    """Whitted's (1979) picture in miniature: a mirror sphere and a glass sphere
    (ior 1.5) over a checker-less diffuse floor with a diffuse block, one point
    light and a sun, a dim uniform world.  Every kind of ray and cut occurs:
    shadow rays free and occluded, reflection, refraction, total internal
    reflection inside the glass, misses to the world, depth limits."""
    parts = []
    fv, ft = quad([-4, -4, 0], [4, -4, 0], [4, 4, 0], [-4, 4, 0])
    parts.append((fv, ft, 0, False, None))
    bv, bt = box([0.6, 0.6, 0.0], [1.3, 1.3, 0.9])
    parts.append((bv, bt, 1, False, None))
    sv, st, sn = uv_sphere([-0.7, 0.3, 0.6], 0.6, 32, 16)
    parts.append((sv, st, 2, True, sn))
    gv, gt, gn = uv_sphere([0.45, -0.7, 0.5], 0.5, 32, 16)
    parts.append((gv, gt, 3, True, gn))
    geo = join_parts(parts)
    materials = Materials.make(
        kd=[(0.7, 0.7, 0.7), (0.7, 0.3, 0.2), (0.05, 0.05, 0.05), (0.0, 0.0, 0.0)],
        ks=[(0, 0, 0), (0.3, 0.3, 0.3), (0.2, 0.2, 0.2), (0.0, 0.0, 0.0)],
        ka=[(0.7, 0.7, 0.7), (0.7, 0.3, 0.2), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)],
        n=[1, 40, 200, 1],
        mirror=[(0, 0, 0), (0, 0, 0), (0.9, 0.9, 0.9), (0.04, 0.04, 0.04)],
        transmittance=[(0, 0, 0), (0, 0, 0), (0, 0, 0), (0.95, 0.95, 0.95)],
        ior=[1.5, 1.5, 1.5, 1.5], roughness=[1.0, 0.5, 0.0, 0.0],
        names=["floor", "block", "mirror", "glass"])
    sun = np.eye(4)
    d = np.array([0.3, -0.4, 0.87])
    d /= np.linalg.norm(d)
    x = np.cross([0, 1.0, 0], d)
    x /= np.linalg.norm(x)
    sun[:3, 0], sun[:3, 1], sun[:3, 2] = x, np.cross(d, x), d
    lights = Lights.make(["POINT", "SUN"], power=[400.0, 1.0], position=None,
                         matrix=[np.eye(4), sun], names=["lamp", "sun"])
    lights.matrix[0, :3, 3] = (-1.5, -1.5, 3.0)
    cam = Camera(width=width, height=height, matrix=look_at([0.2, -4.2, 2.0], [0.0, 0.0, 0.5]),
                 lens_mm=35.0, clip_start=0.05, clip_end=100.0)
    return Scene(**geo, object_names=["floor", "block", "mirror_ball", "glass_ball"],
                 materials=materials, lights=lights, camera=cam,
                 world=np.array([0.05, 0.06, 0.08], np.float32), name="whitted")
