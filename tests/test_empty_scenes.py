"""Empty and degenerate scenes (issue 23) in every mode, rendered as Cycles renders them:
no objects (the world), only lights (the world: lamps are invisible to camera rays), the
camera alone; and the image is opaque where Film > Transparent is off, as Cycles writes it
(every mode but PATH used to write alpha 0 wherever camera rays met the world)."""
import numpy as np
import pytest

from engine import Camera, Lights, Materials, RenderSettings, Scene, render
from engine.render import MODES
from engine.scene import CAMERA_PERSP

WORLD = (0.2, 0.3, 0.4)


def _empty(lights):
    cam = Camera(width=10, height=8, kind=CAMERA_PERSP,
                 matrix=np.eye(4, dtype=np.float64))
    return Scene(vertices=np.zeros((0, 3), np.float32), triangles=np.zeros((0, 3), np.int32),
                 materials=Materials.make(1), lights=lights, camera=cam,
                 world=np.array(WORLD, np.float32))


@pytest.mark.parametrize("lights", ["none", "point"])
@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("transparent", [False, True])
def test_an_empty_scene_renders_the_world(mode, lights, transparent):
    lt = Lights.empty() if lights == "none" else Lights.make(["POINT"], position=[(0, 0, -3)])
    out = render(_empty(lt), RenderSettings(mode=mode, samples=2, options={"film_transparent": transparent}))
    img = out.image
    assert img.shape == (8, 10, 4) and np.isfinite(img).all()
    np.testing.assert_allclose(img[..., :3], np.broadcast_to(WORLD, (8, 10, 3)), rtol=1e-5, atol=1e-6)
    np.testing.assert_array_equal(img[..., 3], 0.0 if transparent else 1.0)
