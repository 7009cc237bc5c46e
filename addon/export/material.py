"""Blender materials → rows of ``engine.Materials``.

Each material becomes both the classic (Phong 1975) coefficients and the
physically based parameters.  The node tree behind the active Material Output
(Surface socket) is walked from the output; every shader node becomes a
*lobe* of physically based parameters, Mix and Add combine lobes with weights,
and the classic coefficients are derived from each lobe and summed with the
same weights (the classic model is linear in them).

Mapping table (one lobe per node; inputs read from the socket's value, or from
a linked RGB / Value node; any other link → its unlinked value + a warning):

=================  ==========================================================
node               physically based parameters
=================  ==========================================================
Principled BSDF    base_color, metallic, roughness, ior, specular = Specular
                   IOR Level (3.x: Specular), transmission = Transmission
                   Weight (3.x: Transmission), emission = Emission Color ×
                   Emission Strength, multiscatter = (distribution is
                   Multiscatter GGX, the node's default)
Diffuse BSDF       base_color = Color, specular = 0 (Lambert)
Glossy BSDF        base_color = Color, metallic = 1, roughness, multiscatter
Glass BSDF         base_color = Color, transmission = 1, roughness, ior, multiscatter
Emission           emission = Color × Strength, base_color = 0
Mix Shader         lobes of both inputs, weights (1 − Fac, Fac)
Add Shader         lobes of both inputs, weights (1, 1)
anything else      base_color = the material's viewport ``diffuse_color``,
                   and a warning naming material and node
=================  ==========================================================

Classic coefficients of one lobe (α = max(roughness², 0.01)):

* F0 = ((ior − 1)/(ior + 1))² · 2 · specular  (0.04 for ior 1.5, specular 0.5)
* kd = base_color · (1 − metallic) · (1 − transmission);  ka = kd, so that the
  world's uniform radiance as ambient ``Ia`` reproduces an unoccluded world
* ks = F0 · (1 − metallic) + base_color · metallic   (the specular colour)
* n  = 2/α² − 2   (the Phong exponent whose lobe width matches GGX α;
  Walter et al. 2007 / Blinn 1977 correspondence)
* roughness < 0.05: the specular part is ideal → mirror = ks, ks = 0
* transmittance = base_color · transmission · (1 − metallic), and the glass'
  normal-incidence reflection F0 · transmission is added to mirror
* emission = emission colour × strength (radiance, two-sided)

Combined lobes: kd, ks, mirror, transmittance, emission, base_color add up
with their weights; roughness, metallic, transmission, specular, ior and
multiscatter (then rounded to 0 / 1) are weight-averaged over the non-emissive lobes.  ``material.illum`` replaces all
of this when its ``use_node_tree`` is off.
"""
import bpy
import numpy as np

MIRROR_ROUGHNESS = 0.05     # below this roughness a lobe is an ideal mirror / refractor
_INPUT_ALIASES = {          # 4.0 renamed Principled inputs (shared/CYCLES.md)
    "Specular IOR Level": ("Specular IOR Level", "Specular"),
    "Transmission Weight": ("Transmission Weight", "Transmission"),
    "Emission Color": ("Emission Color", "Emission"),
}

DEFAULT_ROW = dict(base_color=(0.8, 0.8, 0.8), roughness=0.5, metallic=0.0, specular=0.5,
                   transmission=0.0, ior=1.5, emission=(0.0, 0.0, 0.0), multiscatter=0.0)


def _lobe(base_color=(0.8, 0.8, 0.8), roughness=0.5, metallic=0.0, specular=0.5,
          transmission=0.0, ior=1.5, emission=(0.0, 0.0, 0.0), multiscatter=0.0):
    return dict(base_color=np.clip(np.asarray(base_color[:3], np.float64), 0, None),
                roughness=float(np.clip(roughness, 0, 1)), metallic=float(np.clip(metallic, 0, 1)),
                specular=max(float(specular), 0.0), transmission=float(np.clip(transmission, 0, 1)),
                ior=max(float(ior), 1e-3),
                emission=np.clip(np.asarray(emission[:3], np.float64), 0, None),
                multiscatter=float(bool(multiscatter)))


def _multiscatter(node):
    """1.0 where the node's microfacet distribution is Cycles' Multiscatter GGX."""
    return float(getattr(node, "distribution", "") == "MULTI_GGX")


def classic_from_lobe(lb):
    """Phong coefficients (dict of arrays) of one physically based lobe."""
    base = lb["base_color"]
    m, t, r = lb["metallic"], lb["transmission"], lb["roughness"]
    f0 = ((lb["ior"] - 1.0) / (lb["ior"] + 1.0)) ** 2 * 2.0 * lb["specular"]
    kd = base * (1.0 - m) * (1.0 - t)
    ks = np.full(3, f0 * (1.0 - m)) * (1.0 - t) + base * m
    alpha = max(r * r, 0.01)
    n = 2.0 / (alpha * alpha) - 2.0
    mirror = np.zeros(3)
    if r < MIRROR_ROUGHNESS:
        mirror, ks = ks, np.zeros(3)
    transmittance = base * t * (1.0 - m)
    mirror = mirror + f0 * t * (1.0 - m)
    return dict(ka=kd.copy(), kd=kd, ks=ks, n=max(n, 1.0), mirror=mirror,
                transmittance=transmittance, emission=lb["emission"])


