"""Showing a radiosity solution: camera rays, closest hit, and the hit's
barycentrics interpolating the welded grid-node values of the patches
(Gouraud shading on the patch mesh; patches.py has the grid layout).

Units: a Lambert surface of radiosity B (W/m²) shows radiance B / π, which
is what Cycles shows for the same surface (shared/CYCLES.md).

* RADIOSITY (``radiosity_rows``): radiance = node-interpolated
  (B + ρ · ambient) / π; misses show the world.
* HYBRID (``hybrid_rows``): the radiosity solution only supplies the
  diffuse *indirect* irradiance G (+ the world's, + the ambient term); at
  every diffuse hit the direct light of the lamps is ray traced (stratified
  samples on area lights, shadow rays) and L = Le + ρ/π (H_direct + G);
  ideal mirror (``mirror`` + metallic × base colour) and smooth glass
  (``transmission``, exact Fresnel, ``ior``) continue the path up to
  max_depth, choosing reflection or refraction by the Fresnel weight.
"""
import math

import numba as nb
import numpy as np

from ..accel.offset import spawn
from ..accel.traverse import closest_hit
from ..camera import camera_forward, camera_ray
from ..film import film_add
from ..integrators.common import ESCAPE_NONE, escapes, geometric_normal, hit_point, hit_surface, primary_ray
from ..sampling import DIM_BOUNCE, pixel_key, rand
from .emission import light_irradiance
from .._jit import INLINE
from ..bsdf import layout as BL
from ..shader.closure import CL_SIZE, CT_IOR, CT_MIRROR, CT_SIZE, classic_row, coat_under
from ..shader.hit import RAY_CAMERA, RAY_REFLECT, RAY_SINGULAR, SD_SIZE
from ..shader.svm import shade_hit
from ..world import background


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def grid_lookup(tri_level, tri_patch0, tri_node0, node_map, prim, u, v):
    """Patch id and the three welded node ids + weights for a hit (prim, u, v)."""
    n = tri_level[prim]
    a = u * n
    b = v * n
    i = min(max(int(math.floor(a)), 0), n - 1)
    j = min(max(int(math.floor(b)), 0), n - 1)
    if i + j > n - 1:            # rounding past the hypotenuse
        if a - i > b - j:
            i = n - 1 - j
        else:
            j = n - 1 - i
    fa = min(max(a - i, 0.0), 1.0)
    fb = min(max(b - j, 0.0), 1.0)
    row = j * (n + 1) - (j * (j - 1)) // 2
    row1 = (j + 1) * (n + 1) - ((j + 1) * j) // 2
    base = tri_node0[prim]
    n00 = node_map[base + row + i]
    n10 = node_map[base + row + i + 1]
    n01 = node_map[base + row1 + i]
    local = 2 * n * j - j * j + 2 * i
    if fa + fb <= 1.0 or i + j == n - 1:
        if i + j == n - 1 and fa + fb > 1.0:      # only an up patch here: clamp onto it
            s = fa + fb
            fa /= s
            fb /= s
        return tri_patch0[prim] + local, n00, n10, n01, 1.0 - fa - fb, fa, fb
    n11 = node_map[base + row1 + i + 1]
    # down patch (i+1,j), (i+1,j+1), (i,j+1): weights (1-fb), fa+fb-1, (1-fa)
    return tri_patch0[prim] + local + 1, n10, n11, n01, 1.0 - fb, fa + fb - 1.0, 1.0 - fa


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def interp(vals, n0, n1, n2, w0, w1, w2, c):
    return w0 * vals[n0, c] + w1 * vals[n1, c] + w2 * vals[n2, c]


