"""Graph -> flat program (Cycles' scene/svm.cpp, in shape).

``compile_graph(graph, attrs, n_images, name)`` walks a flattened graph
(graph.flatten) from the output: the closure tree first (Mix Shader factors
become weight arithmetic, OP_WMIX), then every value a closure needs, depth
first.  Only reachable nodes are compiled (dead nodes dropped).  Registers:
every node gets a contiguous block for its inputs (in nodes.py order) and one
for its outputs; an unlinked input is a constant in the initial register file,
a linked one a MOVE (or a CONVERT between kinds).  A pure node whose inputs are
all known at compile time is evaluated there by the same evaluator
(svm.run_ops on a one-instruction program) and becomes constants: constant
folding.  A material left with only closure instructions on constant inputs is
evaluated once (``Program.constant``) and costs the integrator nothing.

The Bump node compiles its Height input three times, at the hit and at the hit
moved by Filter Width times Cycles' dP.dx / dP.dy (OP_BUMP_ENTER / EXIT shift
the position and the barycentrics, so every attribute moves with it), as
Cycles compiles it at the ray differentials' offsets.
"""
from dataclasses import dataclass, field

import numpy as np

from . import nodes as N
from .graph import check_constant, flatten, is_link
from .ops_color import rgb_to_float_luminance

SIZE = {"F": 1, "V": 3, "C": 3, "S": 0}
ZERO3 = (0.0, 0.0, 0.0)
SD_SOURCES = {"@N": 0, "@P": 1, "@I": 2, "@NG": 3}      # OP_SD param: which sd vector
LEFT_OUT_NODE = "is not supported: its inputs' defaults are used"
# Principled inputs that are rendered by an approximation (named in the warning and left_out)
PRINCIPLED_APPROXIMATED = {"Subsurface Weight": "Subsurface approximated as diffuse"}


@dataclass
class Program:
    """One material's program (README section 3)."""
    ops: np.ndarray                    # (N, 6) int32
    consts: np.ndarray                 # (K,) float32: registers [0, nreg) then tables
    nreg: int
    constant: bool                     # no instruction depends on the hit
    uses: set = field(default_factory=set)        # "transparent", "emission", "bump", ...
    warnings: list = field(default_factory=list)
    left_out: set = field(default_factory=set)    # what the closures do not model (stats)
    name: str = "material"