def combine(weighted):
    """[(weight, lobe)] → one material row (classic + physically based)."""
    row = {k: np.zeros(3) for k in ("ka", "kd", "ks", "mirror", "transmittance", "emission",
                                    "base_color")}
    scal = {k: 0.0 for k in ("roughness", "metallic", "specular", "transmission", "ior", "multiscatter")}
    n_num = n_den = wsum = 0.0
    for w, lb in weighted:
        if w <= 0:
            continue
        c = classic_from_lobe(lb)
        for k in ("ka", "kd", "ks", "mirror", "transmittance", "emission"):
            row[k] += w * c[k]
        row["base_color"] += w * lb["base_color"]
        if np.any(lb["base_color"] > 0) or not np.any(lb["emission"] > 0):
            for k in scal:
                scal[k] += w * lb[k]
            wsum += w
        if np.any(c["ks"] > 0):
            n_num += w * c["n"]
            n_den += w
    if wsum > 0:
        for k in scal:
            scal[k] /= wsum
    else:
        scal.update(roughness=0.5, specular=0.5, ior=1.5)
    row.update(scal)
    row["n"] = n_num / n_den if n_den > 0 else 32.0
    row["base_color"] = np.clip(row["base_color"], 0, None)
    row["roughness"] = float(np.clip(row["roughness"], 0, 1))
    row["metallic"] = float(np.clip(row["metallic"], 0, 1))
    row["transmission"] = float(np.clip(row["transmission"], 0, 1))
    row["multiscatter"] = float(row["multiscatter"] >= 0.5)
    return row


def uses_nodes(idblock):
    """Material / world uses its node tree (always from 5.0, where use_nodes is deprecated)."""
    if bpy.app.version >= (5, 0, 0):
        return idblock.node_tree is not None
    return bool(getattr(idblock, "use_nodes", False))


# ------------------------------------------------------------ node walking
def _input(node, name):
    for alias in _INPUT_ALIASES.get(name, (name,)):
        sock = node.inputs.get(alias)
        if sock is not None:
            return sock
    return None


def _value(node, name, default, ctx):
    """Constant value of an input socket (follows RGB / Value nodes)."""
    sock = _input(node, name)
    if sock is None:
        return default
    if sock.is_linked and sock.links:
        src = sock.links[0].from_node
        if src.type == "RGB":
            return tuple(src.outputs[0].default_value)
        if src.type == "VALUE":
            v = src.outputs[0].default_value
            return (v, v, v, 1.0) if isinstance(default, tuple) else v
        if src.type == "REROUTE" and src.inputs[0].is_linked:
            ctx.warn(f"node '{node.name}' input '{sock.name}' through a reroute: using its own value")
        else:
            ctx.warn(f"node '{node.name}' input '{sock.name}' is driven by '{src.name}' "
                     f"({src.type}), which illum does not evaluate: using the unlinked value")
    v = sock.default_value
    if isinstance(default, tuple):
        return tuple(v)
    return float(v)


class _Ctx:
    def __init__(self, mat, warnings):
        self.mat = mat
        self.warnings = warnings

    def warn(self, msg):
        self.warnings.append(f"material '{self.mat.name}': {msg}")


def _fallback_lobe(mat):
    return _lobe(base_color=tuple(mat.diffuse_color)[:3], roughness=getattr(mat, "roughness", 0.5),
                 metallic=getattr(mat, "metallic", 0.0), specular=0.5)


