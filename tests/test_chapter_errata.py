"""Where the slides are wrong, the engine is right — each erratum of
docs/chapter.md pinned by a test of the code that does it right."""
import math

import numpy as np
import pytest

from engine.demo import quad


def test_blinn_uses_n_dot_h_not_h_dot_v():
    """Slide: (H·V)^n.  Blinn 1977 and engine/materials/models.py: (N·H)^n."""
    from engine.materials.models import BLINN_PHONG, classic_factors
    n = 30.0
    rng = np.random.default_rng(0)
    for _ in range(50):
        L, V = rng.normal(size=(2, 3))
        L[2], V[2] = abs(L[2]) + 0.1, abs(V[2]) + 0.1
        L, V = L / np.linalg.norm(L), V / np.linalg.norm(V)
        H = (L + V) / np.linalg.norm(L + V)
        spec = classic_factors(BLINN_PHONG, n, *L, 0.0, 0.0, 1.0, *V)[1]
        assert spec == pytest.approx(max(H[2], 0) ** n, rel=1e-9, abs=1e-300)
    # (H·V)^n would not peak at the mirror direction: at the mirror direction N·H = 1
    L = np.array([-math.sin(0.6), 0, math.cos(0.6)])
    V = np.array([math.sin(0.6), 0, math.cos(0.6)])
    H = (L + V) / np.linalg.norm(L + V)
    assert classic_factors(BLINN_PHONG, n, *L, 0.0, 0.0, 1.0, *V)[1] == pytest.approx(1.0)
    assert float(H @ V) ** n < 0.01


def _two_squares(a_i, a_j, h):
    """Two parallel coaxial squares facing each other at distance h: i of side a_i
    at z = 0 (normal +z), j of side a_j at z = h (normal −z)."""
    from engine.scene import Camera, Lights, Materials, Scene
    si, sj = a_i / 2, a_j / 2
    vi, ti = quad([-si, -si, 0], [si, -si, 0], [si, si, 0], [-si, si, 0])
    vj, tj = quad([-sj, -sj, h], [-sj, sj, h], [sj, sj, h], [sj, -sj, h])
    return Scene(vertices=np.concatenate([vi, vj]), triangles=np.concatenate([ti, tj + 4]),
                 materials=Materials.make(1), lights=Lights.empty(), camera=Camera(width=4, height=4))


def _between(p, F, a, b):
    return float((p.area[a, None] * F[np.ix_(a, b)]).sum() / p.area[a].sum())


@pytest.fixture(scope="module")
def squares():
    from engine.accel import build_bvh
    from engine.radiosity import formfactors as ff
    from engine.radiosity.patches import make_patches
    s = _two_squares(0.1, 0.4, 3.0)
    p = make_patches(s, 1.0)                  # one patch per triangle
    F = ff.raycast_matrix(build_bvh(s.vertices, s.triangles), p, ff.sample_points(p, 16))
    i = np.flatnonzero(p.normal[:, 2] > 0)
    j = np.flatnonzero(p.normal[:, 2] < 0)
    return p, F, i, j


def test_small_patch_form_factor_multiplies_by_a_j(squares):
    """Slide: F_ij ≈ cosθi cosθj A_i / (π r²).  By its own definition (the integral
    over A_j of cosθi cosθj / (π r²)) it is A_j: the fraction i sends to j grows
    with the RECEIVER's area."""
    p, F, i, j = squares
    A_i, A_j, r = 0.1 ** 2, 0.4 ** 2, 3.0
    F_ij = _between(p, F, i, j)
    assert F_ij == pytest.approx(A_j / (math.pi * r * r), rel=0.02)      # both cosines ≈ 1
    assert F_ij != pytest.approx(A_i / (math.pi * r * r), rel=0.5)


def test_f_ij_is_what_leaves_i_and_reaches_j_and_reciprocity(squares):
    """F_ij = the fraction of the power leaving i that arrives at j (engine/radiosity/
    formfactors.py; F[i, j]); the reverse direction is F_ji = A_i F_ij / A_j."""
    p, F, i, j = squares
    F_ij, F_ji = _between(p, F, i, j), _between(p, F, j, i)
    assert F_ji == pytest.approx(F_ij * p.area[i].sum() / p.area[j].sum(), rel=1e-5)
    assert F_ij > 10 * F_ji          # the small patch sends more of its power to the big one


def test_radiosity_is_exitance_and_g_is_irradiance():
    """Slides call radiosity "Bestrahlungsstärke" (irradiance, arriving).  B is the
    radiant exitance (leaving: emitted + reflected); the irradiance is G = F B, and
    B = E + ρ G (engine/radiosity/solvers.py)."""
    from engine.radiosity import solvers
    rng = np.random.default_rng(1)
    P = 12
    F = rng.uniform(size=(P, P))
    np.fill_diagonal(F, 0)
    F /= F.sum(1, keepdims=True) * 1.05
    rho = np.full((P, 3), 0.6)
    E = np.zeros((P, 3)); E[0] = 5.0
    sol = solvers.direct(F, rho, E, np.ones(P))
    np.testing.assert_allclose(sol.G, F @ sol.B, rtol=1e-10)
    np.testing.assert_allclose(sol.B, E + rho * sol.G, rtol=1e-10)
    assert sol.G[0, 0] < sol.B[0, 0]          # the lamp leaves more than it receives


def test_progressive_refinement_shoots():
    """Slides list progressive refinement under gathering.  It shoots (Cohen et al.
    1988): one step takes the patch with the most unshot power and updates EVERY
    receiver, ΔB_j += ρ_j F_ji ΔB_i = ρ_j F_ij (A_i / A_j) ΔB_i; a gathering step
    (Gauss–Seidel) updates one patch from all the others."""
    from engine.radiosity import solvers
    rng = np.random.default_rng(2)
    P = 10
    area = rng.uniform(0.5, 2.0, P)
    G = rng.uniform(size=(P, P)); G = G + G.T; np.fill_diagonal(G, 0)      # A_i F_ij symmetric
    F = G / area[:, None]
    F /= F.sum(1).max() * 1.1
    rho = np.full((P, 3), 0.5)
    E = np.zeros((P, 3)); E[3] = 4.0
    sol = solvers.progressive(rho, E, area, F=F, tol=1e-12, max_iter=1, log_every=1)
    assert sol.iterations == 1
    changed = np.flatnonzero(np.abs(sol.B - E).max(1) > 0)
    assert len(changed) == P - 1 and 3 not in changed                 # every receiver, not the shooter
    want = rho[:, 0] * F[3, :] * area[3] / area * 4.0
    np.testing.assert_allclose((sol.B - E)[:, 0], np.where(np.arange(P) == 3, 0.0, want), rtol=1e-10)
    assert np.all(sol.unshot[3] == 0)                                 # the shooter's power is gone
