"""Solvers for the radiosity system (I − ρ F) B = E, per RGB channel.

B (P,3) radiosity W/m², E (P,3) emitted (+ once-shot direct) radiosity,
ρ (P,3) diffuse reflectance, F (P,P) form factors.  Every solver also
returns G = F B, the irradiance each patch receives from the other patches
(B = E + ρ G), which HYBRID displays as its indirect light.

* ``jacobi``: B ← E + ρ (F B); converges when ρ F has spectral radius < 1
  (row sums ≤ 1 and ρ < 1), the error shrinking by about max ρ per sweep,
  so ~ ln(1/tol) / (1 − ρ) sweeps.
* ``gauss_seidel``: in-place sweeps using the newest values, with optional
  over-relaxation ω (SOR, ω = 1 is plain Gauss–Seidel).
* ``progressive``: progressive refinement (Cohen, Chen, Wallace & Greenberg
  1988) — shoot the patch with the largest unshot power ΔB_i A_i (Southwell
  iteration): ΔB_j += ρ_j F_ji ΔB_i = ρ_j F_ij (A_i / A_j) ΔB_i.  Needs one
  form-factor row per shot, so it runs with O(P) memory by computing rows on
  the fly; the display adds Cohen's ambient term ρ · A_mb, the unshot
  radiosity spread uniformly, A_mb = R̄ Σ ΔB_i A_i / Σ A_i with
  R̄ = 1 / (1 − ρ̄) for the area-weighted mean reflectance ρ̄.  In a proved
  enclosure of one reflectance that term is exact for the uniform part of
  ΔB, so shots send only the deviation ΔB_i − ΔB̄ and the stop tests its
  energy: met in a few sweeps of shots at any ρ, bounding the area-weighted
  relative error by ρ · tol (``progressive``).

* ``progressive_substructured``: progressive refinement with patches and
  elements (Cohen, Greenberg, Immel & Brock 1986).  Shooters are coarse
  patches, each holding about k² elements; a coarse patch's unshot power is
  the sum over its elements, ΔB̄_c = Σ_e A_e ΔB_e / A_c, and a shot sends it
  to every element j with the element-to-patch factor F_jc (computed per
  shot on the fly: ``shoot(c, out)``): ΔB_j += ρ_j F_jc ΔB̄_c.  The number of
  shots scales with the coarse count, the resolution with the elements.  The
  shooter's unshot radiosity is taken as uniform over the patch (the bias of
  substructuring: it vanishes as k → 1).  Each shot removes A_c ΔB̄_c and
  adds Σ_j A_j ρ_j F_jc ΔB̄_c ≤ max ρ · A_c ΔB̄_c (rows normalised to ≤ 1), so
  the unshot energy decreases monotonically.

* ``cg``: preconditioned conjugate gradient (Hestenes & Stiefel 1952) on
  the symmetric form.  With reciprocity A_i F_ij = A_j F_ji, multiplying
  (I − ρF) B = E by diag(A/ρ) gives  M B = diag(A/ρ) E,  M = diag(A/ρ) − G,
  G_ij = A_i F_ij symmetric; M is positive definite while ρ·rowsum < 1
  (diagonally dominant).  Patches with ρ = 0 (lamps) are known, B = E, and
  move to the right-hand side.  Jacobi-preconditioned CG needs O(√κ)
  iterations, κ ~ (1 + ρ)/(1 − ρ): √ of what Jacobi / Gauss–Seidel need.
  The slow mode of a closed stiff scene is the near-uniform one (it decays
  by ρ per sweep), so the preconditioner adds a coarse correction on
  aggregates (the scene's smooth surfaces, ``groups``): P⁻¹ r = D⁻¹ r +
  Z (Zᵀ M Z)⁻¹ Zᵀ r, Z the aggregate indicators (two-level additive
  Schwarz).  Then κ is bounded by the coupling between surfaces, not by
  1/(1 − ρ): the iteration count does not grow as ρ → 1.
* ``direct``: LU in float64 of (I − ρ_c F) per distinct reflectance channel
  (numpy.linalg.solve; O(P³), P² · 8 bytes), exact up to rounding.

Stops: ``tol`` on the relative residual (Jacobi/GS/CG: Σ A |E + ρ F B − B| /
Σ A |B|, products accumulated in float64 (``matvec``): the float32 matrix's
entries are exact, so the floor is float64's, not float32's 1e-7;
progressive: unshot energy Σ A |ΔB| / Σ A |E|, or of ΔB − ΔB̄ in a closed scene
of one reflectance), ``max_iter`` sweeps/shots,
``time_limit`` seconds, ``cancel()``, or stagnation: a residual that makes no
new low (by 0.1 %) over ``STALL_WINDOW`` checks has hit rounding's floor and
ends the solve with halt "stagnated" (a warning upstream), not an iteration
cap.  Each returns a ``Solution`` with its convergence log (iteration,
residual, unshot, time); ``error_bound`` gives the relative error bound
‖r‖∞ / ((1 − ‖ρF‖∞) ‖B‖∞) where the contraction is below 1.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numba as nb
import numpy as np
from .._jit import INLINE


@dataclass
class Solution:
    """B (P,3) radiosity, G (P,3) irradiance from patches, E (P,3), rho (P,3),
    ambient (3,) Cohen's ambient radiosity (progressive, else 0),
    log: list of {iteration, residual, unshot, time}; halt: why it stopped."""
    B: np.ndarray
    G: np.ndarray
    E: np.ndarray
    rho: np.ndarray
    ambient: np.ndarray = field(default_factory=lambda: np.zeros(3))
    log: list = field(default_factory=list)
    halt: str = ""
    iterations: int = 0
    method: str = ""
    unshot: np.ndarray | None = None      # (P,3) ΔB left unshot (progressive), else None
    residual: float | None = None         # final relative residual (float64), matrix solvers
    error_bound: float | None = None      # relative error bound (module doc), None if unknown


STALL_WINDOW = 50       # residual checks without a new low (by STALL_GAIN) → stagnated
STALL_GAIN = 1e-3


def _wsum(area, x):
    return float(np.sum(area[:, None] * np.abs(x)))


@nb.njit(cache=True, parallel=True)
def _matvec(F, X, out):
    """out = F @ X for X (P, 3) float64, accumulated in float64 whatever F's dtype."""
    P = F.shape[0]
    for i in nb.prange(P):
        g0 = 0.0
        g1 = 0.0
        g2 = 0.0
        for j in range(P):
            f = np.float64(F[i, j])
            if f != 0.0:
                g0 += f * X[j, 0]
                g1 += f * X[j, 1]
                g2 += f * X[j, 2]
        out[i, 0] = g0
        out[i, 1] = g1
        out[i, 2] = g2


