"""The world as a light: its compiled program, an importance map, spherical-harmonic irradiance.

A world graph (``Scene.world_shader``, engine/shader/README.md §1, compiled with
``world=True``: P is the ray direction, as Cycles' shader_setup_from_background)
that folds to a constant is a uniform radiance (``Scene.world``, the old fast
path: uniform sphere sampling, nothing evaluated per ray).  One that varies is
evaluated exactly wherever a ray leaves the scene and wherever next-event
estimation picks it, and is *sampled* from a map baked once per scene, as
Cycles' background light does (scene/light.cpp background_cdf,
kernel/light/background.h):

* the map: the program evaluated at the centres of an equirectangular grid of
  ``W x H`` cells (u = (x + 0.5) / W, v = (y + 0.5) / H; φ = π − 2πu, θ = πv
  from +Z: Cycles' equirectangular_to_direction), weight ``average(|rgb|) · sin θ``
  (Cycles' weight); resolution: Cycles' AUTOMATIC (the largest Environment Texture
  image, else 1024 × 512), a manual width (height = width / 2), or 0 = no map
  (uniform sphere sampling); capped at MAX_MAP_WIDTH;
* sampling: a piecewise-constant 2-D distribution (marginal over rows, one
  conditional per row, linear inversion inside a cell, pbrt-v4's
  PiecewiseConstant2D); solid-angle pdf ``p(u, v) / (2π² sin θ)``.  Radiance is
  the program's, not the map's, so the estimator is unbiased whatever the map's
  resolution; cells whose centre is black have pdf 0 and are found by BSDF
  sampling alone (MIS weight 1 there);
* ``Scene.world`` of a varying world is the map's mean radiance (the uniform
  stand-in that a reader of one colour sees: the plan, radiosity's sky);
* the classic models' ambient term becomes directional: the irradiance of the
  world's order-2 spherical-harmonic projection (Ramamoorthi & Hanrahan 2001,
  9 coefficients per channel from the map), divided by π, so that a Lambert
  surface with ka = kd sees what an unoccluded diffuse surface receives from the
  world (exact for worlds of degree ≤ 2 in the direction; the SH ringing of a
  sharp sun is clamped at 0).

The packed array ``world`` (float64) the kernels read keeps the old first four
slots (r, g, b, selection probability), so a kernel that only knows a uniform
world reads the mean; the rest (W_*) describe the program and the map.
"""
import math

import numba as nb
import numpy as np

from ._jit import INLINE
from .shader.closure import CL_SIZE
from .shader.hit import SD_SIZE
from .shader.svm import world_radiance

W_R, W_SEL, W_PROG, W_MW, W_MH, W_TOTAL = 0, 3, 4, 5, 6, 7
W_SH = 8              # 27: SH irradiance / π coefficients, (9, 3) row-major (Ramamoorthi-Hanrahan)
W_DATA = W_SH + 27    # marginal cdf (H + 1), conditional cdfs (H, W + 1), cell weights (H, W)
MAX_MAP_WIDTH = 4096
DEFAULT_MAP = (1024, 512)
AMB_SIZE = 31         # the classic ambient: r, g, b (uniform part), has-SH flag, 27 SH coefficients

_SH_A = np.array([math.pi] + [2 * math.pi / 3] * 3 + [math.pi / 4] * 5) / math.pi


def uniform_world(rgb):
    """The packed world array of a uniform radiance (no program, no map)."""
    w = np.zeros(W_DATA)
    w[:3] = rgb
    w[W_PROG] = -1
    return w


def map_size(resolution, env_sizes=()):
    """(W, H) of the importance map: resolution -1 automatic (the largest
    Environment Texture image, else 1024 x 512), 0 none -> (0, 0), N > 0 -> (N, N // 2)."""
    if resolution == 0:
        return 0, 0
    if resolution < 0:
        w, h = max(env_sizes, default=DEFAULT_MAP, key=lambda s: s[0] * s[1])
    else:
        w, h = int(resolution), int(resolution) // 2
    if w > MAX_MAP_WIDTH:
        h = max(1, int(round(h * MAX_MAP_WIDTH / w)))
        w = MAX_MAP_WIDTH
    return max(int(w), 2), max(int(h), 1)


def cell_directions(W, H):
    """(H, W, 3) float64 unit directions at the map's cell centres."""
    u = (np.arange(W) + 0.5) / W
    v = (np.arange(H) + 0.5) / H
    phi = math.pi - 2 * math.pi * u
    th = math.pi * v
    st = np.sin(th)[:, None]
    return np.stack([st * np.cos(phi)[None], st * np.sin(phi)[None],
                     np.broadcast_to(np.cos(th)[:, None], (H, W))], axis=-1)


