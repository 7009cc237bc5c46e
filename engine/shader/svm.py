"""The evaluator: one loop, one switch over opcodes (Cycles' kernel/svm/svm.h).

``eval_closure(shade, m, sd, regs, cl, row)`` runs material m's program on the
shading data ``sd`` (hit.py) and writes its BSDF row into ``row[0]``
(engine/bsdf/layout.py) and the closure's shading normal into ``sd[SD_N:+3]``.
``shade`` is the tuple ShaderTable.data: (ops, consts, prog, cattr, objinfo,
tex_u8, tex_u16, tex_f32, tex_info, tri_object).  ``regs`` (ShaderTable.max_regs) and
``cl`` (closure.CL_SIZE) are per-thread scratch.

``prog[m]`` = (first op, op count, first const, register count, constant
flag).  Registers start as the program's constants; node instructions read
their input block at IN and write their outputs at OUT (README section 3).
"""
import math

import numba as nb
import numpy as np

from .._jit import INLINE
from . import closure as CL
from . import nodes as N
from ..bsdf.frame import valid_specular_normal
from ..bsdf.layout import MT_COATN as L_COATN
from .hit import fill_background, fill_sd  # noqa: E402
from .hit import (RAY_BAKE, RAY_CAMERA, RAY_DIFFUSE, RAY_GLOSSY, RAY_REFLECT, RAY_SHADOW,
                  RAY_SINGULAR, RAY_TRANSMIT, SD_BACK, SD_DEPTH, SD_DIFF_DEPTH, SD_DPDU, SD_DPDV, SD_GLOSSY_DEPTH,
                  SD_I, SD_INST, SD_N, SD_NG, SD_OBJ, SD_P, SD_PRIM, SD_RAY, SD_RAYLEN, SD_SAVE, SD_SIZE, SD_SPREAD,
                  SD_T, SD_TRANS_DEPTH, SD_TRANSP_DEPTH, SD_U, SD_V)
from .ops_color import (bright_contrast, combine_color, float_curve, fresnel, gamma_node,
                        hsv_adjust, invert_node, layer_weight, mix_color, mix_legacy, ramp_lookup,
                        rgb_curves, rgb_to_bw, rgb_to_float_luminance, separate_color)
from .ops_math import clamp_node, map_range, map_range_vector, math_op, vector_math_op
from .ops_procedural import (brick_texture, checker, gradient, magic_texture, noise_texture,
                             voronoi_texture, wave_texture, white_noise)
from .texture import tex_image_node
from ..sky import sky_eval

# object info row (ShaderTable.objinfo): location, colour, alpha, pass index, random,
# world -> object 3x4
OI_LOC, OI_COLOR, OI_ALPHA, OI_INDEX, OI_RANDOM, OI_INV, OI_SIZE = 0, 3, 6, 7, 8, 9, 21


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _put3(regs, o, x, y, z):
    regs[o] = x
    regs[o + 1] = y
    regs[o + 2] = z


@nb.njit(cache=True, error_model="numpy")
def _normalize(x, y, z):
    ln = math.sqrt(x * x + y * y + z * z)
    if ln < 1e-30:
        return 0.0, 0.0, 0.0
    return x / ln, y / ln, z / ln


@nb.njit(cache=True, error_model="numpy")
def _attr(cattr, sd, col, k, j):
    """Component j of corner attribute columns [col, col + k) at the hit."""
    p = int(sd[SD_PRIM])
    if col < 0 or j >= k or p < 0:              # p < 0: the world (no primitive): 0, as Cycles
        return 0.0
    u, v = sd[SD_U], sd[SD_V]
    w = 1.0 - u - v
    return w * cattr[p, 0, col + j] + u * cattr[p, 1, col + j] + v * cattr[p, 2, col + j]


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def env_uv(x, y, z, mirror_ball):
    """Environment Texture's image coordinates of direction (x, y, z) (Cycles'
    direction_to_equirectangular: u = (atan2(y, x) - pi) / -2pi, v = (acos z - pi) / -pi,
    so +Z is the image's top row and +X its centre column; direction_to_mirrorball).
    The vector is normalised first; a zero vector gives (0, 0)."""
    ln = math.sqrt(x * x + y * y + z * z)
    if not ln > 0.0:
        return 0.0, 0.0
    x, y, z = x / ln, y / ln, z / ln
    if mirror_ball == 0:
        return ((math.atan2(y, x) - math.pi) / (-2.0 * math.pi),
                (math.acos(min(max(z, -1.0), 1.0)) - math.pi) / (-math.pi))
    y -= 1.0
    div = 2.0 * math.sqrt(max(-0.5 * y, 0.0))
    if div > 0.0:
        x, z = x / div, z / div
    return 0.5 * (x + 1.0), 0.5 * (z + 1.0)


@nb.njit(cache=True, error_model="numpy")
def _rotate_euler(rx, ry, rz, x, y, z, inverse):
    """R = Rz Ry Rx (Blender's XYZ Euler) applied to (x, y, z); inverse: Rᵀ."""
    # a zero angle (the usual case) skips its cos / sin: cos(±0) = 1, sin(±0) = ±0 exactly
    cx, sx = (1.0, rx) if rx == 0.0 else (math.cos(rx), math.sin(rx))
    cy, sy = (1.0, ry) if ry == 0.0 else (math.cos(ry), math.sin(ry))
    cz, sz = (1.0, rz) if rz == 0.0 else (math.cos(rz), math.sin(rz))
    m00, m01, m02 = cy * cz, sx * sy * cz - cx * sz, cx * sy * cz + sx * sz
    m10, m11, m12 = cy * sz, sx * sy * sz + cx * cz, cx * sy * sz - sx * cz
    m20, m21, m22 = -sy, sx * cy, cx * cy
    if inverse:
        return (m00 * x + m10 * y + m20 * z, m01 * x + m11 * y + m21 * z,
                m02 * x + m12 * y + m22 * z)
    return (m00 * x + m01 * y + m02 * z, m10 * x + m11 * y + m12 * z,
            m20 * x + m21 * y + m22 * z)


@nb.njit(cache=True, error_model="numpy")
def _mapping(kind, regs, i, o):
    x, y, z = regs[i], regs[i + 1], regs[i + 2]
    lx, ly, lz = regs[i + 3], regs[i + 4], regs[i + 5]
    rx, ry, rz = regs[i + 6], regs[i + 7], regs[i + 8]
    sx, sy, sz = regs[i + 9], regs[i + 10], regs[i + 11]
    if kind == 0:                                   # POINT
        x, y, z = _rotate_euler(rx, ry, rz, x * sx, y * sy, z * sz, False)
        _put3(regs, o, x + lx, y + ly, z + lz)
    elif kind == 1:                                 # TEXTURE: the inverse of POINT
        x, y, z = _rotate_euler(rx, ry, rz, x - lx, y - ly, z - lz, True)
        _put3(regs, o, x / sx if sx != 0.0 else 0.0, y / sy if sy != 0.0 else 0.0,
              z / sz if sz != 0.0 else 0.0)
    elif kind == 2:                                 # VECTOR
        x, y, z = _rotate_euler(rx, ry, rz, x * sx, y * sy, z * sz, False)
        _put3(regs, o, x, y, z)
    else:                                           # NORMAL
        x, y, z = _rotate_euler(rx, ry, rz, x / sx if sx != 0.0 else 0.0,
                                y / sy if sy != 0.0 else 0.0, z / sz if sz != 0.0 else 0.0, False)
        x, y, z = _normalize(x, y, z)
        _put3(regs, o, x, y, z)


