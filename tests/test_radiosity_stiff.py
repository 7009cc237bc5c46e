"""Stiff radiosity (issue 17): in a closed scene of albedo ρ and emission Le
the radiance is Le / (1 − ρ) everywhere (the discretisation of a constant
field is exact), so the solved value is checked against it for ρ → 1 — not
sweep counts.  Also: the enclosure's rules (rows sum to 1, reciprocity), a
solver whose iterations do not grow like 1/(1 − ρ), stop rules that can be
met, and ρ = 1 refused as singular."""
import math

import numpy as np
import pytest

import engine
from engine import Camera, Lights, Materials, RenderSettings, Scene
from engine.demo import box, look_at, uv_sphere
from engine.radiosity import enclosure, solve_scene
from engine.radiosity import formfactors as ff
from engine.radiosity import solvers

RHOS = [0.5, 0.9, 0.99, 0.999, 0.9999]
LE = 0.1                                      # emitted radiance, W/(m² sr)


def _scene(parts, rho, le=LE, res=8, eye=(0, 0, 0), target=(0, 1, 0)):
    vs, ts, off = [], [], 0
    for v, t in parts:
        vs.append(np.asarray(v, np.float64))
        ts.append(np.asarray(t) + off)
        off += len(v)
    m = Materials.make(1, kd=[[rho] * 3], specular=[0.0], emission=[[le] * 3])
    cam = Camera(width=res, height=res, matrix=look_at(list(eye), list(target)), lens_mm=18, clip_start=1e-3)
    return Scene(vertices=np.concatenate(vs).astype(np.float32), triangles=np.concatenate(ts).astype(np.int32),
                 materials=m, lights=Lights.empty(), camera=cam)


def inward_box(lo, hi):
    v, t = box(lo, hi)
    return v, t[:, ::-1].copy()


def cube(rho, **kw):
    """A closed 2 m cube, normals in, camera inside (the issue's scene)."""
    return _scene([inward_box([-1, -1, -1], [1, 1, 1])], rho, **kw)


def room(rho, **kw):
    """A closed 4 x 3 x 2.5 m room with a table top and a cabinet floating in it
    (closed boxes, normals out): an enclosure with furniture."""
    return _scene([inward_box([-2, -1.5, 0], [2, 1.5, 2.5]),
                   box([-0.8, -0.5, 0.7], [0.6, 0.4, 0.78]),
                   box([1.0, 0.6, 0.2], [1.8, 1.3, 1.6])], rho, eye=(-1.5, -1.2, 1.8), target=(0.5, 0.5, 0.8))


def sphere(rho, segments, rings, **kw):
    v, t, _ = uv_sphere([0, 0, 0], 1.0, segments, rings)
    return _scene([(v, t[:, ::-1].copy())], rho, **kw)


def exact(rho, le=LE):
    """Le / (1 − ρ) for the float32 values the scene stores (ρ = 0.9999 is
    0.99989998 in float32: 1 − ρ differs by 1.7e-4 relative)."""
    return float(np.float32(le)) / (1.0 - float(np.float32(rho)))


# ----------------------------------------------------------- enclosures
def test_enclosure_proof():
    assert enclosure.prove_closed(*_arrays(cube(0.5)))[0]
    assert enclosure.prove_closed(*_arrays(room(0.5)))[0]
    v, t = box([-1, -1, -1], [1, 1, 1])
    assert not enclosure.prove_closed(v, t)[0]                 # outward: seen from outside
    assert not enclosure.prove_closed(v, t[:-2, ::-1])[0]      # a face missing: open
    vi, ti = inward_box([-1, -1, -1], [1, 1, 1])
    vo, to = box([2, 2, 2], [3, 3, 3])                         # furniture outside the room
    assert not enclosure.prove_closed(np.concatenate([vi, vo]), np.concatenate([ti, to + 8]))[0]


def _arrays(s):
    return s.vertices, s.triangles


def test_one_proof_per_scene_in_a_render_that_asks_twice(monkeypatch):
    # AUTO → HYBRID on a stiff closed cube asks in the bounce-limit check and in the
    # solve; the proof is remembered by the arrays' content, so a changed scene is
    # proved anew
    calls = []
    real = enclosure._prove_closed
    monkeypatch.setattr(enclosure, "_prove_closed", lambda v, t: calls.append(1) or real(v, t))
    monkeypatch.setattr(enclosure, "_PROOFS", {})
    s = cube(0.999)
    out = engine.render(s, RenderSettings(mode="AUTO", samples=1, max_depth=8,
                                          options={"patch_size": 1.0, "cache": False}))
    assert out.stats["auto"]["mode"] == "HYBRID" and "bounce_limit_bias" in out.stats
    assert out.stats["radiosity"]["closed"] and len(calls) == 1
    assert enclosure.prove_closed(s.vertices, s.triangles)[0] and len(calls) == 1
    assert not enclosure.prove_closed(s.vertices, s.triangles[:-2])[0] and len(calls) == 2   # a face off


