"""The evaluator's fast paths give the same numbers as the plain ones (bit for bit).

* Noise Texture: with its Color output unlinked the compiler flags the instruction
  and the evaluator skips the two colour fractals (Cycles: ``stack_valid(color)``);
  Fac is the same float either way;
* image lookups: the linear and cubic footprint reader (texture._taps, one loop over
  one storage array) equals the sum, in the same order, of the texels the Closest
  reader returns at the taps' centres, for every storage kind, channel count and
  wrapping extension.
"""
import numpy as np
import pytest

from engine.bsdf import layout as L
from engine.shader import build_table, link, node
from engine.shader import nodes as N
from engine.shader import texture as T
from engine.shader.svm import eval_at_points


def _noise_graph(color_linked):
    nodes = {"tc": node("TEX_COORD"),
             "nz": node("TEX_NOISE", Vector=link("tc", "Object"), Scale=3.0, Detail=2.5),
             "p": node("BSDF_PRINCIPLED", **{"Base Color": link("nz", "Fac")})}
    if color_linked:
        nodes["p"]["inputs"]["Emission Color"] = link("nz", "Color")
    return {"nodes": nodes, "output": {"Surface": link("p", "BSDF")}}


def _rows(graph, n=500):
    tris = np.array([[0, 1, 2]], np.int32)
    verts = np.array([[-1.0, -1.0, 0.3], [2.0, -0.5, 0.1], [0.2, 1.7, -0.4]], np.float32)
    obj = np.ascontiguousarray(np.repeat(verts[None], 1, 0), np.float32)
    table, _keys = build_table([graph], 1, attributes={"object": obj}, triangles=tris)
    rng = np.random.default_rng(3)
    us, vs = rng.random(n) * 0.5, rng.random(n) * 0.5
    rows = np.zeros((n, L.MT_SIZE))
    eval_at_points(table.data, np.zeros(n, np.int64), np.zeros(n, np.int64), us, vs, verts, tris,
                   np.tile([0.0, 0.0, 1.0], (n, 1)), rows)
    return table, rows


def test_noise_fac_same_with_color_output_unused():
    t_off, r_off = _rows(_noise_graph(False))
    t_on, r_on = _rows(_noise_graph(True))
    flags = [int(t.ops[t.ops[:, 0] == N.OP_NOISE][0, 4]) >> 9 & 1 for t in (t_off, t_on)]
    assert flags == [1, 0]
    base = slice(L.MT_BASE, L.MT_BASE + 3)
    assert np.ptp(r_off[:, base]) > 0.05                 # the noise varies over the triangle
    assert np.array_equal(r_off[:, base], r_on[:, base])


_DTYPES = (np.uint8, np.uint16, np.float16, np.float32)


def _image(dtype, nch, rng, h=5, w=7):
    if np.dtype(dtype).kind == "f":
        px = (rng.random((h, w, nch)) * 2.0 - 0.25).astype(dtype)
    else:
        px = rng.integers(0, np.iinfo(dtype).max + 1, (h, w, nch)).astype(dtype)
    return T.ImageSpec("im", px, colorspace="Non-Color", alpha_mode="PREMUL")


@pytest.mark.parametrize("dtype", _DTYPES)
@pytest.mark.parametrize("nch", [1, 2, 3, 4])
@pytest.mark.parametrize("interp", [T.INTERP_LINEAR, T.INTERP_CUBIC])
@pytest.mark.parametrize("ext", [T.EXT_REPEAT, T.EXT_EXTEND, T.EXT_MIRROR])
def test_footprint_equals_closest_texels_summed(dtype, nch, interp, ext):
    rng = np.random.default_rng(nch * 10 + interp)
    spec = _image(dtype, nch, rng)
    atlas = T.build_atlas([spec])
    h, w = spec.pixels.shape[:2]
    cubic = interp != T.INTERP_LINEAR
    first, n = (-1, 4) if cubic else (0, 2)
    for u, v in zip(rng.random(40) * 3.0 - 1.0, rng.random(40) * 3.0 - 1.0):
        got = T.tex_lookup(*atlas.args, 0, u, v, interp, ext)
        ix, tx = T._frac(u * w - 0.5)
        iy, ty = T._frac(v * h - 0.5)
        wx, wy = T._weights(cubic, tx), T._weights(cubic, ty)
        want = [0.0, 0.0, 0.0, 0.0]
        for j in range(n):
            y = T._wrap(ext, iy + first + j, h)
            for i in range(n):
                x = T._wrap(ext, ix + first + i, w)
                texel = T.tex_lookup(*atlas.args, 0, (x + 0.5) / w, (y + 0.5) / h,
                                     T.INTERP_CLOSEST, T.EXT_EXTEND)
                wgt = wy[j] * wx[i]
                for c in range(4):
                    want[c] += wgt * texel[c]
        assert tuple(got) == tuple(want), (u, v)
