"""Uniform sampling of the solid angle a triangle subtends (Arvo 1995).

Next-event estimation on an emissive triangle by AREA (pdf 1/A, converted to
solid angle by d²/cos θ_l) has a variance that grows as 1/d⁴ near the triangle:
a surface a few centimetres from a lamp (a ceiling, the wall beside it) sees
fireflies.  Drawing the direction uniformly inside the spherical triangle the
emitter subtends (Arvo, "Stratified sampling of spherical triangles",
SIGGRAPH 1995) makes the pdf 1/Ω, constant over the triangle: the estimator's
variance is then only that of the radiance and the BSDF.

* ``solid_angle(p, a, b, c)``: Ω by Van Oosterom & Strackee (1983),
  tan(Ω/2) = |a·(b×c)| / (|a||b||c| + (a·b)|c| + (a·c)|b| + (b·c)|a|), with a, b, c
  the vertices relative to p — stable for tiny and far triangles.
* ``sample(p, a, b, c, u1, u2)``: a unit direction uniform in the spherical
  triangle (its pdf 1/Ω).  Arvo's two steps: u1 picks the sub-triangle A B C'
  of area u1·Ω (C' on the arc AC, found from the spherical law of cosines),
  u2 the point on the arc from B to C' by the cosine of its arc length.
* ``use_solid_angle(p, a, b, c)``: the rule that decides the strategy (as
  Cycles' triangle_light_sample: when the triangle's longest edge is longer than
  its plane is far from p, and the triangle is not so small seen from p that
  Arvo's angle arithmetic loses its digits).  The rule depends on p and the
  triangle only, so the pdf of a direction found by a BSDF ray (MIS) is known.
"""
import math

import numba as nb

from ._jit import INLINE

MIN_SOLID_ANGLE = 1e-5      # below it (a triangle seen as a point) area sampling is as good


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _unit(x, y, z):
    ln = math.sqrt(x * x + y * y + z * z)
    if ln > 0.0:
        return x / ln, y / ln, z / ln, ln
    return 0.0, 0.0, 0.0, 0.0


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _cross(ax, ay, az, bx, by, bz):
    return ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx


@nb.njit(cache=True, error_model="numpy")
def solid_angle(px, py, pz, ax, ay, az, bx, by, bz, cx, cy, cz):
    """Ω the triangle (a, b, c) subtends from p (sr, in [0, 2π))."""
    ax, ay, az = ax - px, ay - py, az - pz
    bx, by, bz = bx - px, by - py, bz - pz
    cx, cy, cz = cx - px, cy - py, cz - pz
    la = math.sqrt(ax * ax + ay * ay + az * az)
    lb = math.sqrt(bx * bx + by * by + bz * bz)
    lc = math.sqrt(cx * cx + cy * cy + cz * cz)
    nx, ny, nz = _cross(bx, by, bz, cx, cy, cz)
    num = abs(ax * nx + ay * ny + az * nz)
    den = (la * lb * lc + (ax * bx + ay * by + az * bz) * lc + (ax * cx + ay * cy + az * cz) * lb
           + (bx * cx + by * cy + bz * cz) * la)
    om = 2.0 * math.atan2(num, den)
    return om if om > 0.0 else 0.0


@nb.njit(cache=True, error_model="numpy")
def use_solid_angle(px, py, pz, ax, ay, az, bx, by, bz, cx, cy, cz):
    """True where ``sample`` (pdf 1/Ω) is used instead of area sampling (module doc)."""
    e0 = (bx - ax) ** 2 + (by - ay) ** 2 + (bz - az) ** 2
    e1 = (cx - bx) ** 2 + (cy - by) ** 2 + (cz - bz) ** 2
    e2 = (ax - cx) ** 2 + (ay - cy) ** 2 + (az - cz) ** 2
    nx, ny, nz = _cross(bx - ax, by - ay, bz - az, cx - ax, cy - ay, cz - az)
    n2 = nx * nx + ny * ny + nz * nz
    if not (n2 > 0.0):
        return False
    dp = (px - ax) * nx + (py - ay) * ny + (pz - az) * nz
    if dp * dp >= max(e0, max(e1, e2)) * n2:          # plane farther than the longest edge
        return False
    return solid_angle(px, py, pz, ax, ay, az, bx, by, bz, cx, cy, cz) > MIN_SOLID_ANGLE