class _Compiler:
    def __init__(self, graph, attrs, n_images, name):
        self.g = graph
        self.attrs = attrs              # attribute key -> (column, k)
        self.n_images = n_images
        self.name = name
        self.world = False              # compile_graph(world=True): the World's graph
        self.ops = []
        self.regs = []                  # initial values (float)
        self.known = []                 # register value known at compile time
        self.tables = []
        self.memo = {}                  # (node, state) -> output base register
        self.state = 0                  # bump state: 0 hit, 1 / 2 offsets
        self.uses = set()
        self.left_out = set()
        self.warnings = []
        self._warned = set()
        self.linked = {tuple(v) for nd in graph["nodes"].values()
                       for v in (nd.get("inputs") or {}).values() if is_link(v)}
        self.linked |= {tuple(v) for v in graph["output"].values() if is_link(v)}

    # -- registers ----------------------------------------------------------
    def alloc(self, n, values=None, known=False):
        base = len(self.regs)
        vals = list(values) if values is not None else [0.0] * n
        self.regs.extend(float(x) for x in vals)
        self.known.extend([known] * n)
        return base

    def emit(self, op, param=0, in_=0, out=0, extra=0, extra2=0, writes=None):
        self.ops.append((op, param, in_, out, extra, extra2))
        if writes is not None:
            for r in range(*writes):
                self.known[r] = False

    def warn(self, msg):
        if msg not in self._warned:
            self._warned.add(msg)
            self.warnings.append(f"material '{self.name}': {msg}")

    # -- values -------------------------------------------------------------
    def value(self, v, kind, default, where):
        """Register of a block of SIZE[kind] holding ``v`` (link, constant or
        None = the socket default) converted to ``kind``."""
        if v is None:
            v = default
        if isinstance(v, str):
            return self.special(v, where)
        if not is_link(v):
            vals = check_constant(v, where)
            return self.alloc(SIZE[kind], _convert_const(vals, kind), known=True)
        src, sock = v
        nd = self.g["nodes"][src]
        spec = N.spec_of(nd["type"])
        if spec is None:
            self.warn(f"node '{src}' ({nd['type']}) {LEFT_OUT_NODE}; its output '{sock}' reads 0")
            self.left_out.add(f"{nd['type']} node (unsupported: reads 0)")
            return self.alloc(SIZE[kind], [0.0] * SIZE[kind], known=True)
        self.ensure(src)
        outs = self.outputs_of(src, nd, spec)
        off, okind = _output_slot(spec, nd, sock)
        if off is None:
            self.warn(f"node '{src}' has no output '{sock}': 0")
            return self.alloc(SIZE[kind], [0.0] * SIZE[kind], known=True)
        reg = outs + off
        return self.convert(reg, okind, kind)

    def convert(self, reg, from_kind, to_kind):
        if from_kind == to_kind or {from_kind, to_kind} == {"C", "V"} or to_kind == "S":
            return reg
        n_out = SIZE[to_kind]
        if all(self.known[reg:reg + SIZE[from_kind]]):
            vals = _convert_const(tuple(self.regs[reg:reg + SIZE[from_kind]]), to_kind, from_kind)
            return self.alloc(n_out, vals, known=True)
        out = self.alloc(n_out)
        if from_kind == "F":
            for k in range(3):
                self.emit(N.OP_MOVE, 1, reg, out + k, writes=(out + k, out + k + 1))
        else:
            self.emit(N.OP_CONVERT, N.CONV_C2F if from_kind == "C" else N.CONV_V2F, reg, out,
                      writes=(out, out + 1))
        return out

    def special(self, what, where):
        """Registers of an implicit default: "@N", "@UV", "@GENERATED", ..."""
        key = (what, self.state)
        if key in self.memo:
            return self.memo[key]
        out = self.alloc(3)
        if what in SD_SOURCES:
            self.emit(N.OP_SD, SD_SOURCES[what], 0, out, writes=(out, out + 3))
        elif what == "@UV" and self.world:
            return self.alloc(3, [0.0, 0.0, 0.0], known=True)     # no UVs in a world (Cycles: 0)
        elif what == "@GENERATED" and self.world:
            self.emit(N.OP_SD, SD_SOURCES["@P"], 0, out, writes=(out, out + 3))  # the direction
        elif what == "@UV":
            self.attr_into("uv:", 2, out, where)
        elif what == "@GENERATED":
            self.attr_into("generated", 3, out, where)
        elif what == "@T" and self.world:
            return self.alloc(3, [0.0, 0.0, 0.0], known=True)
        elif what == "@T":             # Cycles' default link: the Geometry node's Tangent
            self.emit(N.OP_TANGENT, N.TANGENT_DEFAULT, 0, out, self.attrs.get("generated", (-1, 0))[0],
                      writes=(out, out + 3))
        else:
            raise ValueError(f"{where}: unknown implicit default {what!r}")
        self.memo[key] = out
        return out

    def attr_into(self, key, k, out, where, mode=0):
        """OP_ATTR: attribute ``key`` (k components) into registers ``out``."""
        col = self.attrs.get(key)
        if col is None:
            self.warn(f"{where}: the mesh has no attribute '{key}': reads 0 (as Cycles)")
            self.emit(N.OP_NOP)
            self.uses.add("missing-attr")
            col = (-1, k)
        self.emit(N.OP_ATTR, mode, col[0], out, col[1], 0, writes=(out, out + 8 if mode == 1 else out + 3))

    # -- nodes --------------------------------------------------------------
    def ensure(self, name):
        """Compile ``name``'s upstream nodes first, in post-order with an explicit
        stack, so that a long chain (a 300-node material) never nests Python calls."""
        nodes = self.g["nodes"]
        stack, visiting = [(name, False)], set()
        while stack:
            n, done = stack.pop()
            if (n, self.state) in self.memo:
                continue
            nd = nodes[n]
            spec = N.spec_of(nd["type"])
            if spec is None or spec.closure:
                continue
            if done:
                visiting.discard(n)
                self.outputs_of(n, nd, spec)
                continue
            if n in visiting:
                raise ValueError(f"material '{self.name}': node '{n}' is part of a cycle of links")
            visiting.add(n)
            stack.append((n, True))
            for ident, v in (nd.get("inputs") or {}).items():
                if is_link(v) and not (nd["type"] == "BUMP" and ident == "Height") \
                        and (v[0], self.state) not in self.memo:
                    stack.append((v[0], False))

    def outputs_of(self, name, nd, spec):
        key = (name, self.state)
        if key in self.memo:
            return self.memo[key]
        where = f"node '{name}' ({nd['type']})"
        params = nd.get("params") or {}
        n_out = sum(SIZE[k] for _, k in spec.outputs)
        if nd["type"] in ("VALUE", "RGB"):
            vals = check_constant(params.get("value", 0.0), f"{where} value")
            out = self.alloc(n_out, _convert_const(vals, spec.outputs[0][1]), known=True)
            self.memo[key] = out
            return out
        for ident in (nd.get("inputs") or {}):
            if spec.input_index(ident) < 0 and ident not in ("Shader", "Shader_001"):
                self.warn(f"{where}: input '{ident}' is not modelled: ignored")
        if nd["type"] == "BUMP":
            out = self.bump(name, nd, spec, where)
            self.memo[key] = out
            return out
        if spec.op == N.OP_ATTR:
            out = self.alloc(8)
            self.attribute_node(nd, params, out, where)
            self.memo[key] = out
            return out
        if spec.op == N.OP_TEXCOORD:
            cols = [self.attrs.get(k, (-1, 0))[0] for k in ("generated", "uv:", "object")]
            mtx = 0             # Object output from another object: its world-to-object 3x4
            if params.get("object_matrix") is not None:
                m34 = np.asarray(params["object_matrix"], np.float64).reshape(3, 4)
                mtx = self.alloc(12, m34.reshape(-1), known=True) + 1
            elif params.get("object"):
                self.warn(f"{where}: Object '{params['object']}' has no matrix: "
                          "the Object output is the mesh's own")
            # outputs no link reads are not computed (bit k of param >> 24: output k unused)
            unused = sum(1 << k for k, (ident, _kind) in enumerate(spec.outputs)
                         if (name, ident) not in self.linked)
            out = self.alloc(n_out)
            self.emit(N.OP_TEXCOORD, mtx | (unused << 24), cols[0], out, cols[1], cols[2],
                      writes=(out, out + n_out))
            self.memo[key] = out
            return out
        in_base, all_known = self.inputs(nd, spec, where)
        if spec.op == N.OP_TEX_IMAGE or spec.op == N.OP_TEX_ENV:
            # Cycles unassociates the colour only when the Alpha output is used
            params = dict(params, alpha_output=int((name, "Alpha") in self.linked))
        if spec.op == N.OP_NOISE:
            # and computes the Noise's colour (two more fractals) only when it is used
            params = dict(params, color_output=(name, "Color") in self.linked)
        try:
            param, extra = spec.param(params) if spec.param is not None else (0, 0)
        except ValueError as e:
            raise ValueError(f"material '{self.name}': {where}: {e}") from None
        op = spec.op
        if nd["type"] == "MIX":
            dt = params.get("data_type", "FLOAT")
            op = {"FLOAT": N.OP_MIX_FLOAT, "VECTOR": N.OP_MIX_VECTOR, "RGBA": N.OP_MIX_COLOR}.get(dt)
            if op is None:
                raise ValueError(f"material '{self.name}': {where}: data_type {dt!r} not supported")
        if spec.op == N.OP_NORMAL_MAP and param == 0:
            tkey = "tangent:" + str(params.get("uv_map", ""))
            extra = self.attrs.get(tkey, (-1, 0))[0]
            if extra < 0:
                self.warn(f"{where}: no tangents '{tkey}' exported: the normal map is ignored")
        if spec.op == N.OP_TEX_IMAGE or spec.op == N.OP_TEX_ENV:
            if not (0 <= extra < self.n_images):
                self.warn(f"{where}: no image: renders magenta (1, 0, 1) as Cycles")
                extra = -1
        if spec.op == N.OP_TEX_SKY and params.get("sky_type") == "HOSEK_WILKIE":
            self.left_out.add("Sky Texture HOSEK_WILKIE (needs Hosek-Wilkie's fitted coefficient "
                              "tables, not carried: reads 0)")
            self.warn(f"{where}: sky type HOSEK_WILKIE is not modelled: reads 0")
        if spec.op == N.OP_GEOMETRY:
            # the Tangent output: the Generated column (-1: none, dPdu) when read, else -2
            extra = self.attrs.get("generated", (-1, 0))[0] if (name, "Tangent") in self.linked else -2
        if spec.op == N.OP_TANGENT:
            key = ("tangent:" + str(params.get("uv_map", ""))) if param == N.TANGENT_UV else "generated"
            extra = self.attrs.get(key, (-1, 0))[0]
            if extra < 0 and param == N.TANGENT_UV:
                self.warn(f"{where}: no tangents '{key}' exported: reads 0 (as Cycles)")
        extra2 = 0
        if spec.op == N.OP_NORMAL_MAP:
            # the interpolated corner normals (object space) the tangent frame is built on
            extra2 = self.attrs.get("normal", (-1, 0))[0]
        if spec.tables is not None:
            tab = np.asarray(spec.tables(params), np.float32).reshape(-1)
            extra2 = sum(len(t) for t in self.tables)
            self.tables.append(tab)
            if op in (N.OP_RAMP, N.OP_CURVE_RGB, N.OP_CURVE_FLOAT):
                extra = len(tab)
        out = self.alloc(n_out)
        if spec.pure and all_known:
            self.fold(op, param, in_base, out, extra, extra2, n_out)
        else:
            self.emit(op, param, in_base, out, extra, extra2, writes=(out, out + n_out))
        self.memo[key] = out
        return out

    def _isotropic(self, spec, srcs):
        """Whether the closure's Anisotropic / Anisotropy input, compiled already into
        ``srcs``, is a constant that Cycles treats as isotropic (0; Glossy: |a| <= 1e-4)."""
        for j, (ident, _kind, _d) in enumerate(spec.inputs[:len(srcs)]):
            if ident in ("Anisotropic", "Anisotropy"):
                r = srcs[j]
                return bool(self.known[r]) and abs(self.regs[r]) <= 1e-4
        return True

    def inputs(self, nd, spec, where):
        """Contiguous input block of a node; (base, every input known).  A
        closure's unlinked Normal is (0, 0, 0): the evaluator then takes the
        shading normal, so the closure stays constant-foldable."""
        given = nd.get("inputs") or {}
        srcs = []
        for ident, kind, default in spec.inputs:
            if spec.closure and default == "@N":
                default = ZERO3
            elif default == "@T":
                if self._isotropic(spec, srcs):
                    default = ZERO3     # no anisotropy: the tangent is never read, keep it constant
                else:
                    self.uses.add("anisotropic")
            srcs.append(self.value(given.get(ident), kind, default, f"{where} input '{ident}'"))
        base = len(self.regs)
        known = True
        for (ident, kind, _d), src in zip(spec.inputs, srcs):
            n = SIZE[kind]
            dst = self.alloc(n)
            if all(self.known[src:src + n]):
                self.regs[dst:dst + n] = self.regs[src:src + n]
                self.known[dst:dst + n] = [True] * n
            else:
                known = False
                self.emit(N.OP_MOVE, n, src, dst, writes=(dst, dst + n))
        return base, known

    def fold(self, op, param, in_base, out, extra, extra2, n_out):
        from .svm import fold_instruction
        regs = np.asarray(self.regs, np.float64)
        tables = np.concatenate(self.tables).astype(np.float32) if self.tables else np.zeros(1, np.float32)
        res = fold_instruction(np.array([op, param, in_base, out, extra, extra2], np.int32), regs, tables)
        self.regs[out:out + n_out] = [float(x) for x in res[out:out + n_out]]
        self.known[out:out + n_out] = [True] * n_out

    def attribute_node(self, nd, params, out, where):
        t = nd["type"]
        if t == "UVMAP":
            self.attr_into("uv:" + str(params.get("uv_map", "")), 2, out, where)
        elif t == "VERTEX_COLOR":
            self.attr_into("color:" + str(params.get("layer_name", "")), 4, out, where, mode=2)
        else:
            name = str(params.get("attribute_name", ""))
            key = "color:" + name if ("color:" + name) in self.attrs else "attr:" + name
            if (params.get("attribute_type", "GEOMETRY") != "GEOMETRY"):
                self.warn(f"{where}: {params.get('attribute_type')} attributes are not exported: 0")
                key = "<none>"
            self.attr_into(key, 4 if key.startswith("color:") else 3, out, where, mode=1)

    def bump(self, name, nd, spec, where):
        """Strength, Distance, H, H(dx), H(dy), Normal, Filter Width -> OP_BUMP.

        The Height is compiled three times: at the hit and at the hit moved by
        Filter Width times dP.dx and dP.dy (OP_BUMP_ENTER param 1 / 2 reads the
        width from its IN register), as Cycles' svm_node_bump_P_dx / dy.  The
        width is the socket's value (Cycles reads it at compile time); a linked
        one is not supported (0.1 is used, with a warning)."""
        given = nd.get("inputs") or {}
        self.uses.add("bump")
        strength = self.value(given.get("Strength"), "F", 1.0, f"{where} input 'Strength'")
        dist = self.value(given.get("Distance"), "F", 1.0, f"{where} input 'Distance'")
        fwv = given.get("Filter Width", 0.1)
        if is_link(fwv):
            self.warn(f"{where}: a linked 'Filter Width' is not supported: 0.1 is used")
            fwv = 0.1
        fw = self.alloc(1, [float(check_constant(fwv, f"{where} input 'Filter Width'")[0])],
                        known=True)
        heights = []
        for st in (0, 1, 2):
            if st:
                self.emit(N.OP_BUMP_ENTER, st, fw)
            saved, self.state = self.state, (st if st else self.state)
            heights.append(self.value(given.get("Height"), "F", 1.0, f"{where} input 'Height'"))
            self.state = saved
            if st:
                self.emit(N.OP_BUMP_EXIT)
        normal = self.value(given.get("Normal"), "V", ZERO3, f"{where} input 'Normal'")
        base = self.alloc(9)
        for i, (src, n) in enumerate(((strength, 1), (dist, 1), (heights[0], 1), (heights[1], 1),
                                      (heights[2], 1))):
            self.emit(N.OP_MOVE, n, src, base + i, writes=(base + i, base + i + 1))
        self.emit(N.OP_MOVE, 3, normal, base + 5, writes=(base + 5, base + 8))
        self.emit(N.OP_MOVE, 1, fw, base + 8, writes=(base + 8, base + 9))
        out = self.alloc(3)
        self.emit(N.OP_BUMP, int(bool((nd.get("params") or {}).get("invert", False))), base, out,
                  writes=(out, out + 3))
        return out

    # -- closures -----------------------------------------------------------
    def closure(self, v, weight, where):
        """Emit the closure tree plugged into a shader socket with weight register."""
        if v is None or not is_link(v):
            return
        src, sock = v
        nd = self.g["nodes"][src]
        spec = N.spec_of(nd["type"])
        here = f"node '{src}' ({nd['type']})"
        if spec is None:
            fb = self.g.get("fallback_color")
            self.left_out.add(f"{nd['type']} node (unsupported closure)")
            self.warn(f"{here} {LEFT_OUT_NODE}: renders as a diffuse of "
                      + ("the material's viewport colour" if fb is not None else "grey 0.8"))
            spec = N.SPECS["BSDF_DIFFUSE"]
            nd = {"type": "BSDF_DIFFUSE", "inputs": {} if fb is None else {"Color": list(fb)[:3]}}
        if not spec.closure:
            # a colour linked into a shader socket: Cycles makes it an emission
            col = self.value(v, "C", None, f"{here} output '{sock}' as a shader")
            base = self.alloc(4, [0, 0, 0, 1.0], known=True)
            self.emit(N.OP_MOVE, 3, col, base, writes=(base, base + 3))
            self.emit(N.OP_CL_EMISSION, 0, base, 0, weight)
            self.uses.add("emission")
            return
        given = nd.get("inputs") or {}
        t = nd["type"]
        if t == "MIX_SHADER":
            fac = self.value(given.get("Fac"), "F", 0.5, f"{here} input 'Fac'")
            w = self.alloc(2)
            self.emit(N.OP_WMIX, 0, fac, w, weight, writes=(w, w + 2))
            self.closure(given.get("Shader"), w, where)
            self.closure(given.get("Shader_001"), w + 1, where)
            return
        if t == "ADD_SHADER":
            self.closure(given.get("Shader"), weight, where)
            self.closure(given.get("Shader_001"), weight, where)
            return
        if t == "BSDF_PRINCIPLED":
            for ident, dflt in N.PRINCIPLED_LEFT_OUT.items():
                val = given.get(ident)
                if val is not None and (is_link(val) or check_constant(val, here)[:len(np.atleast_1d(dflt))]
                                        != tuple(np.atleast_1d(dflt).astype(float))):
                    approx = PRINCIPLED_APPROXIMATED.get(ident)
                    if approx is not None:
                        self.warn(f"{here}: {approx} (Lambert of the base colour, no random walk)")
                        self.left_out.add(f"Principled BSDF: {approx}")
                    else:
                        self.warn(f"{here}: '{ident}' is not modelled (left out)")
                        self.left_out.add(f"Principled BSDF {ident}")
        in_base, _known = self.inputs(nd, spec, here)
        param, _ = spec.param(nd.get("params") or {}) if spec.param is not None else (0, 0)
        self.emit(spec.op, param, in_base, 0, weight)
        self.uses.add({N.OP_CL_TRANSPARENT: "transparent", N.OP_CL_EMISSION: "emission",
                       N.OP_CL_BACKGROUND: "emission"}.get(spec.op, "bsdf"))
        self.uses.add(t.lower())
        if t == "BSDF_PRINCIPLED":          # alpha < 1 is transparent, a strength != 0 emits
            for ident, what, idle in (("Alpha", "transparent", 1.0), ("Emission Strength", "emission", 0.0)):
                val = given.get(ident)
                if val is not None and (is_link(val) or check_constant(val, here)[0] != idle):
                    self.uses.add(what)


