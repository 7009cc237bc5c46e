"""Inlined and called helpers render the same image (engine/_jit.py).

The suite compiles with called helpers (``ILLUM_NUMBA_INLINE=never``, set in
conftest.py: 3-5x less cold compile); the product's default under numba >= 0.57
IR-inlines them.  Both are the same sources, so the images must agree to
rounding: here one scene — a node material with an image texture, a checker, a
noise-driven Mix of diffuse and glossy, a transparent sheet, a point light and a
world — renders in a subprocess with ``ILLUM_NUMBA_INLINE=always`` and in this
process (whatever the suite runs with), with the same seed.  PATH runs by
default (the production mode, and the kernel that IR-inlines the most); the
other modes are marked slow (each is a cold compile of its inlined kernels,
minutes on 2 cores).
"""
import json
import os
import subprocess
import sys

import numpy as np
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

SCENE = r'''
import numpy as np
from engine.demo import look_at, quad
from engine.scene import LIGHT_POINT, Camera, Lights, Materials, Scene
from engine.shader import link, node
from engine.shader.texture import image_from_array


def scene():
    fv, ft = quad([-3, -3, 0], [3, -3, 0], [3, 3, 0], [-3, 3, 0])
    sv, st = quad([-1, -1, 0.7], [1, -1, 0.7], [1, 1, 0.7], [-1, 1, 0.7])
    verts = np.concatenate([fv, sv])
    tris = np.concatenate([ft, st + 4])
    uv = ((verts[tris][:, :, :2] + 3) / 6).astype(np.float32)
    y, x = np.mgrid[0:16, 0:16]
    img = np.dstack([(x / 15.0), (y / 15.0), ((x + y) % 2) * 0.5 + 0.25, np.ones((16, 16))]).astype(np.float32)
    floor = {"nodes": {
        "uv": node("UVMAP"),
        "im": node("TEX_IMAGE", Vector=link("uv", "UV"), params={"image": 0, "interpolation": "Linear"}),
        "ch": node("TEX_CHECKER", Vector=link("uv", "UV"), Scale=6.0,
                   Color1=[0.9, 0.9, 0.9, 1], Color2=[0.3, 0.3, 0.3, 1]),
        "mx": node("MIX", params={"data_type": "RGBA", "blend_type": "MULTIPLY"},
                   Factor_Float=1.0, A_Color=link("im", "Color"), B_Color=link("ch", "Color")),
        "no": node("TEX_NOISE", Vector=link("uv", "UV"), Scale=3.0),
        "d": node("BSDF_DIFFUSE", Color=link("mx", "Result_Color")),
        "g": node("BSDF_GLOSSY", Color=[0.8, 0.7, 0.6, 1], Roughness=0.3),
        "m": node("MIX_SHADER", Fac=link("no", "Fac"), Shader=link("d", "BSDF"),
                  Shader_001=link("g", "BSDF")),
    }, "output": {"Surface": link("m", "Shader")}}
    sheet = {"nodes": {"t": node("BSDF_TRANSPARENT", Color=[0.6, 0.9, 0.5, 1])},
             "output": {"Surface": link("t", "BSDF")}}
    m = np.eye(4)
    m[:3, 3] = (0.5, -0.5, 2.0)
    lights = Lights.make(kind=[LIGHT_POINT], color=[(1, 1, 1)], power=[300.0], matrix=[m])
    cam = Camera(width=24, height=18, matrix=look_at([0, -4, 4], [0, 0, 0], (0, 0, 1)))
    return Scene(vertices=verts, triangles=tris, materials=Materials.make(2), lights=lights,
                 camera=cam, material=np.array([0, 0, 1, 1], np.int32), shaders=[floor, sheet],
                 images=[image_from_array("grad", img)], attributes={"uv:": uv},
                 world=np.array([0.1, 0.12, 0.15], np.float32))
'''

CHILD = r'''
import json, os, sys
sys.path.insert(0, {root!r})
import numpy as np
from engine._jit import INLINE
from engine.render import RenderSettings, render
exec({scene!r})
out = render(scene(), RenderSettings(**json.loads({settings!r})))
np.save({path!r}, out.image)
print("INLINE", INLINE)
'''

SETTINGS = {
    "PATH": dict(mode="PATH", samples=8, max_depth=4, seed=3),
    "PREVIEW": dict(mode="PREVIEW", samples=2, seed=3),
    "LOCAL": dict(mode="LOCAL", samples=2, seed=3, shading="PHONG"),
    "WHITTED": dict(mode="WHITTED", samples=4, max_depth=3, seed=3),
    "DISTRIBUTED": dict(mode="DISTRIBUTED", samples=4, max_depth=3, seed=3),
    "RADIOSITY": dict(mode="RADIOSITY", samples=2, seed=3),
    "HYBRID": dict(mode="HYBRID", samples=4, max_depth=3, seed=3),
}


@pytest.mark.parametrize("mode", [m if m == "PATH" else pytest.param(m, marks=pytest.mark.slow)
                                  for m in SETTINGS])
def test_inlined_and_called_helpers_render_the_same_image(mode, tmp_path):
    from engine.render import RenderSettings, render
    ns = {}
    exec(SCENE, ns)
    settings = SETTINGS[mode]
    here = render(ns["scene"](), RenderSettings(**settings)).image
    path = str(tmp_path / "always.npy")
    env = dict(os.environ, ILLUM_NUMBA_INLINE="always")
    env.pop("NUMBA_CACHE_DIR", None)          # engine/_cache.py: the inlined kernels' own cache
    p = subprocess.run([sys.executable, "-c", CHILD.format(root=ROOT, scene=SCENE, path=path,
                                                            settings=json.dumps(settings))],
                       capture_output=True, text=True, env=env, timeout=1800)
    assert p.returncode == 0, p.stderr[-3000:]
    assert "INLINE always" in p.stdout
    there = np.load(path)
    assert here.shape == there.shape
    assert np.isfinite(here).all() and here[..., :3].max() > 1e-3
    np.testing.assert_allclose(here, there, rtol=1e-5, atol=1e-6)