def matvec(F, X, out=None):
    """(P,3) float64 F @ X (float64 accumulation, one pass over F for 3 channels)."""
    X = np.ascontiguousarray(X, np.float64)
    out = np.empty_like(X) if out is None else out
    _matvec(F, X, out)
    return out


def _residual(F, rho, E, B, area):
    return _wsum(area, E + rho * matvec(F, B) - B) / max(_wsum(area, B), 1e-300)


def contraction(F, rho):
    """‖ρF‖∞ = max_i max_c ρ_ic Σ_j |F_ij| (float64)."""
    s = np.empty(F.shape[0])
    _abs_row_sums(F, s)
    return float(np.max(np.max(rho, axis=1) * s)) if s.size else 0.0


@nb.njit(cache=True, parallel=True)
def _abs_row_sums(F, out):
    P = F.shape[0]
    for i in nb.prange(P):
        acc = 0.0
        for j in range(P):
            acc += abs(np.float64(F[i, j]))
        out[i] = acc


def error_bound(F, rho, E, B, c=None):
    """(relative residual Σ A|r| / Σ A|B| is computed by the solvers; this is)
    the relative error bound ‖r‖∞ / ((1 − c) ‖B‖∞), r = E + ρFB − B, c = ‖ρF‖∞;
    None where c ≥ 1 (no bound from the contraction)."""
    if np.size(B) == 0:                      # no patches (an empty scene): nothing to be wrong
        return 0.0
    c = contraction(F, rho) if c is None else c
    if c >= 1.0:
        return None
    r = E + rho * matvec(F, B) - B
    return float(np.abs(r).max() / ((1.0 - c) * max(float(np.abs(B).max()), 1e-300)))


class _Stall:
    """Stagnation: no new low by STALL_GAIN over ``window`` checks."""

    def __init__(self, window=STALL_WINDOW):
        self.window = window
        self.best = np.inf
        self.since = 0

    def __call__(self, res):
        if res < self.best * (1.0 - STALL_GAIN):
            self.best = res
            self.since = 0
            return False
        self.since += 1
        return self.since >= self.window


