"""Every stiff and extreme case (cases.py) in every built mode: no NaN or Inf
anywhere, no divergence, and the analytic answer where one exists."""
import numpy as np
import pytest

from engine import RenderSettings, render
from engine.render import available_modes

from .cases import CASES

MODES = [m for m in available_modes() if m != "AUTO"]


def run_case(case, mode, **kw):
    scene = case.build()
    st = RenderSettings(mode=mode, samples=case.samples, max_depth=case.max_depth, filter="GAUSSIAN",
                        filter_width=0.01, options=dict(case.options), **kw)
    return scene, render(scene, st)


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_case(case, mode, keep_images):
    if mode in case.raises:
        exc, match = case.raises[mode]
        with pytest.raises(exc, match=match):
            run_case(case, mode)
        return
    scene, out = run_case(case, mode)
    keep_images(f"{case.name}_{mode}", out.image)
    assert np.all(np.isfinite(out.image)), "non-finite pixels"
    for name, buf in out.passes.items():
        assert np.all(np.isfinite(buf)), f"non-finite values in pass {name}"
    assert out.stats["nonfinite_samples"] == 0, "the integrator produced NaN/Inf samples (dropped by the film)"
    if case.check is not None:
        ok, detail = case.check(out, scene, mode)
        assert ok, detail


@pytest.mark.parametrize("mode", MODES)
def test_coplanar_faces_are_deterministic(mode):
    case = next(c for c in CASES if c.name == "coplanar_overlap")
    _, a = run_case(case, mode)
    _, b = run_case(case, mode)
    assert np.array_equal(a.image, b.image)
