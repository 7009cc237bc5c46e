"""Node materials: graph description -> compiled programs -> one evaluator.

See README.md beside this file.  The entry point for integrators is
``ShaderTable`` (built once per scene by ``Scene.shader_table()``):

* ``table.data`` — the tuple ``eval_closure`` / ``shade_row`` take;
* ``table.bsdf_rows(mt)`` — the BSDF table with every constant node material's
  row replaced by its evaluated closure (those cost nothing per hit);
* ``table.varying`` — (M,) bool: materials evaluated per hit;
* ``table.max_regs`` — the register scratch each thread needs.
"""
from dataclasses import dataclass, field

import numpy as np

from ..bsdf import layout as L
from .closure import CL_EMIT, CL_SIZE, CT_SIZE, classic_row, coat_under, finish  # noqa: F401
from .compiler import Program, compile_graph  # noqa: F401
from .graph import flatten, link, node, validate  # noqa: F401
from .hit import SD_SIZE  # noqa: F401

PROG_OP0, PROG_NOPS, PROG_C0, PROG_NREG, PROG_CONST = range(5)
REPRESENTATIVE_HITS = 64       # hits a varying material is averaged over for the Materials row


@dataclass
class ShaderTable:
    """Every material's program, concatenated (README section 3)."""
    ops: np.ndarray                 # (N, 6) int32
    consts: np.ndarray              # (K,) float32
    prog: np.ndarray                # (M, 5) int32
    cattr: np.ndarray               # (T, 3, A) float32 corner attributes
    objinfo: np.ndarray             # (O + 1, 21) float32 (svm.OI_*): the objects, then camera_row
    atlas: object                   # texture.Atlas
    programs: list                  # Program or None per material
    const_rows: np.ndarray          # (M, MT_SIZE) float64: evaluated constant rows (NaN: none)
    warnings: list = field(default_factory=list)
    world_index: int = -1           # prog row of a varying world program; -1: none
    world_const: np.ndarray = None  # (3,) radiance of a world graph that folds to a constant
    world_program: object = None    # its Program

    @property
    def varying(self):
        return self.prog[:len(self.programs), PROG_NOPS] > 0

    @property
    def any_varying(self):
        return bool(self.varying.any())

    @property
    def max_regs(self):
        return int(max(self.prog[:, PROG_NREG].max(initial=1), 1))

    tri_object: np.ndarray = None   # (T + 1,) int32 object id per triangle (Object Info), then
    #                                 the first instance row or -1 (build_table._tri_object)

    @property
    def data(self):
        a = self.atlas
        return (self.ops, self.consts, self.prog, self.cattr, self.objinfo, a.u8, a.u16, a.f32, a.info,
                self.tri_object)

    def uses(self, what):
        """Materials whose program uses ``what`` ("transparent", "bump", ...)."""
        return [i for i, p in enumerate(self.programs) if p is not None and what in p.uses]

    def left_out(self):
        """What the node materials ask for that the closures do not model, one
        line each, with the materials that ask (compile warnings say where)."""
        by = {}
        for p in self.programs + [self.world_program]:
            if p is None:
                continue
            for what in sorted(p.left_out):
                by.setdefault(what, []).append(p.name)
        return [f"{what} ({', '.join(repr(n) for n in names[:4])}{', ...' if len(names) > 4 else ''})"
                for what, names in by.items()] + list(getattr(self.atlas, "left_out", []))

    def stats(self):
        """stats["shader"]: materials evaluated per hit, instructions, texture memory."""
        return {"node_materials": int(sum(p is not None for p in self.programs)),
                "varying": int(self.varying.sum()), "instructions": int(self.prog[:, 1].sum()),
                "images": len(self.atlas.names), "texture_bytes": int(self.atlas.nbytes)}

    def bsdf_rows(self, mt):
        """``mt`` with the constant node materials' rows replaced (a copy)."""
        out = np.array(mt, np.float64)
        have = ~np.isnan(self.const_rows[:, 0])
        out[:len(have)][have] = self.const_rows[have]
        return out