@nb.njit(cache=True, error_model="numpy")
def _orthonormals(nx, ny, nz):
    """Cycles' make_orthonormals(N) -> (a, b): a from (1, 1, 1) x N, b = N x a."""
    if nx != ny or nx != nz:
        ax, ay, az = nz - ny, nx - nz, ny - nx
    else:
        ax, ay, az = nz - ny, nx + nz, -ny - nx
    ax, ay, az = _normalize(ax, ay, az)
    return ax, ay, az, ny * az - nz * ay, nz * ax - nx * az, nx * ay - ny * ax


@nb.njit(cache=True, error_model="numpy")
def _bump_frame(sd):
    """Cycles' differential_from_compact(Ng, dP): the Bump node's dP.dx, dP.dy.

    dP is the ray footprint at the hit (hit.py: spread · t, or -spread for an
    orthographic camera's rays), the directions make_orthonormals of the geometric
    normal facing the ray."""
    sp = sd[SD_SPREAD]
    dp = -sp if sp < 0.0 else sp * max(sd[SD_T], 0.0)
    ax, ay, az, bx, by, bz = _orthonormals(sd[SD_NG], sd[SD_NG + 1], sd[SD_NG + 2])
    return ax * dp, ay * dp, az * dp, bx * dp, by * dp, bz * dp


@nb.njit(cache=True, error_model="numpy")
def _bary_step(sd, dx, dy, dz):
    """(du, dv) moving the hit by the in-plane vector d (dpdu du + dpdv dv = d)."""
    ex, ey, ez = sd[SD_DPDU], sd[SD_DPDU + 1], sd[SD_DPDU + 2]
    fx, fy, fz = sd[SD_DPDV], sd[SD_DPDV + 1], sd[SD_DPDV + 2]
    nx, ny, nz = ey * fz - ez * fy, ez * fx - ex * fz, ex * fy - ey * fx
    den = nx * nx + ny * ny + nz * nz
    if den <= 0.0:
        return 0.0, 0.0
    # d x f . n / |n|^2 and e x d . n / |n|^2
    du = ((dy * fz - dz * fy) * nx + (dz * fx - dx * fz) * ny + (dx * fy - dy * fx) * nz) / den
    dv = ((ey * dz - ez * dy) * nx + (ez * dx - ex * dz) * ny + (ex * dy - ey * dx) * nz) / den
    return du, dv


@nb.njit(cache=True, error_model="numpy")
def _bump(regs, i, o, sd, invert):
    """Cycles' svm_node_set_bump: N' from the height's finite differences at
    P + w dP.dx and P + w dP.dy (w: the node's Filter Width)."""
    strength, dist = max(regs[i], 0.0), regs[i + 1]
    hc, hx, hy = regs[i + 2], regs[i + 3], regs[i + 4]
    nx, ny, nz = regs[i + 5], regs[i + 6], regs[i + 7]
    if nx == 0.0 and ny == 0.0 and nz == 0.0:        # unlinked Normal: the shading normal
        nx, ny, nz = sd[SD_N], sd[SD_N + 1], sd[SD_N + 2]
    fw = regs[i + 8]
    ax, ay, az, bx, by, bz = _bump_frame(sd)         # dP.dx, dP.dy
    rxx, rxy, rxz = by * nz - bz * ny, bz * nx - bx * nz, bx * ny - by * nx        # dPdy x N
    ryx, ryy, ryz = ny * az - nz * ay, nz * ax - nx * az, nx * ay - ny * ax        # N x dPdx
    det = ax * rxx + ay * rxy + az * rxz
    gx = (hx - hc) * rxx + (hy - hc) * ryx
    gy = (hx - hc) * rxy + (hy - hc) * ryy
    gz = (hx - hc) * rxz + (hy - hc) * ryz
    if invert:
        dist = -dist
    sgn = -1.0 if det < 0.0 else 1.0
    ad = fw * abs(det)
    ox, oy, oz = _normalize(ad * nx - dist * sgn * gx, ad * ny - dist * sgn * gy,
                            ad * nz - dist * sgn * gz)
    if ox == 0.0 and oy == 0.0 and oz == 0.0:
        ox, oy, oz = nx, ny, nz
    else:
        ox, oy, oz = _normalize(strength * ox + (1.0 - strength) * nx,
                                strength * oy + (1.0 - strength) * ny,
                                strength * oz + (1.0 - strength) * nz)
    _put3(regs, o, ox, oy, oz)


@nb.njit(cache=True, error_model="numpy")
def _object_normal(objinfo, ob, x, y, z):
    """An object-space normal to world space as Cycles' mesh transform does (the inverse
    transpose), keeping its length for a rotation and uniform scale (the tangents'
    export makes the same assumption)."""
    b = OI_INV
    wx = objinfo[ob, b] * x + objinfo[ob, b + 4] * y + objinfo[ob, b + 8] * z
    wy = objinfo[ob, b + 1] * x + objinfo[ob, b + 5] * y + objinfo[ob, b + 9] * z
    wz = objinfo[ob, b + 2] * x + objinfo[ob, b + 6] * y + objinfo[ob, b + 10] * z
    m = objinfo[ob]
    det = (m[b] * (m[b + 5] * m[b + 10] - m[b + 6] * m[b + 9])
           - m[b + 1] * (m[b + 4] * m[b + 10] - m[b + 6] * m[b + 8])
           + m[b + 2] * (m[b + 4] * m[b + 9] - m[b + 5] * m[b + 8]))
    s = abs(det) ** (-1.0 / 3.0) if det != 0.0 else 1.0
    return wx * s, wy * s, wz * s


@nb.njit(cache=True, error_model="numpy")
def _instance_tangent(objinfo, ob, cattr, sd, col, sign):
    """The interpolated tangent of a traced instance's hit in world space, by the
    export's rule for a world-space copy (MeshData.transformed_attrs,
    Scene.flattened): each corner's object-space tangent through the instance's
    matrix A (the inverse of its row's world-to-object part W: A = adj(W) /
    det W), renormalised, then interpolated; the bitangent sign flipped by a
    mirror (det < 0)."""
    b = OI_INV
    m = objinfo[ob]
    w00, w01, w02 = m[b], m[b + 1], m[b + 2]
    w10, w11, w12 = m[b + 4], m[b + 5], m[b + 6]
    w20, w21, w22 = m[b + 8], m[b + 9], m[b + 10]
    c00, c01, c02 = w11 * w22 - w12 * w21, w02 * w21 - w01 * w22, w01 * w12 - w02 * w11
    c10, c11, c12 = w12 * w20 - w10 * w22, w00 * w22 - w02 * w20, w02 * w10 - w00 * w12
    c20, c21, c22 = w10 * w21 - w11 * w20, w01 * w20 - w00 * w21, w00 * w11 - w01 * w10
    det = w00 * c00 + w01 * c10 + w02 * c20
    p = int(sd[SD_PRIM])
    u, v = sd[SD_U], sd[SD_V]
    tx = ty = tz = 0.0
    for c in range(3):
        wc = 1.0 - u - v if c == 0 else (u if c == 1 else v)
        ax, ay, az = cattr[p, c, col], cattr[p, c, col + 1], cattr[p, c, col + 2]
        x = c00 * ax + c01 * ay + c02 * az
        y = c10 * ax + c11 * ay + c12 * az
        z = c20 * ax + c21 * ay + c22 * az
        ln = math.sqrt(x * x + y * y + z * z)
        if ln > 0.0:
            k = wc / ln if det > 0.0 else -wc / ln        # adj(W) = det W · A: undo its sign
            tx += x * k
            ty += y * k
            tz += z * k
    return tx, ty, tz, sign if det >= 0.0 else -sign


