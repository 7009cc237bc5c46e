"""Spectral rendering helpers for PATH and the ray trees (issue #10 item 4).

Wavelengths
-----------
Hero-wavelength sampling (Wilkie, Nawaz, Droske, Weidlich, Hanika 2014,
"Hero Wavelength Spectral Sampling", EGSR): per camera sample one hero
wavelength λ_h uniform in [LAMBDA_MIN, LAMBDA_MAX] = [380, 720] nm (pdf 1/Δ,
Δ = 340 nm) and N_LAMBDA − 1 = 3 rotated companions

    λ_k = 380 + ((λ_h − 380 + k Δ / 4) mod Δ),   k = 0..3,

each marginally uniform, so every one of them alone is an unbiased estimator
and their average is too (a stratified 4-point spectral estimate).  The ray
trees (WHITTED / DISTRIBUTED) carry 3 (their weight channels), rotated by
Δ/3 (``rotated``).

Spectrum → colour
-----------------
The CIE 1931 2° CMFs (engine.gamut.cie1931_cmfs, 5 nm) are linearly
interpolated onto a 1 nm grid over [380, 720].  The renderer's "white" is the
constant spectrum S(λ) = 1 (equal energy, CIE illuminant E restricted to the
range): its CMF integral is the source white W_E, and the von Kries / Bradford
chromatic adaptation E → D65 (Lindbloom's Bradford cone matrix) maps it to
the D65 white of engine.color, scaled to Y = 1.  So

    XYZ(S) = Bradford_{E→D65} · ∫ S(λ) cmf(λ) dλ / ∫ ȳ(λ) dλ
    RGB(S) = color.XYZ_TO_RGB · XYZ(S)

and the constant-1 spectrum is exactly XYZ = D65 white (Y = 1) → linear
Rec.709 (1, 1, 1).  ``RGB_BAR`` (341, 3) holds the combined colour-matching
functions r̄, ḡ, b̄ (so that RGB(S) = ∫ S · RGB_BAR dλ, trapezoid rule on the
1 nm grid — exactly the integral of the piecewise-linear interpolant that
``table_lookup`` evaluates, so the kernel's Monte Carlo estimate
(1/4) Σ_k S(λ_k) RGB_BAR(λ_k) Δ has the same mean).

RGB → spectrum (upsampling)
---------------------------
Linear, with three smooth basis spectra B_r, B_g, B_b (``BASIS``, 341 × 3):

    S_rgb(λ) = r B_r(λ) + g B_g(λ) + b B_b(λ).

Construction: b_j = softmax of three Gaussians in λ (centres 637, 540,
433 nm, widths 25.8, 30.7, 35.7 nm — fitted once, offline, to keep B_j within
[0, 1] while smooth) — positive, Σ_j b_j = 1 — then B = b · A⁻¹ with
A_ij = ∫ RGB_BAR_i b_j dλ.  Hence

* round trip exact: RGB(S_rgb) = A A⁻¹ rgb = rgb for every colour (up to the
  quadrature, ~1e-12) — linear, so it commutes with the BSDF weights, which
  are affine in the base colour (Lambert, glass tint, Schlick metal);
* white exact: A·1 = 1 (RGB(1) = 1), so A⁻¹·1 = 1 and Σ_j B_j = Σ_j b_j = 1:
  (1, 1, 1) → 1 at every λ; a grey g → g at every λ;
* nearly bounded: B_j ∈ [−0.0024, 0.98], so a reflectance in [0, 1]³
  upsamples to within [−0.003, 1] (a linear 3-function basis cannot make every
  saturated primary a non-negative spectrum; the kernel accepts signed
  per-wavelength throughputs, Russian roulette uses max |β_k|).
* Not Smits 1999 / Jakob–Hanika 2019: those are non-linear (better bounded
  for saturated colours) but break the exact round trip or need a fitted
  coefficient table.

Dispersion (Cauchy)
-------------------
n(λ) = A + B / λ² with B = (n_d − 1) / (V_d (λ_F⁻² − λ_C⁻²)) and
A = n_d − B / λ_d² (λ_d = 587.56, λ_F = 486.13, λ_C = 656.27 nm), so that
n(λ_d) = n_d and (n_d − 1)/(n(λ_F) − n(λ_C)) = V_d exactly.
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from . import color
from .gamut import cie1931_cmfs
from ._jit import INLINE

LAMBDA_MIN = 380.0
LAMBDA_MAX = 720.0
LAMBDA_RANGE = LAMBDA_MAX - LAMBDA_MIN
N_LAMBDA = 4
TABLE_STEP = 1.0          # nm
LAMBDA_D, LAMBDA_F, LAMBDA_C = 587.56, 486.13, 656.27

# Bradford cone response matrix (Lam 1985; Lindbloom)
BRADFORD = np.array([[0.8951, 0.2664, -0.1614],
                     [-0.7502, 1.7135, 0.0367],
                     [0.0389, -0.0685, 1.0296]])

WAVELENGTHS = np.linspace(LAMBDA_MIN, LAMBDA_MAX, int(round(LAMBDA_RANGE / TABLE_STEP)) + 1)

_BASIS_CENTRES = (637.0, 540.0, 433.0)
_BASIS_WIDTHS = (25.8, 30.7, 35.7)


def _trapz_weights(n, h):
    w = np.full(n, h)
    w[0] = w[-1] = 0.5 * h
    return w


_W = _trapz_weights(WAVELENGTHS.size, TABLE_STEP)


def _frozen(a):
    a = np.ascontiguousarray(a, np.float64)
    a.setflags(write=False)
    return a


def _cmf_table():
    wl, cmf = cie1931_cmfs()
    return np.stack([np.interp(WAVELENGTHS, wl, cmf[:, i]) for i in range(3)], axis=1)


CMF = _frozen(_cmf_table())                                  # (341, 3) x̄ ȳ z̄ on the 1 nm grid
_Y_NORM = float(_W @ CMF[:, 1])
WHITE_E_XYZ = _frozen(_W @ CMF / _Y_NORM)                    # constant 1, Y = 1 (≈ E)


def bradford_matrix(src_xyz, dst_xyz):
    """Bradford chromatic adaptation matrix mapping white src_xyz to dst_xyz."""
    s = BRADFORD @ np.asarray(src_xyz, np.float64)
    d = BRADFORD @ np.asarray(dst_xyz, np.float64)
    return np.linalg.inv(BRADFORD) @ np.diag(d / s) @ BRADFORD


D65_XYZ = _frozen(color.RGB_TO_XYZ @ np.ones(3))             # Y = 1
ADAPT = _frozen(bradford_matrix(WHITE_E_XYZ, D65_XYZ))
XYZ_BAR = _frozen(CMF @ ADAPT.T / _Y_NORM)                    # adapted, normalised CMFs
RGB_BAR = _frozen(XYZ_BAR @ np.asarray(color.XYZ_TO_RGB).T)  # r̄ ḡ b̄: RGB(S) = ∫ S RGB_BAR


def _basis():
    lam = WAVELENGTHS[:, None]
    c = np.array(_BASIS_CENTRES)[None, :]
    s = np.array(_BASIS_WIDTHS)[None, :]
    g = -0.5 * ((lam - c) / s) ** 2
    g -= g.max(axis=1, keepdims=True)
    e = np.exp(g)
    b = e / e.sum(axis=1, keepdims=True)
    A = (RGB_BAR * _W[:, None]).T @ b                        # A_ij = ∫ rgb̄_i b_j
    return b @ np.linalg.inv(A)


BASIS = _frozen(_basis())                                     # (341, 3) B_r, B_g, B_b


# ---------------------------------------------------------------- numpy API

def spectrum_to_xyz(values, wavelengths=None):
    """XYZ (..., 3) of spectra: ``values`` (..., N) sampled at ``wavelengths``
    (N,) nm (default: the 1 nm grid WAVELENGTHS), integrated over [380, 720]
    after linear interpolation; adapted E → D65 so a constant 1 gives the D65
    white with Y = 1."""
    v = np.asarray(values, np.float64)
    if wavelengths is not None:
        wl = np.asarray(wavelengths, np.float64)
        v = np.apply_along_axis(lambda r: np.interp(WAVELENGTHS, wl, r), -1, v)
    return (v * _W) @ XYZ_BAR


def spectrum_to_rgb(values, wavelengths=None):
    """Linear Rec.709 (..., 3) of spectra (see spectrum_to_xyz)."""
    return color.xyz_to_linear_rgb(spectrum_to_xyz(values, wavelengths))


def rgb_to_spectrum(rgb, wavelengths=None):
    """Upsampled spectrum (..., N) of linear RGB (..., 3) at ``wavelengths``
    (default WAVELENGTHS): r B_r + g B_g + b B_b (see the module doc)."""
    c = np.asarray(rgb, np.float64)
    if wavelengths is None:
        return c @ BASIS.T
    wl = np.asarray(wavelengths, np.float64)
    B = np.stack([np.interp(wl, WAVELENGTHS, BASIS[:, j]) for j in range(3)], axis=-1)
    return c @ B.T


def hero_wavelengths(u):
    """(..., 4) hero λ_0 and rotated λ_1..3 for uniforms u in [0, 1)."""
    u = np.asarray(u, np.float64)[..., None]
    k = np.arange(N_LAMBDA)
    return LAMBDA_MIN + np.mod(u * LAMBDA_RANGE + k * LAMBDA_RANGE / N_LAMBDA, LAMBDA_RANGE)


def cauchy_coefficients(n_d, abbe):
    """(A, B) of n(λ) = A + B/λ² (λ in nm) with n(587.56) = n_d and Abbe number abbe."""
    n_d = np.asarray(n_d, np.float64)
    abbe = np.asarray(abbe, np.float64)
    B = (n_d - 1.0) / (abbe * (1.0 / LAMBDA_F ** 2 - 1.0 / LAMBDA_C ** 2))
    A = n_d - B / LAMBDA_D ** 2
    return A, B


def cauchy_ior(lam, n_d, abbe):
    """Index of refraction at wavelength lam (nm)."""
    A, B = cauchy_coefficients(n_d, abbe)
    lam = np.asarray(lam, np.float64)
    return A + B / (lam * lam)


def abbe_number(n_of_lambda):
    """V_d = (n_d − 1)/(n_F − n_C) of a function λ ↦ n."""
    return (n_of_lambda(LAMBDA_D) - 1.0) / (n_of_lambda(LAMBDA_F) - n_of_lambda(LAMBDA_C))


def spectral_options(opts):
    """(spectral, dispersion) of settings.options, validated for PATH and the ray trees.

    ``spectral``: a bool (default False).  ``dispersion``: None (default), a
    scalar Abbe number > 0, or {material_index: Abbe number > 0}; it needs
    spectral = True.  Anything else raises ValueError naming the option."""
    sp = opts.get("spectral", False)
    if isinstance(sp, str) or sp not in (True, False):
        raise ValueError(f"settings.options['spectral'] = {sp!r}: expected True or False")
    disp = opts.get("dispersion", None)
    if disp is None:
        return bool(sp), None
    if not sp:
        raise ValueError("settings.options['dispersion'] needs settings.options['spectral'] = True")
    for v in (disp.values() if isinstance(disp, dict) else (disp,)):
        try:
            ok = math.isfinite(float(v)) and float(v) > 0 and not isinstance(v, (bool, str))
        except (TypeError, ValueError):
            ok = False
        if not ok:
            raise ValueError(f"settings.options['dispersion'] = {disp!r}: Abbe numbers must be "
                             "finite and > 0 (leave the option out for no dispersion)")
    return True, disp


def dispersion_table(materials, dispersion, transmissive=None):
    """(M, 3) float64 [A, B, 2·specular] per material for the spectral kernel;
    B = 0 marks a non-dispersive material.

    ``dispersion``: None / 0 (none), a scalar Abbe number (every material with
    ``transmissive`` (M,) bool, default transmission > 0), or a dict
    {material_index: abbe_number}."""
    M = materials.count
    tab = np.zeros((max(M, 1), 3), np.float64)
    if M == 0 or dispersion is None:
        return tab
    V = np.zeros(M)
    if isinstance(dispersion, dict):
        for k, v in dispersion.items():
            k = int(k)
            if not 0 <= k < M:
                raise ValueError(f"settings.options['dispersion']: material {k} out of range 0..{M - 1}")
            V[k] = float(v)
    else:
        if transmissive is None:
            transmissive = np.asarray(materials.transmission) > 0
        V[:] = np.where(transmissive, float(dispersion), 0.0)
    if np.any(~np.isfinite(V)) or np.any(V < 0):
        raise ValueError("settings.options['dispersion']: Abbe numbers must be finite and >= 0, "
                         f"got {dispersion!r}")
    ior = np.asarray(materials.ior, np.float64)
    on = V > 0
    A, B = cauchy_coefficients(ior[on], V[on])
    tab[:M, 0][on] = A
    tab[:M, 1][on] = B
    tab[:M, 2] = 2.0 * np.asarray(materials.specular, np.float64)
    return tab


# ---------------------------------------------------------------- kernel helpers

@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def table_lookup(tab, lam, j):
    """Column j of a (341, C) 1 nm table at wavelength lam (linear interpolation)."""
    x = (lam - LAMBDA_MIN) / TABLE_STEP
    n = tab.shape[0]
    if x <= 0.0:
        return tab[0, j]
    if x >= n - 1:
        return tab[n - 1, j]
    i = int(x)
    f = x - i
    return tab[i, j] * (1.0 - f) + tab[i + 1, j] * f


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def upsample(basis, lam, r, g, b):
    """Value at lam of the upsampled spectrum of (r, g, b)."""
    return r * table_lookup(basis, lam, 0) + g * table_lookup(basis, lam, 1) + b * table_lookup(basis, lam, 2)


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def wavelength(u, k):
    """λ_k (nm) of the hero set for the uniform u."""
    x = u * LAMBDA_RANGE + k * (LAMBDA_RANGE / N_LAMBDA)
    if x >= LAMBDA_RANGE:
        x -= LAMBDA_RANGE
    return LAMBDA_MIN + x


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def rotated(lam, k, n):
    """λ_k (nm) of a hero set of n wavelengths: lam rotated by k·Δ/n inside [380, 720)."""
    x = lam - LAMBDA_MIN + k * (LAMBDA_RANGE / n)
    if x >= LAMBDA_RANGE:
        x -= LAMBDA_RANGE
    return LAMBDA_MIN + x


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def cauchy_n(A, B, lam):
    """Cauchy index of refraction A + B/λ² at lam (nm)."""
    return A + B / (lam * lam)


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def eta_at(A, B, spec2, lam):
    """(η, F0) of the Principled specular-level adjustment at λ (see bsdf.adjusted_eta)."""
    n = cauchy_n(A, B, lam)
    f0 = ((n - 1.0) / (n + 1.0)) ** 2 * spec2
    f0 = min(max(f0, 0.0), 0.9999)
    s = math.sqrt(f0)
    eta = (1.0 + s) / (1.0 - s)
    if n < 1.0:
        eta = 1.0 / eta
    return eta, f0
