"""The Denoise setting in Blender (bpy 5.0.1): PATH writes Cycles' Denoising
Albedo / Normal passes, the compositor gets Blender's own OIDN Denoise node fed
by Image + those passes, and turning it off puts the user's setup back."""

import numpy as np
import pytest

bpy = pytest.importorskip("bpy", reason="bpy (Blender as a Python module) is not installed; "
                                        "pip install bpy==5.0.1 to run the add-on tests")
import addon_helpers as H  # noqa: E402


def _scene(sc):
    return H.cube_on_plane(sc, "PATH", 4)


def _tree(sc):
    return sc.compositing_node_group if hasattr(sc, "compositing_node_group") else sc.node_tree


def _roughness(px):
    """Mean absolute difference of horizontal neighbours: pixel noise."""
    return float(np.mean(np.abs(np.diff(px[..., :3], axis=1))))


def test_denoise_render_has_passes_and_denoise_node(empty_scene, tmp_path):
    from addon.denoise import DENOISE_NODE
    from addon.engine import LAST_RENDER
    sc = _scene(empty_scene)
    raw = tmp_path / "raw.exr"
    H.exr_output(sc, raw)
    bpy.ops.render.render(write_still=True)
    assert _tree(sc) is None                                  # off: nothing added
    assert "Denoising Albedo" not in LAST_RENDER["passes"]

    sc.illum.denoise = True
    tree = _tree(sc)
    dn = tree.nodes[DENOISE_NODE]
    den = tmp_path / "denoised.exr"
    H.exr_output(sc, den)
    bpy.ops.render.render(write_still=True)
    passes = LAST_RENDER["passes"]
    assert passes["Denoising Albedo"][0] == 3 and passes["Denoising Normal"][0] == 3
    assert passes["Denoising Albedo"][1] and passes["Denoising Albedo"][2] > 0.1   # finite, not empty
    # wired: Render Layers Image / Denoising Albedo / Denoising Normal -> Denoise -> output
    src = {s: dn.inputs[s].links[0].from_socket.name for s in ("Image", "Albedo", "Normal")}
    assert src == {"Image": "Image", "Albedo": "Denoising Albedo", "Normal": "Denoising Normal"}
    assert dn.outputs["Image"].is_linked
    a, b = H.load_pixels(raw), H.load_pixels(den)
    assert a.shape == b.shape and np.isfinite(b).all()
    assert abs(a[..., :3].mean() - b[..., :3].mean()) < 0.15 * a[..., :3].mean()   # same picture
    assert _roughness(b) < 0.7 * _roughness(a)                                      # less noise

    sc.illum.denoise = False                                   # off again: all of it removed
    assert _tree(sc) is None


def test_denoise_keeps_the_users_compositor(empty_scene):
    from addon import denoise
    sc = _scene(empty_scene)
    if not hasattr(sc, "compositing_node_group"):
        pytest.skip("the node-group compositor is Blender 5.0's")
    tree = bpy.data.node_groups.new("Mine", "CompositorNodeTree")
    tree.interface.new_socket("Image", in_out="OUTPUT", socket_type="NodeSocketColor")
    sc.compositing_node_group = tree
    rl = tree.nodes.new("CompositorNodeRLayers")
    grade = tree.nodes.new("CompositorNodeBrightContrast")
    out = tree.nodes.new("NodeGroupOutput")
    tree.links.new(rl.outputs["Image"], grade.inputs["Image"])
    tree.links.new(grade.outputs["Image"], out.inputs[0])
    n_nodes = len(tree.nodes)
    sc.illum.denoise = True
    denoise.setup(sc)                                          # idempotent: a second call adds nothing
    assert len(tree.nodes) == n_nodes + 1
    dn = tree.nodes[denoise.DENOISE_NODE]
    assert grade.inputs["Image"].links[0].from_node == dn       # the grade now takes the denoised image
    assert dn.inputs["Image"].links[0].from_node == rl
    sc.illum.denoise = False
    assert sc.compositing_node_group == tree and len(tree.nodes) == n_nodes
    assert grade.inputs["Image"].links[0].from_node == rl and out.inputs[0].links[0].from_node == grade
