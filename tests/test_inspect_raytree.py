"""The ray-tree inspector (engine/inspect_raytree.py) is honest: the sum of its
nodes' contributions is the WHITTED render's pixel, for every pixel of a scene
where every kind of ray and of cut occurs."""
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from engine.figures.scenes import whitted_scene
from engine.inspect_raytree import RayTreeInspector, format_tree
from engine.render import RenderSettings, render

W, H = 32, 24


@pytest.mark.parametrize("opts", [
    dict(max_depth=6, options={"fresnel": True}),
    dict(max_depth=2, cutoff=0.05, model="BLINN_PHONG"),
])
def test_tree_sums_to_the_whitted_pixel(opts):
    sc = whitted_scene(W, H)
    st = RenderSettings(mode="WHITTED", samples=1, seed=3, **opts)
    img = render(sc, st).image
    ins = RayTreeInspector(sc, st)
    got = np.zeros((H, W, 3))
    cuts, kinds = set(), set()
    for y in range(H):
        for x in range(W):
            tree = ins.trace(x, y)
            got[y, x] = tree.radiance
            np.testing.assert_allclose(np.sum([n.contribution for n in tree.nodes], axis=0), tree.radiance)
            cuts |= {n.cut for n in tree.nodes}
            kinds |= {n.kind for n in tree.nodes}
    np.testing.assert_allclose(got, img[..., :3], rtol=1e-5, atol=1e-6)
    assert {"camera", "shadow", "reflection", "refraction"} <= kinds
    assert {"miss", "occluded"} <= cuts
    assert ("depth limit" in cuts) if opts["max_depth"] == 2 else ("total internal reflection" in cuts)
    if "cutoff" in opts:
        assert "contribution cut-off" in cuts


def test_several_samples_average_to_the_pixel():
    sc = whitted_scene(W, H)
    st = RenderSettings(mode="WHITTED", samples=4, aa_pattern="JITTERED", seed=1, options={"fresnel": True})
    img = render(sc, st).image
    ins = RayTreeInspector(sc, st)
    for x, y in [(20, 14), (8, 10), (3, 20)]:
        mean = np.mean([ins.trace(x, y, s).radiance for s in range(4)], axis=0)
        np.testing.assert_allclose(mean, img[y, x, :3], rtol=1e-5, atol=1e-6)


def test_nodes_are_a_tree_with_weights_from_the_reflectances():
    sc = whitted_scene(W, H)
    tree = RayTreeInspector(sc, RenderSettings(mode="WHITTED", samples=1, options={"fresnel": True})).trace(20, 14)
    assert tree.nodes[0].kind == "camera" and tree.nodes[0].parent == -1
    for n in tree.nodes[1:]:
        p = tree.nodes[n.parent]
        assert p.hit is not None
        assert n.depth == p.depth + (0 if n.kind == "shadow" else 1)
        assert max(n.weight) <= max(p.weight) + 1e-12      # reflectances ≤ 1
    text = format_tree(tree)
    assert "glass_ball" in text and "refraction depth 1" in text


def test_bad_input_is_refused():
    sc = whitted_scene(8, 6)
    with pytest.raises(ValueError, match="WHITTED"):
        RayTreeInspector(sc, RenderSettings(mode="LOCAL"))
    ins = RayTreeInspector(sc, RenderSettings(mode="WHITTED", samples=1))
    with pytest.raises(ValueError, match="outside"):
        ins.trace(8, 0)
    with pytest.raises(ValueError, match="sample 1"):
        ins.trace(0, 0, 1)


def test_cli_raytree_json():
    env = dict(os.environ, PYTHONPATH=os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    r = subprocess.run([sys.executable, "-m", "engine.cli", "raytree", "demo", "--pixel", "40,30",
                        "--width", "80", "--height", "60", "--json"], capture_output=True, text=True, env=env,
                       timeout=600)
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["pixel"] == [40, 30] and d["nodes"][0]["kind"] == "camera"
    assert np.allclose(np.sum([n["contribution"] for n in d["nodes"]], axis=0), d["radiance"])
    r = subprocess.run([sys.executable, "-m", "engine.cli", "raytree", "demo", "--pixel", "x"],
                       capture_output=True, text=True, env=env, timeout=600)
    assert r.returncode == 2 and "X,Y" in r.stderr