def _residual_halt(res, tol, stall):
    """"converged" / "diverged" / "stagnated" for a residual, else ""."""
    if res < tol:
        return "converged"
    if not np.isfinite(res) or res > 1e30:
        return "diverged"
    if stall(res):
        return "stagnated"
    return ""


def _halt(it, max_iter, t0, time_limit, cancel):
    if cancel is not None and cancel():
        return "cancel"
    if time_limit and time.perf_counter() - t0 > time_limit:
        return "time"
    if it >= max_iter:
        return "iterations"
    return ""


def jacobi(F, rho, E, area, tol=1e-4, max_iter=10000, time_limit=0.0, cancel=None, log_every=1):
    """Jacobi iteration (module doc).  F (P,P) float32/64."""
    t0 = time.perf_counter()
    rho = np.asarray(rho, np.float64)
    E = np.asarray(E, np.float64)
    B = E.copy()
    G = np.empty_like(B)
    log = []
    it = 0
    halt = ""
    stall = _Stall()
    while True:
        matvec(F, B, G)                 # float64 accumulation: no float32 floor
        Bn = E + rho * G
        res = _wsum(area, Bn - B) / max(_wsum(area, B), 1e-300)   # residual of the previous iterate
        B = Bn
        it += 1
        if not np.all(np.isfinite(B)):
            halt = "diverged"
            break
        if it % log_every == 0 or res < tol:
            log.append({"iteration": it, "residual": res, "unshot": None,
                        "time": time.perf_counter() - t0})
        halt = _residual_halt(res, tol, stall) or _halt(it, max_iter, t0, time_limit, cancel)
        if halt:
            break
    G = matvec(F, B)
    return Solution(B=B, G=G, E=E, rho=rho, log=log, halt=halt, iterations=it, method="jacobi",
                    residual=_residual(F, rho, E, B, area))


@nb.njit(cache=True)
def _gs_sweep(F, rho, E, B, omega):
    """One Gauss–Seidel / SOR sweep in place; returns Σ_i |ΔB_i| per channel sum."""
    P = F.shape[0]
    delta = 0.0
    for i in range(P):
        g0 = 0.0
        g1 = 0.0
        g2 = 0.0
        for j in range(P):
            f = F[i, j]
            if f != 0.0:
                g0 += f * B[j, 0]
                g1 += f * B[j, 1]
                g2 += f * B[j, 2]
        for c in range(3):
            g = g0 if c == 0 else (g1 if c == 1 else g2)
            new = E[i, c] + rho[i, c] * g
            upd = (1.0 - omega) * B[i, c] + omega * new
            delta += abs(upd - B[i, c])
            B[i, c] = upd
    return delta


def gauss_seidel(F, rho, E, area, omega=1.0, tol=1e-4, max_iter=10000, time_limit=0.0, cancel=None):
    """Gauss–Seidel (omega = 1) or SOR sweeps (module doc)."""
    t0 = time.perf_counter()
    rho = np.ascontiguousarray(rho, np.float64)
    E = np.ascontiguousarray(E, np.float64)
    B = E.copy()
    log = []
    it = 0
    halt = ""
    check = 1
    stall = _Stall()
    res = None
    while True:
        _gs_sweep(F, rho, E, B, float(omega))
        it += 1
        if not np.all(np.isfinite(B)):
            halt = "diverged"
            break
        if it % check == 0:
            res = _residual(F, rho, E, B, area)
            log.append({"iteration": it, "residual": res, "unshot": None,
                        "time": time.perf_counter() - t0})
            if res < tol:
                halt = "converged"
                break
            if res > 1e30:
                halt = "diverged"
                break
            if stall(res):
                halt = "stagnated"
                break
            # the residual costs a sweep's worth of work: check less often on slow systems
            check = 1 if it < 50 else 5
        halt = _halt(it, max_iter, t0, time_limit, cancel)
        if halt:
            break
    G = matvec(F, B)
    return Solution(B=B, G=G, E=E, rho=rho, log=log, halt=halt, iterations=it,
                    method="gauss_seidel" if omega == 1.0 else f"sor({omega:g})",
                    residual=_residual(F, rho, E, B, area))


