"""Radiosity: form factors against closed forms, reciprocity, enclosures,
the furnace, units against an analytic lamp, display, cache, memory fallback."""
import math

import numpy as np
import pytest

from engine.accel import build_bvh
from engine.demo import quad
from engine.radiosity import bake_vertex_colors, cache, solve_scene
from engine.radiosity import formfactors as ff
from engine.radiosity import solvers
from engine.radiosity.emission import direct_irradiance
from engine.radiosity.patches import make_patches
from engine.render import RenderSettings
from engine.scene import AREA_SQUARE, Camera, Lights, Materials, Scene
import engine


def _scene(parts, materials=None, lights=None, camera=None):
    vs, ts, off = [], [], 0
    for v, t in parts:
        vs.append(np.asarray(v, np.float64))
        ts.append(np.asarray(t) + off)
        off += len(v)
    return Scene(vertices=np.concatenate(vs), triangles=np.concatenate(ts),
                 materials=materials or Materials.make(1), lights=lights or Lights.empty(),
                 camera=camera or Camera(width=8, height=8))


def _between(p, F, a, b):
    """Whole-surface form factor F_ab = Σ_i∈a Σ_j∈b A_i F_ij / A_a."""
    return float((p.area[a, None] * F[np.ix_(a, b)]).sum() / p.area[a].sum())


def _both(s, size, k=16, res=256):
    p = make_patches(s, size)
    bvh = build_bvh(s.vertices, s.triangles)
    F_rc = ff.raycast_matrix(bvh, p, ff.sample_points(p, k))
    F_hc = ff.hemicube_matrix(p, res)
    return p, F_rc, F_hc


# ----------------------------------------------------------- closed forms
def parallel_rectangles(X, Y):
    """Coaxial parallel rectangles a x b at distance c, X = a/c, Y = b/c (Howell C-11)."""
    x, y = math.sqrt(1 + X * X), math.sqrt(1 + Y * Y)
    return 2 / (math.pi * X * Y) * (math.log(x * x * y * y / (x * x + y * y - 1)) / 2
                                    + X * y * math.atan(X / y) + Y * x * math.atan(Y / x)
                                    - X * math.atan(X) - Y * math.atan(Y))


def perpendicular_rectangles(W, H):
    """Rectangles sharing an edge of length l at 90°, W = w/l (emitter), H = h/l (Howell C-14)."""
    a = (1 + W * W) * (1 + H * H) / (1 + W * W + H * H)
    b = (W * W * (1 + W * W + H * H) / ((1 + W * W) * (W * W + H * H))) ** (W * W)
    c = (H * H * (1 + H * H + W * W) / ((1 + H * H) * (H * H + W * W))) ** (H * H)
    s = math.sqrt(H * H + W * W)
    return (W * math.atan(1 / W) + H * math.atan(1 / H) - s * math.atan(1 / s)
            + 0.25 * math.log(a * b * c)) / (math.pi * W)


def coaxial_disks(r1, r2, h):
    """Disk r1 to a parallel coaxial disk r2 at distance h (Howell C-41)."""
    R1, R2 = r1 / h, r2 / h
    X = 1 + (1 + R2 * R2) / (R1 * R1)
    return 0.5 * (X - math.sqrt(X * X - 4 * (R2 / R1) ** 2))


def test_parallel_squares_match_closed_form():
    s = _scene([quad([0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]),
                quad([0, 0, 1], [0, 1, 1], [1, 1, 1], [1, 0, 1])])
    p, F_rc, F_hc = _both(s, 0.1)
    lo = np.flatnonzero(p.centroid[:, 2] < 0.5)
    hi = np.flatnonzero(p.centroid[:, 2] > 0.5)
    exact = parallel_rectangles(1.0, 1.0)            # 0.19982
    assert _between(p, F_rc, lo, hi) == pytest.approx(exact, rel=0.01)
    assert _between(p, F_hc, lo, hi) == pytest.approx(exact, rel=0.01)