def _walk(sock, weight, ctx, out, depth=0):
    """Append (weight, lobe) for the shader plugged into ``sock``."""
    if weight <= 0 or not sock.is_linked or not sock.links:
        return
    link = sock.links[0]
    node = link.from_node
    while node.type == "REROUTE" and node.inputs[0].is_linked and depth < 64:
        node = node.inputs[0].links[0].from_node
        depth += 1
    t = node.type
    v = lambda name, d: _value(node, name, d, ctx)  # noqa: E731
    if getattr(node, "mute", False):
        ctx.warn(f"node '{node.name}' is muted: ignored")
        return
    if t == "BSDF_PRINCIPLED":
        col = v("Emission Color", (0.0, 0.0, 0.0, 1.0))
        strength = v("Emission Strength", 1.0)
        out.append((weight, _lobe(base_color=v("Base Color", (0.8, 0.8, 0.8, 1.0)),
                                  metallic=v("Metallic", 0.0), roughness=v("Roughness", 0.5),
                                  ior=v("IOR", 1.5), specular=v("Specular IOR Level", 0.5),
                                  transmission=v("Transmission Weight", 0.0),
                                  emission=np.asarray(col[:3]) * strength,
                                  multiscatter=_multiscatter(node))))
    elif t == "BSDF_DIFFUSE":
        out.append((weight, _lobe(base_color=v("Color", (0.8, 0.8, 0.8, 1.0)),
                                  roughness=1.0, specular=0.0)))
    elif t in ("BSDF_GLOSSY", "BSDF_ANISOTROPIC"):
        out.append((weight, _lobe(base_color=v("Color", (0.8, 0.8, 0.8, 1.0)), metallic=1.0,
                                  roughness=v("Roughness", 0.5), multiscatter=_multiscatter(node))))
    elif t == "BSDF_GLASS":
        out.append((weight, _lobe(base_color=v("Color", (1.0, 1.0, 1.0, 1.0)), transmission=1.0,
                                  roughness=v("Roughness", 0.0), ior=v("IOR", 1.45),
                                  multiscatter=_multiscatter(node))))
    elif t == "EMISSION":
        col = v("Color", (1.0, 1.0, 1.0, 1.0))
        out.append((weight, _lobe(base_color=(0.0, 0.0, 0.0), specular=0.0,
                                  emission=np.asarray(col[:3]) * v("Strength", 1.0))))
    elif t == "MIX_SHADER":
        fac = float(np.clip(_value(node, node.inputs[0].name, 0.5, ctx), 0, 1))
        _walk(node.inputs[1], weight * (1.0 - fac), ctx, out, depth + 1)
        _walk(node.inputs[2], weight * fac, ctx, out, depth + 1)
    elif t == "ADD_SHADER":
        _walk(node.inputs[0], weight, ctx, out, depth + 1)
        _walk(node.inputs[1], weight, ctx, out, depth + 1)
    else:
        ctx.warn(f"node '{node.name}' ({t}) is not supported: using the viewport colour")
        out.append((weight, _fallback_lobe(ctx.mat)))


def _output_node(tree):
    outs = [n for n in tree.nodes if n.type == "OUTPUT_MATERIAL"]
    for n in outs:
        if n.is_active_output and getattr(n, "target", "ALL") in ("ALL", "CYCLES"):
            return n
    for n in outs:
        if getattr(n, "target", "ALL") in ("ALL", "CYCLES"):
            return n
    return outs[0] if outs else None


def material_row(mat, warnings):
    """One material → dict of the ``engine.Materials.make`` columns (plain numbers)."""
    if mat is None:
        return combine([(1.0, _lobe())])
    ill = getattr(mat, "illum", None)
    if ill is not None and not ill.use_node_tree:
        return _row_from_overrides(ill)
    ctx = _Ctx(mat, warnings)
    tree = mat.node_tree if uses_nodes(mat) else None
    if tree is None:
        return combine([(1.0, _fallback_lobe(mat))])
    out_node = _output_node(tree)
    if out_node is None:
        ctx.warn("no Material Output node: using the viewport colour")
        return combine([(1.0, _fallback_lobe(mat))])
    lobes = []
    surface = out_node.inputs.get("Surface")
    if surface is None or not surface.is_linked:
        # Cycles renders an unconnected surface black.
        return combine([(1.0, _lobe(base_color=(0, 0, 0), specular=0.0))])
    _walk(surface, 1.0, ctx, lobes)
    if not lobes:
        return combine([(1.0, _lobe(base_color=(0, 0, 0), specular=0.0))])
    return combine(lobes)


def _row_from_overrides(ill):
    """``material.illum`` values with ``use_node_tree`` off."""
    kd = np.asarray(ill.kd, np.float64)
    tr = np.asarray(ill.transmittance, np.float64)
    return dict(ka=np.asarray(ill.ka, np.float64), kd=kd, ks=np.asarray(ill.ks, np.float64),
                n=float(ill.n), mirror=np.asarray(ill.mirror, np.float64), transmittance=tr,
                ior=float(ill.ior), emission=np.asarray(ill.emission, np.float64),
                base_color=kd, roughness=float(ill.roughness), metallic=float(ill.metallic),
                specular=0.5, transmission=float(np.clip(tr.max(), 0, 1)), multiscatter=0.0)


_COLUMNS = ("ka", "kd", "ks", "n", "mirror", "transmittance", "ior", "emission",
            "base_color", "roughness", "metallic", "specular", "transmission", "multiscatter")


class MaterialTable:
    """Collects unique materials during export; ``index(mat)`` → row id."""

    def __init__(self):
        self.rows = []
        self.names = []
        self._ids = {}
        self.warnings = []

    def index(self, mat):
        key = None if mat is None else mat.original.name if hasattr(mat, "original") else mat.name
        if key not in self._ids:
            self._ids[key] = len(self.rows)
            self.rows.append(material_row(mat, self.warnings))
            self.names.append("(default)" if mat is None else mat.name)
        return self._ids[key]

    def build(self, engine):
        """``engine.Materials`` of the collected rows (one default row when empty)."""
        if not self.rows:
            self.index(None)
        cols = {c: np.array([r[c] for r in self.rows], np.float32) for c in _COLUMNS}
        return engine.Materials.make(len(self.rows), names=list(self.names), **cols)
