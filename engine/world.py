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
  (Cycles' weight); resolution: automatic (twice the largest Environment
  Texture image, at least 1024 × 512: not Cycles 5.0's 4096 × 2048, see
  ``map_size``), a manual width (height = width / 2), or 0 = no map (uniform
  sphere sampling); capped at MAX_MAP_WIDTH;
* sampling: a piecewise-constant 2-D distribution (marginal over rows, one
  conditional per row, linear inversion inside a cell, pbrt-v4's
  PiecewiseConstant2D); solid-angle pdf ``p(u, v) / (2π² sin θ)``.  Radiance is
  the program's, not the map's, so the estimator is unbiased whatever the map's
  resolution; cells whose centre is black have pdf 0 and are found by BSDF
  sampling alone (MIS weight 1 there);
* a Sky Texture's sun disc (0.545°: smaller than a cell, so point samples at cell
  centres would miss it or hit it by chance) is left out of the bake (RAY_BAKE,
  Cycles' PATH_RAY_IMPORTANCE_BAKE with sun guiding) and sampled on its own: a
  uniform cone about the sun chosen with probability ``P_sun / (P_sun + P_map)``,
  P_sun = average(|rgb|) at the disc centre · solid angle · 0.8 (limb darkening's
  mean), the pdf the mixture of the cone's and the map's (scene/light.cpp samples
  the sun of a sky the same way); the SH and the mean get the sun's power back as
  a point source;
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
from .shader.hit import RAY_BAKE, RAY_DIFFUSE, SD_SIZE
from .shader.svm import world_radiance

W_R, W_SEL, W_PROG, W_MW, W_MH, W_TOTAL = 0, 3, 4, 5, 6, 7
W_SH = 8              # 27: SH irradiance / π coefficients, (9, 3) row-major (Ramamoorthi-Hanrahan)
W_SUN = W_SH + 27     # 8: a Sky Texture's sun disc sampled on its own: direction, cos(half angle),
                      # selection probability within the world (0: none), rgb irradiance at normal
                      # incidence (radiosity's escape rays add it with a shadow ray)
W_DATA = W_SUN + 8    # marginal cdf (H + 1), conditional cdfs (H, W + 1), cell weights (H, W)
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
    """(W, H) of the importance map: resolution 0 none -> (0, 0), N > 0 -> (N, N // 2),
    -1 automatic: twice the largest Environment Texture image per axis, at least
    1024 x 512 (also without an image), capped at MAX_MAP_WIDTH.

    Twice, because the map is point-sampled at its cell centres while the texture is
    read with linear interpolation: on an image-sized map a bright texel's fringe
    (half a texel on every side, up to half its radiance) falls in cells weighted by
    their dim neighbours' centres, and NEE finds it only by chance.  Measured on
    bench/wild.py's hdri scene (a 128 x 64 HDRI with a 5 x 5-texel sun), PATH's MSE
    over Cycles' at 64 spp with maps of 128 / 256 / 512 / 1024 wide: 2.30 / 1.77 /
    1.66 / 1.65 (without the 4 worst pixels 2.00 / 1.34 / 1.24 / 1.23).

    Not Cycles 5.0's AUTOMATIC, which is 4096 x 2048 unless one Sky Texture sun is
    guided (scene/light.cpp; measured: AUTOMATIC renders bit-identical to MANUAL 4096
    on a 128 x 64 HDRI): that bake costs illum 2.6 s on 2 cores (Cycles ~1 s) and made
    the hdri scene's equal-time ratio 2.77x (its equal-sample ratios 0.89-1.07x).
    For images of 2048 x 1024 and more both choose 4096 x 2048."""
    if resolution == 0:
        return 0, 0
    if resolution < 0:
        w = max([2 * int(e[0]) for e in env_sizes], default=0)
        h = max([2 * int(e[1]) for e in env_sizes], default=0)
        w, h = max(w, DEFAULT_MAP[0]), max(h, DEFAULT_MAP[1])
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
    part = np.zeros((H, 9, 3))
    _sh_rows(np.ascontiguousarray(pixels, np.float64), part)
    return part.sum(axis=0) * ((2 * math.pi / W) * (math.pi / H)) * _SH_A[:, None]


@nb.njit(cache=True, parallel=True, error_model="numpy")
def _sh_rows(px, part):
    """Per map row y: Σ_x Y_k(d) · L(d) · sin θ (the row's part of the SH projection)."""
    H, W = px.shape[0], px.shape[1]
    for y in nb.prange(H):
        th = math.pi * (y + 0.5) / H
        st, z = math.sin(th), math.cos(th)
        Y = np.empty(9)
        for i in range(W):
            phi = math.pi - 2.0 * math.pi * (i + 0.5) / W
            x, yy = st * math.cos(phi), st * math.sin(phi)
            Y[0], Y[1], Y[2], Y[3] = 0.282095, 0.488603 * yy, 0.488603 * z, 0.488603 * x
            Y[4], Y[5], Y[6] = 1.092548 * x * yy, 1.092548 * yy * z, 0.315392 * (3 * z * z - 1)
            Y[7], Y[8] = 1.092548 * x * z, 0.546274 * (x * x - yy * yy)
            for k in range(9):
                for c in range(3):
                    part[y, k, c] += Y[k] * px[y, i, c] * st


@nb.njit(cache=True, parallel=True, error_model="numpy")
def _map_rows(px, cond, func, rows):
    """Cell weights average(|rgb|) · sin θ, row totals (cumulative sum / W) and each
    row's conditional cdf (its cumulative sums / W over the total; 0 for a black row)."""
    H, W = px.shape[0], px.shape[1]
    for y in nb.prange(H):
        st = math.sin(math.pi * (y + 0.5) / H)
        acc = 0.0
        cond[y, 0] = 0.0
        for x in range(W):
            f = (abs(px[y, x, 0]) + abs(px[y, x, 1]) + abs(px[y, x, 2])) / 3.0 * st
            func[y, x] = f
            acc += f
            cond[y, x + 1] = acc / W
        r = cond[y, W]
        rows[y] = r
        for x in range(W + 1):
            cond[y, x] = cond[y, x] / r if r > 0.0 else 0.0


def _sun_slots(w, sun, map_power):
    """Fill W_SUN of ``w`` for ``sun`` = (direction (3,), half angle, rgb power (3,)) or None."""
    if sun is None:
        return
    d, half, power = sun
    p = float(np.mean(np.abs(power)))
    if not (p > 0.0 and half > 0.0):
        return
    w[W_SUN:W_SUN + 3] = np.asarray(d, np.float64) / np.linalg.norm(d)
    w[W_SUN + 3] = math.cos(half)
    w[W_SUN + 4] = p / (p + max(map_power, 0.0))
    w[W_SUN + 5:W_SUN + 8] = power


def sun_sh(sun):
    """(9, 3) SH irradiance / π coefficients of the sun as a point source of rgb power."""
    d, _half, power = sun
    x, y, z = np.asarray(d, np.float64) / np.linalg.norm(d)
    Y = np.array([0.282095, 0.488603 * y, 0.488603 * z, 0.488603 * x, 1.092548 * x * y,
                  1.092548 * y * z, 0.315392 * (3 * z * z - 1), 1.092548 * x * z,
                  0.546274 * (x * x - y * y)])
    return Y[:, None] * np.asarray(power, np.float64)[None, :] * _SH_A[:, None]


def pack_world(rgb_mean, prog, pixels, sun=None):
    """The packed array of a varying world: program row ``prog`` (-1: none), the
    baked map ``pixels`` (H, W, 3) or None (no map: uniform sphere sampling), the
    sun disc sampled on its own ``sun`` = (direction, half angle, rgb power) or None
    (its power is not in ``pixels``, it is in ``rgb_mean``)."""
    if pixels is None:
        w = uniform_world(rgb_mean)
        w[W_PROG] = prog
        w = np.concatenate([w, np.zeros(max(0, W_DATA - w.shape[0]))])
        _sun_slots(w, sun, float(np.mean(np.abs(rgb_mean))) * 4 * math.pi)
        return w
    H, W = pixels.shape[:2]
    cond = np.empty((H, W + 1))
    func = np.empty((H, W))
    rows = np.empty(H)
    _map_rows(np.ascontiguousarray(pixels, np.float64), cond, func, rows)
    marg = np.zeros(H + 1)
    marg[1:] = np.cumsum(rows) / H
    total = marg[-1]
    w = np.zeros(W_DATA + (H + 1) + H * (W + 1) + H * W)
    w[:3] = rgb_mean
    w[W_PROG] = prog
    sh = sh_coefficients(pixels)
    if sun is not None:
        sh = sh + sun_sh(sun)
    w[W_SH:W_SH + 27] = sh.reshape(-1)
    _sun_slots(w, sun, total * 2 * math.pi * math.pi)
    if total > 0:
        w[W_MW], w[W_MH], w[W_TOTAL] = W, H, total
        o = W_DATA
        w[o:o + H + 1] = marg / total
        o += H + 1
        w[o:o + H * (W + 1)] = cond.reshape(-1)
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


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _sun_pdf(world, dx, dy, dz):
    """Solid-angle pdf of the sun cone at unit d (0 outside it)."""
    ct = world[W_SUN + 3]
    if dx * world[W_SUN] + dy * world[W_SUN + 1] + dz * world[W_SUN + 2] < ct:
        return 0.0
    return 1.0 / (2.0 * math.pi * (1.0 - ct))


@nb.njit(cache=True, error_model="numpy")
def world_sample(world, u1, u2):
    """(dx, dy, dz, pdf) a direction drawn from the world (its sun cone with its
    selection probability, else its map) and its solid-angle pdf (without the
    world's selection probability); pdf 0: no sample."""
    ps = world[W_SUN + 4] if world.shape[0] >= W_DATA else 0.0
    if ps <= 0.0:
        return _map_sample(world, u1, u2)
    if u1 < ps:
        u1 = u1 / ps
        ct = world[W_SUN + 3]
        cz = 1.0 - u1 * (1.0 - ct)
        sz = math.sqrt(max(0.0, 1.0 - cz * cz))
        phi = 2.0 * math.pi * u2
        sx, sy, s3 = world[W_SUN], world[W_SUN + 1], world[W_SUN + 2]
        # an orthonormal frame about the sun (Duff et al. 2017)
        sg = 1.0 if s3 >= 0.0 else -1.0
        a = -1.0 / (sg + s3)
        b = sx * sy * a
        tx, ty, tz = 1.0 + sg * sx * sx * a, sg * b, -sg * sx
        bx, by, bz = b, sg + sy * sy * a, -sy
        lx, ly = sz * math.cos(phi), sz * math.sin(phi)
        dx, dy, dz = lx * tx + ly * bx + cz * sx, lx * ty + ly * by + cz * sy, lx * tz + ly * bz + cz * s3
        n = math.sqrt(dx * dx + dy * dy + dz * dz)
        dx, dy, dz = dx / n, dy / n, dz / n
    else:
        dx, dy, dz, p = _map_sample(world, min((u1 - ps) / (1.0 - ps), 1.0 - 1e-12), u2)
        if p <= 0.0:
            return 0.0, 0.0, 1.0, 0.0
    return dx, dy, dz, world_pdf(world, dx, dy, dz)


@nb.njit(cache=True, error_model="numpy")
def _map_sample(world, u1, u2):
    """(dx, dy, dz, pdf) a direction from the map alone (module doc); without a map:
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
    ps = world[W_SUN + 4] if world.shape[0] >= W_DATA else 0.0
    if ps <= 0.0:
        return _map_pdf(world, dx, dy, dz)
    return ps * _sun_pdf(world, dx, dy, dz) + (1.0 - ps) * _map_pdf(world, dx, dy, dz)


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _map_pdf(world, dx, dy, dz):
    """Solid-angle pdf of the map's sampling alone at unit d."""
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
def _bake(shade, w, dirs, out, nregs, ray):
    H, W = dirs.shape[0], dirs.shape[1]
    for y in nb.prange(H):
        sd = np.zeros(SD_SIZE)
        regs = np.zeros(nregs)
        cl = np.zeros(CL_SIZE)
        for x in range(W):
            r, g, b = world_radiance(shade, w, sd, regs, cl, dirs[y, x, 0], dirs[y, x, 1],
                                     dirs[y, x, 2], ray)
            out[y, x, 0], out[y, x, 1], out[y, x, 2] = r, g, b


def bake_map(table, W, H, no_sun=True):
    """(H, W, 3) the world program's radiance at the map's cell centres, seen by a
    diffuse ray (not the camera's) of the bake (``no_sun``: a Sky Texture's sun disc
    left out, for a world that samples it on its own)."""
    return eval_world(table, cell_directions(W, H), RAY_DIFFUSE | (RAY_BAKE if no_sun else 0))


def eval_world(table, dirs, ray=RAY_DIFFUSE):
    """(H, W, 3) the world program's radiance along the unit directions ``dirs``
    (H, W, 3) for a ray of type ``ray`` (hit.py RAY_* flags)."""
    dirs = np.ascontiguousarray(dirs, np.float64)
    out = np.zeros(dirs.shape[:2] + (3,))
    _bake(table.data, table.world_index, dirs, out, table.max_regs + 1, ray)
    return out


def _world_sun(scene, table):
    """(direction, half angle, rgb power) of the brightest sun disc of a Sky Texture in
    the world graph whose Vector is the world direction (unlinked), or None.  The power
    is what the program shows at the disc centre beyond its bake (sun left out), times
    the disc's solid angle and 0.8 (the mean of Cycles' limb darkening)."""
    from .sky import sun_of
    g = scene.world_shader or {}
    best = None
    for nd in (g.get("nodes") or {}).values():
        if nd.get("type") != "TEX_SKY" or "Vector" in (nd.get("inputs") or {}):
            continue
        s = sun_of(nd.get("params") or {})
        if s is None:
            continue
        d, half, _rgb = s
        dd = np.asarray(d, np.float64).reshape(1, 1, 3)
        seen = eval_world(table, dd)[0, 0] - eval_world(table, dd, RAY_DIFFUSE | RAY_BAKE)[0, 0]
        power = np.maximum(seen, 0.0) * 2 * math.pi * (1 - math.cos(half)) * 0.8
        if best is None or power.mean() > best[2].mean():
            best = (d, half, power)
    return best


def build_world(scene, table, resolution=-1):
    """(packed array, mean rgb, stats dict) of the scene's world (module doc)."""
    if table.world_index < 0:
        rgb = scene.world.astype(np.float64)
        return uniform_world(rgb), rgb, {"kind": "uniform"}
    env = [(int(s.pixels.shape[1]), int(s.pixels.shape[0])) for s in _env_images(scene, table)]
    W, H = map_size(resolution, env)
    sun = _world_sun(scene, table)
    sun_mean = 0.0 if sun is None else sun[2] / (4 * math.pi)
    info = {} if sun is None else {"sun": {"direction": [float(c) for c in sun[0]],
                                           "half_angle": float(sun[1]),
                                           "power": [float(c) for c in sun[2]]}}
    if W == 0:
        # no map: the mean from a coarse bake, sampled uniformly (and the sun on its own)
        px = bake_map(table, 64, 32, sun is not None)
        mean = _mean(px) + sun_mean
        return pack_world(mean, table.world_index, None, sun), mean, \
            {"kind": "program", "map": None, **info}
    px = bake_map(table, W, H, sun is not None)
    mean = _mean(px) + sun_mean
    w = pack_world(mean, table.world_index, px, sun)
    if sun is not None:
        info["sun"]["probability"] = float(w[W_SUN + 4])
    return w, mean, {"kind": "program", "map": [W, H], "mean": [float(c) for c in mean], **info}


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
