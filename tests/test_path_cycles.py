"""PATH against Cycles, by statistics: one tiny scene per light type.

Each case is a diffuse plane (albedo 0.8) with a diffuse cube, lit by one
emitter (point, soft point, spot, sun with angle, area rectangle, area disk,
emissive mesh, world), 24x24 px, Gaussian 0.01 px filter (pixel centres; the
camera is placed off any symmetry, and silhouette pixels are left out: their
coverage hinges on sub-ulp edge positions),
max bounces 1 (direct light + one diffuse bounce).  The Cycles reference
(``tests/make_cycles_refs.py``, cached in tests/data/cycles/NAME.npz) is the
mean of 4 seeds with its per-pixel variance of the mean; illum renders the
same numbers (camera and light matrices are read back from bpy).  4x4-pixel
block means are compared with Z = Δ / sqrt(var_illum + var_cycles): every
|Z| < 4.5 and mean Z² < 2.5 (it is ~1 when both estimate the same image).
"""
import math
import pathlib

import numpy as np
import pytest

from engine.render import RenderSettings, render
from engine.scene import Camera, Lights, Materials, Scene

DATA = pathlib.Path(__file__).parent / "data" / "cycles"
SIZE = 24
BLOCK = 4
MAX_BOUNCES = 1
FILTER = ("GAUSSIAN", 0.01)

PLANE = np.array([[-5, -5, 0], [5, -5, 0], [5, 5, 0], [-5, 5, 0]], np.float64)
CUBE_LO, CUBE_HI = np.array([-0.5, -0.5, 0.0]), np.array([0.5, 0.5, 1.0])
EMITTER = np.array([[-0.5, -0.5, 2.5], [-0.5, 0.5, 2.5], [0.5, 0.5, 2.5], [0.5, -0.5, 2.5]])

# name -> light (kind, location, target, energy, props) or special emitters
CASES = {
    "point": dict(light=("POINT", (1.5, -1.5, 3.0), None, 800.0, dict(shadow_soft_size=0.0))),
    "point_soft": dict(light=("POINT", (1.5, -1.5, 2.0), None, 800.0,
                              dict(shadow_soft_size=0.4, use_soft_falloff=True))),
    "spot": dict(light=("SPOT", (1.0, -2.0, 3.0), (0.0, 0.0, 0.0), 1500.0,
                        dict(shadow_soft_size=0.0, spot_size=math.radians(40), spot_blend=0.3))),
    "sun": dict(light=("SUN", (0.0, 0.0, 5.0), (1.0, 0.6, 0.0), 3.0, dict(angle=math.radians(8)))),
    "area_rect": dict(light=("AREA", (0.6, -0.8, 2.5), (0.3, 0.0, 0.0), 300.0,
                             dict(shape="RECTANGLE", size=1.2, size_y=0.6))),
    "area_disk": dict(light=("AREA", (-0.6, -0.8, 2.2), (0.0, 0.0, 0.0), 300.0,
                             dict(shape="DISK", size=1.0))),
    "mesh": dict(emission=8.0),
    "world": dict(world=0.6),
}
CAM_EYE, CAM_TARGET = (0.137, -6.0, 4.031), (0.05, 0.0, 0.43)


def cube_geometry():
    from engine.demo import box
    return box(CUBE_LO, CUBE_HI)


