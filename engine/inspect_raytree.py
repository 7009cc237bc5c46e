"""The ray tree of one pixel, node by node (``illum raytree SCENE --pixel X,Y``).

WHITTED's kernel (engine/integrators/raytree.py, ``trace_tree``) keeps its
tree on an explicit stack and sums it as it goes; nothing of the tree
survives.  This module re-traces ONE camera sample of one pixel in plain
Python with the kernel's own pieces — the same packed scene the integrator
builds (``Whitted(ctx)``: materials, lights, plan flags, world), the same
traversal (``scene_closest``), hit frames, local model (``direct_light``
called per light, ``world_direct``, ``ambient_at``), background, Snell /
Fresnel / total internal reflection, ray offsets, node ids and the same
termination rules (``_push``: depth limit, contribution cut-off) — and
records every ray as a node:

    kind         camera / reflection / refraction / shadow
    depth        0 for the camera ray (shadow rays: their surface's depth)
    weight       (r, g, b) product of the reflectances from the pixel down
    hit          object, material, distance, point — or None (a miss)
    local        (r, g, b) radiance the node adds itself: emission + ka·Ia
                 at a hit (its lights are its shadow-ray children), that
                 light's term Ii·(kd (L·N) + ks spec) at a shadow ray, the
                 background on a miss
    contribution weight × local (or × background on a miss): what the node
                 puts into the pixel
    cut          why the ray tree stops here: "miss", "depth limit",
                 "contribution cut-off", "occluded", "light behind surface",
                 "total internal reflection" (on the refraction that became a
                 reflection), or None

so that Σ contribution over the nodes is the pixel's radiance for that
sample — tests/test_inspect_raytree.py checks it against the WHITTED render.
Only WHITTED trees in RGB are inspected (DISTRIBUTED samples lobes and
lights; spectral mode sums wavelengths): other settings raise ValueError.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import asdict, dataclass, field

import numpy as np

KIND_NAMES = {0: "camera", 1: "reflection", 2: "refraction", 3: "glossy"}


@dataclass
class Node:
    id: int                     # index in RayTree.nodes
    parent: int                 # -1 for the camera ray
    kind: str                   # camera / reflection / refraction / shadow
    depth: int
    weight: list                # (3,) product of reflectances from the pixel
    origin: list
    direction: list
    hit: dict | None = None     # object, material, t, point (None: a miss or a free shadow ray)
    local: list = field(default_factory=lambda: [0.0, 0.0, 0.0])
    contribution: list = field(default_factory=lambda: [0.0, 0.0, 0.0])
    cut: str | None = None
    light: str | None = None    # shadow rays: the light's name


@dataclass
class RayTree:
    pixel: tuple
    sample: int
    nodes: list
    radiance: list              # (3,) Σ contribution

    def as_dict(self):
        return {"pixel": list(self.pixel), "sample": self.sample, "radiance": self.radiance,
                "nodes": [asdict(n) for n in self.nodes]}


def _context(scene, settings):
    """The RenderContext render() builds, and the WHITTED integrator on it."""
    from .accel.instance import SceneAccel
    from .camera import pack_camera
    from .film import Film
    from .integrators.whitted import Whitted
    from .modespec import value
    from .plan import RenderPlan, make_plan
    from .render import RenderContext, region_of
    prune = settings.options.get("prune", True)
    plan = make_plan(scene, settings) if prune else RenderPlan()
    accel = SceneAccel.build(scene)
    cam = scene.camera
    film = Film(cam.width, cam.height, settings.filter, settings.filter_width)
    film.opaque = not bool(value(settings.options, "film_transparent"))
    stats = {"warnings": [], "timings": {}}
    ctx = RenderContext(scene, settings, accel.base, pack_camera(cam), film, region_of(cam), stats, [],
                        lambda: False, lambda f, m: None, plan, accel)
    return ctx, Whitted(ctx)


def _names(scene, prim, k):
    if k >= 0:
        obj = f"instance slot {k}"
    elif scene.object_index is not None and scene.object_names:
        oi = int(scene.object_index[prim])
        obj = scene.object_names[oi] if 0 <= oi < len(scene.object_names) else f"object {oi}"
    else:
        obj = f"triangle {prim}"
    m = int(scene.material[prim])
    names = scene.materials.names or []
    return obj, (names[m] if m < len(names) else f"material {m}")


class RayTreeInspector:
    """The WHITTED integrator's packed scene, prepared once; ``trace(x, y, sample)``
    re-traces one camera sample of a pixel as a RayTree (module doc)."""

    def __init__(self, scene, settings=None):
        from .render import RenderSettings
        settings = (settings or RenderSettings(mode="WHITTED")).validate()
        if settings.mode != "WHITTED":
            raise ValueError(f"settings.mode = {settings.mode!r}: the ray-tree inspector traces WHITTED trees")
        self.scene, self.settings = scene, settings
        self.ctx, self.itg = _context(scene, settings)
        if self.itg.spectral:
            raise ValueError("options['spectral']: the ray-tree inspector traces RGB trees only")
        if self.itg.adaptive:
            raise ValueError("options['adaptive']: the ray-tree inspector traces one sample, "
                             "not adaptive subdivision")
        lt = scene.lights
        names = [n for n, k in zip(lt.names or [f"light {i}" for i in range(lt.count)], lt.kind)
                 if int(k) != 0]                     # the integrator drops AMBIENT lights
        self.light_names = names + [f"emissive triangle {i}" for i in range(len(self.itg.lp) - len(names))]

    def trace(self, x, y, sample=0):
        return _trace(self, int(x), int(y), int(sample))


def trace_pixel(scene, settings, x, y, sample=0):
    """RayTree of sample ``sample`` of pixel (x, y) (x from the left, y from the
    top, as the image) under WHITTED ``settings`` (see the module doc)."""
    return RayTreeInspector(scene, settings).trace(x, y, sample)


def _trace(ins, x, y, sample):
    from .aa import aa_sample
    from .accel.offset import spawn
    from .camera import C_APERTURE, camera_ray
    from .film import filter_sample
    from .integrators import raytree as R
    from .integrators.common import ESCAPE_NONE, escapes, hit_frame
    from .lights import light_incident
    from .motion import hit_matrix, new_mats, scene_any, scene_closest, slot_instance
    from .sampling import DIM_LENS_U, DIM_LENS_V, pixel_key, rand
    from .shader.closure import CL_SIZE, classic_row
    from .shader.hit import RAY_CAMERA, RAY_GLOSSY, RAY_REFLECT, RAY_SINGULAR, RAY_TRANSMIT, SD_SIZE
    from .shader.svm import shade_hit
    from .bsdf.layout import MT_SIZE as BSDF_SIZE
    from .world import ambient_at, background

    scene, settings, ctx, itg = ins.scene, ins.settings, ins.ctx, ins.itg
    cam = scene.camera
    if not (0 <= x < cam.width and 0 <= y < cam.height):
        raise ValueError(f"pixel ({x}, {y}) is outside the {cam.width}x{cam.height} image")
    if not 0 <= sample < itg.samples_per_pixel:
        raise ValueError(f"sample {sample}: the pixel has samples 0..{itg.samples_per_pixel - 1}")
    prm, mt, lp, lx = itg.prm, itg.mt, itg.lp, itg.lx
    bvh, mo, nmov = itg.bvh_data, itg.motion.data, itg.motion.count
    mats = new_mats(nmov)
    shd = itg.shade.data
    scr = (np.zeros(SD_SIZE), np.zeros(itg.shade.max_regs + 1), np.zeros(CL_SIZE), np.zeros((1, BSDF_SIZE)),
           np.zeros((1, R.MT_SIZE)), itg.tsp)
    verts, tris, shn, smooth, mat = scene.vertices, scene.triangles, itg.shn, scene.smooth, scene.material
    cnt = np.zeros(R.C_SIZE, np.int64)
    rec = np.zeros((0, R.REC_SIZE), np.float32)
    rpos = np.zeros(2, np.int64)
    lam = 0.0
    spd = R.SPD
    maxd, cutoff = int(prm[R.P_MAXD]), float(prm[R.P_CUTOFF])
    fresnel = prm[R.P_FRESNEL] > 0.0
    escape = int(prm[R.P_ESCAPE])
    lnames = ins.light_names

    # -- the camera sample (tree_rows / trace_camera) --------------------------
    key = pixel_key(settings.seed, y * cam.width + x)
    ux, uy = aa_sample(int(prm[R.P_AA]), int(prm[R.P_AA_N]), sample, key)
    fx = x + 0.5 + filter_sample(ctx.film.table, ux)
    fy = y + 0.5 + filter_sample(ctx.film.table, uy)
    lu = lv = 0.5
    if ctx.cam[C_APERTURE] > 0.0:
        lu, lv = rand(key, sample, DIM_LENS_U), rand(key, sample, DIM_LENS_V)
    ox, oy, oz, dx, dy, dz, tmin, tmax = camera_ray(ctx.cam, fx, fy, lu, lv)
    ox, oy, oz = ox + dx * tmin, oy + dy * tmin, oz + dz * tmin

    nodes: list[Node] = []

    def add(**kw):
        n = Node(id=len(nodes), **kw)
        nodes.append(n)
        return n

    def vec(*a):
        return [float(v) for v in a]

    def push(parent, kind, depth, nid, o, d, w, escaped):
        """_push's rules; the child is recorded either way (a cut child is a leaf)."""
        c = max(w)
        if not c > 0.0:
            return
        n = add(parent=parent, kind=KIND_NAMES[kind], depth=depth, weight=vec(*w), origin=vec(*o),
                direction=vec(*d))
        if depth > maxd:
            n.cut = "depth limit"
        elif c < cutoff:
            n.cut = "contribution cut-off"
        else:
            stack.append((n, kind, nid, tuple(o), tuple(d), tuple(w), -1.0 if escaped else math.inf))

    root = add(parent=-1, kind="camera", depth=0, weight=[1.0, 1.0, 1.0], origin=vec(ox, oy, oz),
               direction=vec(dx, dy, dz))
    stack = [(root, R.KIND_CAMERA, 0, (ox, oy, oz), (dx, dy, dz), (1.0, 1.0, 1.0), tmax - tmin)]
    while stack:
        node, kind, nid, (rox, roy, roz), (rdx, rdy, rdz), (wr, wg, wb), rtmax = stack.pop()
        depth = node.depth
        if rtmax < 0.0:
            t, prim, u, v, k = math.inf, -1, 0.0, 0.0, -1
        else:
            t, prim, u, v, k = scene_closest(bvh, mo, mats, nmov, rox, roy, roz, rdx, rdy, rdz, rtmax)
        if prim < 0:
            er, eg, eb = background(shd, itg.world, scr[0], scr[1], scr[2], rdx, rdy, rdz,
                                    RAY_CAMERA if kind == R.KIND_CAMERA else RAY_REFLECT | RAY_GLOSSY)
            node.local = vec(er, eg, eb)
            node.contribution = vec(wr * er, wg * eg, wb * eb)
            node.cut = "miss"
            continue
        px, py, pz, gx, gy, gz, nx, ny, nz = hit_frame(verts, tris, shn, smooth, prim, u, v,
                                                       hit_matrix(bvh, mats, nmov, k), k)
        obj, mname = _names(scene, int(prim), int(k))
        node.hit = {"object": obj, "material": mname, "t": float(t), "point": vec(px, py, pz),
                    "triangle": int(prim)}
        front = rdx * gx + rdy * gy + rdz * gz < 0.0
        sg = 1.0 if front else -1.0
        gx, gy, gz, nx, ny, nz = sg * gx, sg * gy, sg * gz, sg * nx, sg * ny, sg * nz
        if nx * gx + ny * gy + nz * gz < 0.0:
            nx, ny, nz = -nx, -ny, -nz
        m = int(mat[prim])
        tab, mi = mt, m
        if shd[2][m, 1] > 0:                    # a node material that varies: evaluate it here
            ray = RAY_CAMERA if kind == R.KIND_CAMERA else (
                RAY_TRANSMIT | RAY_SINGULAR if kind == R.KIND_REFRACT else RAY_REFLECT | RAY_SINGULAR | RAY_GLOSSY)
            _t, _i, nx, ny, nz = shade_hit(shd, scr[3], m, scr[0], scr[1], scr[2], scr[3], verts, tris, prim,
                                           u, v, px, py, pz, gx, gy, gz, nx, ny, nz, rdx, rdy, rdz, front,
                                           slot_instance(nmov, k), ray, t, t, itg.spread)
            classic_row(scr[3], 0, scr[4], 0)
            tab, mi = scr[4], 0
        er, eg, eb = tab[mi, R.MT_EMIT:R.MT_EMIT + 3]
        kar, kag, kab = tab[mi, R.MT_KA:R.MT_KA + 3]
        iar, iag, iab = ambient_at(itg.ia, nx, ny, nz)
        nkey = R.node_key(key, nid)
        if prm[R.P_WORLD_M] > 0.0 and kar + kag + kab > 0.0:
            war, wag, wab = R.world_direct(bvh, mo, mats, nmov, shd, scr, scr[5], itg.world, prm, px, py, pz,
                                           nx, ny, nz, gx, gy, gz, nkey, sample, cnt, rec, rpos, verts, tris,
                                           shn, smooth, mat)
            iar, iag, iab = iar + war, iag + wag, iab + wab
        loc = [er + kar * iar, eg + kag * iag, eb + kab * iab]
        node.local = vec(*loc)
        node.contribution = vec(wr * loc[0], wg * loc[1], wb * loc[2])
        if float(np.sum(tab[mi, R.MT_KD:R.MT_KD + 3]) + np.sum(tab[mi, R.MT_KS:R.MT_KS + 3])) > 0.0:
            for i in range(lp.shape[0]):
                lr, lg, lb = R.direct_light(bvh, mo, mats, nmov, lp[i:i + 1], lx[i:i + 1], prm, spd, lam, tab, mi,
                                            px, py, pz, nx, ny, nz, gx, gy, gz, sg, -rdx, -rdy, -rdz, nkey,
                                            sample, cnt, rec, rpos, shd, scr, scr[5], verts, tris, shn, smooth,
                                            mat)
                ir, ig, ib, wx, wy, wz, dist = light_incident(lp, i, px, py, pz)
                side = 1.0 if gx * wx + gy * wy + gz * wz >= 0.0 else -1.0
                qo = spawn(bvh, px, py, pz, side * gx, side * gy, side * gz)
                sh = add(parent=node.id, kind="shadow", depth=depth, weight=vec(wr, wg, wb), origin=vec(*qo),
                         direction=vec(wx, wy, wz), light=lnames[i] if i < len(lnames) else f"light {i}",
                         local=vec(lr, lg, lb), contribution=vec(wr * lr, wg * lg, wb * lb))
                if lr == 0.0 and lg == 0.0 and lb == 0.0:
                    if side * sg < 0.0 or nx * wx + ny * wy + nz * wz <= 0.0:
                        sh.cut = "light behind surface"
                    else:
                        tmx = dist * (1.0 - R.SHADOW_EPS) if dist < math.inf else math.inf
                        tt, pp, _u, _v, kk = scene_closest(bvh, mo, mats, nmov, *qo, wx, wy, wz, tmx)
                        if pp >= 0:
                            o2, m2 = _names(scene, int(pp), int(kk))
                            sh.hit = {"object": o2, "material": m2, "t": float(tt), "triangle": int(pp)}
                            sh.cut = "occluded"
                        elif scene_any(bvh, mo, mats, nmov, *qo, wx, wy, wz, tmx) or int(prm[R.P_VIS]) != 1:
                            sh.cut = "occluded"
        # -- children, in trace_tree's order --------------------------------
        krr, krg, krb = tab[mi, R.MT_MIRROR:R.MT_MIRROR + 3]
        ktr, ktg, ktb = tab[mi, R.MT_TRANS:R.MT_TRANS + 3]
        has_t = ktr + ktg + ktb > 0.0
        has_r = krr + krg + krb > 0.0
        if not (has_t or has_r):
            continue
        ior = tab[mi, R.MT_IOR]
        cos_i = -(rdx * nx + rdy * ny + rdz * nz)
        if cos_i < 0.0:
            nx, ny, nz = gx, gy, gz
            cos_i = -(rdx * nx + rdy * ny + rdz * nz)
        rx, ry, rz = rdx + 2.0 * cos_i * nx, rdy + 2.0 * cos_i * ny, rdz + 2.0 * cos_i * nz
        d1 = depth + 1
        if has_t:
            n1, n2 = (1.0, ior) if front else (ior, 1.0)
            tx, ty, tz, ci, ct, ok = R.refract(rdx, rdy, rdz, nx, ny, nz, n1 / n2)
            if not ok:
                add(parent=node.id, kind="refraction", depth=d1, weight=vec(wr * ktr, wg * ktg, wb * ktb),
                    origin=vec(px, py, pz), direction=vec(rdx, rdy, rdz),
                    cut="total internal reflection")        # its weight goes to the reflected ray
                krr, krg, krb = (1.0, 1.0, 1.0) if fresnel else (krr + ktr, krg + ktg, krb + ktb)
                has_r = True
            else:
                if fresnel:
                    f = R.fresnel_dielectric(ci, ct, n1, n2)
                    krr, krg, krb = f, f, f
                    ktr, ktg, ktb = (1.0 - f) * ktr, (1.0 - f) * ktg, (1.0 - f) * ktb
                    has_r = True
                cgl = tx * gx + ty * gy + tz * gz
                if cgl < 0.0:
                    q = spawn(bvh, px, py, pz, -gx, -gy, -gz)
                    push(node.id, R.KIND_REFRACT, d1, R.child_id(nid, 1), q, (tx, ty, tz),
                         (wr * ktr, wg * ktg, wb * ktb), escape != ESCAPE_NONE and escapes(escape, front, cgl))
        q = spawn(bvh, px, py, pz, gx, gy, gz)
        if has_r:
            cgl = rx * gx + ry * gy + rz * gz
            if cgl > 0.0:
                push(node.id, R.KIND_REFLECT, d1, R.child_id(nid, 0), q, (rx, ry, rz),
                     (wr * krr, wg * krg, wb * krb), escape != ESCAPE_NONE and escapes(escape, front, cgl))
    rad = [float(sum(n.contribution[c] for n in nodes)) for c in range(3)]
    return RayTree(pixel=(int(x), int(y)), sample=int(sample), nodes=nodes, radiance=rad)