@nb.njit(cache=True, error_model="numpy")
def sample(px, py, pz, ax, ay, az, bx, by, bz, cx, cy, cz, u1, u2):
    """(dx, dy, dz, Ω): a unit direction uniform in the spherical triangle (a, b, c)
    seen from p, and its solid angle; Ω = 0 for a degenerate triangle (no sample)."""
    Ax, Ay, Az, la = _unit(ax - px, ay - py, az - pz)
    Bx, By, Bz, lb = _unit(bx - px, by - py, bz - pz)
    Cx, Cy, Cz, lc = _unit(cx - px, cy - py, cz - pz)
    if la == 0.0 or lb == 0.0 or lc == 0.0:
        return 0.0, 0.0, 1.0, 0.0
    # normals of the three great circles (edges AB, BC, CA)
    x, y, z = _cross(Ax, Ay, Az, Bx, By, Bz)
    nabx, naby, nabz, l1 = _unit(x, y, z)
    x, y, z = _cross(Bx, By, Bz, Cx, Cy, Cz)
    nbcx, nbcy, nbcz, l2 = _unit(x, y, z)
    x, y, z = _cross(Cx, Cy, Cz, Ax, Ay, Az)
    ncax, ncay, ncaz, l3 = _unit(x, y, z)
    if l1 == 0.0 or l2 == 0.0 or l3 == 0.0:
        return 0.0, 0.0, 1.0, 0.0
    # the spherical triangle's angles at A, B, C: between the planes meeting there
    alpha = math.acos(min(1.0, max(-1.0, -(nabx * ncax + naby * ncay + nabz * ncaz))))
    beta = math.acos(min(1.0, max(-1.0, -(nbcx * nabx + nbcy * naby + nbcz * nabz))))
    gamma = math.acos(min(1.0, max(-1.0, -(ncax * nbcx + ncay * nbcy + ncaz * nbcz))))
    area = alpha + beta + gamma - math.pi
    if not (area > 0.0):
        return 0.0, 0.0, 1.0, 0.0
    # step 1: the sub-triangle A B C' of area u1 * area; C' on the arc A -> C
    sub = u1 * area
    s_ = math.sin(sub - alpha)
    t_ = math.cos(sub - alpha)
    ca = math.cos(alpha)
    sa = math.sin(alpha)
    cos_c = Ax * Bx + Ay * By + Az * Bz               # cos of the arc AB
    u_ = t_ - ca
    v_ = s_ + sa * cos_c
    den = (v_ * s_ + u_ * t_) * sa
    q = ((v_ * t_ - u_ * s_) * ca - v_) / den if den != 0.0 else 1.0
    q = min(1.0, max(-1.0, q))                          # cos of the arc A -> C'
    # C' = q A + sqrt(1 - q²) (the unit part of C orthogonal to A)
    d = Cx * Ax + Cy * Ay + Cz * Az
    ox, oy, oz, lo = _unit(Cx - d * Ax, Cy - d * Ay, Cz - d * Az)
    sq = math.sqrt(max(0.0, 1.0 - q * q))
    cpx, cpy, cpz = q * Ax + sq * ox, q * Ay + sq * oy, q * Az + sq * oz
    # step 2: on the arc B -> C', cos of the arc from B uniform between 1 and B·C'
    z = 1.0 - u2 * (1.0 - (cpx * Bx + cpy * By + cpz * Bz))
    d = cpx * Bx + cpy * By + cpz * Bz
    ox, oy, oz, lo = _unit(cpx - d * Bx, cpy - d * By, cpz - d * Bz)
    sz = math.sqrt(max(0.0, 1.0 - z * z))
    wx, wy, wz, _l = _unit(z * Bx + sz * ox, z * By + sz * oy, z * Bz + sz * oz)
    return wx, wy, wz, area
