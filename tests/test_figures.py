"""The measured claims behind the chapter's figures (engine/figures)."""
import numpy as np
import pytest


@pytest.fixture(scope="module")
def mach():
    from engine.figures.mach import measure
    return measure(width=256, segments=12, rings=8)


def test_gouraud_has_slope_discontinuities_at_triangle_edges(mach):
    g = mach["shading"]["GOURAUD"]
    edges = set(mach["edges"])
    assert g["discontinuities"] >= 4, g["locations"]
    assert g["steps"] == 0 and mach["shading"]["PHONG"]["steps"] == 0     # both continuous (C0)
    assert set(g["locations"]) <= edges
    # linear inside every face (orthographic view): the slope only changes at the edges
    assert g["interior_max"] < 1e-3 * g["luminance_range"]
    assert min(k for k, e in zip(g["edge_kink"], mach["edges"]) if e in g["locations"]) \
        > 10 * g["interior_max"]


def test_phong_shading_has_fewer_and_smaller_slope_discontinuities(mach):
    g, p = mach["shading"]["GOURAUD"], mach["shading"]["PHONG"]
    assert p["discontinuities"] < g["discontinuities"]
    assert p["kink_sum"] < g["kink_sum"] / 3
    # the same light on the same mesh: the profiles cover the same range
    assert p["luminance_range"] == pytest.approx(g["luminance_range"], rel=0.1)


def test_flat_shading_has_steps_not_kinks(mach):
    f = mach["shading"]["FLAT"]
    assert f["discontinuities"] == 0 and f["kink_sum"] == 0
    assert f["steps"] >= 4
    assert set(f["step_locations"]) <= set(mach["edges"])
    lum = np.array(f["luminance"])
    lo, hi = mach["span"]
    # constant between crossings: the derivative is zero except at the steps
    d = np.abs(np.diff(lum[lo:hi]))
    assert (d > 1e-6).sum() <= len(mach["edges"])


# ------------------------------------------------- illum figures --quick: files and numbers
FAST = ["rgb_cube", "hsv_hexcone", "cmy", "xy_diagram", "bit_depth", "phong_ks_n", "lobes", "bsdf_polar",
        "mach_bands", "raytree", "radiosity_convergence", "hemicube_buffer"]


@pytest.fixture(scope="module")
def figs(tmp_path_factory):
    import json
    from engine.figures.cli import make_figures
    out = tmp_path_factory.mktemp("figures")
    idx = make_figures(str(out), quick=True, only=FAST)
    data = {}
    for name in FAST:
        assert (out / f"{name}.png").stat().st_size > 1000
        data[name] = json.loads((out / f"{name}.json").read_text())
    assert set(idx["figures"]) == set(FAST)
    return data


def test_colour_figures_numbers(figs):
    from engine.gamut import SRGB_PRIMARIES
    xy = figs["xy_diagram"]
    np.testing.assert_allclose(xy["gamut_vertices_xy"], SRGB_PRIMARIES, atol=1e-4)   # from the matrix
    assert xy["white_in_three_light_triangle"]
    assert xy["two_light_line_distance_to_white"] < 0.05       # 480 + 580 nm are near-complementary
    np.testing.assert_allclose(figs["hsv_hexcone"]["vertex_rgb"],
                               [[1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 1, 1], [0, 0, 1], [1, 0, 1]], atol=1e-12)
    np.testing.assert_allclose(figs["cmy"]["cmy_of_rgb_primaries"], 1 - np.eye(3))
    lin, srgb = figs["bit_depth"]["linear"], figs["bit_depth"]["sRGB"]
    assert lin["argmax"] <= 2 and lin["max_dE"] > 3 * srgb["max_dE"]     # linear codes: huge dark steps
    assert lin["steps_over_1"] > srgb["steps_over_1"]


def test_phong_ks_n_grid_numbers(figs):
    d = figs["phong_ks_n"]
    peak, area = np.array(d["specular_peak"]), np.array(d["highlight_pixels"])
    # one sun, orthographic view: every sphere sees the same L and V, so ks scales the peak exactly
    # (to float32 rounding of the normals, which (R·V)^100 amplifies)
    want = np.broadcast_to(np.array(d["ks"])[:, None] / d["ks"][0], peak.shape)
    np.testing.assert_allclose(peak / peak[:1], want, rtol=1e-2)
    assert (np.diff(area, axis=1) < 0).all()                    # larger n, smaller highlight
    assert (area == area[:1]).all()                             # ks does not change the spot's size