def test_perpendicular_plates_sharing_an_edge():
    # floor 1 x 1 (z = 0) and a wall 1 x 1 (x = 0), the edge along y
    s = _scene([quad([0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]),
                quad([0, 0, 0], [0, 1, 0], [0, 1, 1], [0, 0, 1])])
    p, F_rc, F_hc = _both(s, 0.05)
    floor = np.flatnonzero(np.abs(p.normal[:, 2]) > 0.9)
    wall = np.flatnonzero(np.abs(p.normal[:, 0]) > 0.9)
    exact = perpendicular_rectangles(1.0, 1.0)        # 0.20004
    assert _between(p, F_rc, floor, wall) == pytest.approx(exact, rel=0.01)
    assert _between(p, F_hc, floor, wall) == pytest.approx(exact, rel=0.01)


def _disk(center, r, up, n=96):
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    ring = np.stack([r * np.cos(a), r * np.sin(a), np.zeros(n)], 1) + center
    v = np.concatenate([[center], ring])
    t = np.array([[0, 1 + i, 1 + (i + 1) % n] for i in range(n)])
    if not up:
        t = t[:, [0, 2, 1]]
    return v, t


def test_coaxial_disks_match_closed_form():
    r1, r2, h = 0.5, 0.8, 1.0
    n = 96
    s = _scene([_disk(np.zeros(3), r1, True, n), _disk(np.array([0, 0, h]), r2, False, n)])
    p, F_rc, F_hc = _both(s, 0.1)
    lo = np.flatnonzero(p.centroid[:, 2] < 0.5)
    hi = np.flatnonzero(p.centroid[:, 2] > 0.5)
    # the n-gons' inscribed radii shrink the disks slightly: use the equal-area radii
    k = math.sqrt(n * math.sin(2 * math.pi / n) / (2 * math.pi))
    exact = coaxial_disks(r1 * k, r2 * k, h)
    assert _between(p, F_rc, lo, hi) == pytest.approx(exact, rel=0.01)
    assert _between(p, F_hc, lo, hi) == pytest.approx(exact, rel=0.01)


# ------------------------------------------------------------- enclosures
def inside_cube(size=1.0):
    """The six faces of a cube, normals pointing in."""
    a = size
    # listed with outward winding; flipped below so that the normals point in
    faces = [quad([0, 0, 0], [0, a, 0], [a, a, 0], [a, 0, 0]),    # floor
             quad([0, 0, a], [a, 0, a], [a, a, a], [0, a, a]),
             quad([0, 0, 0], [a, 0, 0], [a, 0, a], [0, 0, a]),
             quad([0, a, 0], [0, a, a], [a, a, a], [a, a, 0]),
             quad([0, 0, 0], [0, 0, a], [0, a, a], [0, a, 0]),
             quad([a, 0, 0], [a, a, 0], [a, a, a], [a, 0, a])]
    return [(v, t[:, [0, 2, 1]]) for v, t in faces]


def test_closed_cube_rows_sum_to_one_and_reciprocity():
    s = _scene(inside_cube())
    p, F_rc, F_hc = _both(s, 0.2, k=16, res=128)
    for F in (F_rc, F_hc):
        rs = F.sum(axis=1)
        assert np.mean(np.abs(rs - 1)) < 0.01
        assert np.max(np.abs(rs - 1)) < 0.06
    assert ff.reciprocity_error(F_rc, p.area) < 1e-5        # exact by construction
    assert ff.reciprocity_error(F_hc, p.area) > 1e-3        # the hemicube is not reciprocal ...
    ff.symmetrize(F_hc, p.area)
    assert ff.reciprocity_error(F_hc, p.area) < 1e-5        # ... until symmetrised
    # opposite faces of a cube: the parallel-squares closed form
    floor = np.flatnonzero(p.normal[:, 2] > 0.9)
    ceil = np.flatnonzero(p.normal[:, 2] < -0.9)
    assert _between(p, F_rc, floor, ceil) == pytest.approx(parallel_rectangles(1, 1), rel=0.01)


