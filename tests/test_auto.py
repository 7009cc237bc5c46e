"""AUTO picks the cheapest mode that reproduces the scene, and its image agrees
with PATH (the reference mode) within PATH's noise."""
import numpy as np
import pytest

from engine import RenderSettings, render
from engine.demo import demo_scene
from engine.integrators.auto import choose
from engine.plan import make_plan
from engine.render import available_modes
from engine.stattest import block_test
from stability.cases import closed_box, lit_plane

pytestmark = pytest.mark.skipif(not {"PATH", "LOCAL", "HYBRID"} <= set(available_modes()),
                                reason="AUTO chooses among LOCAL, HYBRID and PATH: not all built yet")


def test_choices():
    lp = lit_plane()
    assert choose(lp, make_plan(lp))[0] == "LOCAL"
    box = closed_box(0.5)
    assert choose(box, make_plan(box))[0] == "HYBRID"
    demo = demo_scene(8, 8)                       # a glossy sphere
    assert choose(demo, make_plan(demo))[0] == "PATH"


def test_auto_local_agrees_with_path():
    sc = lit_plane(res=16)
    auto = render(sc, RenderSettings(mode="AUTO", samples=4, filter="GAUSSIAN", filter_width=0.01))
    assert auto.stats["auto"]["mode"] == "LOCAL"
    path = render(sc, RenderSettings(mode="PATH", samples=64, filter="GAUSSIAN", filter_width=0.01, max_depth=1))
    # both vary only through the sub-pixel positions of their samples
    r = block_test(auto.image, auto.passes["Variance"], path.image, path.passes["Variance"], k=2)
    assert r.passed, str(r)
