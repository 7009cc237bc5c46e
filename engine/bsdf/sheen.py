"""Sheen lobes of Cycles 4.x/5.0: microfiber (LTC) and Ashikhmin velvet.

Microfiber sheen (Cycles' ``bsdf_sheen``: Zeltner, Burley, Chiang 2022,
"Practical Multiple-Scattering Sheen Using Linearly Transformed Cosines").
In the frame T (the view direction wo projected on the surface), B = N × T,
N, with (x, y, z) the light direction wi in that frame,

    f · cosθi = albedo(μ, r) · D(wi),   D = (1/π) max(z, 0) (a / ℓ²)²,
    ℓ² = (a x + b z)² + (a y)² + z²,     a = A(μ, r), b = B(μ, r),

μ = cosθo, r = roughness clamped to [1e-3, 1].  D is a normalised pdf (a
linearly transformed cosine), sampled by a uniform point (x, y) of the
unit disk, z = √(1 − x² − y²), wi ∝ (x − z b, y, z a), so f cosθi / pdf =
albedo.  The closure is dropped (adds nothing) where |A| < 1e-5 or albedo <
1e-5, as in Cycles.  A, B and albedo are read bilinearly from 32 × 32 tables
over μ = i/31 and r = j/31 (Cycles' lookup_table_read_2D).  The tables are
illum's own (``engine/data/sheen_ltc.npz``), measured from Cycles 5.0.1
renders by ``scripts/measure_sheen_ltc.py`` (Cycles' table data is not
copied); after regenerating that file delete the numba cache of
``engine/bsdf``.

Ashikhmin velvet (Cycles' ``bsdf_ashikhmin_velvet``, Blender 3.x "Velvet
BSDF", the Sheen BSDF's other distribution): σ = max(roughness, 0.01),
h = normalize(wo + wi),

    D = exp(−cot²θh / σ²) / (π σ² sin⁴θh),  G = min(1, 2 (n·h)/(wo·h) min(μo, μi)),
    f = D G / (4 μo μi),

sampled uniformly over the hemisphere (pdf 1/2π).
"""
import math
import pathlib

import numba as nb
import numpy as np

from .frame import INV_PI
from .._jit import INLINE

TABLE_FILE = pathlib.Path(__file__).resolve().parents[1] / "data" / "sheen_ltc.npz"
SHEEN_N = 32
ALBEDO_CUTOFF = 1e-5


def _load():
    with np.load(TABLE_FILE) as f:
        a, b, alb = (np.ascontiguousarray(f[k], np.float64) for k in ("A", "B", "albedo"))
    if a.shape != (SHEEN_N, SHEEN_N) or b.shape != a.shape or alb.shape != a.shape:
        raise ValueError(f"{TABLE_FILE}: expected three {SHEEN_N}x{SHEEN_N} tables")
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b)) and np.all(np.isfinite(alb))):
        raise ValueError(f"{TABLE_FILE}: non-finite table entries")
    return a, b, alb


SHEEN_A, SHEEN_B, SHEEN_ALBEDO = _load()


def _avg_albedo():
    """Cosine-weighted hemispherical mean of the albedo per roughness node,
    2 ∫ albedo(μ) μ dμ (Gauss–Legendre over the bilinear table): the classic
    modes' diffuse share of a sheen (closure.classic_row)."""
    g, w = np.polynomial.legendre.leggauss(64)
    mu = 0.5 * (g + 1.0)
    x = mu * (SHEEN_N - 1)
    k = np.minimum(x.astype(int), SHEEN_N - 2)
    t = x - k
    col = SHEEN_ALBEDO[k] * (1.0 - t)[:, None] + SHEEN_ALBEDO[k + 1] * t[:, None]
    return np.ascontiguousarray((col * (mu * w)[:, None]).sum(0), np.float64)   # 2 · ½ Σ