# ------------------------------------------------------------ CG and direct
@nb.njit(cache=True)
def _aggregate(F, area, groups, S, mask, out):
    """out[c, s, t] = Σ_{i∈s, j∈t} A_i F_ij over unknowns (mask[i, c] and mask[j, c])."""
    P = F.shape[0]
    for i in range(P):
        s = groups[i]
        for j in range(P):
            f = np.float64(F[i, j])
            if f == 0.0:
                continue
            t = groups[j]
            for c in range(3):
                if mask[i, c] and mask[j, c]:
                    out[c, s, t] += area[i] * f


class _TwoLevel:
    """P⁻¹ r = D⁻¹ r + Z (Zᵀ M Z)⁻¹ Zᵀ r per channel (module doc, ``cg``)."""

    def __init__(self, F, area, w, U, groups):
        P = F.shape[0]
        fd = np.diagonal(F).astype(np.float64)
        self.D = np.where(U, w - area[:, None] * fd[:, None], 1.0)
        if groups is None:
            groups = np.zeros(P, np.int64)
        if len(groups) != P:
            raise ValueError(f"cg: groups has {len(groups)} entries for {P} patches")
        _, groups = np.unique(np.asarray(groups), return_inverse=True)
        S = int(groups.max()) + 1 if P else 1
        if S > 512:                          # too many aggregates for a dense coarse solve
            groups = np.zeros(P, np.int64)
            S = 1
        self.groups = groups.astype(np.int64)
        self.S = S
        self.U = U
        Gc = np.zeros((3, S, S))
        _aggregate(F, np.ascontiguousarray(area, np.float64), self.groups, S, U, Gc)
        self.inv = np.empty((3, S, S))
        for c in range(3):
            Mc = np.diag(np.bincount(self.groups, weights=np.where(U[:, c], w[:, c], 0.0),
                                     minlength=S)) - Gc[c]
            empty = np.bincount(self.groups, weights=U[:, c].astype(np.float64), minlength=S) == 0
            Mc[empty, empty] = 1.0
            try:
                self.inv[c] = np.linalg.inv(Mc)
            except np.linalg.LinAlgError:
                self.inv[c] = 0.0             # singular coarse system: Jacobi alone

    def coarse(self, R):
        Y = np.zeros_like(R)
        for c in range(3):
            rc = np.bincount(self.groups, weights=R[:, c] * self.U[:, c], minlength=self.S)
            Y[:, c] = (self.inv[c] @ rc)[self.groups] * self.U[:, c]
        return Y

    def __call__(self, R):
        return R / self.D + self.coarse(R)


def cg(F, rho, E, area, tol=1e-4, max_iter=None, time_limit=0.0, cancel=None, groups=None):
    """Preconditioned conjugate gradient on the symmetric form (module doc).

    F (P,P) with A_i F_ij = A_j F_ji (up to float32 rounding: CG tolerates
    that, and the stop tests the true residual of the stored system);
    groups (P,) int: aggregates of the coarse correction (smooth surfaces);
    tol: relative residual Σ A|E + ρFB − B| / Σ A|B|.  Three channels run
    together (one pass over F per iteration)."""
    t0 = time.perf_counter()
    P = F.shape[0]
    rho = np.ascontiguousarray(rho, np.float64)
    E = np.ascontiguousarray(E, np.float64)
    area = np.ascontiguousarray(area, np.float64)
    max_iter = max(100, 2 * P) if max_iter is None else int(max_iter)
    U = rho > 0.0
    w = np.where(U, area[:, None] / np.where(U, rho, 1.0), 0.0)     # A/ρ on unknowns
    Bk = np.where(U, 0.0, E)                                        # known: B = E
    a3 = area[:, None]
    b = np.where(U, w * E + a3 * matvec(F, Bk), 0.0)
    buf = np.empty((P, 3))

    def op(X):
        matvec(F, X, buf)
        return np.where(U, w * X - a3 * buf, 0.0)
    prec = _TwoLevel(F, area, w, U, groups)
    X = prec.coarse(b)                       # start from the coarse solution
    R = b - op(X)
    Z = prec(R)
    Pd = Z.copy()
    rz = np.sum(R * Z, axis=0)
    log = []
    it = 0
    halt = ""
    stall = _Stall()

    def rel(R, X):
        # the original system's residual E + ρFB − B = R / (A/ρ) on the unknowns
        r = np.where(U, R / np.where(U, w, 1.0), 0.0)
        return _wsum(area, r) / max(_wsum(area, X + Bk), 1e-300)
    res = rel(R, X)
    log.append({"iteration": 0, "residual": res, "unshot": None, "time": time.perf_counter() - t0})
    while True:
        halt = _residual_halt(res, tol, stall) or _halt(it, max_iter, t0, time_limit, cancel)
        if halt:
            break
        Q = op(Pd)
        pq = np.sum(Pd * Q, axis=0)
        alpha = np.where(pq > 0, rz / np.where(pq > 0, pq, 1.0), 0.0)
        X += alpha * Pd
        R -= alpha * Q
        it += 1
        if it % 50 == 0:
            R = b - op(X)                    # the recursive residual drifts: refresh it
        Z = prec(R)
        rzn = np.sum(R * Z, axis=0)
        beta = np.where(rz > 0, rzn / np.where(rz > 0, rz, 1.0), 0.0)
        rz = rzn
        Pd = Z + beta * Pd
        res = rel(R, X)
        log.append({"iteration": it, "residual": res, "unshot": None, "time": time.perf_counter() - t0})
    B = X + Bk
    G = matvec(F, B)
    true = _wsum(area, E + rho * G - B) / max(_wsum(area, B), 1e-300)
    return Solution(B=B, G=G, E=E, rho=rho, log=log, halt=halt, iterations=it, method="cg",
                    residual=true)


