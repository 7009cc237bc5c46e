"""Measure the microfiber sheen LTC tables (A, B, albedo) from Cycles renders.

Writes ``engine/data/sheen_ltc.npz``: illum's own 32 × 32 tables over
cosNI = i/31 (rows) × roughness = j/31 (columns), measured from Cycles 5.0.1
renders with bpy (Cycles' own table data is not copied).  Usage:

    PYTHONPATH=. python scripts/measure_sheen_ltc.py [--samples N] [--check] [--validate]

Method.  Cycles' Sheen BSDF (microfiber) is a linearly transformed cosine
(Zeltner, Burley, Chiang 2022): with the frame T (toward the view direction's
projection), B, N,

    f·cos(wo) = albedo · D(wo),   D = (1/π) max(z, 0) (a / ℓ²)²,
    ℓ² = (a x + b z)² + (a y)² + z²,

a normalised distribution over the upper hemisphere (its samples
normalize(x − z b, y, z a) from the uniform disk all have z > 0 for a > 0).
An orthographic camera looks at flat quads (normal +Z) from the direction
(sinθ, 0, cosθ), so T = +X, B = +Y, N = +Z are the world axes; each quad is
a Sheen BSDF of a roughness, colour white.  The world is the
direction-encoded emission (1, ½ + ½ d_x, ½ + ½ d_z) (d = the ray direction,
Texture Coordinate › Generated), strength 1, and Cycles renders direct
light only (max bounces 0: camera → quad → world), no clamping, no
denoising, Standard view, a 32-bit EXR.  A quad's mean pixel is then

    (albedo, albedo (½ + ½ E[x]), albedo (½ + ½ E[z])),

E the lobe's first moments, functions of (a, b) only.  ``ltc_moments``
integrates them (Gauss–Legendre over the uniform disk the lobe is sampled
from); (a, b) follow from (E[x], E[z]) by Newton's method on that map
(started from a fine lookup); albedo = the red mean.

Nodes.  Cycles reads its tables bilinearly in cosNI and roughness
(lookup_table_read_2D, nodes i/31) and clamps roughness to [1e-3, 1], so
every measurement is a known bilinear blend of the node values and the nodes
follow exactly from a linear solve: cosNI node 0 (grazing, not viewable) is
measured at cosNI = 0.5/31 (half way to node 1), node 31 at 1 − 1e-3 (at
exactly 1 Cycles' frame falls back to arbitrary tangents), roughness node 0
at 1e-3 (Cycles' clamp: what it renders for any roughness ≤ 1e-3), the others
at the nodes.  A and B are solved for separately (Cycles blends them
separately and the LTC it uses is that of the blended A, B).

Where Cycles dropped the closure (a black quad: albedo or |A| < 1e-5; 89 of
the 1024 queries, all at low roughness) the albedo is 0 and (a, b) copy the
nearest measured query of the same cosNI row toward higher roughness.

Measured (Blender 5.0.1, 1024 samples, ~270 pixels per quad, about 20 min on
two shared cores): standard error of the albedo ≤ 2.2e-5, moment inversion
residual 2e-16 (Newton converged everywhere; the Jacobian is far from
singular, min |det| 7e-4); held out, 15 quads off the nodes (cosNI 0.23, 0.61,
0.87 × roughness 0, 0.17, 0.45, 0.8, 1) under the second world agree with the
tables' prediction within 3e-4 relative (worst |z| 5.2 at standard errors of
~1e-5).  The raw means are kept in ``.cache/sheen_raw.npz`` (``--reuse``
solves from them without rendering).

``--check`` renders a white Diffuse and a sharp white Glossy quad first and
asserts the world encoding (diffuse: (1, ½, ⅚); mirror: (1, ½ − ½ sinθ,
½ + ½ cosθ)).  ``--validate`` renders held-out points off the nodes under a
second world, (d_x², d_y², d_z²), and compares with the tables' prediction
(albedo · E[x²], E[y²], E[z²] of the interpolated LTC).
"""
from __future__ import annotations