def test_normalize_rows_keeps_sums_at_most_one():
    F = np.array([[0.0, 0.7, 0.54], [0.3, 0.0, 0.2], [0.5, 0.5, 0.0]], np.float32)
    assert ff.normalize_rows(F.copy(), "over") == 1
    G = F.copy()
    ff.normalize_rows(G, "over")
    assert G.sum(axis=1).max() <= 1.0 + 1e-6 and G[1, 1] == 0 and G[1, 2] == pytest.approx(0.2)


@pytest.fixture(scope="module")
def furnace_F():
    s = _scene(inside_cube())
    p = make_patches(s, 0.34)
    F = ff.raycast_matrix(build_bvh(s.vertices, s.triangles), p, ff.sample_points(p, 4))
    ff.normalize_rows(F, "all")                # closed enclosure: every row sums to 1
    return p, F.astype(np.float64)


@pytest.mark.parametrize("rho", [0.5, 0.9, 0.99, 0.999])
def test_furnace_gives_E_over_one_minus_rho(furnace_F, rho, record_property):
    p, F = furnace_F
    P = p.count
    E = np.ones((P, 3))
    R = np.full((P, 3), rho)
    exact = 1.0 / (1.0 - rho)
    tol = 1e-7
    # relative residual of Jacobi on a uniform furnace: B_k = E Σ_{m<=k} ρ^m, so
    # |B_{k+1} − B_k| / |B_k| ≈ ρ^{k+1} (1 − ρ): the count is ln(tol / (1 − ρ)) / ln ρ
    theory = math.log(tol / (1 - rho)) / math.log(rho)
    counts = {}
    for name, sol in (("jacobi", solvers.jacobi(F, R, E, p.area, tol=tol, max_iter=100000)),
                      ("gauss_seidel", solvers.gauss_seidel(F, R, E, p.area, tol=tol, max_iter=100000)),
                      ("sor1.3", solvers.gauss_seidel(F, R, E, p.area, omega=1.3, tol=tol, max_iter=100000))):
        assert sol.halt == "converged", name
        assert np.all(np.isfinite(sol.B))
        assert np.allclose(sol.B, exact, rtol=1e-4), (name, sol.B.min(), sol.B.max(), exact)
        counts[name] = sol.iterations
    print(f"furnace rho={rho}: {counts}, theory {theory:.0f}, 1/(1-rho)={1 / (1 - rho):.0f}")
    assert abs(counts["jacobi"] - theory) <= 2 + 0.01 * theory
    assert counts["gauss_seidel"] <= counts["jacobi"]
    # progressive + Cohen's ambient term: with 5 % of the energy unshot the display
    # is within 2 % (without the ambient term it would be short by up to 5 % · ρ/(1-ρ))
    pr = solvers.progressive(R, E, p.area, F=F, tol=0.05, max_iter=10000 * P)
    shown = pr.B + R * pr.ambient
    assert pr.halt == "converged"
    assert np.all(np.isfinite(shown)) and np.allclose(shown, exact, rtol=0.02)
    assert np.abs(shown - exact).max() <= np.abs(pr.B - exact).max()
    record_property("iterations", dict(counts, theory_1_over_1_minus_rho=1 / (1 - rho),
                                       theory_sweeps=theory, progressive_shots=pr.iterations))


def test_unnormalised_point_sampling_can_exceed_one_and_normalising_fixes_jacobi():
    # bare point-to-point kernel without the disk term on touching patches
    s = _scene(inside_cube())
    p = make_patches(s, 0.34)
    c = p.centroid
    d = c[None, :, :] - c[:, None, :]
    r2 = np.sum(d * d, -1) + np.eye(p.count)
    ci = np.clip(np.sum(p.normal[:, None, :] * d, -1), 0, None)
    cj = np.clip(-np.sum(p.normal[None, :, :] * d, -1), 0, None)
    F = (ci * cj / r2 ** 2 / math.pi * p.area[None, :]).astype(np.float32)
    np.fill_diagonal(F, 0)
    assert F.sum(axis=1).max() > 1.05
    ff.normalize_rows(F, "over")
    E = np.ones((p.count, 3))
    sol = solvers.jacobi(F, np.full((p.count, 3), 0.95), E, p.area, tol=1e-6, max_iter=5000)
    assert sol.halt == "converged" and np.all(np.isfinite(sol.B))


