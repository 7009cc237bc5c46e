"""The light tree (engine/lighttree.py): its selection pmf is a distribution over
the emitters at every shading point, the sampler draws from it (chi-square), the
pmf MIS evaluates is the one NEE sampled with, PATH's mean does not depend on
the sampler, and degenerate emitter sets stay finite."""
import math

import numba as nb
import numpy as np
import pytest
from scipy import stats

from engine.bsdf import pack_materials
from engine.demo import look_at, quad
from engine.lightsample import (LT_TREE, light_hit, light_tree_pmf, pack_light_set, sample_light,
                                triangle_pdf, triangle_tree_pmf)
from engine.lighttree import N_IDX, N_LEFT, TREE_MIN, build_tree, tree_pmf, tree_sample
from engine.render import RenderSettings, render
from engine.scene import Camera, Lights, Materials, Scene
from engine.stattest import block_test


def many_lights(n_points=300, n_spheres=40, seed=3, scale=1.0, world=0.0, radius=0.02):
    """A floor (12 m × scale) with n_points point lights (some sized), two area lights
    and n_spheres emissive octahedra (8 triangles each) of random colour."""
    rng = np.random.default_rng(seed)
    h = 6.0 * scale
    fv, ft = quad([-h, -h, 0], [h, -h, 0], [h, h, 0], [-h, h, 0])
    vs, ts, ms = [fv], [ft], [np.zeros(2, np.int32)]
    off = 4
    octa = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], float)
    of = np.array([[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]])
    for _ in range(n_spheres):
        c = np.array([rng.uniform(-h, h), rng.uniform(-h, h), 0.3 * scale])
        vs.append(c + 0.1 * scale * octa)
        ts.append(of + off)
        ms.append(np.full(8, 1 + int(rng.integers(3)), np.int32))
        off += 6
    mats = Materials.make(4, kd=[[.5, .5, .5]] + [[0, 0, 0]] * 3, specular=[0] * 4, roughness=[1] * 4,
                          emission=[[0, 0, 0], [4, 1, 1], [1, 4, 1], [1, 1, 8]])
    kinds = ["POINT"] * n_points + ["AREA", "AREA"]
    pos = np.column_stack([rng.uniform(-h, h, n_points + 2), rng.uniform(-h, h, n_points + 2),
                           rng.uniform(0.1, 1.2, n_points + 2) * scale])
    mats_l = []
    for p in pos:
        m = np.eye(4)
        m[:3, 3] = p
        mats_l.append(m)
    lights = Lights.make(kinds, matrix=mats_l, power=list(rng.uniform(0.5, 20.0, n_points + 2) * scale ** 2),
                         color=[tuple(c) for c in rng.uniform(0.1, 1.0, (n_points + 2, 3))],
                         radius=[radius * scale * (i % 2) for i in range(n_points)] + [0.0, 0.0],
                         soft_falloff=[False] * (n_points + 2), size_x=[0.5 * scale] * (n_points + 2))
    cam = Camera(width=16, height=12, matrix=look_at([0, -9 * scale, 7 * scale], [0, 0, 0]), lens_mm=30,
                 clip_start=0.05 * scale, clip_end=100 * scale)
    return Scene(vertices=np.concatenate(vs).astype(np.float32), triangles=np.concatenate(ts).astype(np.int32),
                 material=np.concatenate(ms), materials=mats, lights=lights, camera=cam,
                 world=np.full(3, world, np.float32))


