"""Every catalogue scene renders end to end through the add-on's loader and
exporter in every mode it is meant for (tiny images): finite, not blank, and
what the mode left out is reported."""
import numpy as np
import pytest

pytest.importorskip("bpy", reason="needs Blender's bpy module (pip install -e '.[blender]')")

from addon.loader import load_scene  # noqa: E402
from engine import RenderSettings, render  # noqa: E402
from engine.render import available_modes  # noqa: E402
from scenes import catalogue  # noqa: E402

CASES = [(name, mode) for name in catalogue.SCENES for mode in catalogue.MODES[name]]


@pytest.mark.parametrize("name, mode", CASES, ids=[f"{n}-{m}" for n, m in CASES])
def test_catalogue_scene_renders(name, mode):
    if mode not in available_modes():
        pytest.skip(f"{mode} not built")
    scene, settings = load_scene(catalogue.path(name), width=24, height=18)
    opts = dict(settings.get("options") or {})
    if mode in ("RADIOSITY", "HYBRID"):
        opts.setdefault("max_iter", 200)          # keep the stiff box quick; the test is end-to-end
    out = render(scene, RenderSettings(mode=mode, samples=2, max_depth=4, options=opts))
    img = out.image
    assert img.shape == (18, 24, 4) and np.all(np.isfinite(img))
    assert float(img[..., :3].max()) > 0.0, "a blank image"
    assert out.stats["nonfinite_samples"] == 0
    assert isinstance(out.stats["left_out"], list)