@nb.njit(cache=True, parallel=True)
def radiosity_rows(bvh, cam, table, tri_level, tri_patch0, tri_node0, node_map, node_rad,
                   patch_B, world, W, x0, x1, y0, y1, s0, s1, seed,
                   fsum, fsq, fcount, nonfinite, depth, nsum, verts, tris, shn, smooth,
                   pidx_pass, rad_pass, shd, nregs):
    """Gouraud-interpolated radiosity display (module doc) into the film; misses show
    the world (its program along the ray when it has one, engine/world.py)."""
    fwx, fwy, fwz = camera_forward(cam)
    h0, h1, h2, h3, h4, h5, h6, h7, h8, h9 = shd
    for y in nb.prange(y0, y1):
        shd = (h0, h1, h2, h3, h4, h5, h6, h7, h8, h9)
        wsd, wregs, wcl = np.zeros(SD_SIZE), np.zeros(nregs), np.zeros(CL_SIZE)
        for x in range(x0, x1):
            key = pixel_key(seed, y * W + x)
            # pixel-centre patch id for the "Patch Index" pass (ids do not average)
            ox, oy, oz, dx, dy, dz, tmin, tmax = camera_ray(cam, x + 0.5, y + 0.5, 0.5, 0.5)
            t, prim, u, v = closest_hit(bvh, ox + dx * tmin, oy + dy * tmin, oz + dz * tmin,
                                        dx, dy, dz, tmax - tmin)
            pid = -1.0
            if prim >= 0:
                pid = float(grid_lookup(tri_level, tri_patch0, tri_node0, node_map, prim, u, v)[0])
            pidx_pass[y, x, 0] += pid * (s1 - s0)
            for s in range(s0, s1):
                ox, oy, oz, dx, dy, dz, tmin, tmax = primary_ray(cam, table, key, x, y, s)
                t, prim, u, v = closest_hit(bvh, ox, oy, oz, dx, dy, dz, tmax - tmin)
                if prim < 0:
                    wr, wg, wb = background(shd, world, wsd, wregs, wcl, dx, dy, dz, RAY_CAMERA)
                    film_add(fsum, fsq, fcount, nonfinite, y, x, wr, wg, wb, 0.0)
                    continue
                p, n0, n1, n2, w0, w1, w2 = grid_lookup(tri_level, tri_patch0, tri_node0,
                                                        node_map, prim, u, v)
                film_add(fsum, fsq, fcount, nonfinite, y, x,
                         interp(node_rad, n0, n1, n2, w0, w1, w2, 0),
                         interp(node_rad, n0, n1, n2, w0, w1, w2, 1),
                         interp(node_rad, n0, n1, n2, w0, w1, w2, 2), 1.0)
                rad_pass[y, x, 0] += patch_B[p, 0]
                rad_pass[y, x, 1] += patch_B[p, 1]
                rad_pass[y, x, 2] += patch_B[p, 2]
                nx, ny, nz = hit_surface(verts, tris, shn, smooth, prim, u, v)
                nsum[y, x, 0] += nx
                nsum[y, x, 1] += ny
                nsum[y, x, 2] += nz
                if s == 0:
                    depth[y, x] = (t + tmin) * (dx * fwx + dy * fwy + dz * fwz)


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _fresnel_dielectric(cosi, eta):
    """Unpolarised Fresnel reflectance; eta = n_t / n_i; cosi > 0."""
    s2 = (1.0 - cosi * cosi) / (eta * eta)
    if s2 >= 1.0:
        return 1.0, 0.0
    cost = math.sqrt(1.0 - s2)
    rs = (cosi - eta * cost) / (cosi + eta * cost)
    rp = (eta * cosi - cost) / (eta * cosi + cost)
    return 0.5 * (rs * rs + rp * rp), cost


@nb.njit(cache=True, error_model="numpy")
def _node_surface(shd, scr, m, verts, tris, prim, u, v, px, py, pz, gx, gy, gz, nx, ny, nz,
                  dx, dy, dz, front, spread, t, surf):
    """A node material that varies, at a HYBRID hit: surf[0:3] diffuse albedo,
    [3:6] emission, [6:9] mirror weight, [9] transmission weight, [10] IOR (the
    per-material tables' meaning, from the evaluated closure); returns the
    closure's normal."""
    sd, regs, cl, row, crow = scr
    _t, _i, nx, ny, nz = shade_hit(shd, row, m, sd, regs, cl, row, verts, tris, prim, u, v,
                                   px, py, pz, gx, gy, gz, nx, ny, nz, dx, dy, dz, front, -1,
                                   RAY_CAMERA, t, t, spread)
    classic_row(row, 0, crow, 0)
    lam = row[0, BL.MT_TYPE] == BL.BSDF_LAMBERT
    for k in range(3):
        base = row[0, BL.MT_BASE + k]
        rho = base if lam else (row[0, BL.MT_WLAYER] * base + row[0, BL.MT_DIFF + k]
                                + row[0, BL.MT_TRANSL + k]) * coat_under(row, 0, k)
        surf[k] = min(max(rho, 0.0), 1.0)
        surf[3 + k] = row[0, BL.MT_EMIT + k]
        surf[6 + k] = min(max(crow[0, CT_MIRROR + k] + row[0, BL.MT_METAL] * row[0, BL.MT_MCOL + k],
                              0.0), 1.0)
    surf[9] = min(row[0, BL.MT_WGLASS] + max(row[0, BL.MT_TRANSP], max(row[0, BL.MT_TRANSP + 1],
                                                                      row[0, BL.MT_TRANSP + 2])), 1.0)
    surf[10] = crow[0, CT_IOR]
    return nx, ny, nz