@nb.njit(cache=True, error_model="numpy")
def _normal_map(space, regs, i, o, sd, cattr, col, ncol, objinfo):
    """Cycles' svm_node_normal_map (tangent / object / world / Blender's spaces).

    Tangent space: the colour's x, y scaled by Strength and z mixed towards 1 by it,
    then applied to (tangent, sign · normal x tangent, normal) with the *unnormalised*
    interpolated corner normal of the unflipped side (``ncol``: corner attribute
    "normal", object space; the shading normal where it is missing), negated on back faces."""
    strength = regs[i]
    cx, cy, cz = 2.0 * (regs[i + 1] - 0.5), 2.0 * (regs[i + 2] - 0.5), 2.0 * (regs[i + 3] - 0.5)
    back = sd[SD_BACK] > 0.0
    if space == 0:                                   # TANGENT
        if col < 0:
            _put3(regs, o, sd[SD_N], sd[SD_N + 1], sd[SD_N + 2])
            return
        tx, ty, tz = _attr(cattr, sd, col, 4, 0), _attr(cattr, sd, col, 4, 1), _attr(cattr, sd, col, 4, 2)
        sign = _attr(cattr, sd, col, 4, 3)
        ob = int(sd[SD_OBJ])
        if sd[SD_INST] >= 0.0 and ob >= 0 and ob < objinfo.shape[0]:
            # a traced instance: its prototype's tangents are in object space
            tx, ty, tz, sign = _instance_tangent(objinfo, ob, cattr, sd, col, sign)
        if ncol >= 0 and ob >= 0 and ob < objinfo.shape[0]:
            snx, sny, snz = _object_normal(objinfo, ob, _attr(cattr, sd, ncol, 3, 0),
                                           _attr(cattr, sd, ncol, 3, 1), _attr(cattr, sd, ncol, 3, 2))
        else:                                        # no corner normals: the shading normal
            snx, sny, snz = sd[SD_N], sd[SD_N + 1], sd[SD_N + 2]
            if back:                                 # the unflipped side
                snx, sny, snz = -snx, -sny, -snz
        cx *= strength
        cy *= strength
        cz = 1.0 + (cz - 1.0) * min(max(strength, 0.0), 1.0)
        bx = sign * (sny * tz - snz * ty)
        by = sign * (snz * tx - snx * tz)
        bz = sign * (snx * ty - sny * tx)
        nx, ny, nz = _normalize(cx * tx + cy * bx + cz * snx, cx * ty + cy * by + cz * sny,
                                cx * tz + cy * bz + cz * snz)
        if back:
            nx, ny, nz = -nx, -ny, -nz
    else:
        if space == 3 or space == 4:                 # Blender's spaces: y and z flipped
            cy, cz = -cy, -cz
        if space == 1 or space == 3:                 # object -> world: inverse transpose
            ob = int(sd[SD_OBJ])
            b = OI_INV
            nx = objinfo[ob, b] * cx + objinfo[ob, b + 4] * cy + objinfo[ob, b + 8] * cz
            ny = objinfo[ob, b + 1] * cx + objinfo[ob, b + 5] * cy + objinfo[ob, b + 9] * cz
            nz = objinfo[ob, b + 2] * cx + objinfo[ob, b + 6] * cy + objinfo[ob, b + 10] * cz
        else:
            nx, ny, nz = cx, cy, cz
        nx, ny, nz = _normalize(nx, ny, nz)
        if back:
            nx, ny, nz = -nx, -ny, -nz
        if strength != 1.0:
            snx, sny, snz = sd[SD_N], sd[SD_N + 1], sd[SD_N + 2]
            st = max(strength, 0.0)
            nx, ny, nz = _normalize(snx + (nx - snx) * st, sny + (ny - sny) * st, snz + (nz - snz) * st)
    if nx == 0.0 and ny == 0.0 and nz == 0.0:
        nx, ny, nz = sd[SD_N], sd[SD_N + 1], sd[SD_N + 2]
    _put3(regs, o, nx, ny, nz)


@nb.njit(cache=True, error_model="numpy")
def _tangent(mode, sd, cattr, col, objinfo):
    """Cycles' svm_node_tangent and primitive_tangent (the Geometry node's Tangent).

    Radial (mode 0 / 1 / 2 about X / Y / Z): the Generated coordinate g (object space)
    gives (0, −(g_z − ½), g_y − ½), (−(g_z − ½), 0, g_x − ½) or (−(g_y − ½), g_x − ½, 0),
    taken to world space as a normal is (the inverse transpose, as Cycles'
    object_normal_transform); without Generated the hit position stands in for g.
    UV map (3): the exported tangent of that map (world space; a traced instance's
    through its matrix).  The Geometry default (4): radial about Z, or the normalised
    triangle edge dPdu (p1 − p0) without Generated.  The result is the part of it
    orthogonal to the shading normal N: N × normalize(t × N)."""
    ob = int(sd[SD_OBJ])
    has_ob = ob >= 0 and ob < objinfo.shape[0]
    if mode == N.TANGENT_UV:
        if col < 0 or sd[SD_PRIM] < 0.0:
            return 0.0, 0.0, 0.0
        tx, ty, tz = _attr(cattr, sd, col, 4, 0), _attr(cattr, sd, col, 4, 1), _attr(cattr, sd, col, 4, 2)
        if sd[SD_INST] >= 0.0 and has_ob:
            tx, ty, tz, _s = _instance_tangent(objinfo, ob, cattr, sd, col, 1.0)
    elif mode == N.TANGENT_DEFAULT and (col < 0 or sd[SD_PRIM] < 0.0):
        tx, ty, tz = _normalize(sd[SD_DPDU], sd[SD_DPDU + 1], sd[SD_DPDU + 2])
        if tx == 0.0 and ty == 0.0 and tz == 0.0:
            return 0.0, 0.0, 0.0
    else:
        if col >= 0 and sd[SD_PRIM] >= 0.0:
            gx, gy, gz = _attr(cattr, sd, col, 3, 0), _attr(cattr, sd, col, 3, 1), _attr(cattr, sd, col, 3, 2)
        else:
            gx, gy, gz = sd[SD_P], sd[SD_P + 1], sd[SD_P + 2]
        if mode == N.TANGENT_RADIAL_X:
            tx, ty, tz = 0.0, -(gz - 0.5), gy - 0.5
        elif mode == N.TANGENT_RADIAL_Y:
            tx, ty, tz = -(gz - 0.5), 0.0, gx - 0.5
        else:
            tx, ty, tz = -(gy - 0.5), gx - 0.5, 0.0
        if has_ob:
            wx, wy, wz = _object_normal(objinfo, ob, tx, ty, tz)
            if wx != 0.0 or wy != 0.0 or wz != 0.0:   # a singular (unset) matrix: object = world
                tx, ty, tz = wx, wy, wz
    nx, ny, nz = sd[SD_N], sd[SD_N + 1], sd[SD_N + 2]
    cx, cy, cz = _normalize(ty * nz - tz * ny, tz * nx - tx * nz, tx * ny - ty * nx)
    return ny * cz - nz * cy, nz * cx - nx * cz, nx * cy - ny * cx


