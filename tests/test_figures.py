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
