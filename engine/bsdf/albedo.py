"""Directional-albedo tables of the GGX lobes, computed by illum itself.

Cycles (4.x/5.0) needs three tabulated integrals for its Principled BSDF and
its "Multiscatter GGX" distribution (``intern/cycles/kernel/closure/
bsdf_microfacet.h``; the tables are made by ``app/cycles_precompute.cpp``).
illum computes the same integrals with its own GGX code (``ggx.py``), on the
same grids, and reads them with the same clamped multilinear interpolation
(``kernel/util/lookup_table.h``), so that table and interpolation error match
Cycles' rather than add to the difference:

``E[μ, r]`` (32 × 32)
    single-scatter albedo of white GGX reflection (no Fresnel),
    E(r, μ) = ∫ D_wo(h) · G2(wo, wi) / G1(wo) · [wi above] dh,
    roughness r = i/31, μ = cosθo = j/31 (both clamped to ≥ 1e-4).
``EAVG[r]`` (32)
    its cosine-weighted average E_avg(r) = ∫₀¹ 2 μ E(r, μ) dμ.
``S[z, μ, r]`` (16 × 16 × 16)
    the Fresnel interpolation factor of Principled's dielectric specular,
    s(r, μ, η) = ∫ D_wo(h) · [wi above] · (F(wo·h, η) − F0) / (1 − F0) dh,
    so that the layer's albedo estimate is F0 + (1 − F0) s (Cycles'
    ``ggx_gen_schlick_ior_s``; like Cycles it averages over visible normals
    without the G2/G1 factor, i.e. it assumes an energy-preserving lobe).
    z = k/15 (clamped to [1e-4, 0.99]) parametrises η by F0 = z⁴:
    z = sqrt(|η − 1| / (η + 1)).
``GLASS_E[z, μ, r]``, ``GLASS_E_INV[z, μ, r]`` (16 × 16 × 16 each)
    single-scatter albedo of the white rough dielectric (GGX reflection and
    refraction, lobe chosen by the Fresnel term at the microfacet),
    E = ∫ D_wo(h) [F · G2(wo, wr) + (1 − F) · G2(wo, wt)] / G1(wo) dh over valid
    directions, for η = ior(z) (entering) and 1 / ior(z) (leaving) — energy,
    without refraction's radiance factor 1/η² (Cycles' ``ggx_glass_E`` /
    ``ggx_glass_inv_E``; the same grid as S).
``GLASS_EAVG[z, r]``, ``GLASS_EAVG_INV[z, r]`` (16 × 16)
    their cosine-weighted averages ∫₀¹ 2 μ E dμ (Gauss–Legendre).
``FAVG[z]``, ``FAVG_INV[z]`` (64 each)
    hemispherical average of the smooth dielectric Fresnel,
    F_avg(η) = ∫₀¹ 2 μ F(μ, η) dμ, for η = ior(z) and η = 1 / ior(z)
    (Cycles uses a fitted rational function, ``fresnel_dielectric_Fss``;
    this is the integral that fit approximates).

The integrals over visible normals are midpoint rules on the (u1, u2) square
of the VNDF sampler (Heitz 2018) with n × n points (u1 = 1 − (1 − t)², denser at
the rim where grazing microfacets lie; u2 folded onto half the disk
by the lobe's mirror symmetry about the plane of wo and n); the μ average is Gauss–Legendre.

The shipped tables (``engine/data/ggx_albedo.npz``, n = 512; they agree with
Cycles' own tables within 3e-5 except where η → 1 and there is no specular lobe) are made by
``python -m engine.bsdf.albedo``; without that file they are computed at
import with n = 128 (a few seconds; within ~1e-3 of the shipped ones).  The
kernels read the tables as numba compile-time constants: after regenerating
the file, delete the numba cache (``*.nbi`` / ``*.nbc``) of ``engine/bsdf``.
"""
import math
import pathlib

import numba as nb
import numpy as np

from .frame import fresnel_dielectric
from .ggx import ggx_lambda, ggx_sample_vndf
from .._jit import INLINE

TABLE_FILE = pathlib.Path(__file__).resolve().parents[1] / "data" / "ggx_albedo.npz"
N_E, N_S, N_F = 32, 16, 64


def ior_of_z(z):
    """η > 1 with F0 = z⁴ (Cycles' ``ior_parametrization``)."""
    f0 = np.minimum(np.asarray(z, np.float64) ** 4, 0.99)
    s = np.sqrt(f0)
    return (1.0 + s) / (1.0 - s)