def direct(F, rho, E, area):
    """B from an LU factorisation in float64 of (I − ρ_c F) for each distinct
    reflectance channel c (module doc).  Raises ValueError where the system is
    singular (ρ = 1 in a closed scene)."""
    t0 = time.perf_counter()
    P = F.shape[0]
    rho = np.ascontiguousarray(rho, np.float64)
    E = np.ascontiguousarray(E, np.float64)
    B = np.empty_like(E)
    done = []
    for c in range(3):
        if c in done:
            continue
        same = [d for d in range(c, 3) if d not in done and np.array_equal(rho[:, d], rho[:, c])]
        M = F.astype(np.float64)
        M *= -rho[:, c:c + 1]
        M[np.diag_indices(P)] += 1.0
        try:
            B[:, same] = np.linalg.solve(M, E[:, same])
        except np.linalg.LinAlgError as exc:
            raise ValueError("radiosity system (I − ρF) is singular (ρ = 1 in a closed scene?): "
                             f"{exc}") from None
        del M
        done += same
    G = matvec(F, B)
    res = _wsum(area, E + rho * G - B) / max(_wsum(area, B), 1e-300)
    log = [{"iteration": 1, "residual": res, "unshot": None, "time": time.perf_counter() - t0}]
    return Solution(B=B, G=G, E=E, rho=rho, log=log, halt="converged" if np.isfinite(res) else "diverged",
                    iterations=1, method="direct", residual=res)


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _reflect(j, f, d0, d1, d2, rho, B, G, dB):
    """Patch j receives f·ΔB from a shooter: gathered G grows by it, radiosity
    B and unshot ΔB by the reflected part (Cohen et al. 1988), returned."""
    G[j, 0] += f * d0
    G[j, 1] += f * d1
    G[j, 2] += f * d2
    a0 = rho[j, 0] * f * d0
    a1 = rho[j, 1] * f * d1
    a2 = rho[j, 2] * f * d2
    B[j, 0] += a0
    B[j, 1] += a1
    B[j, 2] += a2
    dB[j, 0] += a0
    dB[j, 1] += a1
    dB[j, 2] += a2
    return a0, a1, a2


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _unshot_power(dB, area, j):
    """A_j |ΔB_j| summed over the channels."""
    return (abs(dB[j, 0]) + abs(dB[j, 1]) + abs(dB[j, 2])) * area[j]


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def _receive(j, f, d0, d1, d2, rho, area, B, G, dB, power):
    """_reflect, and patch j's unshot power updated; returns the reflected part."""
    a0, a1, a2 = _reflect(j, f, d0, d1, d2, rho, B, G, dB)
    power[j] = _unshot_power(dB, area, j)
    return a0, a1, a2


