"""Holdout in the modes other than PATH (engine/integrators/holdout.py).

Mix(Holdout, Diffuse) at factor f (the convention of test_shader.py's PATH test):
holdout weight 1 − f.  With Film › Transparent every mode's alpha on the plane is
f (Cycles: alpha × (1 − w) where camera rays see the holdout); without it the
alpha stays 1; the colour is f times the plain Diffuse's (the holdout part is
black) either way.
"""
import numpy as np
import pytest

from engine.demo import look_at, quad
from engine.render import RenderSettings, available_modes, render
from engine.scene import Camera, Lights, Materials, Scene
from engine.shader import link, node

MODES = ["LOCAL", "WHITTED", "DISTRIBUTED", "RADIOSITY", "HYBRID", "PREVIEW"]
FAC = 0.3


def _scene(fac, n=6):
    g = {"nodes": {"h": node("HOLDOUT"), "d": node("BSDF_DIFFUSE", Color=[0.8, 0.8, 0.8, 1]),
                   "m": node("MIX_SHADER", Fac=fac, Shader=link("h", "Holdout"),
                             Shader_001=link("d", "BSDF"))},
         "output": {"Surface": link("m", "Shader")}}
    v, t = quad([-1.2, -1.2, 0], [1.2, -1.2, 0], [1.2, 1.2, 0], [-1.2, 1.2, 0])
    cam = Camera(width=n, height=n, kind=1, ortho_scale=2.0,
                 matrix=look_at([0, 0, 5], [0, 0, 0], (0, 1, 0)))
    lights = Lights.make(["POINT"], position=[[0.3, 0.2, 3.0]], color=[[1, 1, 1]], power=[200.0])
    return Scene(vertices=v, triangles=t, materials=Materials.make(1), camera=cam, lights=lights,
                 shaders=[g], world=np.full(3, 0.2, np.float32))


def _render(sc, mode, transparent):
    return render(sc, RenderSettings(mode=mode, samples=2, max_depth=2, filter="GAUSSIAN",
                                     filter_width=0.01, options={"film_transparent": transparent}))


@pytest.mark.parametrize("mode", MODES)
def test_holdout_cuts_the_alpha_in_every_mode(mode):
    if mode not in available_modes():
        pytest.skip(f"mode {mode} is not built")
    held, plain = _scene(FAC), _scene(1.0)
    out = _render(held, mode, True)
    np.testing.assert_allclose(out.image[..., 3], FAC, atol=1e-6)
    assert not any(s.startswith("Holdout") for s in out.stats["left_out"])
    opaque = _render(held, mode, False)
    np.testing.assert_allclose(opaque.image[..., 3], 1.0, atol=1e-6)
    ref = _render(plain, mode, True)
    np.testing.assert_allclose(ref.image[..., 3], 1.0, atol=1e-6)
    # the holdout part adds no colour: f times the plain Diffuse (same rays, same seed)
    assert ref.image[..., :3].min() > 0.0
    np.testing.assert_allclose(out.image[..., :3], FAC * ref.image[..., :3], rtol=1e-4, atol=1e-6)
    np.testing.assert_allclose(opaque.image[..., :3], out.image[..., :3], rtol=1e-6, atol=1e-7)


def test_a_textured_holdout_factor_is_evaluated_at_each_hit():
    """The factor is the UV's u (a varying program): alpha = u per pixel column (LOCAL)."""
    if "LOCAL" not in available_modes():
        pytest.skip("mode LOCAL is not built")
    n = 8
    sc = _scene(FAC, n)
    g = sc.shaders[0]
    g["nodes"]["tc"] = node("TEX_COORD")
    g["nodes"]["sep"] = node("SEPXYZ", Vector=link("tc", "UV"))
    g["nodes"]["m"]["inputs"]["Fac"] = link("sep", "X")
    uv = ((sc.vertices[sc.triangles][:, :, :2] + 1.2) / 2.4).astype(np.float32)
    sc = Scene(vertices=sc.vertices, triangles=sc.triangles, materials=Materials.make(1),
               camera=sc.camera, lights=sc.lights, shaders=[g], world=sc.world,
               attributes={"uv:": uv})
    out = render(sc, RenderSettings(mode="LOCAL", samples=1, filter="GAUSSIAN", filter_width=0.01,
                                    options={"film_transparent": True}))
    x = ((np.arange(n) + 0.5) / n) * 2.0 - 1.0           # x at the pixel centres
    np.testing.assert_allclose(out.image[..., 3], np.broadcast_to((x + 1.2) / 2.4, (n, n)), atol=2e-3)