import argparse
import math
import pathlib
import sys
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
OUT = ROOT / "engine" / "data" / "sheen_ltc.npz"
N = 32
PX = 10          # pixels per quad pitch (horizontal)
QW = 8           # quad width in pixels
H = 40           # image height in pixels


# ----------------------------------------------------------------- the LTC model

def _quad(n=160):
    """Gauss–Legendre nodes over the unit disk (u = ρ² uniform, φ in [0, π]: symmetric in y)."""
    g, w = np.polynomial.legendre.leggauss(n)
    u = 0.5 * (g + 1.0)
    wu = 0.5 * w
    phi = 0.5 * np.pi * (g + 1.0)
    wp = 0.5 * np.pi * w
    U, P = np.meshgrid(u, phi, indexing="ij")
    W = np.outer(wu, wp) / np.pi          # density 1/π over the disk, ×2 for the half
    rho = np.sqrt(U)
    x, y = rho * np.cos(P), rho * np.sin(P)
    z = np.sqrt(np.maximum(1.0 - U, 0.0))
    return x.ravel(), y.ravel(), z.ravel(), W.ravel()


_Q = _quad()


def ltc_dirs(a, b):
    """Directions of the LTC lobe for the disk quadrature (..., nq, 3) and weights."""
    x, y, z, w = _Q
    a = np.asarray(a, float)[..., None]
    b = np.asarray(b, float)[..., None]
    vx, vy, vz = x - z * b, np.broadcast_to(y, np.broadcast(a, x).shape), z * a
    ln = np.sqrt(vx * vx + vy * vy + vz * vz)
    return vx / ln, vy / ln, vz / ln, w


def ltc_moments(a, b):
    """(E[x], E[z]) of the normalised LTC lobe (a > 0)."""
    dx, _dy, dz, w = ltc_dirs(a, b)
    return (dx * w).sum(-1), (dz * w).sum(-1)


def ltc_second(a, b):
    dx, dy, dz, w = ltc_dirs(a, b)
    return (dx * dx * w).sum(-1), (dy * dy * w).sum(-1), (dz * dz * w).sum(-1)


def invert(mx, mz, a0=None, b0=None):
    """(a, b) with ltc_moments(a, b) = (mx, mz): a coarse lookup, then Newton."""
    mx, mz = np.atleast_1d(mx).astype(float), np.atleast_1d(mz).astype(float)
    if a0 is None:
        la = np.linspace(np.log(0.02), np.log(50.0), 120)
        bb = np.linspace(-6.0, 6.0, 121)
        LA, BB = np.meshgrid(la, bb, indexing="ij")
        gx, gz = ltc_moments(np.exp(LA), BB)
        d = (gx[None] - mx[:, None, None]) ** 2 + (gz[None] - mz[:, None, None]) ** 2
        k = d.reshape(len(mx), -1).argmin(1)
        a0, b0 = np.exp(LA.ravel()[k]), BB.ravel()[k]
    la, b = np.log(np.asarray(a0, float)), np.asarray(b0, float).copy()
    for _ in range(40):
        fx, fz = ltc_moments(np.exp(la), b)
        h = 1e-5
        ax, az = ltc_moments(np.exp(la + h), b)
        bx, bz = ltc_moments(np.exp(la), b + h)
        J = np.stack([np.stack([(ax - fx) / h, (bx - fx) / h], -1),
                      np.stack([(az - fz) / h, (bz - fz) / h], -1)], -2)
        r = np.stack([mx - fx, mz - fz], -1)
        det = J[:, 0, 0] * J[:, 1, 1] - J[:, 0, 1] * J[:, 1, 0]
        ok = np.abs(det) > 1e-14
        step = np.zeros_like(r)
        step[ok] = np.linalg.solve(J[ok], r[ok][..., None])[..., 0]
        step = np.clip(step, -0.5, 0.5)
        la += step[:, 0]
        b += step[:, 1]
    fx, fz = ltc_moments(np.exp(la), b)
    return np.exp(la), b, np.hypot(fx - mx, fz - mz), det