# -------------------------------------------------------------- units
def lamp_floor(light_w=100.0, h=1.0, a=0.5, rho=0.5, size=0.1):
    lm = np.eye(4)
    lm[:3, 3] = (0, 0, h)
    lights = Lights.make(["AREA"], power=[light_w], matrix=[lm], shape=[AREA_SQUARE],
                         size_x=[a], size_y=[a])
    cam_m = np.eye(4)
    cam_m[:3, 3] = (0, 0, 3.0)                      # looking down -Z at the floor
    s = _scene([quad([-3, -3, 0], [3, -3, 0], [3, 3, 0], [-3, 3, 0])],
               materials=Materials.make(base_color=[(rho, rho, rho)]), lights=lights,
               camera=Camera(width=33, height=33, matrix=cam_m, lens_mm=50, clip_start=0.01))
    return s


def square_irradiance(L, a, h):
    """E at the foot of the axis of a square lamp a x a of radiance L at height h:
    four corner rectangles of the differential-to-rectangle form factor (Howell B-3)."""
    A = B = (a / 2) / h
    f = (A / math.sqrt(1 + A * A) * math.atan(B / math.sqrt(1 + A * A))
         + B / math.sqrt(1 + B * B) * math.atan(A / math.sqrt(1 + B * B))) / (2 * math.pi)
    return L * math.pi * 4 * f


def test_area_lamp_on_a_diffuse_floor_shows_cycles_units():
    s = lamp_floor()
    L = 100.0 / (math.pi * 0.25)                     # P / (π A)
    E0 = square_irradiance(L, 0.5, 1.0)
    out = engine.render(s, RenderSettings(mode="RADIOSITY", samples=1, filter="GAUSSIAN",
                                          filter_width=0.01,
                                          options={"patch_size": 0.1, "light_samples": 64,
                                                   "cache": False}))
    centre = out.image[16, 16, :3]
    # Lambert: radiance = ρ E / π (no other surface, black world)
    assert centre == pytest.approx(np.full(3, 0.5 * E0 / math.pi), rel=0.02)
    p = make_patches(s, 0.1)
    bvh = build_bvh(s.vertices, s.triangles)
    H = direct_irradiance(s, bvh, p, ff.sample_points(p, 1) * 0 + p.centroid[:, None, :], 256)
    near = np.argmin(np.linalg.norm(p.centroid[:, :2], axis=1))
    assert H[near, 0] == pytest.approx(square_irradiance(L, 0.5, 1.0), rel=0.02)


# -------------------------------------------------------- pipeline, display
def small_box(width=24, height=24):
    from engine.demo import box, look_at
    v, t = box([0, 0, 0], [1, 1, 1])
    t = t[:, [0, 2, 1]]                              # normals inward
    lm = np.eye(4)
    lm[:3, 3] = (0.5, 0.5, 0.98)
    lights = Lights.make(["AREA", "POINT"], power=[20.0, 5.0], matrix=[lm, np.eye(4)],
                         size_x=[0.3, 1], size_y=[0.3, 1])
    lights.matrix[1, :3, 3] = (0.3, 0.3, 0.5)
    mats = Materials.make(base_color=[(0.7, 0.7, 0.7), (0.7, 0.2, 0.2)])
    mat = np.zeros(len(t), np.int32)
    mat[8:10] = 1
    cam = Camera(width=width, height=height, matrix=look_at([0.5, 0.05, 0.5], [0.5, 1, 0.5]),
                 lens_mm=16, clip_start=0.01)
    return Scene(vertices=v, triangles=t, material=mat, materials=mats, lights=lights, camera=cam)