@pytest.fixture(scope="module")
def cube_solution():
    return solve_scene(cube(0.9), options={"patch_size": 0.25, "cache": False})


def test_closed_cube_rows_sum_to_one_with_reciprocity(cube_solution):
    st = cube_solution.stats
    assert st["closed"] and st["normalize"] == "all"
    # the estimator alone: the factor from a point integrates over the receiver
    # exactly, so rows scatter by sampling but lose no energy on average
    assert abs(st["row_sum_raw"]["mean"] - 1.0) < 2e-3
    assert st["row_sum_raw"]["min"] > 0.9 and st["row_sum_raw"]["max"] < 1.1
    # balanced: unit rows and A_i F_ij = A_j F_ji at once
    assert abs(st["row_sum"]["min"] - 1.0) < 1e-6 and abs(st["row_sum"]["max"] - 1.0) < 1e-6
    assert st["reciprocity"]["max"] < 1e-5


def test_balance_rows_keeps_reciprocity_on_unequal_areas():
    rng = np.random.default_rng(1)
    P = 40
    area = rng.uniform(0.8, 1.25, P)
    G = rng.uniform(0, 1, (P, P))
    G = G + G.T
    np.fill_diagonal(G, 0)
    G /= np.mean(G.sum(axis=1) / area)               # symmetric A_i F_ij, rows about 0.75 .. 1.3
    F = (G / area[:, None]).astype(np.float32)
    n, _, before = ff.balance_rows(F)
    assert n == P and before > 0.1
    assert np.allclose(F.sum(axis=1, dtype=np.float64), 1.0, atol=1e-12)
    assert ff.reciprocity_stats(F, area)["max"] < 1e-6
    H = (G / area[:, None]).astype(np.float32)
    assert ff.normalize_rows(H, "over") > 0
    assert H.sum(axis=1, dtype=np.float64).max() <= 1.0 + 1e-6
    assert ff.reciprocity_stats(H, area)["max"] < 1e-6


# ------------------------------------------------- values against E/(1−ρ)
@pytest.mark.parametrize("solver", ["auto", "direct", "cg", "progressive"])
@pytest.mark.parametrize("rho", RHOS)
def test_closed_cube_radiosity_is_le_over_one_minus_rho(rho, solver):
    sol = solve_scene(cube(rho), options={"patch_size": 0.5, "cache": False, "solver": solver})
    L = sol.display_B()[:, 0] / math.pi
    assert np.all(np.isfinite(L))
    assert np.max(np.abs(L / exact(rho) - 1)) < 5e-3, (L.min(), L.max(), exact(rho))
    st = sol.stats
    assert st["halt"] == "converged" and st["error_bound"] is not None and st["error_bound"] < 5e-3


@pytest.mark.parametrize("rho", [0.5, 0.99, pytest.param(0.9999, marks=pytest.mark.slow)])
def test_gauss_seidel_and_jacobi_reach_a_tolerance_above_float32s_floor(rho):
    # the float64 residual reaches tol·(1 − ρ) = 1e-8 at ρ = 0.9999; 48 patches keep it cheap
    for solver in ("gauss_seidel", "jacobi"):
        sol = solve_scene(cube(rho), options={"patch_size": 1.0, "cache": False, "solver": solver})
        L = sol.display_B()[:, 0] / math.pi
        assert sol.stats["halt"] == "converged", (solver, sol.stats["halt"])
        err = np.max(np.abs(L / exact(rho) - 1))
        # the bound holds, and the stop (relative residual 1e-4 · (1 − ρ)) bounds the error
        assert err <= sol.stats["error_bound"] < 1e-3


@pytest.mark.parametrize("mode", ["RADIOSITY", "HYBRID"])
@pytest.mark.parametrize("rho", [0.9, 0.999, 0.9999])
def test_render_of_the_closed_cube_shows_le_over_one_minus_rho(mode, rho):
    out = engine.render(cube(rho), RenderSettings(mode=mode, samples=2, filter="GAUSSIAN", filter_width=0.01,
                                                  options={"patch_size": 0.5, "cache": False}))
    img = out.image[..., :3]
    assert np.all(np.isfinite(img))
    assert np.max(np.abs(img / exact(rho) - 1)) < 5e-3, (img.min(), img.max(), exact(rho))
    rad = out.stats["radiosity"]
    assert rad["solver"] == "direct" and abs(rad["row_sum"]["min"] - 1) < 2e-3