def empty_atlas():
    from .texture import build_atlas
    return build_atlas([])


def camera_row(camera_matrix, plane=None, ortho=False):
    """The object-info row that Texture Coordinate's Camera and Window outputs
    read: OI_INV = world -> camera 3x4, Cycles' worldtocamera — the camera's
    matrix with its scale cleared and local Z flipped (+Z in front of the
    camera); slots 0-3 the view plane (left, right, bottom, top; camera.view_plane:
    at z = 1 for a perspective camera) and slot 4 1 for an orthographic camera,
    so that Window is the point's position on the frame, 0..1 (Cycles' NDC).
    Without a plane Window reads 0."""
    m = np.asarray(camera_matrix, np.float64).reshape(4, 4)
    r = m[:3, :3] / np.maximum(np.linalg.norm(m[:3, :3], axis=0), 1e-30)
    r = r * np.array([1.0, 1.0, -1.0])
    w2c = np.concatenate([r.T, -(r.T @ m[:3, 3])[:, None]], axis=1)
    row = np.zeros(21, np.float32)
    row[9:21] = w2c.reshape(-1)
    if plane is not None:
        row[0:4] = plane
        row[4] = 1.0 if ortho else 0.0
    return row


def _camera_row(camera, camera_matrix):
    if camera is not None:
        from ..camera import view_plane
        from ..scene import CAMERA_ORTHO
        return camera_row(camera.matrix, view_plane(camera), camera.kind == CAMERA_ORTHO)
    return camera_row(np.eye(4) if camera_matrix is None else camera_matrix)


def _tri_object(object_index, T, instance_base):
    """(max(T, 1) + 1,) int32: the object id per triangle, then the Object Info row
    of instance 0 (-1 without instances: an instance hit keeps its prototype's row)."""
    ids = np.zeros(max(T, 1), np.int32) if object_index is None or T == 0 else \
        np.asarray(object_index, np.int32)
    return np.ascontiguousarray(np.concatenate(
        [ids, [-1 if instance_base is None else int(instance_base)]]), np.int32)