def engine_scene(name, ref):
    """The engine.Scene of case ``name`` with the matrices stored in ``ref``."""
    case = CASES[name]
    bv, bt = cube_geometry()
    verts = [PLANE, bv]
    tris = [np.array([[0, 1, 2], [0, 2, 3]]), bt + 4]
    mat = [np.zeros(2), np.zeros(12)]
    mats = dict(base_color=[(0.8, 0.8, 0.8)], specular=[0.0], emission=[(0, 0, 0)])
    if "emission" in case:
        verts.append(EMITTER)
        tris.append(np.array([[0, 1, 2], [0, 2, 3]]) + 12)
        mat.append(np.ones(2))
        mats = dict(base_color=[(0.8,) * 3, (0, 0, 0)], specular=[0.0, 0.0],
                    emission=[(0, 0, 0), (case["emission"],) * 3])
    if "light" in case:
        kind, _, _, energy, props = case["light"]
        kw = dict(power=[energy], matrix=[ref["light_matrix"]])
        if kind in ("POINT", "SPOT"):
            kw["radius"] = [props.get("shadow_soft_size", 0.0)]
            kw["soft_falloff"] = [props.get("use_soft_falloff", True)]
        if kind == "SPOT":
            kw["spot_size"] = [props["spot_size"]]
            kw["spot_blend"] = [props["spot_blend"]]
        if kind == "SUN":
            kw["angle"] = [props["angle"]]
        if kind == "AREA":
            kw["shape"] = [props["shape"]]
            kw["size_x"] = [props["size"]]
            kw["size_y"] = [props.get("size_y", props["size"])]
        lights = Lights.make([kind], **kw)
    else:
        lights = Lights.empty()
    cam = Camera(width=SIZE, height=SIZE, matrix=ref["camera_matrix"], lens_mm=50.0,
                 sensor_width=36.0)
    world = np.full(3, case.get("world", 0.0), np.float32)
    return Scene(vertices=np.concatenate(verts), triangles=np.concatenate(tris).astype(np.int32),
                 materials=Materials.make(len(mats["base_color"]), **mats), lights=lights,
                 camera=cam, material=np.concatenate(mat).astype(np.int32), world=world)


def silhouette_mask(depth):
    """True for pixels away from depth discontinuities (3x3 neighbourhood jump < 5 %)."""
    d = np.pad(np.minimum(depth, 1e6), 1, mode="edge")
    H, W = depth.shape
    jump = np.zeros((H, W))
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            n = d[1 + dy:1 + dy + H, 1 + dx:1 + dx + W]
            jump = np.maximum(jump, np.abs(n - depth) / np.minimum(n, depth))
    return jump < 0.05


def blocks(img, var, mask=None):
    """Block means and their variances over the pixels in ``mask``."""
    H, W = img.shape[:2]
    if mask is None:
        mask = np.ones((H, W), bool)
    sh = (H // BLOCK, BLOCK, W // BLOCK, BLOCK)
    m = mask[:H // BLOCK * BLOCK, :W // BLOCK * BLOCK].reshape(sh)[..., None].astype(float)
    b = img[:H // BLOCK * BLOCK, :W // BLOCK * BLOCK].reshape(sh + (-1,))
    v = var[:H // BLOCK * BLOCK, :W // BLOCK * BLOCK].reshape(sh + (-1,))
    n = np.maximum(m.sum(axis=(1, 3)), 1)
    return (b * m).sum(axis=(1, 3)) / n, (v * m).sum(axis=(1, 3)) / n ** 2


@pytest.mark.parametrize("name", list(CASES))
def test_path_matches_cycles(name, keep_images):
    path = DATA / f"{name}.npz"
    if not path.exists():
        pytest.skip(f"no Cycles reference {path.name}: run tests/make_cycles_refs.py (needs bpy)")
    ref = np.load(path)
    sc = engine_scene(name, ref)
    out = render(sc, RenderSettings(mode="PATH", samples=512, max_depth=MAX_BOUNCES, seed=1,
                                    filter=FILTER[0], filter_width=FILTER[1]))
    img = out.image[..., :3].astype(np.float64)
    var = out.passes["Variance"].astype(np.float64)
    keep_images(f"{name}_illum", out.image, ref["mean"])
    # Silhouette pixels are left out: with a pixel-centre filter their coverage
    # hinges on float rounding of edge positions, which no two tracers share.
    mask = silhouette_mask(out.passes["Depth"][..., 0].astype(np.float64))
    bi, vi = blocks(img, var, mask)
    bc, vc = blocks(ref["mean"].astype(np.float64), ref["var"].astype(np.float64), mask)
    z = (bi - bc) / np.sqrt(vi + vc + 1e-12)
    assert bc.mean() > 1e-3, "reference is black"
    assert np.max(np.abs(z)) < 4.5, (name, np.max(np.abs(z)), bi.mean(), bc.mean())
    assert np.mean(z ** 2) < 2.5, (name, np.mean(z ** 2), bi.mean(), bc.mean())
