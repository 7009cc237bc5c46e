"""Radiosity is view independent: solve once, display from two cameras, no re-solve
(the chapter's claim, tested with a moved camera)."""
import numpy as np

from engine.demo import box, look_at
from engine.radiosity import cache
from engine.render import RenderSettings, render
from engine.scene import Camera, Lights, Materials, Scene


def _room(cam_matrix):
    v, t = box([0, 0, 0], [1, 1, 1])
    t = t[:, [0, 2, 1]]                              # normals inward
    lm = np.eye(4)
    lm[:3, 3] = (0.5, 0.5, 0.98)
    lights = Lights.make(["AREA"], power=[20.0], matrix=[lm], size_x=[0.3], size_y=[0.3])
    mats = Materials.make(base_color=[(0.7, 0.7, 0.7), (0.7, 0.2, 0.2)])
    mat = np.zeros(len(t), np.int32)
    mat[8:10] = 1
    cam = Camera(width=24, height=24, matrix=cam_matrix, lens_mm=14, clip_start=0.01)
    return Scene(vertices=v, triangles=t, material=mat, materials=mats, lights=lights, camera=cam)


CAM_A = look_at([0.5, 0.05, 0.5], [0.5, 1, 0.5])
CAM_B = look_at([0.9, 0.1, 0.8], [0.2, 0.9, 0.3])


def test_moved_camera_reuses_the_solution_and_displays_what_a_fresh_solve_does():
    st = RenderSettings(mode="RADIOSITY", samples=1, filter="GAUSSIAN", filter_width=0.01,
                        options={"patch_size": 0.25})
    cache.clear()
    a = render(_room(CAM_A), st)
    b = render(_room(CAM_B), st)                     # moved camera: same key, no solve
    assert not a.stats["radiosity_reused"] and b.stats["radiosity_reused"]
    assert not np.array_equal(a.image, b.image)      # the view did change
    # one solution serves both views: the cache holds one entry, the same object
    assert len(cache._CACHE) == 1
    sol = next(iter(cache._CACHE.values()))
    # and the reused solution displays exactly what a fresh solve for camera B does
    cache.clear()
    fresh = render(_room(CAM_B), st)
    assert not fresh.stats["radiosity_reused"]
    np.testing.assert_array_equal(fresh.image, b.image)
    np.testing.assert_array_equal(next(iter(cache._CACHE.values())).display_B(), sol.display_B())