def bilinear_weights(q):
    """(N, N) matrix: a query at q (Cycles' lookup_table_read) blends the nodes so."""
    Wm = np.zeros((len(q), N))
    for i, v in enumerate(q):
        x = min(max(v, 0.0), 1.0) * (N - 1)
        k = min(int(x), N - 1)
        t = x - k
        Wm[i, k] += 1.0 - t
        if t > 0.0:
            Wm[i, min(k + 1, N - 1)] += t
    return Wm


def queries():
    c = np.arange(N) / (N - 1.0)
    c[0] = 0.5 / (N - 1.0)
    c[-1] = 1.0 - 1e-3
    r = np.arange(N) / (N - 1.0)
    r[0] = 1e-3
    return c, r


# ----------------------------------------------------------------- Cycles

def _world(bpy, scene, kind):
    from reference.cycles import _use_nodes
    world = bpy.data.worlds.new("enc")
    scene.world = world
    _use_nodes(world)
    nt = world.node_tree
    for n in list(nt.nodes):
        nt.nodes.remove(n)
    tc = nt.nodes.new("ShaderNodeTexCoord")
    sep = nt.nodes.new("ShaderNodeSeparateXYZ")
    nt.links.new(tc.outputs["Generated"], sep.inputs[0])
    comb = nt.nodes.new("ShaderNodeCombineXYZ")

    def lin(src, k, c):
        m = nt.nodes.new("ShaderNodeMath")
        m.operation = "MULTIPLY_ADD"
        nt.links.new(src, m.inputs[0])
        m.inputs[1].default_value = k
        m.inputs[2].default_value = c
        return m.outputs[0]

    def sq(src):
        m = nt.nodes.new("ShaderNodeMath")
        m.operation = "MULTIPLY"
        nt.links.new(src, m.inputs[0])
        nt.links.new(src, m.inputs[1])
        return m.outputs[0]

    if kind == 1:
        comb.inputs[0].default_value = 1.0
        nt.links.new(lin(sep.outputs[0], 0.5, 0.5), comb.inputs[1])
        nt.links.new(lin(sep.outputs[2], 0.5, 0.5), comb.inputs[2])
    else:
        for k in range(3):
            nt.links.new(sq(sep.outputs[k]), comb.inputs[k])
    bg = nt.nodes.new("ShaderNodeBackground")
    bg.inputs["Strength"].default_value = 1.0
    nt.links.new(comb.outputs[0], bg.inputs["Color"])
    out = nt.nodes.new("ShaderNodeOutputWorld")
    nt.links.new(bg.outputs[0], out.inputs["Surface"])


def _mat(bpy, name, kind, rough):
    from reference.cycles import _use_nodes
    mat = bpy.data.materials.new(name)
    _use_nodes(mat)
    nt = mat.node_tree
    for n in list(nt.nodes):
        nt.nodes.remove(n)
    if kind == "sheen":
        b = nt.nodes.new("ShaderNodeBsdfSheen")
        b.distribution = "MICROFIBER"
        b.inputs["Roughness"].default_value = rough
    elif kind == "diffuse":
        b = nt.nodes.new("ShaderNodeBsdfDiffuse")
    else:
        b = nt.nodes.new("ShaderNodeBsdfGlossy")
        b.inputs["Roughness"].default_value = 0.0
    b.inputs["Color"].default_value = (1, 1, 1, 1)
    out = nt.nodes.new("ShaderNodeOutputMaterial")
    nt.links.new(b.outputs[0], out.inputs["Surface"])
    return mat