def test_memory_fallback_progressive_on_the_fly_matches_the_matrix_solve():
    s = small_box()
    a = solve_scene(s, options={"patch_size": 0.15, "cache": False, "tol": 1e-6})
    b = solve_scene(s, options={"patch_size": 0.15, "cache": False, "ff_memory_mb": 0.001,
                                "tol": 1e-3})
    assert a.stats["ff_stored"] and not b.stats["ff_stored"]
    assert b.stats["solver"] == "progressive"
    rel = np.sum(np.abs(a.display_B() - b.display_B())) / np.sum(a.display_B())
    assert rel < 0.01
    h = solve_scene(s, options={"patch_size": 0.15, "cache": False, "ff_memory_mb": 0.001,
                                "ff_method": "hemicube", "hemicube_res": 64, "tol": 1e-3})
    assert np.sum(np.abs(a.display_B() - h.display_B())) / np.sum(a.display_B()) < 0.03


def test_render_modes_passes_cache_and_bake():
    cache.clear()
    s = small_box()
    st = RenderSettings(mode="RADIOSITY", samples=2, options={"patch_size": 0.2})
    out1 = engine.render(s, st)
    out2 = engine.render(s, st)
    assert out1.stats["radiosity_reused"] is False and out2.stats["radiosity_reused"] is True
    assert np.array_equal(out1.image, out2.image)
    log = out1.stats["radiosity_log"]
    assert log and {"iteration", "residual", "unshot", "time"} <= set(log[0])
    assert "radiosity_form_factors" in out1.stats["timings"]
    assert out1.stats["radiosity"]["peak_matrix_mb"] > 0
    assert out1.passes["Patch Index"].shape == (24, 24, 1)
    assert out1.passes["Radiosity"].shape == (24, 24, 3)
    assert out1.passes["Patch Index"].max() >= 0
    assert np.isfinite(out1.image).all() and out1.image[..., :3].mean() > 0
    sol = solve_scene(s, options={"patch_size": 0.2})
    assert sol.stats["reused"]
    vc = bake_vertex_colors(s, sol)
    assert vc.shape == (s.triangle_count, 3, 3) and np.all(vc >= 0)
    out3 = engine.render(s, RenderSettings(mode="HYBRID", samples=2, options={"patch_size": 0.2}))
    assert out3.stats["radiosity_reused"] is True and np.isfinite(out3.image).all()
    # HYBRID and RADIOSITY agree on a diffuse scene up to discretisation
    a = out1.image[..., :3].mean()
    b = out3.image[..., :3].mean()
    assert abs(a - b) / b < 0.15


def test_gouraud_is_continuous_across_a_quad_diagonal_and_stops_at_creases():
    s = small_box()
    sol = solve_scene(s, options={"patch_size": 0.25, "cache": False})
    p = sol.patches
    # the two triangles of each wall share the diagonal's nodes: fewer welded nodes than local
    assert p.node_count < p.node_map.shape[0]
    # six walls meet at 90° creases: six surface groups of two triangles
    # (the area lamp's two triangles, appended after the scene's, are a seventh)
    assert p.scene_triangles == s.triangle_count
    assert len(np.unique(p.surface[:s.triangle_count])) == 6
    assert len(np.unique(p.surface)) == 7
    # no welded node belongs to two surfaces
    tri_of_node = np.repeat(np.arange(p.tri_level.shape[0]),
                            (p.tri_level.astype(int) + 1) * (p.tri_level + 2) // 2)
    surf_of_node = p.surface[tri_of_node]
    owners = {}
    for nd, sf in zip(p.node_map, surf_of_node):
        owners.setdefault(nd, set()).add(sf)
    assert max(len(v) for v in owners.values()) == 1


def test_cancel_during_the_form_factors_returns_a_cancelled_render():
    s = small_box()
    out = engine.render(s, RenderSettings(mode="RADIOSITY", samples=1,
                                          options={"patch_size": 0.1, "cache": False}),
                        cancel=lambda: True)
    assert out.cancelled and out.stats.get("radiosity_cancelled")


def test_adaptive_refinement_splits_where_the_radiosity_varies():
    s = small_box()
    sol = solve_scene(s, options={"patch_size": 0.34, "cache": False, "refine": 1,
                                  "refine_threshold": 0.3})
    assert sum(sol.stats["refined_triangles"]) > 0
    assert sol.patches.count > make_patches(s, 0.34).count