@pytest.mark.parametrize("rho", RHOS)
def test_closed_room_with_furniture(rho):
    s = room(rho)
    for solver in ("direct", "cg"):
        sol = solve_scene(s, options={"patch_size": 0.35, "cache": False, "solver": solver})
        st = sol.stats
        assert st["closed"], st["closed_why"]
        L = sol.display_B()[:, 0] / math.pi
        assert np.max(np.abs(L / exact(rho) - 1)) < 5e-3, (solver, L.min(), L.max())
        assert abs(st["row_sum"]["min"] - 1) < 2e-3 and abs(st["row_sum"]["max"] - 1) < 2e-3
        assert st["reciprocity"]["max"] < 5e-3


def lamp_room(rho):
    """The room lit by a point lamp under the ceiling, no emission: a
    non-uniform field, so CG has more than the coarse space to find."""
    s = room(rho, le=0.0)
    lm = np.eye(4)
    lm[:3, 3] = (0, 0, 2.4)
    s.lights = Lights.make(["POINT"], power=[100.0], matrix=[lm])
    return s


def test_cg_iterations_do_not_grow_like_one_over_one_minus_rho():
    its = {}
    for rho in (0.5, 0.9999):
        sol = solve_scene(lamp_room(rho), options={"patch_size": 0.35, "cache": False, "solver": "cg"})
        its[rho] = sol.stats["iterations"]
        assert sol.stats["halt"] == "converged"
    # Jacobi / Gauss–Seidel would need ~ 5000 times more sweeps at 0.9999 than at 0.5
    assert its[0.9999] <= 2 * its[0.5] + 10, its


def test_cg_on_a_nonuniform_stiff_system_matches_direct():
    s = lamp_room(0.999)
    a = solve_scene(s, options={"patch_size": 0.35, "cache": False, "solver": "direct"})
    b = solve_scene(s, options={"patch_size": 0.35, "cache": False, "solver": "cg", "tol": 1e-6})
    assert b.stats["halt"] == "converged"
    assert np.max(np.abs(b.B / a.B - 1)) < 1e-4
    assert b.stats["iterations"] < 100


# ------------------------------------------------------- stops and ρ = 1
def test_stagnation_ends_the_solve_with_a_reason_not_the_cap():
    # CG's residual floors at float64's rounding, 1e-30 is unreachable.  (Jacobi and
    # Gauss–Seidel reach an exact fixed point of their own arithmetic: residual 0.)
    s = lamp_room(0.99)
    sol = solve_scene(s, options={"patch_size": 0.5, "cache": False, "solver": "cg",
                                  "tol": 1e-30, "max_iter": 10 ** 6})
    st = sol.stats
    assert st["halt"] == "stagnated" and st["iterations"] < 1000
    assert any("stagnated" in w for w in st["warnings"])
    assert st["error_bound"] < 1e-9


@pytest.mark.parametrize("mode", ["RADIOSITY", "HYBRID"])
def test_albedo_one_in_a_closed_scene_is_refused_as_singular(mode):
    with pytest.raises(ValueError, match="singular"):
        engine.render(cube(1.0), RenderSettings(mode=mode, samples=1, options={"patch_size": 1.0, "cache": False}))


def test_direct_solve_of_a_singular_system_raises():
    F = np.array([[0.0, 1.0], [1.0, 0.0]], np.float32)
    with pytest.raises(ValueError, match="singular"):
        solvers.direct(F, np.ones((2, 3)), np.ones((2, 3)), np.ones(2))


# --------------------------------------------------------------- heavy
@pytest.mark.slow
@pytest.mark.parametrize("rho", RHOS)
def test_sphere_of_5000_patches(rho):
    s = sphere(rho, 72, 36)                   # 2 · 72 · 35 = 5040 triangles, one patch each
    sol = solve_scene(s, options={"patch_size": 0.2, "cache": False})
    st = sol.stats
    assert st["closed"] and 4500 <= st["patches"] <= 6000, st["patches"]
    L = sol.display_B()[:, 0] / math.pi
    assert np.max(np.abs(L / exact(rho) - 1)) < 5e-3
    assert abs(st["row_sum"]["min"] - 1) < 2e-3 and st["reciprocity"]["max"] < 5e-3
    assert abs(st["row_sum_raw"]["mean"] - 1) < 2e-3