def render_row(cos_theta, mats, world_kind, samples, seed=0, threads=2):
    """Mean RGB (n, 3) and its standard error of each quad (one material each) seen at cosθ."""
    import bpy
    from reference.cycles import configure_cycles, render_bpy
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    n = len(mats)
    W = n * PX
    pix = 1.0 / PX                       # world units per pixel (quad pitch = 1)
    c = cos_theta
    s = math.sqrt(max(0.0, 1.0 - c * c))
    Lx = 1.3 * H * pix / c
    mesh = bpy.data.meshes.new("quads")
    verts, faces = [], []
    half = 0.5 * QW / PX
    for j in range(n):
        y0 = (j - 0.5 * (n - 1))
        k = len(verts)
        verts += [(-Lx / 2, y0 - half, 0), (Lx / 2, y0 - half, 0), (Lx / 2, y0 + half, 0),
                  (-Lx / 2, y0 + half, 0)]
        faces.append((k, k + 1, k + 2, k + 3))
    mesh.from_pydata(verts, [], faces)
    for j, (kind, r) in enumerate(mats):
        mesh.materials.append(_mat(bpy, f"m{j}", kind, r))
    for j, p in enumerate(mesh.polygons):
        p.material_index = j
    mesh.update()
    obj = bpy.data.objects.new("quads", mesh)
    scene.collection.objects.link(obj)
    cam_data = bpy.data.cameras.new("cam")
    cam_data.type = "ORTHO"
    cam_data.ortho_scale = float(n)
    D = 10.0 * Lx + 10.0
    cam_data.clip_start = 0.01
    cam_data.clip_end = 3.0 * D
    cam = bpy.data.objects.new("cam", cam_data)
    scene.collection.objects.link(cam)
    import mathutils
    zc = mathutils.Vector((s, 0.0, c))
    xc = mathutils.Vector((0.0, 1.0, 0.0))
    yc = zc.cross(xc)
    M = mathutils.Matrix(((xc[0], yc[0], zc[0], D * zc[0]), (xc[1], yc[1], zc[1], D * zc[1]),
                          (xc[2], yc[2], zc[2], D * zc[2]), (0, 0, 0, 1)))
    cam.matrix_world = M
    scene.camera = cam
    _world(bpy, scene, world_kind)
    scene.render.resolution_x = W
    scene.render.resolution_y = H
    scene.render.resolution_percentage = 100
    configure_cycles(scene, samples, seed=seed, max_bounces=0, threads=threads)
    scene.cycles.use_light_tree = True
    img = render_bpy(scene)[..., :3].astype(np.float64)
    mean = np.zeros((n, 3))
    sem = np.zeros((n, 3))
    for j in range(n):
        x0 = j * PX + (PX - QW) // 2 + 1
        block = img[2:H - 2, x0:x0 + QW - 2].reshape(-1, 3)
        mean[j] = block.mean(0)
        sem[j] = block.std(0, ddof=1) / math.sqrt(len(block))
    return mean, sem


def check(samples):
    for c in (0.3, 0.8):
        m, e = render_row(c, [("diffuse", 0.0), ("glossy", 0.0)], 1, samples)
        s = math.sqrt(1 - c * c)
        want = np.array([[1.0, 0.5, 5.0 / 6.0], [1.0, 0.5 - 0.5 * s, 0.5 + 0.5 * c]])
        print(f"check cos {c}: diffuse {m[0]} (want {want[0]}), mirror {m[1]} (want {want[1]}), "
              f"sem {e.max():.2e}")
        assert np.allclose(m, want, atol=max(6 * e.max(), 2e-3)), (m, want)


def measure(samples):
    cq, rq = queries()
    mats = [("sheen", float(r)) for r in rq]
    V = np.zeros((N, N, 3))
    E = np.zeros((N, N, 3))
    for i, c in enumerate(cq):
        t = time.time()
        V[i], E[i] = render_row(float(c), mats, 1, samples, seed=i)
        print(f"cos {c:.4f}: albedo {V[i, ::8, 0].round(4)} sem {E[i].max():.1e} "
              f"({time.time() - t:.0f} s)", flush=True)
    return cq, rq, V, E