def test_lobe_widths_and_exponent_correspondence(figs):
    d = figs["lobes"]
    ph, bl = d["phong"], d["blinn"]
    assert d["n_blinn"] == 4 * d["n_phong"]
    assert bl[0]["width"] == pytest.approx(ph[0]["width"], rel=0.02)          # n_B = 4 n_P at normal incidence
    w = [p["width"] for p in ph] + [p["width_across"] for p in ph]
    assert max(w) - min(w) < 0.1                                # Phong: the same cone for every L
    assert bl[2]["width_across"] < 0.6 * ph[2]["width_across"]  # Blinn's highlight narrows across at 60°
    for p, b, a in zip(ph, bl, d["angles"]):
        assert p["peak"] == pytest.approx(a, abs=0.1) and b["peak"] == pytest.approx(a, abs=0.1)
    bp = figs["bsdf_polar"]
    assert bp["Lambert"]["peak"] == pytest.approx(0, abs=1)
    for k in ("Phong n=20", "Blinn-Phong n=80", "GGX metal r=0.3"):
        assert bp[k]["peak"] == pytest.approx(bp["theta_o"], abs=5), k


def test_mach_and_raytree_figure_numbers(figs, mach):
    m = figs["mach_bands"]
    for sh in ("FLAT", "GOURAUD", "PHONG"):
        assert m["shading"][sh]["discontinuities"] == mach["shading"][sh]["discontinuities"]
        assert m["shading"][sh]["locations"] == mach["shading"][sh]["locations"]
    t = figs["raytree"]
    np.testing.assert_allclose(np.sum([n["contribution"] for n in t["nodes"]], axis=0), t["radiance"])
    assert {n["kind"] for n in t["nodes"]} >= {"camera", "reflection", "refraction", "shadow"}


def test_radiosity_convergence_numbers(figs):
    d = figs["radiosity_convergence"]
    for k in ("jacobi", "gauss_seidel", "progressive"):
        assert d[k]["halt"] == "converged", k
        assert d[k]["rel_error_vs_direct"] < 1e-4, k
        assert np.all(np.diff(d[k]["error"]) <= 1e-12) or k == "jacobi"
    assert d["gauss_seidel"]["sweeps"] < d["jacobi"]["sweeps"] <= d["theory_jacobi_sweeps"] + 2


def test_hemicube_buffer_numbers(figs):
    """One floor patch of the closed box: every hemicube pixel sees a patch, the
    buffer's delta form factors sum to 1 and give exactly hemicube_matrix's row."""
    d = figs["hemicube_buffer"]
    res = d["res"]
    assert d["pixels_per_face"] == [res * res] + [res * res // 2] * 4 and d["empty_pixels"] == 0
    assert d["row_sum"] == pytest.approx(1.0, abs=1e-9)
    assert d["max_diff_to_hemicube_matrix_row"] == 0.0
    assert d["normal"][2] > 0.9 and 0 < d["patches_seen"] < d["patches"]


def test_unfolded_hemicube_edges_meet():
    """The cross puts each side face next to the top edge it shares: across
    every seam the same patch shows on both sides for most pixels."""
    from engine.figures.hemicube import measure, unfold
    r = measure(0.34, 32)
    c = unfold(r["_faces"])
    h, res = 16, 32
    seams = [(c[h:h + res, h + res - 1], c[h:h + res, h + res]), (c[h:h + res, h], c[h:h + res, h - 1]),
             (c[h + res - 1, h:h + res], c[h + res, h:h + res]), (c[h, h:h + res], c[h - 1, h:h + res])]
    for a, b in seams:
        assert (a == b).mean() > 0.6, (a, b)


@pytest.mark.slow
def test_path_error_falls_as_one_over_sqrt_samples():
    """(slow: PATH's cold compile) RMSE against a 16× reference falls like N^(−1/2)."""
    from engine.figures.convergence import path_error
    d = path_error(width=16, height=12, spp=(1, 2, 4, 8), ref_spp=128)
    assert (np.diff(d["rmse"]) < 0).all()
    assert -0.65 < d["exponent"] < -0.3, d