@nb.njit(cache=True, error_model="numpy")
def _aniso_tangent(regs, t, nx, ny, nz, rot, sd):
    """A closure's tangent input at regs[t:t+3] rotated about its normal (the shading
    normal when the closure's Normal is the (0, 0, 0) default) by rot · 2π (Cycles'
    rotate_around_axis: Rodrigues' formula)."""
    tx, ty, tz = regs[t], regs[t + 1], regs[t + 2]
    if rot == 0.0:
        return tx, ty, tz
    if nx == 0.0 and ny == 0.0 and nz == 0.0:
        nx, ny, nz = sd[SD_N], sd[SD_N + 1], sd[SD_N + 2]
    nx, ny, nz = _normalize(nx, ny, nz)
    a = rot * 2.0 * math.pi
    c, sn = math.cos(a), math.sin(a)
    d = (nx * tx + ny * ty + nz * tz) * (1.0 - c)
    return (tx * c + (ny * tz - nz * ty) * sn + nx * d, ty * c + (nz * tx - nx * tz) * sn + ny * d,
            tz * c + (nx * ty - ny * tx) * sn + nz * d)


@nb.njit(cache=True, error_model="numpy")
def _coat_normal_in(regs, i, sd):
    """The Principled's Coat Normal input normalised, or (0, 0, 0) where it is unlinked: the
    shading normal at the hit (Cycles links an unlinked Coat Normal to the Geometry node's
    Normal, not to Normal), which eval_closure puts in."""
    if regs[i] == 0.0 and regs[i + 1] == 0.0 and regs[i + 2] == 0.0:
        return 0.0, 0.0, 0.0
    return _normalize(regs[i], regs[i + 1], regs[i + 2])


@nb.njit(cache=True, error_model="numpy")
def _closure_normal_in(regs, i, sd):
    """A closure's Normal input, or (0, 0, 0) = the shading normal."""
    return regs[i], regs[i + 1], regs[i + 2]


