"""The node-graph description (README section 1): validation and flattening.

A graph is ``{"nodes": {name: node}, "output": {socket: link | constant}}`` with
``node = {"type": str, "params": dict, "inputs": {identifier: link | constant}}``
and optionally ``"fallback_color": [r, g, b]``, what a closure node the engine does not
model renders as (the add-on puts the material's viewport colour there);
a link is ``[node name, output identifier]``, a constant a number or a list of
3 or 4 numbers.  ``flatten(graph)`` returns an equivalent graph without GROUP,
GROUP_INPUT and REROUTE nodes (group contents renamed ``group/inner``), which is
what the compiler reads.

Python users build graphs with the two helpers::

    g = {"nodes": {"tex": node("TEX_IMAGE", image=0),
                   "bsdf": node("BSDF_PRINCIPLED", **{"Base Color": link("tex", "Color")})},
         "output": {"Surface": link("bsdf", "BSDF")}}

(keyword arguments that are node inputs or links go to ``inputs``; the rest to
``params``).
"""
import math

MAX_GROUP_DEPTH = 64        # deeper nesting is taken for a cycle


def link(node_name, output="Result"):
    """A link to ``node_name``'s output socket ``output``."""
    return [str(node_name), str(output)]


def node(type_, inputs=None, params=None, **kw):
    """A node dict; keyword arguments naming one of the type's inputs become
    inputs, the others params (nodes.py knows each type's inputs)."""
    from .nodes import spec_of
    spec = spec_of(type_)
    names = {i[0] for i in spec.inputs} if spec is not None else set()
    names |= {"Shader", "Shader_001"}              # Mix / Add Shader's closure inputs
    ins, prm = dict(inputs or {}), dict(params or {})
    for k, v in kw.items():
        (ins if k in names or is_link(v) else prm)[k] = v
    return {"type": str(type_), "params": prm, "inputs": ins}


def is_link(v):
    return isinstance(v, (list, tuple)) and len(v) == 2 and isinstance(v[0], str)


def check_constant(v, where):
    """A constant as a tuple of 1, 3 or 4 finite floats (ValueError naming ``where``)."""
    if isinstance(v, bool) or isinstance(v, (int, float)):
        vals = (float(v),)
    elif isinstance(v, (list, tuple)) and len(v) in (2, 3, 4) and all(
            isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
        vals = tuple(float(x) for x in v)
    else:
        raise ValueError(f"{where}: expected a number, a list of 3 or 4 numbers or a link "
                         f"[node, output], got {v!r}")
    for x in vals:
        if not math.isfinite(x):
            raise ValueError(f"{where}: constant {v!r} is not finite")
    return vals


def validate(graph, where="graph"):
    """Structural checks with a ValueError naming the material and node."""
    if not isinstance(graph, dict) or "nodes" not in graph or "output" not in graph:
        raise ValueError(f"{where}: a graph is a dict with 'nodes' and 'output'")
    nodes = graph["nodes"]
    if not isinstance(nodes, dict):
        raise ValueError(f"{where}: 'nodes' must be a dict name -> node")
    for name, nd in nodes.items():
        w = f"{where}: node '{name}'"
        if not isinstance(nd, dict) or not isinstance(nd.get("type"), str):
            raise ValueError(f"{w}: a node is a dict with a string 'type'")
        for sock, v in (nd.get("inputs") or {}).items():
            _check_value(v, nodes, f"{w} input '{sock}'")
        if nd["type"] == "GROUP":
            tree = (nd.get("params") or {}).get("tree")
            if tree is None:
                raise ValueError(f"{w}: a GROUP needs params['tree']")
    for sock, v in graph["output"].items():
        _check_value(v, nodes, f"{where}: output '{sock}'")


def _check_value(v, nodes, where):
    if is_link(v):
        if v[0] not in nodes:
            raise ValueError(f"{where}: links to '{v[0]}', which is not a node of this graph")
        return
    check_constant(v, where)


# ------------------------------------------------------------ flattening
def flatten(graph, where="graph", warnings=None):
    """Graph without GROUP / GROUP_INPUT / REROUTE nodes (module doc)."""
    validate(graph, where)
    out_nodes = {}
    warnings = warnings if warnings is not None else []
    resolved = _inline(graph, "", {}, out_nodes, where, warnings, 0)
    outputs = {k: resolved(v) for k, v in graph["output"].items()}
    flat = {"nodes": out_nodes, "output": outputs}
    if "fallback_color" in graph:       # what an unsupported closure renders as (the viewport colour)
        flat["fallback_color"] = graph["fallback_color"]
    return flat


def _inline(graph, prefix, group_inputs, out_nodes, where, warnings, depth):
    """Copy ``graph``'s nodes into ``out_nodes`` under ``prefix``; returns a
    resolver mapping a value of this graph (link or constant) to the flat one."""
    if depth > MAX_GROUP_DEPTH:
        raise ValueError(f"{where}: node groups nested more than {MAX_GROUP_DEPTH} deep "
                         "(a group that contains itself?)")
    nodes = graph["nodes"]
    group_outputs = {}          # group node name -> {output id: flat value}
    resolving = set()

    def resolve(v, _seen=None):
        if not is_link(v):
            return v
        name, sock = v[0], v[1]
        nd = nodes[name]
        t = nd["type"]
        if t == "REROUTE":
            key = (name, "reroute")
            if key in resolving:
                raise ValueError(f"{where}: reroute '{prefix}{name}' is part of a loop")
            resolving.add(key)
            try:
                return resolve((nd.get("inputs") or {}).get("Input", 0.0))
            finally:
                resolving.discard(key)
        if t == "GROUP_INPUT":
            if sock not in group_inputs:
                return None                 # unconnected group socket: the inner default
            return group_inputs[sock]
        if t == "GROUP":
            if name not in group_outputs:
                group_outputs[name] = _expand_group(name, nd)
            outs = group_outputs[name]
            if sock not in outs:
                warnings.append(f"{where}: group node '{prefix}{name}' has no output '{sock}': 0")
                return 0.0
            return outs[sock]
        return [prefix + name, sock]

    def _expand_group(name, nd):
        tree = nd["params"]["tree"]
        validate(tree, f"{where} > group '{prefix}{name}'")
        inner_inputs = {}
        for sock, v in (nd.get("inputs") or {}).items():
            r = resolve(v)
            if r is not None:
                inner_inputs[sock] = r
        inner = _inline(tree, f"{prefix}{name}/", inner_inputs, out_nodes,
                        f"{where} > group '{prefix}{name}'", warnings, depth + 1)
        return {k: inner(v) for k, v in tree["output"].items()}

    for name, nd in nodes.items():
        if nd["type"] in ("REROUTE", "GROUP_INPUT", "GROUP", "GROUP_OUTPUT"):
            continue
        ins = {}
        for sock, v in (nd.get("inputs") or {}).items():
            r = resolve(v)
            if r is not None:
                ins[sock] = r
        out_nodes[prefix + name] = {"type": nd["type"], "params": dict(nd.get("params") or {}),
                                    "inputs": ins}
    return resolve