def sh_coefficients(pixels):
    """(9, 3) SH irradiance / π coefficients of the world's map ``pixels`` (H, W, 3)
    radiance at the cell centres (each cell weighted by its solid angle)."""
    H, W = pixels.shape[:2]
    d = cell_directions(W, H)
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    Y = np.stack([np.full_like(x, 0.282095), 0.488603 * y, 0.488603 * z, 0.488603 * x,
                  1.092548 * x * y, 1.092548 * y * z, 0.315392 * (3 * z * z - 1),
                  1.092548 * x * z, 0.546274 * (x * x - y * y)], axis=-1)          # (H, W, 9)
    dw = (2 * math.pi / W) * (math.pi / H) * np.sin(math.pi * (np.arange(H) + 0.5) / H)
    L = np.einsum("hwk,hwc,h->kc", Y, pixels, dw)
    return L * _SH_A[:, None]


def pack_world(rgb_mean, prog, pixels):
    """The packed array of a varying world: program row ``prog`` (-1: none), the
    baked map ``pixels`` (H, W, 3) or None (no map: uniform sphere sampling)."""
    if pixels is None:
        w = uniform_world(rgb_mean)
        w[W_PROG] = prog
        return w
    H, W = pixels.shape[:2]
    func = np.abs(pixels).mean(axis=2) * np.sin(math.pi * (np.arange(H) + 0.5) / H)[:, None]
    cond = np.zeros((H, W + 1))
    cond[:, 1:] = np.cumsum(func, axis=1) / W
    rows = cond[:, -1].copy()
    marg = np.zeros(H + 1)
    marg[1:] = np.cumsum(rows) / H
    total = marg[-1]
    w = np.zeros(W_DATA + (H + 1) + H * (W + 1) + H * W)
    w[:3] = rgb_mean
    w[W_PROG] = prog
    w[W_SH:W_SH + 27] = sh_coefficients(pixels).reshape(-1)
    if total > 0:
        w[W_MW], w[W_MH], w[W_TOTAL] = W, H, total
        o = W_DATA
        w[o:o + H + 1] = marg / total
        o += H + 1
        nz = rows > 0
        cn = np.where(nz[:, None], cond / np.where(nz, rows, 1.0)[:, None], 0.0)
        w[o:o + H * (W + 1)] = cn.reshape(-1)
        o += H * (W + 1)
        w[o:o + H * W] = func.reshape(-1)
    return w


def ambient_table(constant_rgb, world):
    """(AMB_SIZE,) the classic models' ambient: a uniform part plus, for a world
    with a map, its SH irradiance / π (AMB_SIZE doc)."""
    a = np.zeros(AMB_SIZE)
    a[:3] = constant_rgb
    if world is not None and world[W_PROG] >= 0 and np.any(world[W_SH:W_SH + 27] != 0):
        a[3] = 1.0
        a[4:] = world[W_SH:W_SH + 27]
    return a


def classic_ambient(scene, ia):
    """The classic modes' ambient table: ``ia`` (3,) (world + AMBIENT lights,
    engine.lights.ambient) for a uniform world; for a world program the AMBIENT
    lights' part plus the world's SH irradiance (AMB_SIZE,)."""
    if not scene.world_varies:
        return np.asarray(ia, np.float64)
    return ambient_table(np.asarray(ia, np.float64) - scene.world.astype(np.float64),
                         scene.world_light()[0])


# ---------------------------------------------------------------- kernels
@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def background(shade, world, sd, regs, cl, dx, dy, dz, ray):
    """(r, g, b) the world seen along the unit direction d: its program when it has
    one, else its uniform radiance."""
    if world.shape[0] > W_PROG and world[W_PROG] >= 0.0:
        return world_radiance(shade, int(world[W_PROG]), sd, regs, cl, dx, dy, dz, ray)
    return world[0], world[1], world[2]


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def ambient_at(amb, nx, ny, nz):
    """(r, g, b) ambient Ia at a surface of unit normal n: the uniform part, plus the
    world's SH irradiance / π (clamped at 0) when there is one."""
    if amb.shape[0] < AMB_SIZE or amb[3] == 0.0:
        return amb[0], amb[1], amb[2]
    y0 = 0.282095
    y1, y2, y3 = 0.488603 * ny, 0.488603 * nz, 0.488603 * nx
    y4, y5, y6 = 1.092548 * nx * ny, 1.092548 * ny * nz, 0.315392 * (3.0 * nz * nz - 1.0)
    y7, y8 = 1.092548 * nx * nz, 0.546274 * (nx * nx - ny * ny)
    out = np.empty(3)
    for c in range(3):
        b = 4 + c
        e = (y0 * amb[b] + y1 * amb[b + 3] + y2 * amb[b + 6] + y3 * amb[b + 9] + y4 * amb[b + 12]
             + y5 * amb[b + 15] + y6 * amb[b + 18] + y7 * amb[b + 21] + y8 * amb[b + 24])
        out[c] = max(e, 0.0)
    return amb[0] + out[0], amb[1] + out[1], amb[2] + out[2]


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _find(cdf, o, n, u):
    """Largest i in [0, n) with cdf[o + i] <= u (cdf[o] = 0, cdf[o + n] = 1)."""
    lo, hi = 0, n
    while lo + 1 < hi:
        mid = (lo + hi) // 2
        if cdf[o + mid] <= u:
            lo = mid
        else:
            hi = mid
    return lo