@nb.njit(cache=True, error_model="numpy")
def run_ops(ops, k0, k1, regs, consts, tbase, sd, cl, cattr, objinfo, tex_u8, tex_u16, tex_f32,
            tex_info):
    """Instructions ops[k0:k1] in order (module doc).

    The switch sits in the loop itself rather than in an inlined one-instruction
    helper: an IR-inlined callee binds its ten array arguments afresh at every
    instruction, and numba then increfs and decrefs each of them per instruction
    (20 NRT calls, about 55 ns: half the time of a 110-instruction material)."""
    for pc in range(k0, k1):
        op, param, i, o, extra, extra2 = ops[pc, 0], ops[pc, 1], ops[pc, 2], ops[pc, 3], ops[pc, 4], \
            ops[pc, 5]
        if op == N.OP_NOP:
            continue
        if op == N.OP_MOVE:
            for k in range(param):
                regs[o + k] = regs[i + k]
        elif op == N.OP_CONVERT:
            if param == N.CONV_C2F:
                regs[o] = rgb_to_float_luminance(regs[i], regs[i + 1], regs[i + 2])
            else:
                regs[o] = (regs[i] + regs[i + 1] + regs[i + 2]) / 3.0
        elif op == N.OP_SD:
            src = SD_N if param == 0 else SD_P if param == 1 else SD_I if param == 2 else SD_NG
            _put3(regs, o, sd[src], sd[src + 1], sd[src + 2])
        elif op == N.OP_ATTR:
            k = extra
            if param == 0:                              # UV map / generic vector
                _put3(regs, o, _attr(cattr, sd, i, k, 0), _attr(cattr, sd, i, k, 1),
                      _attr(cattr, sd, i, k, 2))
            elif param == 2:                            # colour attribute: Color, Alpha
                _put3(regs, o, _attr(cattr, sd, i, k, 0), _attr(cattr, sd, i, k, 1),
                      _attr(cattr, sd, i, k, 2))
                regs[o + 3] = _attr(cattr, sd, i, k, 3) if k == 4 else 1.0
            else:                                       # Attribute node: Color, Vector, Fac, Alpha
                a, b, c = _attr(cattr, sd, i, k, 0), _attr(cattr, sd, i, k, 1), _attr(cattr, sd, i, k, 2)
                if k == 1:
                    b = c = a
                _put3(regs, o, a, b, c)
                _put3(regs, o + 3, a, b, c)
                regs[o + 6] = a if k == 1 else (a + b + c) / 3.0
                regs[o + 7] = _attr(cattr, sd, i, k, 3) if k == 4 else 1.0
        elif op == N.OP_WMIX:
            f = min(max(regs[i], 0.0), 1.0)
            w = regs[extra]
            regs[o] = w * (1.0 - f)
            regs[o + 1] = w * f
        elif op == N.OP_BUMP_ENTER:
            # the hit moved by Filter Width (regs[i]) times dP.dx (param 1) or dP.dy (param 2)
            sd[SD_SAVE], sd[SD_SAVE + 1] = sd[SD_U], sd[SD_V]
            for k in range(3):
                sd[SD_SAVE + 2 + k] = sd[SD_P + k]
            ax, ay, az, bx, by, bz = _bump_frame(sd)
            w = regs[i]
            if param == 1:
                dx, dy, dz = w * ax, w * ay, w * az
            else:
                dx, dy, dz = w * bx, w * by, w * bz
            du, dv = _bary_step(sd, dx, dy, dz)
            sd[SD_U] += du
            sd[SD_V] += dv
            sd[SD_P] += dx
            sd[SD_P + 1] += dy
            sd[SD_P + 2] += dz
        elif op == N.OP_BUMP_EXIT:
            sd[SD_U], sd[SD_V] = sd[SD_SAVE], sd[SD_SAVE + 1]
            for k in range(3):
                sd[SD_P + k] = sd[SD_SAVE + 2 + k]
        elif op == N.OP_MATH:
            r = math_op(param, regs[i], regs[i + 1], regs[i + 2])
            if extra:
                r = min(max(r, 0.0), 1.0)
            regs[o] = r
        elif op == N.OP_VMATH:
            x, y, z, val = vector_math_op(param, regs[i], regs[i + 1], regs[i + 2], regs[i + 3],
                                          regs[i + 4], regs[i + 5], regs[i + 6], regs[i + 7],
                                          regs[i + 8], regs[i + 9])
            _put3(regs, o, x, y, z)
            regs[o + 3] = val
        elif op == N.OP_MIX_FLOAT or op == N.OP_MIX_VECTOR or op == N.OP_MIX_COLOR:
            f = regs[i]
            if extra & 1:
                f = min(max(f, 0.0), 1.0)
            if op == N.OP_MIX_FLOAT:
                regs[o] = (1.0 - f) * regs[i + 4] + f * regs[i + 5]
            elif op == N.OP_MIX_VECTOR:
                for k in range(3):
                    fk = f
                    if extra & 4:
                        fk = regs[i + 1 + k]
                        if extra & 1:
                            fk = min(max(fk, 0.0), 1.0)
                    regs[o + 1 + k] = (1.0 - fk) * regs[i + 6 + k] + fk * regs[i + 9 + k]
            else:
                r, g, b = mix_color(param, regs[i], regs[i + 12], regs[i + 13], regs[i + 14],
                                    regs[i + 15], regs[i + 16], regs[i + 17], (extra & 1) != 0,
                                    (extra & 2) != 0)
                _put3(regs, o + 4, r, g, b)
        elif op == N.OP_MIXRGB:
            r, g, b = mix_legacy(param, regs[i], regs[i + 1], regs[i + 2], regs[i + 3], regs[i + 4],
                                 regs[i + 5], regs[i + 6], (extra & 2) != 0)
            _put3(regs, o, r, g, b)
        elif op == N.OP_RAMP:
            r, g, b, a = ramp_lookup(consts, tbase + extra2, regs[i], param != 0)
            _put3(regs, o, r, g, b)
            regs[o + 3] = a
        elif op == N.OP_CURVE_RGB:
            t0 = tbase + extra2
            r, g, b = rgb_curves(consts, t0 + 2, regs[i], regs[i + 1], regs[i + 2], regs[i + 3],
                                 consts[t0], consts[t0 + 1], param != 0)
            _put3(regs, o, r, g, b)
        elif op == N.OP_CURVE_FLOAT:
            t0 = tbase + extra2
            regs[o] = float_curve(consts, t0 + 2, regs[i], regs[i + 1], consts[t0], consts[t0 + 1],
                                  param != 0)
        elif op == N.OP_MAP_RANGE:
            kind = param & 15
            if param & 16:                              # FLOAT_VECTOR: inputs 6.. (nodes.py)
                for k in range(3):
                    regs[o + 1 + k] = map_range_vector(kind, regs[i + 6 + k], regs[i + 9 + k],
                                                       regs[i + 12 + k], regs[i + 15 + k],
                                                       regs[i + 18 + k], regs[i + 21 + k], extra != 0)
            else:
                regs[o] = map_range(kind, regs[i], regs[i + 1], regs[i + 2], regs[i + 3], regs[i + 4],
                                    regs[i + 5], extra != 0)
        elif op == N.OP_CLAMP:
            regs[o] = clamp_node(param, regs[i], regs[i + 1], regs[i + 2])
        elif op == N.OP_INVERT:
            r, g, b = invert_node(regs[i], regs[i + 1], regs[i + 2], regs[i + 3])
            _put3(regs, o, r, g, b)
        elif op == N.OP_GAMMA:
            r, g, b = gamma_node(regs[i], regs[i + 1], regs[i + 2], regs[i + 3])
            _put3(regs, o, r, g, b)
        elif op == N.OP_BRIGHT:
            r, g, b = bright_contrast(regs[i], regs[i + 1], regs[i + 2], regs[i + 3], regs[i + 4])
            _put3(regs, o, r, g, b)
        elif op == N.OP_HSV:
            r, g, b = hsv_adjust(regs[i], regs[i + 1], regs[i + 2], regs[i + 3], regs[i + 4],
                                 regs[i + 5], regs[i + 6])
            _put3(regs, o, r, g, b)
        elif op == N.OP_SEP_RGB:
            r, g, b = separate_color(param, regs[i], regs[i + 1], regs[i + 2])
            _put3(regs, o, r, g, b)
        elif op == N.OP_COMB_RGB:
            r, g, b = combine_color(param, regs[i], regs[i + 1], regs[i + 2])
            _put3(regs, o, r, g, b)
        elif op == N.OP_RGBTOBW:
            regs[o] = rgb_to_bw(regs[i], regs[i + 1], regs[i + 2])
        elif op == N.OP_MAPPING:
            _mapping(param, regs, i, o)
        elif op == N.OP_NORMAL_MAP:
            _normal_map(param, regs, i, o, sd, cattr, extra, extra2, objinfo)
        elif op == N.OP_BUMP:
            _bump(regs, i, o, sd, param != 0)
        elif op == N.OP_FRESNEL or op == N.OP_LAYER_WEIGHT:
            nx, ny, nz = regs[i + 1], regs[i + 2], regs[i + 3]
            cos_i = nx * sd[SD_I] + ny * sd[SD_I + 1] + nz * sd[SD_I + 2]
            if op == N.OP_FRESNEL:
                regs[o] = fresnel(regs[i], cos_i, sd[SD_BACK] > 0.0)
            else:
                fr, fc = layer_weight(regs[i], cos_i, sd[SD_BACK] > 0.0)
                regs[o] = fr
                regs[o + 1] = fc
        elif op == N.OP_GEOMETRY:
            _put3(regs, o, sd[SD_P], sd[SD_P + 1], sd[SD_P + 2])
            _put3(regs, o + 3, sd[SD_N], sd[SD_N + 1], sd[SD_N + 2])
            if extra > -2:        # the Tangent output is read (extra: the Generated column or -1)
                tx, ty, tz = _tangent(N.TANGENT_DEFAULT, sd, cattr, extra, objinfo)
                _put3(regs, o + 6, tx, ty, tz)
            else:
                _put3(regs, o + 6, 0.0, 0.0, 0.0)
            _put3(regs, o + 9, sd[SD_NG], sd[SD_NG + 1], sd[SD_NG + 2])
            _put3(regs, o + 12, sd[SD_I], sd[SD_I + 1], sd[SD_I + 2])
            _put3(regs, o + 15, 1.0 - sd[SD_U] - sd[SD_V], sd[SD_U], 0.0)
            regs[o + 18] = sd[SD_BACK]
            regs[o + 19] = 0.5
            regs[o + 20] = 0.0
        elif op == N.OP_TANGENT:
            tx, ty, tz = _tangent(param, sd, cattr, extra, objinfo)
            _put3(regs, o, tx, ty, tz)
        elif op == N.OP_TEXCOORD:
            # Generated (i = column or -1), Normal, UV (extra), Object (extra2; or, mtx > 0,
            # the world-to-object 3x4 of the node's Object at regs[mtx - 1:]), Camera (the
            # world-to-camera 3x4 in objinfo's last row, build_table), Window, Reflection;
            # bit k of param >> 24: output k is unused (not computed)
            mtx, unused = param & 0xFFFFFF, param >> 24
            cb = objinfo.shape[0] - 1
            bg = sd[SD_PRIM] < 0.0       # the world: Generated and Object are the direction P
            for j in range(3):
                if bg:
                    regs[o + j] = sd[SD_P + j]
                elif not unused & 1:
                    regs[o + j] = _attr(cattr, sd, i, 3, j)
                if not unused & 4:
                    regs[o + 6 + j] = _attr(cattr, sd, extra, 2, j)
                if mtx > 0 and not unused & 8:
                    b = mtx - 1 + 4 * j
                    regs[o + 9 + j] = (regs[b] * sd[SD_P] + regs[b + 1] * sd[SD_P + 1]
                                       + regs[b + 2] * sd[SD_P + 2] + regs[b + 3])
                elif bg:
                    regs[o + 9 + j] = sd[SD_P + j]
                elif not unused & 8:
                    regs[o + 9 + j] = _attr(cattr, sd, extra2, 3, j)
                if (unused & 48) != 48:           # Camera, or Window (which needs it)
                    c4 = OI_INV + 4 * j
                    regs[o + 12 + j] = (objinfo[cb, c4] * sd[SD_P] + objinfo[cb, c4 + 1] * sd[SD_P + 1]
                                        + objinfo[cb, c4 + 2] * sd[SD_P + 2]
                                        + (0.0 if bg else objinfo[cb, c4 + 3]))   # world: P + camera
                regs[o + 15 + j] = 0.0
            if not unused & 32:
                # Window: the camera-space point on the view plane, 0..1 over the frame (Cycles'
                # camera_world_to_ndc): x/z, y/z for a perspective camera, x, y for an orthographic
                xs, ys, zs = regs[o + 12], regs[o + 13], regs[o + 14]
                if objinfo[cb, 4] == 0.0:
                    zs = zs if abs(zs) > 1e-30 else 1e-30
                    xs, ys = xs / zs, ys / zs
                w = objinfo[cb, 1] - objinfo[cb, 0]
                h = objinfo[cb, 3] - objinfo[cb, 2]
                if w != 0.0 and h != 0.0:
                    regs[o + 15] = (xs - objinfo[cb, 0]) / w
                    regs[o + 16] = (ys - objinfo[cb, 2]) / h
            if not unused & 2:
                ob = int(sd[SD_OBJ])
                nx, ny, nz = sd[SD_N], sd[SD_N + 1], sd[SD_N + 2]
                b = OI_INV
                if ob >= 0 and ob < objinfo.shape[0]:
                    # normals to object space: the transpose of the world->object matrix's inverse...
                    # for a rotation and uniform scale the world->object linear part, renormalised
                    ox = objinfo[ob, b] * nx + objinfo[ob, b + 1] * ny + objinfo[ob, b + 2] * nz
                    oy = objinfo[ob, b + 4] * nx + objinfo[ob, b + 5] * ny + objinfo[ob, b + 6] * nz
                    oz = objinfo[ob, b + 8] * nx + objinfo[ob, b + 9] * ny + objinfo[ob, b + 10] * nz
                    nx, ny, nz = _normalize(ox, oy, oz)
                _put3(regs, o + 3, nx, ny, nz)
            if not unused & 64:
                ix, iy, iz = sd[SD_I], sd[SD_I + 1], sd[SD_I + 2]
                wx, wy, wz = sd[SD_N], sd[SD_N + 1], sd[SD_N + 2]
                d = 2.0 * (wx * ix + wy * iy + wz * iz)
                _put3(regs, o + 18, d * wx - ix, d * wy - iy, d * wz - iz)
        elif op == N.OP_OBJINFO:
            ob = int(sd[SD_OBJ])
            if ob >= 0 and ob < objinfo.shape[0]:
                for j in range(3):
                    regs[o + j] = objinfo[ob, OI_LOC + j]
                    regs[o + 3 + j] = objinfo[ob, OI_COLOR + j]
                regs[o + 6] = objinfo[ob, OI_ALPHA]
                regs[o + 7] = objinfo[ob, OI_INDEX]
                regs[o + 8] = 0.0
                regs[o + 9] = objinfo[ob, OI_RANDOM]
            else:
                for j in range(10):
                    regs[o + j] = 0.0
        elif op == N.OP_LIGHTPATH:
            ray = int(sd[SD_RAY])
            regs[o] = 1.0 if ray & RAY_CAMERA else 0.0
            regs[o + 1] = 1.0 if ray & RAY_SHADOW else 0.0
            regs[o + 2] = 1.0 if ray & RAY_DIFFUSE else 0.0
            regs[o + 3] = 1.0 if ray & RAY_GLOSSY else 0.0
            regs[o + 4] = 1.0 if ray & RAY_SINGULAR else 0.0
            regs[o + 5] = 1.0 if ray & RAY_REFLECT else 0.0
            regs[o + 6] = 1.0 if ray & RAY_TRANSMIT else 0.0
            regs[o + 7] = 0.0
            regs[o + 8] = sd[SD_RAYLEN]
            regs[o + 9] = sd[SD_DEPTH]
            regs[o + 10] = sd[SD_DIFF_DEPTH]
            regs[o + 11] = sd[SD_GLOSSY_DEPTH]
            regs[o + 12] = sd[SD_TRANSP_DEPTH]
            regs[o + 13] = sd[SD_TRANS_DEPTH]
        elif op == N.OP_TEX_IMAGE:
            interp, ext = param & 15, (param >> 4) & 15
            r, g, b, a = tex_image_node(tex_u8, tex_u16, tex_f32, tex_info, extra, regs[i], regs[i + 1],
                                        interp, ext, (param >> 8) & 1)
            _put3(regs, o, r, g, b)
            regs[o + 3] = a
        elif op == N.OP_TEX_ENV:
            interp, ext = param & 15, (param >> 4) & 15
            eu, ev = env_uv(regs[i], regs[i + 1], regs[i + 2], (param >> 9) & 1)
            r, g, b, a = tex_image_node(tex_u8, tex_u16, tex_f32, tex_info, extra, eu, ev,
                                        interp, ext, (param >> 8) & 1)
            _put3(regs, o, r, g, b)
            regs[o + 3] = a
        elif op == N.OP_TEX_SKY:
            r, g, b = sky_eval(consts, tbase + extra2, regs[i], regs[i + 1], regs[i + 2],
                               (int(sd[SD_RAY]) & RAY_BAKE) != 0)
            _put3(regs, o, r, g, b)
        elif op == N.OP_CHECKER:
            f = checker(regs[i], regs[i + 1], regs[i + 2], regs[i + 9])
            if f > 0.5:
                _put3(regs, o, regs[i + 3], regs[i + 4], regs[i + 5])
            else:
                _put3(regs, o, regs[i + 6], regs[i + 7], regs[i + 8])
            regs[o + 3] = f
        elif op == N.OP_GRADIENT:
            f = gradient(param, regs[i], regs[i + 1], regs[i + 2])
            _put3(regs, o, f, f, f)
            regs[o + 3] = f
        elif op == N.OP_NOISE:
            f, r, g, b = noise_texture(param, extra & 255, regs[i], regs[i + 1], regs[i + 2], regs[i + 3],
                                       regs[i + 4], regs[i + 5], regs[i + 6], regs[i + 7], regs[i + 8],
                                       regs[i + 9], regs[i + 10], (extra >> 8) & 1,
                                       ((extra >> 9) & 1) == 0)
            regs[o] = f
            _put3(regs, o + 1, r, g, b)
        elif op == N.OP_WHITE_NOISE:
            val, r, g, b = white_noise(param, regs[i], regs[i + 1], regs[i + 2], regs[i + 3])
            regs[o] = val
            _put3(regs, o + 1, r, g, b)
        elif op == N.OP_VORONOI:
            d, r, g, b, px, py, pz, pw, rad = voronoi_texture(
                param, extra & 255, (extra >> 8) & 255, regs[i], regs[i + 1], regs[i + 2], regs[i + 3],
                regs[i + 4], regs[i + 5], regs[i + 6], regs[i + 7], regs[i + 8], regs[i + 9],
                regs[i + 10], (extra >> 16) & 1)
            regs[o] = d
            _put3(regs, o + 1, r, g, b)
            _put3(regs, o + 4, px, py, pz)
            regs[o + 7] = pw
            regs[o + 8] = rad
        elif op == N.OP_WAVE:
            r, g, b, f = wave_texture(param, extra & 255, (extra >> 8) & 255, (extra >> 16) & 255,
                                      regs[i], regs[i + 1], regs[i + 2], regs[i + 3], regs[i + 4],
                                      regs[i + 5], regs[i + 6], regs[i + 7], regs[i + 8])
            _put3(regs, o, r, g, b)
            regs[o + 3] = f
        elif op == N.OP_BRICK:
            t0 = tbase + extra2
            r, g, b, f = brick_texture(regs[i], regs[i + 1], regs[i + 2], regs[i + 3], regs[i + 4],
                                       regs[i + 5], regs[i + 6], regs[i + 7], regs[i + 8], regs[i + 9],
                                       regs[i + 10], regs[i + 11], regs[i + 12], regs[i + 13],
                                       regs[i + 14], regs[i + 15], regs[i + 16], regs[i + 17],
                                       consts[t0], param & 255, consts[t0 + 1], (param >> 8) & 255)
            _put3(regs, o, r, g, b)
            regs[o + 3] = f
        elif op == N.OP_MAGIC:
            r, g, b, f = magic_texture(param, regs[i], regs[i + 1], regs[i + 2], regs[i + 3], regs[i + 4])
            _put3(regs, o, r, g, b)
            regs[o + 3] = f
        # ---------------------------------------------------------------- closures
        elif op == N.OP_CL_PRINCIPLED:
            nx, ny, nz = _closure_normal_in(regs, i + 7, sd)
            cnx, cny, cnz = _coat_normal_in(regs, i + 38, sd)
            CL.cl_principled(cl, regs[extra], regs[i], regs[i + 1], regs[i + 2], regs[i + 3],
                             regs[i + 4], regs[i + 5], regs[i + 6], nx, ny, nz, regs[i + 10],
                             regs[i + 14], regs[i + 15], regs[i + 16], regs[i + 17], regs[i + 18],
                             float(param), regs[i + 33], regs[i + 19], regs[i + 23], regs[i + 24],
                             regs[i + 25], regs[i + 26], regs[i + 27], regs[i + 20], regs[i + 28],
                             regs[i + 29], regs[i + 30], regs[i + 31], regs[i + 11], regs[i + 12],
                             regs[i + 13], cnx, cny, cnz)
            an = min(max(regs[i + 22], 0.0), 1.0)
            if an > 0.0:          # Cycles: aspect sqrt(1 − 0.9 a); α_x = r² / aspect along the tangent
                tx, ty, tz = _aniso_tangent(regs, i + 35, nx, ny, nz, regs[i + 34], sd)
                CL.cl_aniso(cl, regs[extra] * min(max(regs[i + 6], 0.0), 1.0), math.sqrt(1.0 - 0.9 * an),
                            tx, ty, tz)
        elif op == N.OP_CL_DIFFUSE:
            CL.cl_diffuse(cl, regs[extra], regs[i], regs[i + 1], regs[i + 2], regs[i + 4],
                          regs[i + 5], regs[i + 6], regs[i + 3])
        elif op == N.OP_CL_SHEEN:
            nx, ny, nz = _closure_normal_in(regs, i + 4, sd)
            CL.cl_sheen(cl, regs[extra], regs[i], regs[i + 1], regs[i + 2], regs[i + 3], nx, ny, nz,
                        float(param))
        elif op == N.OP_CL_TRANSLUCENT:
            CL.cl_translucent(cl, regs[extra], regs[i], regs[i + 1], regs[i + 2], regs[i + 3],
                              regs[i + 4], regs[i + 5])
        elif op == N.OP_CL_GLOSSY:
            CL.cl_glossy(cl, regs[extra], regs[i], regs[i + 1], regs[i + 2], regs[i + 3], regs[i + 4],
                         regs[i + 5], regs[i + 6], float(param))
            an = min(max(regs[i + 7], -0.99), 0.99)
            if abs(an) > 1e-4:    # Cycles: α_x = r² (1 − a), α_y = r² / (1 − a) (a < 0: mirrored)
                tx, ty, tz = _aniso_tangent(regs, i + 9, regs[i + 4], regs[i + 5], regs[i + 6], regs[i + 8], sd)
                CL.cl_aniso(cl, regs[extra], 1.0 / (1.0 - an) if an > 0.0 else 1.0 + an, tx, ty, tz)
        elif op == N.OP_CL_GLASS or op == N.OP_CL_REFRACTION:
            CL.cl_glass(cl, regs[extra], regs[i], regs[i + 1], regs[i + 2], regs[i + 3], regs[i + 4],
                        regs[i + 5], regs[i + 6], regs[i + 7], float(param))
        elif op == N.OP_CL_TRANSPARENT:
            CL.cl_transparent(cl, regs[extra], regs[i], regs[i + 1], regs[i + 2])
        elif op == N.OP_CL_EMISSION or op == N.OP_CL_BACKGROUND:
            CL.cl_emission(cl, regs[extra], regs[i], regs[i + 1], regs[i + 2], regs[i + 3])
        elif op == N.OP_CL_HOLDOUT:
            cl[CL.CL_HOLD] += regs[extra]


