"""Shared per-hit helpers for the integrators (njit, scalar in / scalar out)."""
import math

import numba as nb
import numpy as np

from ..accel.instance import closest, instance_row  # noqa: F401  (instance_row re-exported)
from ..accel.xform import xform_normal, xform_point
from ..camera import camera_ray
from ..film import filter_sample
from ..sampling import DIM_FILTER_X, DIM_FILTER_Y, DIM_LENS_U, DIM_LENS_V, rand
from .._jit import INLINE


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def primary_ray(cam, table, key, x, y, s):
    """Camera ray of sample ``s`` of pixel (x, y): the film's importance-sampled
    filter offset, the lens sample, and the origin moved to the near clip
    plane.  Returns (ox, oy, oz, dx, dy, dz, tmin, tmax) with the ray's
    extent tmax − tmin from that origin (d unit length)."""
    fx = x + 0.5 + filter_sample(table, rand(key, s, DIM_FILTER_X))
    fy = y + 0.5 + filter_sample(table, rand(key, s, DIM_FILTER_Y))
    ox, oy, oz, dx, dy, dz, tmin, tmax = camera_ray(
        cam, fx, fy, rand(key, s, DIM_LENS_U), rand(key, s, DIM_LENS_V))
    return ox + dx * tmin, oy + dy * tmin, oz + dz * tmin, dx, dy, dz, tmin, tmax


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def camera_hit(acc, cam, table, key, x, y, s):
    """Sample ``s`` of pixel (x, y): its camera ray (primary_ray) and the nearest
    hit in SceneAccel.data ``acc``.  Returns (dx, dy, dz, tmin, t, prim, u, v,
    inst); prim < 0 on a miss; the hit lies at distance t + tmin from the camera
    along d.  Callers use error_model="numpy" (instance.closest)."""
    ox, oy, oz, dx, dy, dz, tmin, tmax = primary_ray(cam, table, key, x, y, s)
    t, prim, u, v, inst = closest(acc, ox, oy, oz, dx, dy, dz, tmax - tmin)
    return dx, dy, dz, tmin, t, prim, u, v, inst


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def geometric_normal(verts, tris, prim):
    """Unit geometric normal of triangle ``prim`` (counter-clockwise front)."""
    i0, i1, i2 = tris[prim, 0], tris[prim, 1], tris[prim, 2]
    ax = verts[i1, 0] - verts[i0, 0]
    ay = verts[i1, 1] - verts[i0, 1]
    az = verts[i1, 2] - verts[i0, 2]
    bx = verts[i2, 0] - verts[i0, 0]
    by = verts[i2, 1] - verts[i0, 1]
    bz = verts[i2, 2] - verts[i0, 2]
    nx = ay * bz - az * by
    ny = az * bx - ax * bz
    nz = ax * by - ay * bx
    ln = math.sqrt(nx * nx + ny * ny + nz * nz)
    if ln == 0.0:
        return 0.0, 0.0, 1.0
    return nx / ln, ny / ln, nz / ln


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def hit_surface(verts, tris, shn, smooth, prim, u, v):
    """Unit shading normal at barycentrics (u, v) of ``prim``: interpolated
    corner normals on smooth faces (Phong's normal interpolation), the face
    normal on flat ones."""
    if not smooth[prim]:
        return geometric_normal(verts, tris, prim)
    w = 1.0 - u - v
    nx = w * shn[prim, 0, 0] + u * shn[prim, 1, 0] + v * shn[prim, 2, 0]
    ny = w * shn[prim, 0, 1] + u * shn[prim, 1, 1] + v * shn[prim, 2, 1]
    nz = w * shn[prim, 0, 2] + u * shn[prim, 1, 2] + v * shn[prim, 2, 2]
    ln = math.sqrt(nx * nx + ny * ny + nz * nz)
    if ln < 1e-20:
        return geometric_normal(verts, tris, prim)
    return nx / ln, ny / ln, nz / ln


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def hit_point(verts, tris, prim, u, v):
    """World position at barycentrics (u, v) of ``prim``, from the vertices
    (more accurate than o + t d for secondary-ray origins)."""
    i0, i1, i2 = tris[prim, 0], tris[prim, 1], tris[prim, 2]
    w = 1.0 - u - v
    px = w * verts[i0, 0] + u * verts[i1, 0] + v * verts[i2, 0]
    py = w * verts[i0, 1] + u * verts[i1, 1] + v * verts[i2, 1]
    pz = w * verts[i0, 2] + u * verts[i1, 2] + v * verts[i2, 2]
    return px, py, pz


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def interp_corners(cn, prim, u, v, m, inst):
    """Corner vectors cn[prim] (3,3) interpolated at (u, v), NOT normalised.
    inst >= 0: each corner is first taken to world space through the inverse
    transpose of the row ``m`` and renormalised — the order of
    Scene.flattened(), so a non-uniformly scaled instance shades like its
    flattened copy."""
    w = 1.0 - u - v
    if inst < 0:
        return (w * cn[prim, 0, 0] + u * cn[prim, 1, 0] + v * cn[prim, 2, 0],
                w * cn[prim, 0, 1] + u * cn[prim, 1, 1] + v * cn[prim, 2, 1],
                w * cn[prim, 0, 2] + u * cn[prim, 1, 2] + v * cn[prim, 2, 2])
    ax, ay, az = xform_normal(m, cn[prim, 0, 0], cn[prim, 0, 1], cn[prim, 0, 2])
    bx, by, bz = xform_normal(m, cn[prim, 1, 0], cn[prim, 1, 1], cn[prim, 1, 2])
    cx, cy, cz = xform_normal(m, cn[prim, 2, 0], cn[prim, 2, 1], cn[prim, 2, 2])
    return w * ax + u * bx + v * cx, w * ay + u * by + v * cy, w * az + u * bz + v * cz


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _instanced_shading(shn, smooth, prim, u, v, m, inst, gx, gy, gz):
    """World shading normal of an instanced hit (interp_corners); (gx, gy, gz):
    the world geometric normal, used on flat faces."""
    if not smooth[prim]:
        return gx, gy, gz
    nx, ny, nz = interp_corners(shn, prim, u, v, m, inst)
    ln = math.sqrt(nx * nx + ny * ny + nz * nz)
    if ln < 1e-20:
        return gx, gy, gz
    return nx / ln, ny / ln, nz / ln


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def hit_frame(verts, tris, shn, smooth, prim, u, v, m, inst):
    """World hit point, unit geometric normal (counter-clockwise front) and unit
    shading normal of a hit on ``prim`` at barycentrics (u, v).

    inst < 0: the triangle is in world space (``m`` unused); inst >= 0: the
    triangle is in an object's frame and ``m`` is its (24,) transform row
    (engine/accel/xform.py): the point through the matrix, normals through its
    inverse transpose.  For a mirroring matrix the object-frame winding normal
    maps to the world normal of the flipped winding Scene.flattened() stores,
    so "front" agrees with the flattened scene."""
    px, py, pz = hit_point(verts, tris, prim, u, v)
    gx, gy, gz = geometric_normal(verts, tris, prim)
    if inst < 0:
        nx, ny, nz = hit_surface(verts, tris, shn, smooth, prim, u, v)
        return px, py, pz, gx, gy, gz, nx, ny, nz
    px, py, pz = xform_point(m, 0, px, py, pz)
    gx, gy, gz = xform_normal(m, gx, gy, gz)
    nx, ny, nz = _instanced_shading(shn, smooth, prim, u, v, m, inst, gx, gy, gz)
    return px, py, pz, gx, gy, gz, nx, ny, nz