def build_table(graphs, materials_count, images=(), attributes=None, object_info=None,
                triangles=None, names=None, object_index=None, camera_matrix=None, camera=None,
                world=None, instance_base=None):
    """Compile the node materials of a scene.

    graphs: list (one per material row) of graph dicts or None (the Materials
    row as given); attributes: {key: (T, 3, k) float32}; object_info (O, 21), or
    (O + N, 21) with instances: the instances' rows from row ``instance_base`` = O on
    (Scene.info_rows; an instance hit reads row O + its instance index, through
    ``tri_object``'s last entry);
    camera_matrix: the camera's camera-to-world 4x4 (Texture Coordinate > Camera;
    its row is appended after the objects' rows, objinfo[-1]); camera: the scene's
    engine.Camera instead (its matrix, and its view plane for Texture Coordinate >
    Window); world: the World's graph (compiled for ray directions, its program in
    the row after the materials' — ``table.world_index`` — or, when it folds to a
    constant, ``table.world_const``).
    """
    from .svm import run_program
    from .texture import build_atlas
    names = names or [f"material{i}" for i in range(materials_count)]
    attributes = attributes or {}
    T = 0 if triangles is None else len(triangles)
    cols, keys, off = [], {}, 0
    for key in sorted(attributes):
        a = np.asarray(attributes[key], np.float32)
        if a.ndim != 3 or a.shape[:2] != (T, 3):
            raise ValueError(f"attributes['{key}']: expected shape ({T}, 3, k), got {a.shape}")
        if not np.all(np.isfinite(a)):
            i = int(np.argwhere(~np.isfinite(a))[0][0])
            raise ValueError(f"attributes['{key}'][{i}]: not finite")
        keys[key] = (off, a.shape[2])
        cols.append(a)
        off += a.shape[2]
    # "uv:" / "color:" name the active layer too
    cattr = np.ascontiguousarray(np.concatenate(cols, axis=2)) if cols else np.zeros((max(T, 1), 3, 1), np.float32)
    atlas = build_atlas(list(images))
    warnings = list(atlas.warnings)
    n_rows = max(materials_count, 1)
    ops, consts, prog, programs = [], [], np.zeros((n_rows + (world is not None), 5), np.int32), []
    n_ops = n_consts = 0
    wprog = None
    for m in range(materials_count + (world is not None)):
        if m == materials_count:                    # the world, after the materials
            wprog = p = compile_graph(world, {}, len(images), "World", world=True)
            warnings.extend(p.warnings)
            prog[n_rows] = (n_ops, len(p.ops), n_consts, p.nreg, int(p.constant))
            ops.append(p.ops)
            consts.append(p.consts)
            n_ops += len(p.ops)
            n_consts += len(p.consts)
            break
        g = graphs[m] if graphs is not None and m < len(graphs) else None
        if g is None:
            programs.append(None)
            continue
        p = compile_graph(g, keys, len(images), names[m])
        warnings.extend(p.warnings)
        programs.append(p)
        prog[m] = (n_ops, len(p.ops), n_consts, p.nreg, int(p.constant))
        ops.append(p.ops)
        consts.append(p.consts)
        n_ops += len(p.ops)
        n_consts += len(p.consts)
    ops_a = np.ascontiguousarray(np.concatenate(ops) if ops else np.zeros((1, 6), np.int32), np.int32)
    consts_a = np.ascontiguousarray(np.concatenate(consts) if consts else np.zeros(1, np.float32), np.float32)
    objinfo = np.zeros((1, 21), np.float32) if object_info is None else \
        np.ascontiguousarray(object_info, np.float32).reshape(-1, 21)
    objinfo = np.ascontiguousarray(np.concatenate(
        [objinfo, _camera_row(camera, camera_matrix)[None]]), np.float32)
    table = ShaderTable(ops=ops_a, consts=consts_a, prog=prog, cattr=cattr, objinfo=objinfo,
                        atlas=atlas, programs=programs,
                        const_rows=np.full((max(materials_count, 1), L.MT_SIZE), np.nan),
                        warnings=warnings,
                        tri_object=_tri_object(object_index, T, instance_base))
    # constant programs: evaluate once; their instruction count drops to 0
    sd = np.zeros(SD_SIZE)
    sd[3:6] = (0.0, 0.0, 1.0)
    sd[9:12] = (0.0, 0.0, 1.0)
    regs = np.zeros(table.max_regs + 1)
    cl = np.zeros(CL_SIZE)
    row = np.zeros((1, L.MT_SIZE))
    data = table.data
    for m, p in enumerate(programs):
        if p is None or not p.constant:
            continue
        run_program(data[0], data[1], prog[m, 0], prog[m, 1], prog[m, 2], prog[m, 3], regs, sd, cl,
                    data[3], data[4], data[5], data[6], data[7], data[8])  # noqa: E501
        finish(cl, row, 0)
        table.const_rows[m] = row[0]
        prog[m, PROG_NOPS] = 0
    if wprog is not None:
        table.world_program = wprog
        if wprog.constant:
            from .hit import fill_background
            fill_background(sd, 0.0, 0.0, 1.0, 1)
            run_program(data[0], data[1], prog[n_rows, 0], prog[n_rows, 1], prog[n_rows, 2],
                        prog[n_rows, 3], regs, sd, cl, data[3], data[4], data[5], data[6], data[7],
                        data[8])
            table.world_const = np.array(cl[CL_EMIT:CL_EMIT + 3], np.float64)
            prog[n_rows, PROG_NOPS] = 0
        else:
            table.world_index = n_rows
    return table, keys