def solve(cq, rq, V, E):
    alb = V[..., 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        mx = 2.0 * V[..., 1] / alb - 1.0
        mz = 2.0 * V[..., 2] / alb - 1.0
    dropped = ~(alb > 0.0)                  # Cycles dropped the closure there: no lobe to measure
    mx[dropped], mz[dropped] = 0.0, 0.5
    a, b, res, det = invert(mx.ravel(), mz.ravel())
    a, b, res = a.reshape(N, N), b.reshape(N, N), res.reshape(N, N)
    # a dropped query has albedo < 1e-5 (or |A| < 1e-5) in Cycles and no measurable (a, b):
    # its albedo stays 0 and (a, b) copy the nearest measured query of its cosNI row
    # toward higher roughness (the lobe adds < 1e-5 there either way)
    for i in range(N):
        for j in range(N - 2, -1, -1):
            if dropped[i, j]:
                a[i, j], b[i, j], res[i, j] = a[i, j + 1], b[i, j + 1], 0.0
    Wc, Wr = bilinear_weights(cq), bilinear_weights(rq)
    iWc, iWr = np.linalg.inv(Wc), np.linalg.inv(Wr)
    nodes = [iWc @ q @ iWr.T for q in (a, b, alb)]
    return nodes, dict(mx=mx, mz=mz, res=res, det=det.reshape(N, N), dropped=dropped)


def lookup(T, c, r):
    """Cycles' lookup_table_read_2D of a (cosNI rows, roughness columns) table."""
    r = min(max(r, 1e-3), 1.0)
    wc = bilinear_weights([c])[0]
    wr = bilinear_weights([r])[0]
    return wc @ T @ wr


def validate(A, B, ALB, samples):
    pts_c = [0.23, 0.61, 0.87]
    pts_r = [0.0, 0.17, 0.45, 0.8, 1.0]
    worst = 0.0
    for c in pts_c:
        m, e = render_row(c, [("sheen", r) for r in pts_r], 2, samples, seed=99)
        for j, r in enumerate(pts_r):
            a, b, al = lookup(A, c, r), lookup(B, c, r), lookup(ALB, c, r)
            p = al * np.array(ltc_second(a, b))
            z = (m[j] - p) / np.maximum(e[j], 1e-12)
            worst = max(worst, np.abs(z).max())
            print(f"validate c {c} r {r}: cycles {m[j].round(5)} tables {p.round(5)} "
                  f"ratio {(m[j] / p).round(4)} z {z.round(1)}")
    print(f"validate: worst |z| {worst:.1f}")
    return worst


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--samples", type=int, default=1024)
    ap.add_argument("--check", action="store_true")
    ap.add_argument("--validate", action="store_true")
    ap.add_argument("--raw", default=str(ROOT / ".cache" / "sheen_raw.npz"))
    ap.add_argument("--reuse", action="store_true", help="solve from the saved raw measurements")
    args = ap.parse_args(argv)
    import bpy
    print("Blender", bpy.app.version_string)
    if args.check:
        check(args.samples)
    raw = pathlib.Path(args.raw)
    if args.reuse and raw.exists():
        d = np.load(raw)
        cq, rq, V, E = d["cq"], d["rq"], d["V"], d["E"]
    else:
        cq, rq, V, E = measure(args.samples)
        raw.parent.mkdir(parents=True, exist_ok=True)
        np.savez(raw, cq=cq, rq=rq, V=V, E=E)
    (A, B, ALB), info = solve(cq, rq, V, E)
    print("inversion residual max", np.nanmax(info["res"]), "min |det|", np.nanmin(np.abs(info["det"])))
    print("A range", A.min(), A.max(), "B range", B.min(), B.max(), "albedo range", ALB.min(), ALB.max())
    np.savez(OUT, A=A.astype(np.float64), B=B.astype(np.float64), albedo=ALB.astype(np.float64),
             source=np.array(f"measured from Cycles {bpy.app.version_string} renders by "
                             f"scripts/measure_sheen_ltc.py, {args.samples} samples"))
    print("wrote", OUT)
    if args.validate:
        validate(A, B, ALB, args.samples)
    return 0


if __name__ == "__main__":
    sys.exit(main())