@nb.njit(cache=True, error_model="numpy")
def run_program(ops, consts, o0, n, c0, nreg, regs, sd, cl, cattr, objinfo, tex_u8, tex_u16,
                tex_f32, tex_info):
    """Registers from the constants, then every instruction in order."""
    # through slices: indices from 0 within each slice's own length, no offset to wrap
    # (``regs[r] = consts[c0 + r]`` measured about 4% slower per evaluation of the bench's
    # 697-register material; that LLVM now vectorises the float32 -> float64 copy is the
    # likely reason, not checked in the assembly)
    src = consts[c0:c0 + nreg]
    dst = regs[:nreg]
    for r in range(src.shape[0]):
        dst[r] = src[r]
    CL.cl_clear(cl)
    run_ops(ops, o0, o0 + n, regs, consts, c0 + nreg, sd, cl, cattr, objinfo, tex_u8, tex_u16,
            tex_f32, tex_info)


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def eval_closure(shade, m, sd, regs, cl, row):
    """Material m at the hit ``sd``: BSDF row into row[0], normal into sd[SD_N]."""
    ops, consts, prog, cattr, objinfo, tex_u8, tex_u16, tex_f32, tex_info, _tri_obj = shade
    run_program(ops, consts, prog[m, 0], prog[m, 1], prog[m, 2], prog[m, 3], regs, sd, cl, cattr,
                objinfo, tex_u8, tex_u16, tex_f32, tex_info)
    CL.finish(cl, row, 0)
    if cl[CL.CL_COW] > 0.0:
        _coat_normal(cl, sd, row)
    nx, ny, nz = CL.closure_normal(cl, sd[SD_N:SD_N + 3])
    # a normal facing away from the viewer would make the shading frame cross the surface
    if nx * sd[SD_I] + ny * sd[SD_I + 1] + nz * sd[SD_I + 2] > 0.0:
        sd[SD_N], sd[SD_N + 1], sd[SD_N + 2] = nx, ny, nz
    c = L_COATN
    cx, cy, cz = row[0, c], row[0, c + 1], row[0, c + 2]
    if cx != 0.0 or cy != 0.0 or cz != 0.0:
        # the coat's own normal only where it differs from the row's and faces the viewer
        if (cx * sd[SD_N] + cy * sd[SD_N + 1] + cz * sd[SD_N + 2] > 1.0 - 1e-12
                or cx * sd[SD_I] + cy * sd[SD_I + 1] + cz * sd[SD_I + 2] <= 0.0):
            row[0, c] = row[0, c + 1] = row[0, c + 2] = 0.0