ESCAPE_NONE, ESCAPE_FLAT, ESCAPE_CONVEX = 0, 1, 2


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def escapes(escape, front, cgl):
    """True when the plan proves the next ray (cgl = its direction · g) cannot
    hit any geometry, so it is not traced."""
    if escape == ESCAPE_FLAT:
        return True
    return escape == ESCAPE_CONVEX and (cgl > 0.0) == front


def plan_flags(ctx, record_escape=True):
    """(shadow test, escape rule) from the render plan, each exact.

    shadow: 1 shadow rays; 0 nothing can block a light; 2 one closed convex
    body lit from outside: a light is visible exactly when it lies outside the
    face's own (outward) plane.  escape: ESCAPE_NONE trace every bounce;
    ESCAPE_FLAT all geometry in one plane: no bounce ray can hit it again;
    ESCAPE_CONVEX one convex surface facing outwards (closed or open): a ray
    leaving a face outwards cannot hit it again.
    The side-of-plane shadow test is only used without emissive meshes: a
    segment between two points of the convex surface itself is never blocked.
    record_escape=False: the escape rule is not put in left_out (a caller that
    only reads the shadow test)."""
    plan = ctx.plan
    shadow = ctx.shadow_mode()
    if shadow == 2 and plan.emissive_meshes:
        shadow = 1
    escape = ESCAPE_NONE
    orient = getattr(plan, "orientation", None) if plan is not None else None
    if orient == "flat":
        escape = ESCAPE_FLAT
    elif orient == "out":
        # every vertex lies behind (or on) every face's plane, closed surface or
        # open: a ray leaving a face outwards stays in front of that plane
        escape = ESCAPE_CONVEX
    if escape != ESCAPE_NONE and record_escape:
        if not plan.interreflection:
            ctx.skip("interreflection")
        ctx.left_out.append("bounce rays leaving the surface outwards are not traced: the plan proves "
                            "they meet no geometry (only lights and the world)")
    return shadow, escape
