"""Substructured progressive refinement (issue #6, part 2: memory and scale).

Cohen, Greenberg, Immel & Brock 1986: coarse patches (about k² elements
each) shoot; every element receives, with element-to-patch form factors
computed per shot on the fly (exact point-to-triangle factor × one shadow
ray), so the shots scale with the coarse count and the resolution with the
elements: 100k elements reach 1 % unshot in about 80 s on 2 shared cores
(bench/radiosity.py).  ``solver="auto"`` picks it when the matrix does not fit.

Measured bias against Gauss–Seidel on the very same elements (closed box,
normalize "all" in both, relative area-weighted mean |ΔB|): k = 1: 0.4 %,
k = 2: 0.55 %, k = 4: 1.2 % at 0.1 m elements (coarse shooters 0.1, 0.2,
0.4 m in a 1 m room) — it grows with the shooter size (the shooter's unshot
radiosity taken as uniform); the mean agrees within 0.05 %.  On the open
Cornell box (0.025 m elements, default "over") k = 2: B 0.7 %, k = 4: 1.5 %.
"""
import math

import numpy as np
import pytest

from engine.radiosity import solve_scene
from engine.radiosity import formfactors as ff
from engine.radiosity import solvers
from engine.radiosity.patches import make_patches, parent_of, substructure_levels
from engine.scene import Materials
import engine.radiosity as R

from test_radiosity import _scene, inside_cube, small_box


def _gs_on(scene, patches, opt):
    """Gauss–Seidel with the stored matrix on exactly these elements."""
    from engine.accel import build_bvh
    o = R.options_from(dict(opt, tol=1e-6, solver="gauss_seidel"))
    st = {"timings": {}, "warnings": [], "left_out": [], "log": []}
    pm, _ = R._em.patch_lights(scene, o["area_lights"])
    lg = R.light_geometry(scene.lights, pm) if pm.any() else None
    sol = R._solve_once(scene, build_bvh(scene.vertices, scene.triangles), o, patches, None, None, st, lg)
    assert st["solver"] == "gauss_seidel"
    return sol


def _l1(a, b, area):
    return float(np.sum(area[:, None] * np.abs(a - b)) / np.sum(area[:, None] * np.abs(b)))


def test_nested_levels_put_every_element_in_one_coarse_patch():
    s = small_box()
    base = make_patches(s, 0.13)
    lc, lf = substructure_levels(base.tri_level, 3)
    assert np.all(lf % lc == 0) and np.all(lf >= base.tri_level) and np.all(lf < base.tri_level + lc)
    e, c = make_patches(s, 0.13, levels=lf), make_patches(s, 0.13, levels=lc)
    par = parent_of(e, c)
    assert np.allclose(np.bincount(par, weights=e.area, minlength=c.count), c.area)
    # each element centroid lies in its parent triangle
    cc = c.corners[par]
    e1, e2, d = cc[:, 1] - cc[:, 0], cc[:, 2] - cc[:, 0], e.centroid - cc[:, 0]
    g = np.stack([np.einsum("ij,ij->i", e1, e1), np.einsum("ij,ij->i", e1, e2),
                  np.einsum("ij,ij->i", e2, e2)], 1)
    r1, r2 = np.einsum("ij,ij->i", d, e1), np.einsum("ij,ij->i", d, e2)
    det = g[:, 0] * g[:, 2] - g[:, 1] ** 2
    u = (g[:, 2] * r1 - g[:, 1] * r2) / det
    v = (g[:, 0] * r2 - g[:, 1] * r1) / det
    assert u.min() > -1e-9 and v.min() > -1e-9 and (u + v).max() < 1 + 1e-9