@nb.njit(cache=True)
def _shoot_matrix(F, rho, area, B, G, dB, power, nshots, tol_abs, deviation):
    """Up to ``nshots`` Southwell shots with the stored matrix (column i = F_ji).
    deviation: shoot ΔB_i − ΔB̄ (ΔB̄ the area mean, kept in float64 as the
    shots change it) and choose the shooter by A_i |ΔB_i − ΔB̄|: the uniform
    part is left to the ambient term (``progressive``, closed).  Returns shots
    taken."""
    P = F.shape[0]
    at = 0.0
    s0 = 0.0
    s1 = 0.0
    s2 = 0.0
    if deviation:
        for j in range(P):
            at += area[j]
            s0 += area[j] * dB[j, 0]
            s1 += area[j] * dB[j, 1]
            s2 += area[j] * dB[j, 2]
    for s in range(nshots):
        m0 = 0.0
        m1 = 0.0
        m2 = 0.0
        if deviation:
            m0 = s0 / at
            m1 = s1 / at
            m2 = s2 / at
        i = 0
        best = -1.0
        for j in range(P):
            pj = power[j]
            if deviation:
                pj = (abs(dB[j, 0] - m0) + abs(dB[j, 1] - m1) + abs(dB[j, 2] - m2)) * area[j]
            if pj > best:
                best = pj
                i = j
        if best <= tol_abs:
            return s
        d0, d1, d2 = dB[i, 0] - m0, dB[i, 1] - m1, dB[i, 2] - m2
        dB[i, 0] -= d0
        dB[i, 1] -= d1
        dB[i, 2] -= d2
        power[i] = _unshot_power(dB, area, i)
        s0 -= area[i] * d0
        s1 -= area[i] * d1
        s2 -= area[i] * d2
        for j in range(P):
            f = F[j, i]
            if f == 0.0:
                continue
            a0, a1, a2 = _receive(j, f, d0, d1, d2, rho, area, B, G, dB, power)
            s0 += area[j] * a0
            s1 += area[j] * a1
            s2 += area[j] * a2
    return nshots


@nb.njit(cache=True)
def _shoot_row(row, i, d0, d1, d2, rho, area, B, G, dB, power):
    """One shot of d from patch i given its form-factor row F_i·
    (F_ji = F_ij A_i / A_j); ΔB_i loses d."""
    dB[i, 0] -= d0
    dB[i, 1] -= d1
    dB[i, 2] -= d2
    power[i] = _unshot_power(dB, area, i)
    ai = area[i]
    for j in range(row.shape[0]):
        if row[j] == 0.0:
            continue
        f = row[j] * ai / area[j]
        _receive(j, f, d0, d1, d2, rho, area, B, G, dB, power)


def _area_mean(area, x):
    """(3,) area-weighted mean of the per-patch (P,3) values x."""
    return np.sum(area[:, None] * x, axis=0) / max(float(area.sum()), 1e-300)


def ambient_term(rho, area, dB):
    """Cohen et al. 1988's ambient radiosity (3,) for the unshot dB."""
    rbar = _area_mean(area, rho)
    mean = _area_mean(area, dB)
    if np.any((rbar >= 1.0) & (mean != 0.0)):
        raise ValueError("Cohen's ambient term 1/(1 − ρ̄) is unbounded: the mean reflectance is 1 "
                         "(a closed scene of albedo 1 has no finite radiosity)")
    return np.where(mean != 0.0, mean / np.where(rbar < 1.0, 1.0 - rbar, 1.0), 0.0)


def _uniform_part(rho, area, dB, norm):
    """Σ A |ΔB − ΔB̄| / norm, ΔB̄ the area mean: the unshot energy the ambient
    term does not carry exactly."""
    return _wsum(area, dB - _area_mean(area, dB)[None, :]) / norm


