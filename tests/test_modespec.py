"""engine/modespec.py: one declaration per mode, and what is derived from it.

* an option key no mode has is refused with a did-you-mean (``--option shadow_sample=1``
  used to render with the default and no word);
* values of the wrong type or out of their declared limits are refused naming the option;
* a key the chosen mode does not read is a warning in ``stats["warnings"]``;
* every pass a mode writes is declared, and every declared pass is written;
* the declared defaults are the integrators' defaults: a render with every option of the
  mode spelled out at its declared default is bit-identical to one with none;
* ``illum modes --options`` lists them and the CLI refuses a misspelled key before rendering.
"""
import subprocess
import sys

import numpy as np
import pytest

from engine import aa, modespec
from engine.demo import demo_scene
from engine.render import MODES, RenderSettings, render

# What the film writes for every mode (engine/film.py Film.passes) beside a mode's own passes.
FILM_PASSES = {"Depth", "Normal", "Variance", "Sample Count"}


def test_every_mode_is_declared_once():
    assert tuple(modespec.SPECS) == MODES
    keys = [o.key for o in modespec.OPTIONS]
    assert len(keys) == len(set(keys))
    props = [o.prop for o in modespec.OPTIONS if o.prop]
    assert len(props) == len(set(props))
    for o in modespec.OPTIONS:
        assert o.modes and set(o.modes) <= set(MODES), o.key
        assert "AUTO" in o.modes, f"{o.key}: AUTO renders with any mode's options"
        assert o.label and o.doc, o.key
        if o.items:
            assert o.default in [i[1] for i in o.items], o.key
        elif o.default is not None and o.kind != "any":
            assert o.check(o.default) == o.default, o.key


def test_declared_limits_match_the_engine_constants():
    from engine.integrators.raytree import ADAPTIVE_CAP
    assert modespec.default("adaptive_threshold") == aa.ADAPTIVE_THRESHOLD
    assert modespec.default("adaptive_depth") == aa.ADAPTIVE_DEPTH
    assert modespec.option("adaptive_depth").hi == ADAPTIVE_CAP


@pytest.mark.parametrize("key, suggestion", [
    ("shadow_sample", "shadow_samples"),
    ("dist_shadow_samples", "shadow_samples"),      # the Blender property's name
    ("hemicube_resolution", "hemicube_res"),
    ("rr_dpeth", "rr_depth"),
])
def test_an_unknown_option_is_refused_with_a_did_you_mean(key, suggestion):
    with pytest.raises(ValueError, match=rf"settings.options\['{key}'\].*did you mean '{suggestion}'"):
        RenderSettings(mode="DISTRIBUTED", options={key: 1}).validate()


def test_a_key_like_nothing_gets_no_suggestion_but_the_modes_keys():
    with pytest.raises(ValueError) as e:
        RenderSettings(mode="LOCAL", options={"zzzz": 1}).validate()
    assert "did you mean" not in str(e.value) and "flat_at" in str(e.value)


@pytest.mark.parametrize("mode, key, value, word", [
    ("RADIOSITY", "omega", 3.0, "(0, 2)"),               # SOR with ω ≥ 2 diverges
    ("RADIOSITY", "omega", 2.0, "(0, 2)"),
    ("RADIOSITY", "patch_size", "big", "> 0"),           # was a TypeError deep in the mesher
    ("RADIOSITY", "patch_size", 0.0, "> 0"),
    ("RADIOSITY", "patch_size", -1.0, "> 0"),
    ("RADIOSITY", "hemicube_res", 0, "[8, 8192]"),
    ("RADIOSITY", "hemicube_subdivide", 0, "[1, 16]"),
    ("RADIOSITY", "hemicube_subdivide", 2.5, "integer"),
    ("RADIOSITY", "ff_samples", -4, "[1, 4096]"),
    ("RADIOSITY", "solver", "newton", "'gauss_seidel'"),
    ("RADIOSITY", "max_iter", 2.5, "integer"),
    ("DISTRIBUTED", "shadow_samples", 0, "[1, 4096]"),
    ("DISTRIBUTED", "shadow_samples", -3, "[1, 4096]"),
    ("WHITTED", "adaptive_depth", 9, "[0, 8]"),
    ("WHITTED", "fresnel", "yes", "true or false"),
    ("PATH", "clamp", "{bad", "finite number"),          # a bad JSON value from --option
    ("PATH", "clamp", float("nan"), "finite number"),
    ("PATH", "rr_depth", -1, ">= 0"),
    ("PATH", "sampler", "halton", "'sobol'"),
])
def test_a_bad_value_is_refused_naming_the_option(mode, key, value, word):
    with pytest.raises(ValueError) as e:
        RenderSettings(mode=mode, options={key: value}).validate()
    msg = str(e.value)
    assert f"settings.options[{key!r}]" in msg and word in msg, msg


def test_values_are_coerced_to_the_engines_spelling():
    o = RenderSettings(mode="RADIOSITY", options={"solver": "GAUSS_SEIDEL", "ff_samples": 9.0,
                                                  "cache": 0, "omega": 1.5}).validate().options
    assert o == {"solver": "gauss_seidel", "ff_samples": 9, "cache": False, "omega": 1.5}
    assert isinstance(o["ff_samples"], int)