@nb.njit(cache=True)
def _glass_weight(wox, woz, hx, hz, oh, wrz, eta, alpha, lo):
    """F · G2/G1 of the reflection (wr·n = wrz) plus (1 − F) · G2/G1 of the
    refraction through the microfacet h (zero if invalid or total internal
    reflection) for wo = (wox, 0, woz)."""
    F = fresnel_dielectric(oh, eta)
    acc = 0.0
    if wrz > 0.0:
        acc += F * (1.0 + lo) / (1.0 + lo + ggx_lambda(wrz, alpha))
    sin2_t = max(0.0, 1.0 - oh * oh) / (eta * eta)
    if F < 1.0 and sin2_t < 1.0:
        k = oh / eta - math.sqrt(1.0 - sin2_t)
        wtz = -woz / eta + k * hz
        if wtz < 0.0:
            acc += (1.0 - F) * (1.0 + lo) / (1.0 + lo + ggx_lambda(-wtz, alpha))
    return acc


@nb.njit(cache=True)
def _vndf_average(alpha, mu, eta, n, what):
    """∫ over visible normals of wo = (sin, 0, μ): what 0 → G2/G1 (albedo),
    1 → the Fresnel interpolation factor s_h, 2 → the rough dielectric's
    albedo (``_glass_weight``); invalid reflections count 0."""
    wox, woz = math.sqrt(max(0.0, 1.0 - mu * mu)), mu
    f0 = ((eta - 1.0) / (eta + 1.0)) ** 2
    lo = ggx_lambda(woz, alpha)
    acc = 0.0
    half = n // 2
    for a in range(n):
        t = (a + 0.5) / n
        u1 = 1.0 - (1.0 - t) * (1.0 - t)      # denser towards the rim (grazing microfacets)
        wa = 2.0 * (1.0 - t)                  # du1/dt
        for b in range(half):
            u2 = (b + 0.5) / n + 0.75       # φ = 2π u2 in [-π/2, π/2): p1 ≥ 0
            if u2 >= 1.0:
                u2 -= 1.0
            hx, hy, hz = ggx_sample_vndf(wox, 0.0, woz, alpha, u1, u2)
            oh = wox * hx + woz * hz
            wiz = 2.0 * oh * hz - woz
            if oh <= 0.0 or (wiz <= 0.0 and what != 2):
                continue
            if what == 0:
                acc += wa * (1.0 + lo) / (1.0 + lo + ggx_lambda(wiz, alpha))
            elif what == 2:
                acc += wa * _glass_weight(wox, woz, hx, hz, oh, wiz, eta, alpha, lo)
            else:
                s = (fresnel_dielectric(oh, eta) - f0) / (1.0 - f0)
                acc += wa * min(max(s, 0.0), 1.0)
    return acc / (n * half)


@nb.njit(cache=True, parallel=True)
def _table_E(rough, mus, n):
    out = np.zeros((mus.shape[0], rough.shape[0]))
    for k in nb.prange(mus.shape[0] * rough.shape[0]):
        j, i = k // rough.shape[0], k % rough.shape[0]
        out[j, i] = _vndf_average(rough[i] * rough[i], mus[j], 1.0, n, 0)
    return out


@nb.njit(cache=True, parallel=True)
def _table_S(rough, mus, etas, n, what=1):
    out = np.zeros((etas.shape[0], mus.shape[0], rough.shape[0]))
    nr, nm = rough.shape[0], mus.shape[0]
    for k in nb.prange(etas.shape[0] * nm * nr):
        z, r = k // (nm * nr), k % (nm * nr)
        j, i = r // nr, r % nr
        out[z, j, i] = _vndf_average(rough[i] * rough[i], mus[j], etas[z], n, what)
    return out


def _grid(size, lo=1e-4, hi=1.0):
    return np.clip(np.arange(size) / (size - 1), lo, hi)


def _favg(etas, nmu=256):
    x, w = np.polynomial.legendre.leggauss(nmu)
    mu, w = 0.5 * (x + 1.0), 0.5 * w
    F = np.array([[fresnel_dielectric(m, e) for m in mu] for e in etas])
    return (F * 2.0 * mu * w).sum(axis=1)