@pytest.mark.slow
@pytest.mark.parametrize("solver", ["cg", "direct"])
def test_1200_patch_cube_at_0999_in_well_under_a_second(solver):
    s = cube(0.999)
    solve_scene(s, options={"patch_size": 1.0, "cache": False, "solver": solver})     # JIT warm
    sol = solve_scene(s, options={"patch_size": 0.2, "cache": False, "solver": solver})
    assert sol.stats["patches"] == 1200
    assert sol.stats["timings"]["solve"] < 1.0
    L = sol.display_B()[:, 0] / math.pi
    assert np.max(np.abs(L / exact(0.999) - 1)) < 5e-3


# ----------------------------------------------------------- PATH at rho -> 1
def _pixel_mean_and_error(img):
    """Mean radiance and its standard error over pixels (each an independent estimate)."""
    px = img[..., :3].mean(axis=2).reshape(-1)
    return float(px.mean()), float(px.std(ddof=1) / math.sqrt(px.size))


def test_path_with_the_bounce_limit_warns_and_shows_the_truncated_series():
    """max_depth d: the emission seen plus direct light at d + 1 vertices is
    Le (1 − ρ^(d+2)) / (1 − ρ) — at ρ = 0.999 and d = 8 under 1 % of Le / (1 − ρ),
    so the render warns, naming the bias ρ^(d+2)."""
    rho, d = 0.999, 8
    out = engine.render(cube(rho), RenderSettings(mode="PATH", samples=16, max_depth=d, seed=5))
    r = float(np.float32(rho))
    want = exact(rho) * (1 - r ** (d + 2))
    mean, se = _pixel_mean_and_error(out.image)
    assert abs(mean - want) < 4 * se + 1e-6 * want, (mean, se, want)
    assert out.stats["bounce_limit_bias"] == pytest.approx(r ** (d + 2), rel=1e-6)
    assert any("bounce limit 8" in w and "RADIOSITY solves it exactly" in w for w in out.stats["warnings"])


def test_path_without_a_bounce_limit_converges_to_le_over_one_minus_rho():
    """Russian roulette alone (max_depth far above the mean path length 1/(1 − ρ)
    = 1000): the estimate is unbiased for Le / (1 − ρ), and nothing warns."""
    rho = 0.999
    out = engine.render(cube(rho), RenderSettings(mode="PATH", samples=32, max_depth=1_000_000, seed=7))
    mean, se = _pixel_mean_and_error(out.image)
    assert se < 0.05 * exact(rho)                     # a test that can tell 5 % apart
    assert abs(mean - exact(rho)) < 4 * se, (mean, se, exact(rho))
    assert "bounce_limit_bias" not in out.stats
    assert np.all(np.isfinite(out.image))


def test_path_at_albedo_one_warns_that_the_image_grows_with_the_bounce_limit():
    """ρ = 1 in a closed scene: no finite answer; PATH shows Le (d + 2) (every vertex
    emits, nothing is absorbed) and says so."""
    out = engine.render(cube(1.0), RenderSettings(mode="PATH", samples=4, max_depth=8, seed=2))
    mean, se = _pixel_mean_and_error(out.image)
    assert abs(mean - LE * 10) < 4 * se + 1e-6, (mean, se)
    assert out.stats["bounce_limit_bias"] == 1.0
    assert any("albedo 1 in a closed scene" in w for w in out.stats["warnings"])


@pytest.mark.parametrize("rho", [0.9, 0.99, 0.999, 0.9999])
def test_progressive_refinement_stops_on_its_rule_at_rho_near_one(rho):
    # the lamp-lit room: one reflectance, a non-uniform field.  The ambient term
    # carries the uniform part of the unshot radiosity exactly, shots send only the
    # deviation from it, so the stop (deviation energy < tol) is met in a few sweeps
    # of shots at any ρ — not at the shot cap — and bounds the area-weighted
    # relative error by ρ · tol (‖ρF‖ = ρ in the area-weighted 1-norm, module doc).
    s = lamp_room(rho)
    ref = solve_scene(s, options={"patch_size": 0.35, "cache": False, "solver": "direct"}).display_B()
    P = ref.shape[0]
    for tol in (1e-2, 1e-3):
        sol = solve_scene(s, options={"patch_size": 0.35, "cache": False, "solver": "progressive", "tol": tol})
        st = sol.stats
        assert st["halt"] == "converged" and st["iterations"] < 10 * P, (st["halt"], st["iterations"], P)
        D = sol.display_B()
        area = sol.patches.area[:, None]
        l1 = np.sum(area * np.abs(D - ref), axis=0) / np.sum(area * np.abs(ref), axis=0)
        assert np.all(l1 <= rho * tol), (tol, l1)
    assert np.max(np.abs(D / ref - 1)) < 5e-3      # tol 1e-3: every patch within 0.5 %