@pytest.mark.parametrize("field, value", [("threads", -1), ("threads", 1.5), ("filter_width", 0.0),
                                          ("filter_width", 1e6), ("filter_width", "wide")])
def test_bad_fields_are_refused(field, value):
    with pytest.raises(ValueError, match=f"settings.{field}"):
        RenderSettings(mode="PREVIEW", **{field: value}).validate()


def test_an_option_the_mode_does_not_read_is_a_warning():
    sc = demo_scene(8, 6)
    out = render(sc, RenderSettings(mode="PREVIEW", samples=1, options={"shadow_samples": 4}))
    w = [x for x in out.stats["warnings"] if "shadow_samples" in x]
    assert len(w) == 1 and "not read by PREVIEW" in w[0] and "DISTRIBUTED" in w[0]
    out = render(sc, RenderSettings(mode="PREVIEW", samples=1, options={"film_transparent": False}))
    assert not [x for x in out.stats["warnings"] if "not read" in x]


# conditional passes switched on, so that every declared pass must appear
_ON = {"WHITTED": {"adaptive": True}, "DISTRIBUTED": {"adaptive": True, "shadow_samples": 1},
       "PATH": {"denoising_passes": True}, "HYBRID": {"patch_size": 2.0}, "RADIOSITY": {"patch_size": 2.0},
       "AUTO": {"patch_size": 2.0}}


@pytest.mark.parametrize("mode", MODES)
def test_every_pass_a_mode_writes_is_declared(mode):
    sc = demo_scene(12, 9)
    opts = _ON.get(mode, {})
    out = render(sc, RenderSettings(mode=mode, samples=2, max_depth=3, options=opts))
    ran = out.stats["auto"]["mode"] if mode == "AUTO" else mode   # AUTO: its choice's passes
    declared = {p.name for p in modespec.passes(ran, opts)}
    written = set(out.passes)
    assert written - FILM_PASSES == declared - FILM_PASSES, (mode, ran, written)
    assert declared <= written
    # a conditional pass is written only with its option on
    off = {p.name for p in modespec.passes(ran, {})}
    assert off <= declared


def _spelled_out(mode):
    """Every option ``mode`` reads at its declared default (those with a value)."""
    return {o.key: o.default for o in modespec.SPECS[mode].options
            if o.default is not None or o.nullable}


@pytest.mark.parametrize("mode", ["LOCAL", "WHITTED", "DISTRIBUTED", "RADIOSITY", "HYBRID", "PATH"])
def test_declared_defaults_are_the_integrators_defaults(mode):
    sc = demo_scene(12, 9)
    kw = dict(mode=mode, samples=2, max_depth=3, seed=5)
    base = render(sc, RenderSettings(**kw, options={"patch_size": 2.0} if mode in ("RADIOSITY", "HYBRID") else {}))
    opts = _spelled_out(mode)
    if mode in ("RADIOSITY", "HYBRID"):
        opts["patch_size"] = 2.0                  # the demo's default patches: a slow solve
    spelled = render(sc, RenderSettings(**kw, options=opts))
    assert np.array_equal(base.image, spelled.image), mode
    assert not [w for w in spelled.stats["warnings"] if "not read" in w]


def test_illum_modes_lists_every_option():
    r = subprocess.run([sys.executable, "-m", "engine.cli", "modes", "--options"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    for o in modespec.OPTIONS:
        assert f"  {o.key}: default" in r.stdout, o.key
    for m in MODES:
        assert f"\n{m} (" in "\n" + r.stdout, m


def test_cli_refuses_a_misspelled_option_before_rendering(tmp_path):
    r = subprocess.run([sys.executable, "-m", "engine.cli", "render", "demo", "-o", str(tmp_path / "x.png"),
                        "--mode", "distributed", "--option", "shadow_sample=1", "--samples", "100000"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 2 and "did you mean 'shadow_samples'" in r.stderr, r.stderr
    assert "Traceback" not in r.stderr and not (tmp_path / "x.png").exists()


def test_compare_refuses_a_mistyped_mode_before_any_reference():
    r = subprocess.run([sys.executable, "-m", "engine.cli", "compare", "demo", "--modes", "PATH,WHITED"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "'WHITED' is not a mode; did you mean 'WHITTED'?" in r.stderr, r.stderr


def test_compare_contracts_are_the_declared_ones():
    from reference import compare
    assert set(compare.CONTRACTS) == set(MODES)
    for m, spec in modespec.SPECS.items():
        assert (compare.CONTRACTS[m] is None) == (not spec.contract), m
    assert compare.CONTRACTS["WHITTED"](5)["diffuse_bounces"] == 0
    assert compare.CONTRACTS["LOCAL"](5) == {"max_bounces": 0}


def test_a_bundle_of_every_modes_defaults_is_quiet():
    """Settings carrying every mode's options at their defaults (a .blend's, as the loader
    reads it) warn of nothing; a changed one of another mode does."""
    bundle = {o.key: o.default for o in modespec.OPTIONS if o.default is not None}
    assert modespec.unread_options("PREVIEW", bundle) == {}
    assert set(modespec.unread_options("PREVIEW", dict(bundle, shadow_samples=4))) == {"shadow_samples"}
