"""`illum compare` end to end: references, runs, CSV/JSON, the log-log plot
and the HTML report — on a catalogue builder as the issue asks."""
import json
import subprocess
import sys

import pytest

pytest.importorskip("bpy", reason="needs Blender's bpy module (pip install -e '.[blender]')")


def test_compare_writes_plot_report_and_tables(tmp_path):
    out = tmp_path / "cmp"
    r = subprocess.run([sys.executable, "-m", "engine.cli", "compare", "scenes/cornell_box.py", "--modes", "PATH,HYBRID",
                        "--budget", "1", "--width", "16", "--height", "16", "--reference-samples", "32",
                        "-o", str(out)], capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr[-3000:]
    for f in ("results.csv", "results.json", "error_vs_time.png", "report.html"):
        assert (out / f).stat().st_size > 0, f
    rows = json.loads((out / "results.json").read_text())["rows"]
    kinds = {(x["renderer"], x["mode"]) for x in rows}
    assert {("illum", "PATH"), ("illum", "HYBRID"), ("cycles", "CYCLES")} <= kinds
    path = [x for x in rows if x["mode"] == "PATH"]
    assert all(x["rmse_contract"] >= 0 and x["seconds"] > 0 for x in path)
    if len(path) >= 2:      # more samples, less error against the contract reference
        assert path[-1]["rmse_contract"] < path[0]["rmse_contract"]


def test_compare_denoise_series_beside_raw(tmp_path):
    pytest.importorskip("pyoidn")
    out = tmp_path / "cmpd"
    r = subprocess.run([sys.executable, "-m", "engine.cli", "compare", "scenes/cornell_box.py", "--modes", "PATH",
                        "--budget", "1", "--width", "16", "--height", "16", "--reference-samples", "32",
                        "--no-cycles-runs", "--denoise", "-o", str(out)], capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr[-3000:]
    rows = json.loads((out / "results.json").read_text())["rows"]
    raw = {x["samples"]: x for x in rows if x["mode"] == "PATH"}
    den = {x["samples"]: x for x in rows if x["mode"] == "PATH+OIDN"}
    assert raw and set(den) == set(raw)
    for s, d in den.items():     # the denoised run's time is the raw run's plus the denoise
        assert d["denoise_seconds"] > 0 and abs(d["seconds"] - raw[s]["seconds"] - d["denoise_seconds"]) < 1e-9
        assert d["rmse_full"] >= 0 and d["rmse_contract"] >= 0