@nb.njit(cache=True, parallel=True)
def hybrid_rows(bvh, cam, table, tri_level, tri_patch0, tri_node0, node_map, node_G, mat,
                rho_m, emit_m, mirror_m, trans_m, ior_m, lr, light_samples, max_depth,
                world, W, x0, x1, y0, y1, s0, s1, seed,
                fsum, fsq, fcount, nonfinite, depth, nsum, verts, tris, shn, smooth, shd, nregs,
                spread, vis, escape):
    """HYBRID display (module doc) into the film.  The render plan's flags
    (integrators/common.py plan_flags): ``vis`` 0 traces no shadow ray to a
    lamp (nothing can block one); 2 (one closed convex body lit from outside)
    replaces a lamp's shadow ray from the body's outside by the side-of-plane
    test where that proves the lamp visible (emission.py light_irradiance);
    a mirror or glass ray that ``escape`` proves meets no geometry is not
    traced (it sees the world).  Node materials that vary over the surface are
    evaluated at each hit (their albedo times the solution's irradiance: the
    texture at pixel resolution, the indirect light at patch resolution)."""
    fwx, fwy, fwz = camera_forward(cam)
    inv_pi = 1.0 / math.pi
    h0, h1, h2, h3, h4, h5, h6, h7, h8, h9 = shd
    for y in nb.prange(y0, y1):
        shd = (h0, h1, h2, h3, h4, h5, h6, h7, h8, h9)
        scr = (np.zeros(SD_SIZE), np.zeros(nregs), np.zeros(CL_SIZE), np.zeros((1, BL.MT_SIZE)),
               np.zeros((1, CT_SIZE)))
        surf = np.zeros(11)
        for x in range(x0, x1):
            key = pixel_key(seed, y * W + x)
            for s in range(s0, s1):
                ox, oy, oz, dx, dy, dz, tmin, tmax = primary_ray(cam, table, key, x, y, s)
                tlim = tmax - tmin
                cr, cg, cb = 0.0, 0.0, 0.0        # radiance gathered along the path
                tr, tg, tb = 1.0, 1.0, 1.0        # path throughput
                alpha = 0.0
                free = False                      # the plan proves this ray meets no geometry
                for d in range(max_depth + 1):
                    if free:
                        t, prim, u, v = math.inf, -1, 0.0, 0.0
                    else:
                        t, prim, u, v = closest_hit(bvh, ox, oy, oz, dx, dy, dz, tlim)
                    if prim < 0:
                        wr, wg, wb = background(shd, world, scr[0], scr[1], scr[2], dx, dy, dz,
                                                RAY_CAMERA if d == 0 else RAY_REFLECT | RAY_SINGULAR)
                        cr += tr * wr
                        cg += tg * wg
                        cb += tb * wb
                        break
                    nx, ny, nz = hit_surface(verts, tris, shn, smooth, prim, u, v)
                    gx, gy, gz = geometric_normal(verts, tris, prim)
                    if d == 0:
                        alpha = 1.0
                        nsum[y, x, 0] += nx
                        nsum[y, x, 1] += ny
                        nsum[y, x, 2] += nz
                        if s == 0:
                            depth[y, x] = (t + tmin) * (dx * fwx + dy * fwy + dz * fwz)
                    m = mat[prim]
                    front = gx * dx + gy * dy + gz * dz < 0.0
                    if not front:            # shade the side the ray arrives on
                        gx, gy, gz = -gx, -gy, -gz
                    if nx * gx + ny * gy + nz * gz < 0.0:
                        nx, ny, nz = -nx, -ny, -nz
                    px, py, pz = hit_point(verts, tris, prim, u, v)
                    if h2[m, 1] > 0:
                        nx, ny, nz = _node_surface(shd, scr, m, verts, tris, prim, u, v, px, py, pz,
                                                   gx, gy, gz, nx, ny, nz, dx, dy, dz, front, spread,
                                                   t, surf)
                    else:
                        for k in range(3):
                            surf[k] = rho_m[m, k]
                            surf[3 + k] = emit_m[m, k]
                            surf[6 + k] = mirror_m[m, k]
                        surf[9] = trans_m[m]
                        surf[10] = ior_m[m]
                    cr += tr * surf[3]
                    cg += tg * surf[4]
                    cb += tb * surf[5]
                    if surf[0] + surf[1] + surf[2] > 0.0:
                        # seen from inside the body (through glass) the side test does not apply
                        hr, hg, hb = light_irradiance(bvh, lr, px, py, pz, nx, ny, nz, key, s,
                                                      light_samples, vis if front or vis != 2 else 1,
                                                      gx, gy, gz)
                        p, n0, n1, n2, w0, w1, w2 = grid_lookup(tri_level, tri_patch0, tri_node0,
                                                                node_map, prim, u, v)
                        hr += interp(node_G, n0, n1, n2, w0, w1, w2, 0)
                        hg += interp(node_G, n0, n1, n2, w0, w1, w2, 1)
                        hb += interp(node_G, n0, n1, n2, w0, w1, w2, 2)
                        cr += tr * surf[0] * inv_pi * hr
                        cg += tg * surf[1] * inv_pi * hg
                        cb += tb * surf[2] * inv_pi * hb
                    if d == max_depth:
                        break
                    cosi = -(dx * nx + dy * ny + dz * nz)
                    kt = surf[9]
                    refract = False
                    if kt > 0.0:
                        eta = surf[10] if front else 1.0 / surf[10]
                        fr, cost = _fresnel_dielectric(max(cosi, 0.0), eta)
                        # choose reflection or refraction by the Fresnel weight (unbiased)
                        refract = rand(key, s, DIM_BOUNCE + 16 * d) >= fr
                        tr *= kt
                        tg *= kt
                        tb *= kt
                    else:
                        tr *= surf[6]
                        tg *= surf[7]
                        tb *= surf[8]
                    if tr + tg + tb <= 0.0:
                        break
                    if refract:
                        k = cosi / eta - cost
                        dx, dy, dz = dx / eta + k * nx, dy / eta + k * ny, dz / eta + k * nz
                        ox, oy, oz = spawn(bvh, px, py, pz, -gx, -gy, -gz)
                    else:
                        dx, dy, dz = dx + 2.0 * cosi * nx, dy + 2.0 * cosi * ny, dz + 2.0 * cosi * nz
                        ox, oy, oz = spawn(bvh, px, py, pz, gx, gy, gz)
                    ln = math.sqrt(dx * dx + dy * dy + dz * dz)
                    dx /= ln
                    dy /= ln
                    dz /= ln
                    tlim = math.inf
                    free = escape != ESCAPE_NONE and escapes(escape, front, dx * gx + dy * gy + dz * gz)
                film_add(fsum, fsq, fcount, nonfinite, y, x, cr, cg, cb, alpha)


def node_display(patches, values):
    """(nodes, 3) float64 node values of per-patch ``values`` (area-weighted)."""
    return patches.node_values(values)


def bake_vertex_colors(scene, solution):
    """(T, 3, 3) float32 linear corner colours (radiance B / π, with the ambient
    term) of every scene triangle, for a mesh colour attribute (corner domain).

    solution: an ``engine.radiosity.RadiositySolution``.
    """
    p = solution.patches
    node_rad = solution.node_radiance()
    T = p.scene_triangles if p.scene_triangles >= 0 else p.tri_level.shape[0]
    n = p.tri_level[:T].astype(np.int64)          # area-light triangles follow the scene's
    base = p.tri_node0[:T]
    # local nodes (0,0), (n,0), (0,n): rows 0 and n of the grid
    c0 = p.node_map[base]
    c1 = p.node_map[base + n]
    c2 = p.node_map[base + n * (n + 1) - (n * (n - 1)) // 2]
    out = np.stack([node_rad[c0], node_rad[c1], node_rad[c2]], axis=1)
    if out.shape[0] != scene.triangle_count:
        raise ValueError("bake_vertex_colors: the solution belongs to another scene")
    return out.astype(np.float32)