def format_tree(tree):
    """Indented text: one line per node, children under their parent."""
    kids = {}
    for n in tree.nodes:
        kids.setdefault(n.parent, []).append(n)
    lines = [f"pixel {tree.pixel[0]},{tree.pixel[1]} sample {tree.sample}: radiance "
             f"({tree.radiance[0]:.5g}, {tree.radiance[1]:.5g}, {tree.radiance[2]:.5g}), {len(tree.nodes)} rays"]

    def rgb(a):
        return "(" + ", ".join(f"{v:.4g}" for v in a) + ")"

    def walk(n, ind):
        what = n.kind + (f" -> {n.light}" if n.light else "")
        if n.hit:
            hit = f"hit {n.hit['object']} [{n.hit['material']}] t={n.hit['t']:.4g}"
        elif n.cut in ("depth limit", "contribution cut-off", "total internal reflection"):
            hit = "not traced"
        else:
            hit = "no hit" if n.kind != "shadow" else ("free" if n.cut is None else "not traced")
        cut = f"  cut: {n.cut}" if n.cut else ""
        lines.append(f"{'  ' * ind}{what} depth {n.depth}  weight {rgb(n.weight)}  {hit}  "
                     f"contribution {rgb(n.contribution)}{cut}")
        for c in kids.get(n.id, []):
            walk(c, ind + 1)
    for r in kids.get(-1, []):
        walk(r, 0)
    return "\n".join(lines)