def compute_tables(n=512, nmu=32):
    """The tables of the module doc, integrated with n × n points per entry."""
    rE = _grid(N_E)
    E = _table_E(rE, _grid(N_E), n)
    x, w = np.polynomial.legendre.leggauss(nmu)
    mu, w = 0.5 * (x + 1.0), 0.5 * w
    Emu = _table_E(rE, mu, n)                      # (nmu, 32)
    EAVG = (Emu * (2.0 * mu * w)[:, None]).sum(axis=0)
    rS = _grid(N_S)
    etas = ior_of_z(_grid(N_S, 1e-4, 0.99))
    S = _table_S(rS, _grid(N_S), etas, n)
    eF = ior_of_z(_grid(N_F, 1e-4, 0.99))
    out = dict(E=E, EAVG=EAVG, S=S, FAVG=_favg(eF), FAVG_INV=_favg(1.0 / eF), n=np.int64(n))
    for key, e in (("GLASS_E", etas), ("GLASS_E_INV", 1.0 / etas)):
        out[key] = np.minimum(_table_S(rS, _grid(N_S), e, n, 2), 1.0)
        Emu = _table_S(rS, mu, e, max(n // 2, 16), 2)           # (16, nmu, 16)
        out[key.replace("_E", "_EAVG")] = np.minimum((Emu * (2.0 * mu * w)[None, :, None]).sum(axis=1), 1.0)
    return out


KEYS = ("E", "EAVG", "S", "FAVG", "FAVG_INV", "GLASS_E", "GLASS_E_INV", "GLASS_EAVG", "GLASS_EAVG_INV")


def _load():
    if TABLE_FILE.exists():
        with np.load(TABLE_FILE) as f:
            if all(k in f for k in KEYS):
                return {k: np.ascontiguousarray(f[k], np.float64) for k in KEYS}
    t = compute_tables(n=128)
    return {k: np.ascontiguousarray(t[k], np.float64) for k in KEYS}


_T = _load()
E_TAB, EAVG_TAB, S_TAB, FAVG_TAB, FAVG_INV_TAB = _T["E"], _T["EAVG"], _T["S"], _T["FAVG"], _T["FAVG_INV"]
GLASS_E_TAB, GLASS_E_INV_TAB = _T["GLASS_E"], _T["GLASS_E_INV"]
GLASS_EAVG_TAB = _T["GLASS_EAVG"].reshape(1, N_S, N_S)
GLASS_EAVG_INV_TAB = _T["GLASS_EAVG_INV"].reshape(1, N_S, N_S)


# ------------------------------------------------------------ lookups (kernels)
@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _idx(x, size):
    x = min(max(x, 0.0), 1.0) * (size - 1)
    i = min(int(x), size - 1)
    return i, min(i + 1, size - 1), x - i


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _read2(tab, z, x, y):
    """Bilinear read of slice z of a (nz, ny, nx) or the (ny, nx) table at (x, y)."""
    nx, ny = tab.shape[-1], tab.shape[-2]
    i0, i1, tx = _idx(x, nx)
    j0, j1, ty = _idx(y, ny)
    a = (1.0 - tx) * tab[z, j0, i0] + tx * tab[z, j0, i1]
    b = (1.0 - tx) * tab[z, j1, i0] + tx * tab[z, j1, i1]
    return (1.0 - ty) * a + ty * b


_E3 = E_TAB.reshape(1, N_E, N_E)


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def ggx_E(rough, mu):
    """Single-scatter albedo of white GGX reflection at roughness r, cosθo μ."""
    return _read2(_E3, 0, rough, mu)


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def ggx_Eavg(rough):
    i0, i1, t = _idx(rough, N_E)
    return (1.0 - t) * EAVG_TAB[i0] + t * EAVG_TAB[i1]


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def eta_z(eta):
    return math.sqrt(abs(eta - 1.0) / (eta + 1.0))


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def spec_s(rough, mu, eta):
    """Fresnel interpolation factor s(r, μ, η): the dielectric specular
    layer's albedo estimate is F0 + (1 − F0) s."""
    k0, k1, t = _idx(eta_z(eta), N_S)
    a = _read2(S_TAB, k0, rough, mu)
    if t == 0.0:
        return a
    return (1.0 - t) * a + t * _read2(S_TAB, k1, rough, mu)


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def glass_E(rough, mu, eta):
    """(E, E_avg) of the white rough dielectric of relative IOR η (η < 1:
    leaving the medium, the inverse tables) at roughness r, cosθo μ — read as
    Cycles' microfacet_ggx_preserve_energy reads its glass tables."""
    inv = eta < 1.0
    z = eta_z(1.0 / eta if inv else eta)
    k0, k1, t = _idx(z, N_S)
    if inv:
        e = (1.0 - t) * _read2(GLASS_E_INV_TAB, k0, rough, mu) + t * _read2(GLASS_E_INV_TAB, k1, rough, mu)
        ea = _read2(GLASS_EAVG_INV_TAB, 0, rough, z)
    else:
        e = (1.0 - t) * _read2(GLASS_E_TAB, k0, rough, mu) + t * _read2(GLASS_E_TAB, k1, rough, mu)
        ea = _read2(GLASS_EAVG_TAB, 0, rough, z)
    return e, ea


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def fresnel_avg(eta):
    """∫₀¹ 2 μ F(μ, η) dμ of the smooth dielectric (η < 1: with TIR)."""
    i0, i1, t = _idx(eta_z(eta), N_F)
    if eta >= 1.0:
        return (1.0 - t) * FAVG_TAB[i0] + t * FAVG_TAB[i1]
    return (1.0 - t) * FAVG_INV_TAB[i0] + t * FAVG_INV_TAB[i1]


if __name__ == "__main__":
    import time
    t0 = time.time()
    tabs = compute_tables()
    np.savez_compressed(TABLE_FILE, **tabs)
    print(f"wrote {TABLE_FILE} in {time.time() - t0:.1f} s")