def eval_rows(table, scene, prims, us, vs):
    """(n, MT_SIZE) BSDF rows of the faces ``prims`` at barycentrics (us, vs),
    seen along their normals; constant materials read their row."""
    from .svm import eval_at_points
    prims = np.asarray(prims, np.int32)
    mats = scene.material[prims].astype(np.int32)
    rows = np.empty((len(prims), L.MT_SIZE))
    var = table.varying[mats]
    const = ~var
    rows[const] = table.const_rows[mats[const]]
    if var.any():
        fn = scene.face_normals().astype(np.float64)
        sel = np.flatnonzero(var)
        out = np.empty((len(sel), L.MT_SIZE))
        eval_at_points(table.data, mats[sel], prims[sel], np.asarray(us, np.float64)[sel],
                       np.asarray(vs, np.float64)[sel], scene.vertices, scene.triangles,
                       np.ascontiguousarray(fn[prims[sel]]), out)
        rows[sel] = out
    return rows


def derive_material_rows(scene, table):
    """Fill the Materials rows of node materials from their closures (constant
    graphs exactly; varying ones averaged over up to REPRESENTATIVE_HITS face
    centres), so every reader of ``scene.materials`` (the plan, radiosity's
    emission, the light sampler's emitter table) sees them."""
    m = scene.materials
    rows = {}
    for i, p in enumerate(table.programs):
        if p is None:
            continue
        if not table.varying[i]:
            rows[i] = table.const_rows[i]
            continue
        faces = np.flatnonzero(scene.material == i)
        if faces.size == 0:
            rows[i] = None
            continue
        pick = faces[np.linspace(0, faces.size - 1, min(faces.size, REPRESENTATIVE_HITS)).astype(int)]
        third = np.full(pick.size, 1.0 / 3.0)
        rows[i] = eval_rows(table, scene, pick, third, third).mean(axis=0)
    ct = np.zeros((1, CT_SIZE))
    bs = np.zeros((1, L.MT_SIZE))
    from .closure import CT_EMIT, CT_IOR, CT_KA, CT_KD, CT_KS, CT_MIRROR, CT_N, CT_TRANS
    for i, r in rows.items():
        if r is None:
            continue
        bs[0] = r
        classic_row(bs, 0, ct, 0)
        wl, wm, wg = r[L.MT_WLAYER], r[L.MT_METAL], r[L.MT_WGLASS]
        diff = r[L.MT_DIFF:L.MT_DIFF + 3] + r[L.MT_TRANSL:L.MT_TRANSL + 3]
        base = wl * r[L.MT_BASE:L.MT_BASE + 3] + diff + wm * r[L.MT_MCOL:L.MT_MCOL + 3] \
            + wg * r[L.MT_TCOL:L.MT_TCOL + 3]
        base = base * np.array([coat_under(bs, 0, k) for k in range(3)])     # under a Principled Coat
        total = wl + wm + wg + (max(0.0, 1.0 - (wl + wm + wg)) if diff.max() > 0 else 0.0)
        m.base_color[i] = np.clip(base, 0, None)
        glossy = wm > 0 or wg > 0 or (wl > 0 and r[L.MT_F0] > 0)     # a GGX lobe at all
        m.roughness[i] = np.clip(np.sqrt(r[L.MT_ALPHA]), 0, 1) if glossy else 0.0
        m.metallic[i] = np.clip(wm / total, 0, 1) if total > 0 else 0.0
        m.transmission[i] = np.clip(r[L.MT_TRANS], 0, 1)
        m.specular[i] = 0.5 if r[L.MT_F0] > 0 else 0.0
        m.multiscatter[i] = float(r[L.MT_MS] > 0.5)
        m.ka[i] = ct[0, CT_KA:CT_KA + 3]
        m.kd[i] = ct[0, CT_KD:CT_KD + 3]
        m.ks[i] = ct[0, CT_KS:CT_KS + 3]
        m.n[i] = ct[0, CT_N]
        m.mirror[i] = ct[0, CT_MIRROR:CT_MIRROR + 3]
        m.transmittance[i] = ct[0, CT_TRANS:CT_TRANS + 3]
        m.ior[i] = max(ct[0, CT_IOR], 1e-3)
        m.emission[i] = np.clip(ct[0, CT_EMIT:CT_EMIT + 3], 0, None)   # the table stays >= 0