SHEEN_AVG_ALBEDO = _avg_albedo()


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _lerp_index(v):
    x = min(max(v, 0.0), 1.0) * (SHEEN_N - 1)
    k = min(int(x), SHEEN_N - 1)
    k1 = min(k + 1, SHEEN_N - 1)
    return k, k1, x - k


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _read(tab, mu, r):
    i0, i1, tc = _lerp_index(mu)
    j0, j1, tr = _lerp_index(r)
    lo = (1.0 - tc) * tab[i0, j0] + tc * tab[i1, j0]
    hi = (1.0 - tc) * tab[i0, j1] + tc * tab[i1, j1]
    return (1.0 - tr) * lo + tr * hi


@nb.njit(cache=True, error_model="numpy")
def sheen_ltc(mu, rough):
    """(a, b, albedo) of the microfiber lobe at cosθo = mu and roughness; albedo 0 where
    Cycles drops the closure (|a| < 1e-5 or albedo < 1e-5)."""
    r = min(max(rough, 1e-3), 1.0)
    if not (mu == mu):
        return 1.0, 0.0, 0.0
    a = _read(SHEEN_A, mu, r)
    b = _read(SHEEN_B, mu, r)
    alb = _read(SHEEN_ALBEDO, mu, r)
    if abs(a) < ALBEDO_CUTOFF or alb < ALBEDO_CUTOFF or a <= 0.0:
        return 1.0, 0.0, 0.0
    return a, b, alb


@nb.njit(cache=True, error_model="numpy")
def sheen_avg_albedo(rough):
    """Hemispherical (cosine-weighted) mean albedo of the microfiber lobe."""
    _j0, _j1, tr = _lerp_index(min(max(rough, 1e-3), 1.0))
    return (1.0 - tr) * SHEEN_AVG_ALBEDO[_j0] + tr * SHEEN_AVG_ALBEDO[_j1]


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _frame(wox, woy):
    """(tx, ty): T = wo's projection on the surface (any tangent at normal incidence)."""
    ln = math.sqrt(wox * wox + woy * woy)
    if ln < 1e-7:
        return 1.0, 0.0
    return wox / ln, woy / ln


@nb.njit(cache=True, error_model="numpy")
def microfiber_eval(wox, woy, woz, wix, wiy, wiz, a, b):
    """(f / albedo, pdf): the lobe's D(wi) / cosθi and D(wi) for the LTC (a, b)."""
    if wiz <= 0.0 or woz <= 0.0:
        return 0.0, 0.0
    tx, ty = _frame(wox, woy)
    x = wix * tx + wiy * ty
    y = -wix * ty + wiy * tx
    z = wiz
    l2 = (a * x + b * z) ** 2 + (a * y) ** 2 + z * z
    if l2 <= 0.0:
        return 0.0, 0.0
    q = a / l2
    f = INV_PI * q * q
    return f, f * z


@nb.njit(cache=True, error_model="numpy")
def microfiber_sample(wox, woy, woz, a, b, u1, u2):
    """(wix, wiy, wiz, ok): a direction of the LTC lobe (uniform disk point, transformed)."""
    r = math.sqrt(u1)
    phi = 2.0 * math.pi * u2
    dx, dy = r * math.cos(phi), r * math.sin(phi)
    dz = math.sqrt(max(0.0, 1.0 - dx * dx - dy * dy))
    lx, ly, lz = dx - dz * b, dy, dz * a
    ln = math.sqrt(lx * lx + ly * ly + lz * lz)
    if ln <= 0.0 or lz <= 0.0:
        return 0.0, 0.0, 1.0, False
    lx, ly, lz = lx / ln, ly / ln, lz / ln
    tx, ty = _frame(wox, woy)
    return lx * tx - ly * ty, lx * ty + ly * tx, lz, lz > 0.0


