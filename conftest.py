"""Fixtures shared by tests/ and blender_tests/ (no bpy needed here).

The suite compiles its kernels with called helpers (``ILLUM_NUMBA_INLINE=never``,
engine/_jit.py) unless the caller sets the variable: the same sources, the same
images (tests/test_inline.py renders with both and compares), 3-5x less cold
compile time — the suite's largest cost on a fresh machine.  The product's
default (IR-inlined helpers, faster renders) is what tests/test_inline.py and
the benchmarks run.  Set before anything imports the engine; subprocesses
(the CLI, Blender 3.4) inherit it.
"""
import os
import pathlib

os.environ.setdefault("ILLUM_NUMBA_INLINE", "never")

import numpy as np
import pytest

FAILURES = pathlib.Path(__file__).parent / "tests" / "_failures"


@pytest.fixture
def keep_images(request):
    """Call keep(name, image, reference=None) to save images for a person to look at;
    they are written only when the test fails (see pytest_runtest_makereport)."""
    saved = []

    def keep(name, image, reference=None):
        saved.append((name, np.asarray(image), None if reference is None else np.asarray(reference)))
    yield keep
    rep = getattr(request.node, "rep_call", None)
    if rep is not None and rep.failed and saved:
        from engine.imageio import write_exr
        out = FAILURES / request.node.name
        out.mkdir(parents=True, exist_ok=True)
        for name, img, ref in saved:
            img4 = img if img.ndim == 3 and img.shape[2] == 4 else np.dstack([img[..., :3], np.ones(img.shape[:2])])
            write_exr(out / f"{name}.exr", img4.astype(np.float32))
            if ref is not None:
                ref4 = ref if ref.shape[2] == 4 else np.dstack([ref[..., :3], np.ones(ref.shape[:2])])
                write_exr(out / f"{name}_reference.exr", ref4.astype(np.float32))
                err = np.abs(img4 - ref4).astype(np.float32)
                err[..., 3] = 1
                write_exr(out / f"{name}_error.exr", err)


@pytest.hookimpl(tryfirst=True, hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    rep = outcome.get_result()
    setattr(item, "rep_" + rep.when, rep)


# blender_tests/test_blender34.py renders in the Blender 3.4 binary, whose first
# run compiles the kernels for numba 0.56 (tens of seconds a mode), and
# blender_tests/test_blender_lts.py runs Blender 4.2 / 4.5 with the extension installed
# (a cold compile of every mode, then the second version from its cache): each starts its
# work in the background when collection ends, their tests run last (in file order: the
# 3.4 GUI test reuses the smoke render's cache), and the work stops if the session ends first.
_LAST = ("test_blender_lts.py::", "test_blender34.py::", "test_viewport_gui.py::")
_BACKGROUND = ("test_blender34.py::test_render_in_blender_34", "test_blender_lts.py::test_extension_smoke")


@pytest.hookimpl(trylast=True)
def pytest_collection_modifyitems(config, items):
    # stable: the rest keep their order; LTS before 3.4 (its GUI test runs last)
    items.sort(key=lambda it: next((i + 1 for i, k in enumerate(_LAST) if k in it.nodeid), 0))


def _background_modules(session):
    seen = []
    for it in getattr(session, "items", []):
        if any(b in it.nodeid for b in _BACKGROUND) and it.module not in seen:
            seen.append(it.module)
    return seen


def pytest_collection_finish(session):
    if session.config.option.collectonly:
        return
    for mod in _background_modules(session):
        mod.start()


def pytest_sessionfinish(session):
    for mod in _background_modules(session):
        mod.stop()