def _points(rng, n, scale=1.0):
    p = np.column_stack([rng.uniform(-7, 7, n), rng.uniform(-7, 7, n), rng.uniform(0.0, 2.0, n)]) * scale
    nrm = rng.normal(size=(n, 3))
    nrm /= np.linalg.norm(nrm, axis=1)[:, None]
    nrm[: n // 4] = 0.0                                   # some without the normal bound
    return p, nrm


def _pmf_all(tree, p, n):
    lf = np.flatnonzero(tree[:, N_LEFT] < 0)
    return np.array([tree_pmf(tree, int(i), p[0], p[1], p[2], n[0], n[1], n[2]) for i in lf]), lf


@nb.njit(cache=True)
def _draw(tree, p, n, count, seed):
    np.random.seed(seed)
    leaf = np.zeros(count, np.int64)
    pmf = np.zeros(count)
    for k in range(count):
        _kind, _idx, lf, pm = tree_sample(tree, p[0], p[1], p[2], n[0], n[1], n[2], np.random.random())
        leaf[k] = lf
        pmf[k] = pm
    return leaf, pmf


def test_uses_tree_above_threshold_and_power_cdf_below():
    ls = pack_light_set(many_lights())
    assert ls.sampler == "tree" and ls.tree.shape[0] == 2 * (300 + 2 + 40 * 8) - 1
    assert pack_light_set(many_lights(), light_tree=False).sampler == "power"
    few = many_lights(n_points=TREE_MIN - 3, n_spheres=0)      # + 2 area lights < TREE_MIN
    assert pack_light_set(few).sampler == "power"


def test_selection_sums_to_one():
    sc = many_lights(world=0.2)
    ls = pack_light_set(sc)
    rng = np.random.default_rng(1)
    P, N = _points(rng, 20)
    for p, n in zip(P, N):
        pm, _ = _pmf_all(ls.tree, p, n)
        assert np.all(np.isfinite(pm)) and np.all(pm >= 0)
        assert pm.sum() == pytest.approx(1.0, abs=1e-9)
    # the tree's share and the world's make the whole selection
    share = ls.ecdf[1:] - ls.ecdf[:-1]
    assert share.sum() == pytest.approx(1.0)
    assert ls.world[3] == pytest.approx(0.25)


def test_sampled_frequencies_match_pmf():
    ls = pack_light_set(many_lights())
    rng = np.random.default_rng(2)
    P, N = _points(rng, 3)
    for j, (p, n) in enumerate(zip(P, N)):
        pm, lf = _pmf_all(ls.tree, p, n)
        count = 200_000
        leaf, got = _draw(ls.tree, p, n, count, 10 + j)
        where = np.searchsorted(lf, leaf)
        np.testing.assert_allclose(got, pm[where], rtol=1e-10)          # reported pmf = tree_pmf
        obs = np.bincount(where, minlength=lf.size).astype(float)
        exp = pm * count
        big = exp >= 5                                                  # pool the rare cells
        o = np.append(obs[big], obs[~big].sum())
        e = np.append(exp[big], exp[~big].sum())
        if e[-1] < 5:
            o, e = o[:-1], e[:-1]
        chi2 = float(np.sum((o - e) ** 2 / e))
        pval = stats.chi2.sf(chi2, o.size - 1)
        assert pval > 1e-3, f"chi2 {chi2:.1f} with {o.size - 1} dof: p = {pval:.2e}"


@nb.njit(cache=True)
def _nee_vs_mis(ltab, ekind, eidx, ecdf, tri_sel, tri_area, world, tree, tri_leaf, verts, tris, mat,
                mt, p, n, count, seed):
    """(NEE pdf, pdf MIS computes for the same direction) per sample; MIS −1 where not recomputed."""
    np.random.seed(seed)
    out = np.full((count, 2), -1.0)
    for k in range(count):
        wx, wy, wz, d, lr, lg, lb, pdf, delta, tri, _b1, _b2 = sample_light(
            ltab, ekind, eidx, ecdf, tri_sel, tri_area, world, tree, tri_leaf, verts, tris, mat, mt,
            p[0], p[1], p[2], n[0], n[1], n[2], np.random.random(), np.random.random(), np.random.random())
        out[k, 0] = pdf
        if pdf <= 0.0 or delta:
            continue
        if tri >= 0:
            a = verts[tris[tri, 1]] - verts[tris[tri, 0]]
            b = verts[tris[tri, 2]] - verts[tris[tri, 0]]
            g = np.cross(a, b)
            cos_l = abs(wx * g[0] + wy * g[1] + wz * g[2]) / np.linalg.norm(g)
            sel = tri_sel[tri] * triangle_tree_pmf(tri_leaf, tree, tri, p[0], p[1], p[2], n[0], n[1], n[2])
            # what PATH's MIS computes for a BSDF ray meeting the triangle (lightsample.triangle_pdf:
            # 1 / Ω where the triangle is sampled in its solid angle, else d² / (cos A))
            out[k, 1] = sel * triangle_pdf(verts, tris, tri_area, tri, p[0], p[1], p[2], d, cos_l)
            continue
        for i in range(ltab.shape[0]):
            t, r, g_, b, hp = light_hit(ltab, i, p[0], p[1], p[2], wx, wy, wz, 1e31)
            if t > 0.0 and abs(t - d) < 1e-6 * max(1.0, d):
                out[k, 1] = hp * light_tree_pmf(ltab, tree, i, p[0], p[1], p[2], n[0], n[1], n[2])
    return out


def test_mis_pdf_equals_sampling_pdf():
    sc = many_lights(radius=0.3)
    mt = pack_materials(sc.materials)
    ls = pack_light_set(sc, mt)
    assert np.all(ls.ltab[:, LT_TREE] > 0)
    rng = np.random.default_rng(4)
    P, N = _points(rng, 4)
    checked = 0
    for j, (p, n) in enumerate(zip(P, N)):
        res = _nee_vs_mis(*ls.arrays(), sc.vertices.astype(np.float64), sc.triangles, sc.material, mt,
                          p, n, 4000, j)
        hit = res[res[:, 1] >= 0]
        np.testing.assert_allclose(hit[:, 0], hit[:, 1], rtol=1e-4)   # float32 vertices vs float64
        checked += len(hit)
    assert checked > 2000


def test_path_tree_mean_matches_power_cdf():
    """PATH's image with the tree and with the power cdf: the same mean (block z-test)."""
    sc = many_lights(n_points=200, n_spheres=30, radius=0.05)
    outs = []
    for tree in (True, False):
        out = render(sc, RenderSettings(mode="PATH", samples=256, max_depth=3, seed=5 if tree else 6,
                                        options={"light_tree": tree}))
        assert out.stats["path"]["light_sampler"] == ("tree" if tree else "power")
        outs.append(out)
    a, b = outs
    res = block_test(a.image, a.passes["Variance"], b.image, b.passes["Variance"], k=4)
    ratio = a.image[..., :3].mean() / b.image[..., :3].mean()
    assert abs(ratio - 1) < 0.03, f"mean tree / power = {ratio:.4f}; {res}"
    assert res.passed, f"{res}; mean tree / power = {ratio:.4f}"


# ---------------------------------------------------------------- degenerate cases
def _tree_of(lo, hi, energy, axis=None, tho=None):
    M = len(energy)
    axis = np.tile([0.0, 0.0, 1.0], (M, 1)) if axis is None else axis
    tho = np.full(M, math.pi) if tho is None else tho
    return build_tree(np.asarray(lo, float), np.asarray(hi, float), np.asarray(energy, float), axis,
                      tho, np.full(M, 0.5 * math.pi), np.zeros(M, np.int32), np.arange(M, dtype=np.int32))


def _check_finite(tree, points, normals):
    for p, n in zip(points, normals):
        pm, _ = _pmf_all(tree, p, n)
        assert np.all(np.isfinite(pm)) and pm.sum() == pytest.approx(1.0, abs=1e-9), pm
        leaf, got = _draw(tree, p, n, 200, 1)
        assert np.all(np.isfinite(got)) and np.all(got > 0)


@pytest.mark.parametrize("case", ["one_point", "zero_power", "one_emitter", "coplanar", "huge", "tiny",
                                  "facing_away"])
def test_degenerate_emitters_stay_finite(case):
    rng = np.random.default_rng(9)
    M = 64
    P, N = _points(rng, 6)
    if case == "one_point":                       # every emitter at one point, and p there too
        lo = hi = np.zeros((M, 3))
        P[0] = 0.0
        tree = _tree_of(lo, hi, rng.uniform(1, 2, M))
    elif case == "zero_power":                    # half of them without power
        c = rng.uniform(-5, 5, (M, 3))
        e = rng.uniform(1, 2, M)
        e[::2] = 0.0
        tree = _tree_of(c, c, e)
        pm, lf = _pmf_all(tree, P[1], N[1])
        assert np.all(pm[tree[lf, N_IDX].astype(int) % 2 == 0] == 0)
    elif case == "one_emitter":
        tree = _tree_of([[1, 2, 3]], [[1, 2, 3]], [5.0])
        assert tree.shape[0] == 1
        P[0] = (1, 2, 3)
    elif case == "coplanar":                      # triangles in the floor plane, p on it
        c = np.column_stack([rng.uniform(-5, 5, (M, 2)), np.zeros(M)])
        tree = _tree_of(c - [0.1, 0.1, 0], c + [0.1, 0.1, 0], rng.uniform(1, 2, M))
        P[:, 2] = 0.0
        N[:] = (0, 0, 1)
    elif case in ("huge", "tiny"):
        s = 1e6 if case == "huge" else 1e-6
        c = rng.uniform(-5, 5, (M, 3)) * s
        tree = _tree_of(c - 0.01 * s, c + 0.01 * s, rng.uniform(1, 2, M) * s * s)
        P *= s
    else:                                         # one-sided emitters all facing away from p
        c = rng.uniform(-5, 5, (M, 3))
        c[:, 2] = 1.0
        axis = np.tile([0.0, 0.0, 1.0], (M, 1))
        tree = _tree_of(c, c, rng.uniform(1, 2, M), axis, np.zeros(M))
        P[:, 2] = 0.0                             # below: every importance 0, energies decide
    _check_finite(tree, P, N)


def test_scene_with_every_emitter_at_one_point_renders_finite():
    sc = many_lights(n_points=40, n_spheres=0, radius=0.0)
    sc.lights.matrix[:, :3, 3] = (0.0, 0.0, 1.0)
    out = render(sc, RenderSettings(mode="PATH", samples=4, max_depth=2))
    assert out.stats["path"]["light_sampler"] == "tree"
    assert np.all(np.isfinite(out.image)) and out.image[..., :3].mean() > 0
