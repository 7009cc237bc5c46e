"""engine.denoise (Intel OIDN through pyoidn): on a noisy PATH render the
denoised image is closer to a high-sample reference than the raw one; size,
alpha and finiteness kept; bad input and a missing pyoidn give clear errors;
``illum render --denoise`` keeps the raw image beside the denoised one."""
import json
import subprocess
import sys

import numpy as np
import pytest

from engine import denoise as dn
from engine.demo import box, look_at, quad
from engine.render import RenderSettings, render
from engine.scene import Camera, Lights, Materials, Scene


def _scene(n=32):
    fv, ft = quad([-5, -5, 0], [5, -5, 0], [5, 5, 0], [-5, 5, 0])
    bv, bt = box([-0.5, -0.5, 0.0], [0.5, 0.5, 1.0])
    mats = Materials.make(2, base_color=[(0.8, 0.8, 0.8), (0.8, 0.3, 0.2)], specular=[0.0, 0.0])
    cam = Camera(width=n, height=n, matrix=look_at([0, -4, 3], [0, 0, 0.4], (0, 0, 1)))
    return Scene(vertices=np.concatenate([fv, bv]), triangles=np.concatenate([ft, bt + 4]),
                 material=np.concatenate([np.zeros(2, np.int32), np.ones(12, np.int32)]),
                 materials=mats, camera=cam,
                 lights=Lights.make(["AREA"], matrix=[np.array(look_at([1.5, -1.5, 3.0], [0, 0, 0], (0, 1, 0)))],
                                    power=[300.0], size_x=[1.0], size_y=[1.0]))


def _rmse(a, b):
    return float(np.sqrt(np.mean((a[..., :3].astype(np.float64) - b[..., :3]) ** 2)))


def test_denoised_closer_to_reference_than_raw():
    pytest.importorskip("pyoidn")
    sc = _scene()
    ref = render(sc, RenderSettings(mode="PATH", samples=512, seed=1)).image
    out = render(sc, RenderSettings(mode="PATH", samples=4, options={"denoising_passes": True}))
    raw = out.image.copy()
    dn.denoise_output(out)
    assert out.image.shape == raw.shape and np.all(np.isfinite(out.image))
    np.testing.assert_array_equal(out.image[..., 3], raw[..., 3])      # alpha kept
    np.testing.assert_array_equal(out.passes["Noisy Image"], raw)      # raw kept, as Cycles' Noisy Image
    assert out.stats["denoise"]["guides"] == ["albedo", "normal"] and out.stats["denoise"]["time"] > 0
    r_raw, r_den = _rmse(raw, ref), _rmse(out.image, ref)
    print(f"RMSE raw {r_raw:.4g}, denoised {r_den:.4g}, ratio {r_den / r_raw:.3f}, "
          f"denoise {out.stats['denoise']['time']:.3f} s")
    assert r_den < 0.7 * r_raw
    # without the guides OIDN still helps, less than with them
    plain = dn.denoise(raw)
    assert _rmse(plain, ref) < r_raw


def test_bad_input_is_a_clear_error():
    pytest.importorskip("pyoidn")
    img = np.ones((4, 4, 4), np.float32)
    img[1, 1, 0] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        dn.denoise(img)
    with pytest.raises(ValueError, match="shape"):
        dn.denoise(np.ones((4, 4), np.float32))
    with pytest.raises(ValueError, match="albedo"):
        dn.denoise(np.ones((4, 4, 3), np.float32), normal=np.zeros((4, 4, 3), np.float32))


def test_missing_pyoidn_names_the_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "pyoidn", None)          # import pyoidn -> ImportError
    assert not dn.available()
    with pytest.raises(dn.DenoiseUnavailable, match="pip install pyoidn"):
        dn.denoise(np.ones((4, 4, 3), np.float32))


def test_cli_denoise_without_pyoidn_fails_cleanly(tmp_path):
    code = ("import sys; sys.modules['pyoidn'] = None; from engine.cli import main; "
            f"sys.exit(main(['render', '--mode', 'preview', '--samples', '1', '--width', '8', '--height', '8', "
            f"'-q', '--denoise', '-o', {str(tmp_path / 'x.png')!r}]))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
    assert r.returncode == 2 and "pip install pyoidn" in r.stderr and "Traceback" not in r.stderr


def test_cli_denoise_writes_both(tmp_path):
    pytest.importorskip("pyoidn")
    png, rep = tmp_path / "d.png", tmp_path / "r.json"
    r = subprocess.run([sys.executable, "-m", "engine.cli", "render", "demo", "--mode", "path", "--samples", "2",
                        "--width", "32", "--height", "24", "-q", "--denoise", "-o", str(png), "--json", str(rep)],
                       capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr
    assert "denoised with OIDN" in r.stderr
    report = json.loads(rep.read_text())
    assert report["noisy_output"] == str(tmp_path / "d_noisy.png")
    assert png.exists() and (tmp_path / "d_noisy.png").exists()
    d = report["stats"]["denoise"]
    assert d["guides"] == ["albedo", "normal"] and d["time"] > 0 and "denoise" in report["stats"]["timings"]