@nb.njit(cache=True, error_model="numpy")
def velvet_eval(wox, woy, woz, wix, wiy, wiz, sigma):
    """(f, pdf) of the Ashikhmin velvet (Cycles' bsdf_ashikhmin_velvet; pdf: uniform hemisphere)."""
    if woz <= 0.0 or wiz <= 0.0:
        return 0.0, 0.0
    pdf = 0.5 * INV_PI
    hx, hy, hz = wox + wix, woy + wiy, woz + wiz
    ln = math.sqrt(hx * hx + hy * hy + hz * hz)
    if ln <= 0.0:
        return 0.0, pdf
    hx, hy, hz = hx / ln, hy / ln, hz / ln
    cnh = hz
    chi = abs(wox * hx + woy * hy + woz * hz)
    if not (abs(cnh) < 1.0 - 1e-5 and chi > 1e-5 and woz > 1e-5):
        return 0.0, pdf
    s = max(sigma, 0.01)
    inv_s2 = 1.0 / (s * s)
    k = max(cnh / chi, 1e-5)
    g = min(1.0, min(2.0 * abs(k * woz), 2.0 * abs(k * wiz)))
    sin2 = 1.0 - cnh * cnh
    cot2 = cnh * cnh / sin2
    d = math.exp(-cot2 * inv_s2) * inv_s2 * INV_PI / (sin2 * sin2)
    return 0.25 * d * g / (woz * wiz), pdf


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def uniform_hemisphere(u1, u2):
    z = u1
    r = math.sqrt(max(0.0, 1.0 - z * z))
    phi = 2.0 * math.pi * u2
    return r * math.cos(phi), r * math.sin(phi), z


def _velvet_avg_albedo(n=48):
    """Cosine-weighted hemispherical mean albedo of the velvet at σ = j/31 (numpy
    quadrature of ``velvet_eval``'s formula): the classic modes' diffuse share."""
    g, w = np.polynomial.legendre.leggauss(n)
    mu = 0.5 * (g + 1.0)
    wm = 0.5 * w
    phi = np.pi * mu                       # φ in [0, π] (symmetric), weights π/2 w
    wp = 0.5 * np.pi * w * 2.0
    out = np.zeros(SHEEN_N)
    MO, MI, P = np.meshgrid(mu, mu, phi, indexing="ij")
    W = wm[:, None, None] * wm[None, :, None] * wp[None, None, :]
    so, si = np.sqrt(1.0 - MO ** 2), np.sqrt(1.0 - MI ** 2)
    hx, hy, hz = so + si * np.cos(P), si * np.sin(P), MO + MI
    ln = np.sqrt(hx * hx + hy * hy + hz * hz)
    hx, hy, hz = hx / ln, hy / ln, hz / ln
    chi = np.abs(so * hx + MO * hz)
    ok = (np.abs(hz) < 1.0 - 1e-5) & (chi > 1e-5)
    k = np.maximum(hz / np.maximum(chi, 1e-30), 1e-5)
    G = np.minimum(1.0, np.minimum(2.0 * k * MO, 2.0 * k * MI))
    sin2 = np.maximum(1.0 - hz * hz, 1e-30)
    cot2 = hz * hz / sin2
    for j in range(SHEEN_N):
        s = max(j / (SHEEN_N - 1.0), 0.01)
        D = np.exp(-cot2 / (s * s)) / (s * s) / np.pi / (sin2 * sin2)
        fcos = np.where(ok, 0.25 * D * G / MO, 0.0)          # f · μi
        E = (fcos * W).sum(axis=(1, 2))                      # directional albedo per μo
        out[j] = 2.0 * (E * mu * wm).sum()
    return out


SHEEN_VELVET_AVG = _velvet_avg_albedo()


@nb.njit(cache=True, error_model="numpy")
def sheen_classic_albedo(rough, kind):
    """Hemispherical mean albedo of a white sheen lobe (kind 0 microfiber, 1 velvet)."""
    j0, j1, tr = _lerp_index(min(max(rough, 1e-3), 1.0))
    if kind > 0.5:
        return (1.0 - tr) * SHEEN_VELVET_AVG[j0] + tr * SHEEN_VELVET_AVG[j1]
    return (1.0 - tr) * SHEEN_AVG_ALBEDO[j0] + tr * SHEEN_AVG_ALBEDO[j1]
