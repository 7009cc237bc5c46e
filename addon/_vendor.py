"""Import the renderer package ``engine`` from wherever this add-on lives.

Decision: the installed add-on carries a copy of the repository's ``engine/``
in ``<addon>/vendor/engine`` (``build.py`` puts it there).  When that folder
exists it is put at the front of ``sys.path`` and ``import engine`` finds the
copy that matches this add-on.  Running from the repository there is no
``vendor/``: ``engine`` is the top-level package beside ``addon/`` (the
repository root is on ``sys.path``: pytest's rootdir, ``illum`` installed in
development mode, or a script's ``sys.path.insert``).  ``engine`` uses only
relative imports, so being top-level under either root is equivalent.
"""
import importlib
import os
import sys

VENDOR_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "vendor")
_REPO_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def load_engine():
    """Return the ``engine`` module (imports numba on first use)."""
    if os.path.isdir(os.path.join(VENDOR_DIR, "engine")):
        if VENDOR_DIR not in sys.path:
            sys.path.insert(0, VENDOR_DIR)
    elif os.path.isfile(os.path.join(_REPO_ROOT, "engine", "scene.py")) and _REPO_ROOT not in sys.path:
        # From a repository checkout: the repository root holds ``engine/``.
        sys.path.append(_REPO_ROOT)
    return importlib.import_module("engine")


def available_modes():
    """Mode names the renderer has built, or [] when it cannot be imported."""
    try:
        eng = load_engine()
        render_mod = sys.modules.get("engine.render")
        fn = getattr(render_mod, "available_modes", None)
        return list(fn()) if fn else ["PREVIEW"]
    except Exception:  # the renderer is missing or broken: the UI says so
        return []


def load_modespec():
    """``engine/modespec.py`` (the mode declarations) without importing the engine
    package: it uses the standard library only, so the add-on's properties and
    panels can be built at registration, before numba is imported (or where it is
    missing)."""
    mod = sys.modules.get("engine.modespec") or sys.modules.get("illum_modespec")
    if mod is not None:
        return mod
    import importlib.util
    for root in (VENDOR_DIR, _REPO_ROOT):
        path = os.path.join(root, "engine", "modespec.py")
        if os.path.isfile(path):
            spec = importlib.util.spec_from_file_location("illum_modespec", path)
            mod = importlib.util.module_from_spec(spec)
            sys.modules["illum_modespec"] = mod      # dataclasses look their module up
            spec.loader.exec_module(mod)
            return mod
    raise ImportError("engine/modespec.py not found beside the add-on")