def progressive(rho, E, area, F=None, row=None, tol=1e-2, max_iter=None, time_limit=0.0,
                cancel=None, log_every=None, row_normalize=True, closed=False):
    """Progressive refinement, shooting (module doc).

    F: the stored (P,P) matrix, or row(i, out) -> out: a callable filling the
    (P,) row F_i· on the fly (O(P) memory).  ``row_normalize`` rescales an
    on-the-fly row whose sum exceeds 1.  tol: unshot energy fraction.

    closed: the rows are those of an enclosure (sum 1, reciprocal).  With one
    reflectance everywhere the constant vector is then an eigenvector of ρF
    (eigenvalue ρ) and the area-mean-zero vectors an invariant subspace, so the
    ambient term ρ ΔB̄ / (1 − ρ) carries the uniform part of the unshot
    radiosity exactly, however close ρ is to 1.  Each shot then sends only the
    deviation ΔB_i − ΔB̄ (Southwell on the mean-zero part; shooting any amount
    keeps B_true = B + ρF(I − ρF)⁻¹ ΔB, so this is exact), the shooter is the
    patch with the largest A_i |ΔB_i − ΔB̄|, and the stop tests
    Σ A |ΔB − ΔB̄| / Σ A |E| < tol: it decays at the rate of F's second
    eigenvalue, not of ρ.  (Shooting all of ΔB_i instead moves the uniform
    part from patch to patch and keeps re-creating a deviation, so the
    deviation decays only like ρ per sweep: ~ ln(1/tol) / (1 − ρ) sweeps.)
    Otherwise (open, or several reflectances) it tests the whole unshot
    energy, which takes ~ ln(1/tol) / (1 − ρ) sweeps of shots.
    """
    t0 = time.perf_counter()
    P = area.shape[0]
    rho = np.ascontiguousarray(rho, np.float64)
    E = np.ascontiguousarray(E, np.float64)
    area = np.ascontiguousarray(area, np.float64)
    max_iter = 50 * P if max_iter is None else int(max_iter)
    B = E.copy()
    dB = E.copy()
    G = np.zeros_like(E)
    power = np.abs(dB).sum(axis=1) * area
    norm = max(float(power.sum()), 1e-300)
    log = []
    shots = 0
    halt = ""
    buf = np.empty(P)
    log_every = log_every or max(1, min(1000, P // 10))
    ambient_exact = bool(closed) and P > 0 and float(np.ptp(rho, axis=0).max()) <= 1e-12
    while True:
        unshot = float(power.sum()) / norm
        if ambient_exact and unshot >= tol:
            unshot = _uniform_part(rho, area, dB, norm)
        if shots % log_every == 0 or unshot < tol:
            log.append({"iteration": shots, "residual": None, "unshot": unshot,
                        "time": time.perf_counter() - t0})
        if unshot < tol or not np.isfinite(unshot):
            halt = "converged" if unshot < tol else "diverged"
            break
        halt = _halt(shots, max_iter, t0, time_limit, cancel)
        if halt:
            break
        if F is not None:
            n = min(log_every - shots % log_every, max_iter - shots)
            # stop the batch when the unshot power reaches tol (absolute per patch bound)
            done = _shoot_matrix(F, rho, area, B, G, dB, power, n, 0.0, ambient_exact)
            shots += max(done, 1)
            if done == 0:
                halt = "converged"
                break
        else:
            if ambient_exact:
                m = _area_mean(area, dB)
                i = int(np.argmax(np.abs(dB - m[None, :]).sum(axis=1) * area))
                d = dB[i] - m
            else:
                i = int(np.argmax(power))
                d = dB[i].copy()
            row(i, buf)
            if row_normalize:
                s = buf.sum()
                if s > 1.0:
                    buf /= s
            _shoot_row(buf, i, d[0], d[1], d[2], rho, area, B, G, dB, power)
            shots += 1
    if log[-1]["iteration"] != shots:
        log.append({"iteration": shots, "residual": None, "unshot": float(power.sum()) / norm,
                    "time": time.perf_counter() - t0})
    return Solution(B=B, G=G, E=E, rho=rho, ambient=ambient_term(rho, area, dB), log=log,
                    halt=halt, iterations=shots, method="progressive", unshot=dB)


ROW_SLACK = 0.05     # substructured rows: quadrature scatter tolerated above 1


@nb.njit(cache=True)
def _gather_shooter(c, members, offsets, area, dB, carea):
    """ΔB̄_c (area mean of the members' unshot radiosity); zeroes the members' ΔB."""
    d0 = 0.0
    d1 = 0.0
    d2 = 0.0
    for q in range(offsets[c], offsets[c + 1]):
        e = members[q]
        a = area[e]
        d0 += a * dB[e, 0]
        d1 += a * dB[e, 1]
        d2 += a * dB[e, 2]
        dB[e, 0] = 0.0
        dB[e, 1] = 0.0
        dB[e, 2] = 0.0
    inv = 1.0 / carea[c]
    return d0 * inv, d1 * inv, d2 * inv


@nb.njit(cache=True)
def _shoot_coarse(row, d0, d1, d2, rho, area, parent, B, G, dB, cpower):
    """Every element j receives F_jc ΔB̄_c (row[j] = F_jc); the coarse unshot
    power of its parent grows by what it reflects.  Returns the power added."""
    added = 0.0
    for j in range(row.shape[0]):
        f = row[j]
        if f == 0.0:
            continue
        a0, a1, a2 = _reflect(j, f, d0, d1, d2, rho, B, G, dB)
        w = (abs(a0) + abs(a1) + abs(a2)) * area[j]
        cpower[parent[j]] += w
        added += w
    return added


def progressive_substructured(rho, E, area, parent, coarse_area, shoot, tol=1e-2, max_iter=None,
                              time_limit=0.0, cancel=None, log_every=None, row_normalize=True,
                              log_seconds=1.0):
    """Substructured progressive refinement (module doc).

    rho, E (P,3), area (P,): the elements; parent (P,) int: the coarse patch of
    each element; coarse_area (C,); shoot(c, out) fills out (P,) with the
    element-to-patch factors F_jc (0 for c's own elements).  row_normalize:
    True / "over" rescales a shot whose Σ_j A_j F_jc exceeds (1 + ROW_SLACK) A_c
    or whose reflected power Σ_j A_j ρ_j F_jc would exceed its own, "all"
    every shot to exactly A_c (closed enclosures), False / "none" none.  tol: unshot
    energy fraction Σ A |ΔB| / Σ A |E|.  The log gets a row every
    ``log_every`` shots and at least every ``log_seconds``."""
    t0 = time.perf_counter()
    P = area.shape[0]
    rho = np.ascontiguousarray(rho, np.float64)
    E = np.ascontiguousarray(E, np.float64)
    area = np.ascontiguousarray(area, np.float64)
    parent = np.ascontiguousarray(parent, np.int64)
    carea = np.ascontiguousarray(coarse_area, np.float64)
    C = carea.shape[0]
    members = np.argsort(parent, kind="stable").astype(np.int64)
    offsets = np.searchsorted(parent[members], np.arange(C + 1)).astype(np.int64)
    max_iter = 50 * C if max_iter is None else int(max_iter)
    B = E.copy()
    dB = E.copy()
    G = np.zeros_like(E)
    cpower = np.bincount(parent, weights=np.abs(dB).sum(axis=1) * area, minlength=C).astype(np.float64)
    norm = max(float(cpower.sum()), 1e-300)
    log = []
    shots = 0
    halt = ""
    buf = np.empty(P)
    log_every = log_every or max(1, min(1000, C // 10))
    t_log = t0
    total = float(cpower.sum())
    ar = area[:, None] * rho                      # (P,3) A_j ρ_j
    while True:
        now = time.perf_counter()
        unshot = total / norm
        if shots % log_every == 0 or now - t_log >= log_seconds or unshot < tol:
            log.append({"iteration": shots, "residual": None, "unshot": unshot, "time": now - t0})
            t_log = now
        if unshot < tol or not np.isfinite(unshot):
            halt = "converged" if unshot < tol else "diverged"
            break
        halt = _halt(shots, max_iter, t0, time_limit, cancel)
        if halt:
            break
        c = int(np.argmax(cpower))
        shoot(c, buf)
        if row_normalize:
            s = float(np.dot(buf, area)) / carea[c]
            if row_normalize == "all":
                if s > 0.0:
                    buf /= s
            elif s > 0.0:
                # the row is a quadrature of Σ_j A_j F_jc = A_c (reciprocity) that scatters
                # about ±2 % around it: rescaling every row above 1 would lose energy on
                # every bounce.  Rescale above 1 + ROW_SLACK, or where the shot would
                # reflect more power than it takes away (monotone unshot energy).
                sr = float(np.max(buf @ ar)) / carea[c]
                f = min(1.0, (1.0 + ROW_SLACK) / s, (1.0 - 1e-3) / sr if sr > 0 else 1.0)
                if f < 1.0:
                    buf *= f
        d0, d1, d2 = _gather_shooter(c, members, offsets, area, dB, carea)
        total -= cpower[c]
        cpower[c] = 0.0
        total += _shoot_coarse(buf, d0, d1, d2, rho, area, parent, B, G, dB, cpower)
        shots += 1
        if shots % log_every == 0:
            # the running sums drift by rounding over thousands of shots: refresh them
            cpower[:] = np.bincount(parent, weights=np.abs(dB).sum(axis=1) * area, minlength=C)
            total = float(cpower.sum())
    unshot = float(np.sum(np.abs(dB).sum(axis=1) * area)) / norm
    if log[-1]["iteration"] != shots:
        log.append({"iteration": shots, "residual": None, "unshot": unshot,
                    "time": time.perf_counter() - t0})
    return Solution(B=B, G=G, E=E, rho=rho, ambient=ambient_term(rho, area, dB), log=log,
                    halt=halt, iterations=shots, method="progressive_substructured", unshot=dB)
