"""The world → uniform background radiance (Background colour × strength).

No world → black (as an empty factory scene in Cycles).  A colour input
driven by another node (sky, environment texture) cannot be represented by a
uniform background: its unlinked value is used and a warning is collected.
"""
import numpy as np

from .material import uses_nodes


def export_world(world, warnings):
    """(3,) float32 radiance of ``world`` (None allowed)."""
    if world is None:
        return np.zeros(3, np.float32)
    tree = world.node_tree if uses_nodes(world) else None
    if tree is None:
        return np.asarray(world.color[:3], np.float32)
    outs = [n for n in tree.nodes if n.type == "OUTPUT_WORLD"]
    out = next((n for n in outs if n.is_active_output), outs[0] if outs else None)
    if out is None or not out.inputs["Surface"].is_linked:
        return np.zeros(3, np.float32)
    node = out.inputs["Surface"].links[0].from_node
    if node.type != "BACKGROUND":
        warnings.append(f"world '{world.name}': surface node '{node.name}' ({node.type}) is not "
                        "supported: black background")
        return np.zeros(3, np.float32)
    col, strength = node.inputs["Color"], node.inputs["Strength"]
    for s in (col, strength):
        if s.is_linked:
            warnings.append(f"world '{world.name}': '{node.name}' input '{s.name}' is driven by "
                            f"'{s.links[0].from_node.name}', which illum does not evaluate: "
                            "using the unlinked value")
    rgb = np.asarray(col.default_value[:3], np.float64) * float(strength.default_value)
    return np.clip(rgb, 0, None).astype(np.float32)