@nb.njit(cache=True, error_model="numpy")
def _coat_normal(cl, sd, row):
    """The coat's normal at the hit into row[0, MT_COATN]: the weighted linked Coat Normals plus
    the shading normal for the unlinked ones, bent as Cycles' maybe_ensure_valid_specular_reflection
    bends a specular closure's normal (not where it is the true normal)."""
    d = cl[CL.CL_COATD]
    x = cl[CL.CL_COATN] + d * sd[SD_N]
    y = cl[CL.CL_COATN + 1] + d * sd[SD_N + 1]
    z = cl[CL.CL_COATN + 2] + d * sd[SD_N + 2]
    x, y, z = _normalize(x, y, z)
    if x == 0.0 and y == 0.0 and z == 0.0:
        return
    if not (sd[SD_NG] == x and sd[SD_NG + 1] == y and sd[SD_NG + 2] == z):
        x, y, z = valid_specular_normal(sd[SD_NG], sd[SD_NG + 1], sd[SD_NG + 2], sd[SD_I], sd[SD_I + 1],
                                        sd[SD_I + 2], x, y, z)
    row[0, L_COATN], row[0, L_COATN + 1], row[0, L_COATN + 2] = x, y, z


@nb.njit(cache=True, error_model="numpy")
def shade_row(shade, mt, m, sd, regs, cl, row):
    """(table, index) of material m's BSDF at the hit: (mt, m) for a constant
    material (nothing evaluated), else (row, 0) after eval_closure."""
    if shade[2][m, 1] == 0:
        return mt, m
    eval_closure(shade, m, sd, regs, cl, row)
    return row, 0