@pytest.mark.parametrize("k,bound", [(1, 0.01), (2, 0.012), (4, 0.025)])
def test_substructured_converges_to_gauss_seidel_on_the_elements(k, bound, record_property):
    s = small_box()
    opt = {"patch_size": 0.1, "cache": False, "normalize": "all"}     # closed room
    sub = solve_scene(s, options=dict(opt, shoot_from="patches", substructure=k, tol=1e-4))
    assert sub.stats["solver"] == "progressive (substructured)" and sub.stats["halt"] == "converged"
    assert sub.stats["substructure"]["k"] == k
    gs = _gs_on(s, sub.patches, opt)
    sc = sub.patches.light < 0
    area = sub.patches.area[sc]
    d = _l1(sub.display_B()[sc], gs.display_B()[sc], area)
    mean = float(np.sum(area[:, None] * sub.display_B()[sc]) / np.sum(area[:, None] * gs.display_B()[sc]))
    record_property("rel_l1", d)
    print(f"k={k}: {sub.stats['substructure']}, shots {sub.stats['iterations']}, "
          f"|B_sub − B_GS| / |B_GS| = {d:.4f}, mean ratio {mean:.4f}")
    assert d < bound                   # measured 0.4 %, 0.55 %, 1.2 %
    assert abs(mean - 1) < 0.003
    # the unshot energy falls monotonically (each shot reflects less than it takes)
    u = [r["unshot"] for r in sub.stats["log"]]
    t = [r["time"] for r in sub.stats["log"]]
    assert u[0] == 1.0 and u[-1] < 1e-4 and all(x >= y for x, y in zip(u, u[1:]))
    assert all(x <= y for x, y in zip(t, t[1:]))


def test_unshot_energy_falls_at_every_shot():
    s = small_box()
    base = make_patches(s, 0.15)
    lc, lf = substructure_levels(base.tri_level, 2)
    e, c = make_patches(s, 0.15, levels=lf), make_patches(s, 0.15, levels=lc)
    par = parent_of(e, c)
    from engine.accel import build_bvh
    bvh = build_bvh(s.vertices, s.triangles)
    rho = np.full((e.count, 3), 0.8)
    E = np.zeros((e.count, 3))
    E[:20] = 5.0
    rows = ff.CoarseRows(bvh, e, ff.sample_points(e, 4), c, par)
    sol = solvers.progressive_substructured(rho, E, e.area, par, c.area, rows, tol=1e-3, log_every=1)
    u = np.array([r["unshot"] for r in sol.log])
    assert sol.halt == "converged" and len(u) == sol.iterations + 1
    assert np.all(np.diff(u) <= 1e-15)


@pytest.mark.parametrize("rho", [0.5, 0.9])
def test_substructured_furnace_gives_E_over_one_minus_rho(rho):
    # closed cube, every element emitting E = 1 (Le = 1/π) with reflectance ρ
    s = _scene(inside_cube(), materials=Materials.make(base_color=[(rho,) * 3],
                                                       emission=[(1 / math.pi,) * 3]))
    sol = solve_scene(s, options={"patch_size": 0.1, "cache": False, "shoot_from": "patches",
                                  "substructure": 3, "tol": 1e-5})
    B = sol.display_B()
    a = sol.patches.area
    exact = 1.0 / (1.0 - rho)
    mean = float(np.sum(a[:, None] * B) / (3 * a.sum()))
    print(f"furnace ρ={rho}: mean {mean:.4f}, min {B.min():.4f}, max {B.max():.4f}, exact {exact:.4f}")
    assert mean == pytest.approx(exact, rel=0.005)       # measured +0.2 % at ρ = 0.9
    # elements next to a shooter take k sample points, the others their centroid:
    # their receiving sums scatter by ±1.5 % (ρ = 0.9: B within −1.2 %, +1.5 %)
    assert np.allclose(B, exact, rtol=0.025)
    # Gauss–Seidel with "over" rows is 5.7 % low here at ρ = 0.9 (point-sampled rows
    # summing above 1 are clipped, the others kept): the substructured rows are exact
    # contour integrals, rescaled only above 1 + ROW_SLACK


def test_auto_picks_substructuring_when_the_matrix_does_not_fit():
    s = small_box()
    sol = solve_scene(s, options={"patch_size": 0.1, "cache": False, "ff_memory_mb": 0.001,
                                  "shooters": 100, "tol": 1e-2})
    st = sol.stats
    assert not st["ff_stored"] and st["solver"] == "progressive (substructured)"
    assert st["substructure"]["k"] == round(math.sqrt(1232 / 100)) or st["substructure"]["k"] > 1
    assert st["substructure"]["shooters"] < st["patches"] / 4
    assert st["halt"] == "converged" and st["log"][-1]["unshot"] < 1e-2
    assert {"time", "unshot"} <= set(st["log"][0])
    # "elements" keeps the old one-patch-one-shooter progressive on the fly
    el = solve_scene(s, options={"patch_size": 0.2, "cache": False, "ff_memory_mb": 0.001,
                                 "shoot_from": "elements", "tol": 1e-2})
    assert el.stats["solver"] == "progressive" and "substructure" not in el.stats