def _output_slot(spec, nd, sock):
    off = 0
    outs = spec.outputs
    for ident, kind in outs:
        if ident == sock:
            return off, kind
        off += SIZE[kind]
    return None, None


def _convert_const(vals, kind, from_kind=None):
    """Constant tuple -> the register values of ``kind``."""
    if kind == "F":
        if len(vals) == 1:
            return [vals[0]]
        if from_kind == "V":
            return [(vals[0] + vals[1] + vals[2]) / 3.0]
        return [rgb_to_float_luminance(vals[0], vals[1], vals[2])]
    if len(vals) == 1:
        return [vals[0]] * 3
    if len(vals) == 2:
        return [vals[0], vals[1], 0.0]
    return list(vals[:3])


def compile_graph(graph, attrs=None, n_images=0, name="material", world=False):
    """Program of one material graph (module doc); ``world``: the World's graph, shaded
    for a ray direction as Cycles' shader_setup_from_background (P = the direction,
    N = Ng = I = -direction, no object or primitive): Generated defaults to P, UV reads 0."""
    warnings = []
    flat = flatten(graph, f"{'world' if world else 'material'} '{name}'", warnings)
    c = _Compiler(flat, attrs or {}, n_images, name)
    c.world = world
    c.warnings.extend(warnings)
    w = c.alloc(1, [1.0], known=True)
    surface = flat["output"].get("Surface")
    if surface is not None and not is_link(surface):
        c.warn("Surface is a constant, not a shader: black")
        surface = None
    c.closure(surface, w, "output")
    regs = np.asarray(c.regs if c.regs else [0.0], np.float32)
    tables = [t for t in c.tables]
    consts = np.concatenate([regs] + tables).astype(np.float32) if tables else regs
    ops = np.asarray(c.ops, np.int32).reshape(-1, 6)
    closure_ops = (N.OP_CL_PRINCIPLED, N.OP_CL_DIFFUSE, N.OP_CL_GLOSSY, N.OP_CL_GLASS,
                   N.OP_CL_REFRACTION, N.OP_CL_TRANSPARENT, N.OP_CL_TRANSLUCENT, N.OP_CL_SHEEN,
                   N.OP_CL_EMISSION, N.OP_CL_HOLDOUT, N.OP_CL_BACKGROUND, N.OP_WMIX, N.OP_NOP)
    constant = all(int(o[0]) in closure_ops for o in ops)   # MOVEs exist only for varying values
    return Program(ops=ops, consts=consts, nreg=max(len(c.regs), 1), constant=constant,
                   uses=c.uses, warnings=c.warnings, left_out=c.left_out, name=name)