def _pixel(text):
    try:
        x, y = (int(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected X,Y (pixels, from the top left)") from None
    return x, y


def main(argv=None):
    ap = argparse.ArgumentParser(prog="illum raytree", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scene", nargs="?", default="demo", help="'demo', a .blend or a scenes/*.py builder")
    ap.add_argument("--pixel", type=_pixel, required=True, help="X,Y from the top left")
    ap.add_argument("--sample", type=int, default=0, help="which camera sample of the pixel (default 0)")
    ap.add_argument("--samples", type=int, default=1, help="samples per pixel of the render it mirrors")
    ap.add_argument("--max-depth", dest="max_depth", type=int, default=8)
    ap.add_argument("--cutoff", type=float, default=1e-3)
    ap.add_argument("--model", type=str.upper, default="PHONG")
    ap.add_argument("--option", action="append", default=[], metavar="KEY=VALUE", help="a WHITTED option")
    ap.add_argument("--width", type=int)
    ap.add_argument("--height", type=int)
    ap.add_argument("-f", "--frame", type=int)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", nargs="?", const="-", help="write the tree as JSON (to a file, or stdout)")
    a = ap.parse_args(argv)
    from .cli import _load_scene
    from .render import RenderSettings
    try:
        scene, _ = _load_scene(a.scene, a.frame, a.width, a.height)
        opts = {}
        for kv in a.option:
            k, _, v = kv.partition("=")
            try:
                opts[k] = json.loads(v)
            except json.JSONDecodeError:
                opts[k] = v
        st = RenderSettings(mode="WHITTED", samples=a.samples, max_depth=a.max_depth, cutoff=a.cutoff,
                            model=a.model, seed=a.seed, options=opts)
        tree = trace_pixel(scene, st, a.pixel[0], a.pixel[1], a.sample)
    except ValueError as exc:
        print(f"illum raytree: error: {exc}", file=sys.stderr)
        return 2
    if a.json:
        text = json.dumps(tree.as_dict(), indent=1)
        if a.json == "-":
            print(text)
        else:
            with open(a.json, "w") as fh:
                fh.write(text)
    if a.json != "-":
        print(format_tree(tree))
    return 0


if __name__ == "__main__":
    sys.exit(main())
