"""The Denoise setting in Blender: Blender's own OIDN, the compositor's Denoise node.

With ``scene.illum.denoise`` on, PATH writes Cycles' "Denoising Albedo" and
"Denoising Normal" passes (registered as Cycles registers them, engine.py) and
``setup(scene)`` wires the compositor: Render Layers Image, Denoising Albedo,
Denoising Normal → a Denoise node (HDR) → whatever the Image went to before.
Only what is missing is added, and every run finds what an earlier one added
(by node name), so it is idempotent; ``remove(scene)`` takes out exactly what
``setup`` added and puts the user's links back.

Blender 5.0 keeps the compositor in a node group (``scene.compositing_node_group``,
output a Group Output node); 3.4 – 4.x in ``scene.node_tree`` with
``scene.use_nodes`` and a Composite node.  Both are handled; the 5.0 path is
the tested one (blender_tests/test_denoise_blender.py).
"""
import bpy

DENOISE_NODE = "Illum Denoise"
LAYERS_NODE = "Illum Render Layers"
OUTPUT_NODE = "Illum Output"
TREE_NAME = "Illum Compositor"
MARK_TREE = "illum_denoise_tree"        # scene id property: the tree setup() created
MARK_USE_NODES = "illum_denoise_use_nodes"   # 4.x: use_nodes was off before setup()


def _tree(scene, create):
    """(tree, is_group) of the scene's compositor; created when ``create``."""
    if hasattr(scene, "compositing_node_group"):         # Blender 5.0+
        tree = scene.compositing_node_group
        if tree is None and create:
            tree = bpy.data.node_groups.new(TREE_NAME, "CompositorNodeTree")
            scene.compositing_node_group = tree
            scene[MARK_TREE] = tree.name
        return tree, True
    if create and not scene.use_nodes:                   # Blender 3.4 – 4.x
        scene[MARK_USE_NODES] = True
        scene.use_nodes = True                           # makes the default Render Layers → Composite
    return scene.node_tree, False


def _output(tree, is_group):
    """The tree's final output node, created (named OUTPUT_NODE) when it has none."""
    kind = "NodeGroupOutput" if is_group else "CompositorNodeComposite"
    for n in tree.nodes:
        if n.bl_idname == kind and (not is_group or getattr(n, "is_active_output", True)):
            return n
    n = tree.nodes.new(kind)
    n.name = OUTPUT_NODE
    n.location = (600, 0)
    if is_group and not any(s.in_out == "OUTPUT" for s in tree.interface.items_tree
                            if getattr(s, "item_type", "SOCKET") == "SOCKET"):
        tree.interface.new_socket("Image", in_out="OUTPUT", socket_type="NodeSocketColor")
    return n


def _layers(tree, scene):
    for n in tree.nodes:
        if n.bl_idname == "CompositorNodeRLayers" and getattr(n, "scene", scene) in (scene, None):
            return n
    n = tree.nodes.new("CompositorNodeRLayers")
    n.name = LAYERS_NODE
    n.location = (-400, 0)
    return n


def setup(scene):
    """Wire the Denoise node (idempotent).  Returns the Denoise node."""
    tree, is_group = _tree(scene, create=True)
    if tree is None:
        raise RuntimeError("Illum Denoise: the scene has no compositor node tree")
    rl = _layers(tree, scene)
    for vl in scene.view_layers:          # the Render Layers node's sockets: the engine's passes now
        try:
            vl.update_render_passes()
        except (AttributeError, RuntimeError):
            pass
    dn = tree.nodes.get(DENOISE_NODE)
    if dn is None:
        dn = tree.nodes.new("CompositorNodeDenoise")
        dn.name = DENOISE_NODE
        dn.label = "Denoise (Illum)"
        dn.location = (rl.location[0] + 300, rl.location[1])
        # what took the render's Image now takes the denoised one
        for link in list(tree.links):
            if link.from_node == rl and link.from_socket.name == "Image":
                to = link.to_socket
                tree.links.remove(link)
                tree.links.new(dn.outputs["Image"], to)
    if "HDR" in dn.inputs:
        dn.inputs["HDR"].default_value = True
    elif hasattr(dn, "use_hdr"):
        dn.use_hdr = True
    # guides: Render Layers exposes the passes the engine registered
    for src, dst in (("Image", "Image"), ("Denoising Albedo", "Albedo"), ("Denoising Normal", "Normal")):
        out = rl.outputs.get(src)
        if out is not None and not dn.inputs[dst].is_linked:
            tree.links.new(out, dn.inputs[dst])
    if not dn.outputs["Image"].is_linked:        # nothing downstream: to the output
        o = _output(tree, is_group)
        tree.links.new(dn.outputs["Image"], o.inputs[0])
    return dn


def remove(scene):
    """Undo setup(): the user's links back, the nodes and tree it added gone."""
    tree, is_group = _tree(scene, create=False)
    if tree is None:
        return
    dn = tree.nodes.get(DENOISE_NODE)
    if dn is not None:
        src = dn.inputs["Image"].links[0].from_socket if dn.inputs["Image"].is_linked else None
        targets = [lk.to_socket for lk in dn.outputs["Image"].links]
        tree.nodes.remove(dn)
        if src is not None:
            for to in targets:
                if to.node.name != OUTPUT_NODE:
                    tree.links.new(src, to)
    for name in (OUTPUT_NODE, LAYERS_NODE):
        n = tree.nodes.get(name)
        if n is not None:
            tree.nodes.remove(n)
    if is_group and scene.get(MARK_TREE) == tree.name:
        scene.compositing_node_group = None
        if tree.users == 0:
            bpy.data.node_groups.remove(tree)
        del scene[MARK_TREE]
    if not is_group and scene.get(MARK_USE_NODES):
        scene.use_nodes = False
        del scene[MARK_USE_NODES]


def update(settings, context):
    """The Denoise property's update callback."""
    scene = settings.id_data
    if settings.denoise:
        setup(scene)
    else:
        remove(scene)