@nb.njit(cache=True, error_model="numpy")
def world_sample(world, u1, u2):
    """(dx, dy, dz, pdf) a direction drawn from the world's map and its solid-angle
    pdf (without the selection probability); pdf 0: no sample.  Without a map:
    uniform on the sphere, pdf 1 / 4π."""
    W, H = int(world[W_MW]), int(world[W_MH])
    if W == 0:
        z = 1.0 - 2.0 * u1
        s = math.sqrt(max(0.0, 1.0 - z * z))
        phi = 2.0 * math.pi * u2
        return s * math.cos(phi), s * math.sin(phi), z, 1.0 / (4.0 * math.pi)
    om = W_DATA
    oc = om + H + 1
    of = oc + H * (W + 1)
    y = _find(world, om, H, u1)
    c0, c1 = world[om + y], world[om + y + 1]
    dv = (u1 - c0) / (c1 - c0) if c1 > c0 else 0.5
    dv = min(max(dv, 0.0), 1.0)
    r = oc + y * (W + 1)
    x = _find(world, r, W, u2)
    c0, c1 = world[r + x], world[r + x + 1]
    du = (u2 - c0) / (c1 - c0) if c1 > c0 else 0.5
    du = min(max(du, 0.0), 1.0)
    f = world[of + y * W + x]
    if f <= 0.0:
        return 0.0, 0.0, 1.0, 0.0
    th = math.pi * (y + dv) / H
    phi = math.pi - 2.0 * math.pi * (x + du) / W
    st = math.sin(th)
    if st <= 0.0:
        return 0.0, 0.0, 1.0, 0.0
    return st * math.cos(phi), st * math.sin(phi), math.cos(th), \
        f / world[W_TOTAL] / (2.0 * math.pi * math.pi * st)


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def world_pdf(world, dx, dy, dz):
    """Solid-angle pdf world_sample has for the unit direction d (no selection)."""
    W, H = int(world[W_MW]), int(world[W_MH])
    if W == 0:
        return 1.0 / (4.0 * math.pi)
    z = min(max(dz, -1.0), 1.0)
    st = math.sqrt(max(0.0, 1.0 - z * z))
    if st <= 0.0:
        return 0.0
    th = math.acos(z)
    u = (math.pi - math.atan2(dy, dx)) / (2.0 * math.pi)
    x = min(max(int(u * W), 0), W - 1)
    y = min(max(int(th / math.pi * H), 0), H - 1)
    f = world[W_DATA + H + 1 + H * (W + 1) + y * W + x]
    return f / world[W_TOTAL] / (2.0 * math.pi * math.pi * st)


@nb.njit(cache=True, parallel=True, error_model="numpy")
def _bake(shade, w, dirs, out, nregs):
    H, W = dirs.shape[0], dirs.shape[1]
    for y in nb.prange(H):
        sd = np.zeros(SD_SIZE)
        regs = np.zeros(nregs)
        cl = np.zeros(CL_SIZE)
        for x in range(W):
            r, g, b = world_radiance(shade, w, sd, regs, cl, dirs[y, x, 0], dirs[y, x, 1],
                                     dirs[y, x, 2], 4)      # a diffuse ray (not the camera's)
            out[y, x, 0], out[y, x, 1], out[y, x, 2] = r, g, b


def bake_map(table, W, H):
    """(H, W, 3) the world program's radiance at the map's cell centres."""
    dirs = np.ascontiguousarray(cell_directions(W, H))
    out = np.zeros((H, W, 3))
    _bake(table.data, table.world_index, dirs, out, table.max_regs + 1)
    return out


def build_world(scene, table, resolution=-1):
    """(packed array, mean rgb, stats dict) of the scene's world (module doc)."""
    if table.world_index < 0:
        rgb = scene.world.astype(np.float64)
        return uniform_world(rgb), rgb, {"kind": "uniform"}
    env = [(int(s.pixels.shape[1]), int(s.pixels.shape[0])) for s in _env_images(scene, table)]
    W, H = map_size(resolution, env)
    if W == 0:
        # no map: the mean from a coarse bake, sampled uniformly
        px = bake_map(table, 64, 32)
        mean = _mean(px)
        return pack_world(mean, table.world_index, None), mean, {"kind": "program", "map": None}
    px = bake_map(table, W, H)
    mean = _mean(px)
    return pack_world(mean, table.world_index, px), mean, \
        {"kind": "program", "map": [W, H], "mean": [float(c) for c in mean]}


def _mean(px):
    H = px.shape[0]
    s = np.sin(math.pi * (np.arange(H) + 0.5) / H)
    return np.clip((px * s[:, None, None]).sum(axis=(0, 1)) / (s.sum() * px.shape[1]), 0, None)


def _env_images(scene, table):
    from .shader import nodes as N
    p = table.world_program
    out = []
    if p is None:
        return out
    for o in p.ops:
        if int(o[0]) == N.OP_TEX_ENV and 0 <= int(o[4]) < len(scene.images):
            s = scene.images[int(o[4])]
            if getattr(s, "pixels", None) is not None and np.ndim(s.pixels) >= 2:
                out.append(s)
    return out
