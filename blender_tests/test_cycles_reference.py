"""The Cycles reference renderer itself, checked against analytic values —
every comparison with Cycles rests on it (shared/CYCLES.md's numbers)."""
import math

import numpy as np
import pytest

bpy = pytest.importorskip("bpy", reason="needs Blender's bpy module (pip install -e '.[blender]')")

from reference.cycles import render_cycles  # noqa: E402
from engine import Camera, Lights, Materials, Scene  # noqa: E402
from engine.demo import look_at  # noqa: E402
from engine.scene import CAMERA_ORTHO  # noqa: E402


def plane_scene(lights, size=8.0, albedo=0.8, res=17, world=(0, 0, 0)):
    s = size / 2
    v = np.array([[-s, -s, 0], [s, -s, 0], [s, s, 0], [-s, s, 0]], np.float32)
    t = np.array([[0, 1, 2], [0, 2, 3]], np.int32)
    cam = Camera(width=res, height=res, kind=CAMERA_ORTHO, ortho_scale=2.0,
                 matrix=look_at([0, 0, 5], [0, 0, 0], up=(0, 1, 0)), clip_start=0.1, clip_end=100)
    return Scene(vertices=v, triangles=t, materials=Materials.make(1, kd=[[albedo] * 3], specular=[0.0]),
                 lights=lights, camera=cam, world=np.array(world, np.float32), name="plane")


def test_point_light_over_lambert_plane_gives_5066():
    lights = Lights.make(["POINT"], power=[1000.0], position=[[0, 0, 2]], radius=[0.0])
    img, _, _ = render_cycles(plane_scene(lights), samples=16, max_bounces=0)
    c = img[8, 8, :3]
    expect = 0.8 / math.pi * 1000 / (4 * math.pi * 4)      # ρ/π · P/(4π d²) = 5.066
    assert expect == pytest.approx(5.066, abs=1e-3)
    np.testing.assert_allclose(c, expect, rtol=5e-3)


def test_image_rows_are_top_first():
    # A point light above the TOP half of the frame (+Y in the camera's up) lights row 0 more.
    lights = Lights.make(["POINT"], power=[100.0], position=[[0, 0.8, 0.3]], radius=[0.0])
    img, _, _ = render_cycles(plane_scene(lights), samples=4, max_bounces=0)
    assert img[2, 8, 0] > 3 * img[14, 8, 0]


def test_sun_irradiance_and_world():
    lights = Lights.make(["SUN"], power=[3.0], angle=[0.0])   # pointing down (-Z), E = 3 W/m²
    img, _, _ = render_cycles(plane_scene(lights, world=(0.5, 0.5, 0.5)), samples=64, max_bounces=1)
    # direct sun ρ/π·E plus the uniform world reflected by a plane: ρ · L_world
    expect = 0.8 / math.pi * 3.0 + 0.8 * 0.5
    np.testing.assert_allclose(img[8, 8, :3].mean(), expect, rtol=0.03)


def test_instanced_scene_is_built_flattened():
    """An engine.Scene with instances becomes one flattened mesh for Cycles, and
    its cache key is that of the flattened scene."""
    from reference.cycles import scene_key, scene_to_bpy
    from engine import Instances
    base = plane_scene(Lights.make(["POINT"], power=[100.0], position=[[0, 0, 2]]))
    m2 = np.eye(4)
    m2[:3, 3] = (0, 0, 1)
    sc = Scene(vertices=base.vertices, triangles=base.triangles, materials=base.materials,
               lights=base.lights, camera=base.camera, name="inst",
               instances=Instances.make(object=[0, 0], matrix=[np.eye(4), np.diag([-1.0, 1, 1, 1]) @ m2]))
    bscene = scene_to_bpy(sc)
    me = [o for o in bscene.objects if o.type == "MESH"][0].data
    assert len(me.polygons) == sc.flattened().triangle_count == 4
    assert scene_key(sc) == scene_key(sc.flattened())