def fold_instruction(ins, regs, tables):
    """Compile-time evaluation of one pure instruction on known registers."""
    out = np.array(regs, np.float64)
    consts = np.concatenate([np.zeros(0, np.float32), np.asarray(tables, np.float32)])
    sd = np.zeros(SD_SIZE)
    cl = np.zeros(CL.CL_SIZE)
    dummy3 = np.zeros((1, 3, 1), np.float32)
    _fold(ins, out, consts, sd, cl, dummy3)
    return out


@nb.njit(cache=True, error_model="numpy")
def _fold(ins, regs, consts, sd, cl, cattr):
    objinfo = np.zeros((1, OI_SIZE), np.float32)
    tex_u8 = np.zeros(1, np.uint8)
    tex_u16 = np.zeros(1, np.uint16)
    tex_f32 = np.zeros(1, np.float32)
    tex_info = np.zeros((1, 12), np.int64)
    run_ops(ins.reshape(1, 6), 0, 1, regs, consts, 0, sd, cl, cattr, objinfo, tex_u8, tex_u16, tex_f32,
            tex_info)


@nb.njit(cache=True, error_model="numpy")
def eval_at_points(shade, mats, prims, us, vs, verts, tris, normals, rows):
    """rows[j] = BSDF row of material mats[j] at barycentrics (us[j], vs[j]) of
    triangle prims[j], seen head-on along its normal ``normals[j]`` (a camera
    ray of a diffuse view: radiosity's patch averages, the Materials rows)."""
    sd = np.zeros(SD_SIZE)
    regs = np.zeros(max(int(shade[2][:, 3].max()), 1) + 1)
    cl = np.zeros(CL.CL_SIZE)
    row = np.zeros((1, rows.shape[1]))
    for j in range(mats.shape[0]):
        p = prims[j]
        u, v = us[j], vs[j]
        w = 1.0 - u - v
        i0, i1, i2 = tris[p, 0], tris[p, 1], tris[p, 2]
        for k in range(3):
            sd[SD_P + k] = w * verts[i0, k] + u * verts[i1, k] + v * verts[i2, k]
            sd[SD_N + k] = normals[j, k]
            sd[SD_NG + k] = normals[j, k]
            sd[SD_I + k] = normals[j, k]
            sd[SD_DPDU + k] = verts[i1, k] - verts[i0, k]
            sd[SD_DPDV + k] = verts[i2, k] - verts[i0, k]
        sd[SD_PRIM] = p
        sd[SD_U] = u
        sd[SD_V] = v
        sd[SD_RAY] = RAY_CAMERA
        sd[SD_T] = 1.0
        sd[SD_INST] = -1.0        # a scene triangle, not a traced instance's
        eval_closure(shade, mats[j], sd, regs, cl, row)
        for k in range(rows.shape[1]):
            rows[j, k] = row[0, k]


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def shade_hit(shade, mt, m, sd, regs, cl, row, verts, tris, prim, u, v, px, py, pz, gx, gy, gz,
              nx, ny, nz, dx, dy, dz, front, inst, ray, t, raylen, spread):
    """(table, index, nx, ny, nz): the BSDF of material m at a hit and its shading
    normal.  A constant material returns (mt, m) and n unchanged, evaluating
    nothing; a varying one fills ``sd`` (g and n already face the ray), runs
    its program and returns (row, 0) and the closure's normal.

    The scalars are cast here, in the caller, so that ``_shade_hit`` (which holds
    the whole evaluator) has one specialisation whatever the callers pass
    (float32 barycentrics, an int32 primitive, a literal ray type): each
    specialisation is the evaluator compiled again, into every kernel above it."""
    if shade[2][m, 1] == 0:
        return mt, m, nx, ny, nz
    f = np.float64
    nxo, nyo, nzo = _shade_hit(shade, m, sd, regs, cl, row, verts, tris, np.int64(prim), f(u), f(v),
                               f(px), f(py), f(pz), f(gx), f(gy), f(gz), f(nx), f(ny), f(nz), f(dx),
                               f(dy), f(dz), bool(front), np.int64(inst), np.int64(ray), f(t),
                               f(raylen), f(spread))
    return row, 0, nxo, nyo, nzo


@nb.njit(cache=True, error_model="numpy")
def _shade_hit(shade, m, sd, regs, cl, row, verts, tris, prim, u, v, px, py, pz, gx, gy, gz,
               nx, ny, nz, dx, dy, dz, front, inst, ray, t, raylen, spread):
    """shade_hit's evaluation of a varying material (scalars already cast)."""
    tob = shade[9]
    ob = tob[prim]
    if inst >= 0 and tob[tob.shape[0] - 1] >= 0:     # an instance: its own Object Info row
        ob = tob[tob.shape[0] - 1] + inst
    fill_sd(sd, verts, tris, prim, u, v, px, py, pz, gx, gy, gz, nx, ny, nz, dx, dy, dz,
            not front, ob, inst, m, ray, t, raylen, spread)
    eval_closure(shade, m, sd, regs, cl, row)
    return sd[SD_N], sd[SD_N + 1], sd[SD_N + 2]


@nb.njit(cache=True, error_model="numpy")
def world_radiance(shade, w, sd, regs, cl, dx, dy, dz, ray):
    """(r, g, b) radiance of the world program ``w`` (prog row) along the unit
    direction d, for a ray of type ``ray`` (Light Path flags; the caller's depths
    in sd stay as set_depths left them: fill_background clears them, so they are
    passed back).  Non-finite results read 0 (counted nowhere: the map build
    reports them)."""
    ops, consts, prog, cattr, objinfo, tex_u8, tex_u16, tex_f32, tex_info, _tri_obj = shade
    d0, d1, d2, d3, d4 = sd[SD_DEPTH], sd[SD_DEPTH + 1], sd[SD_DEPTH + 2], sd[SD_DEPTH + 3], \
        sd[SD_DEPTH + 4]
    fill_background(sd, dx, dy, dz, ray)
    sd[SD_DEPTH], sd[SD_DEPTH + 1], sd[SD_DEPTH + 2], sd[SD_DEPTH + 3], sd[SD_DEPTH + 4] = \
        d0, d1, d2, d3, d4
    run_program(ops, consts, prog[w, 0], prog[w, 1], prog[w, 2], prog[w, 3], regs, sd, cl, cattr,
                objinfo, tex_u8, tex_u16, tex_f32, tex_info)
    r, g, b = cl[CL.CL_EMIT], cl[CL.CL_EMIT + 1], cl[CL.CL_EMIT + 2]
    if not (math.isfinite(r) and math.isfinite(g) and math.isfinite(b)):
        return 0.0, 0.0, 0.0
    return r, g, b
