"""Reuse of a solved radiosity across frames and re-renders.

A solution is view independent: while the geometry, the materials, the
lights, the world and the solve options stay the same, a camera move or a
new frame needs only the display.  ``scene_key`` hashes exactly those inputs
(not the camera); the module keeps the last few solutions by key.
"""
import hashlib
import json

import numpy as np

_CACHE: dict = {}
MAX_ENTRIES = 4


def _feed(h, a):
    a = np.ascontiguousarray(a)
    h.update(str(a.dtype).encode())
    h.update(str(a.shape).encode())
    h.update(a.tobytes())


def scene_key(scene, options):
    """Hex digest of geometry, materials, lights, world and the solve options."""
    h = hashlib.blake2b(digest_size=16)
    for a in (scene.vertices, scene.triangles, scene.material, scene.world):
        _feed(h, a)
    # the patches carry the shading normals (the display interpolates them, flipped faces
    # follow them): a normals-only change is a new solution (issue 23: it reused a stale one)
    for a in (scene.normals, scene.smooth):
        h.update(b"none" if a is None else b"array")
        if a is not None:
            _feed(h, a)
    m = scene.materials
    for name in ("base_color", "kd", "emission", "metallic", "transmission", "mirror", "ior"):
        _feed(h, getattr(m, name))
    table = scene.shader_table()
    if table.any_varying or scene.world_varies:   # textured materials / a world program
        for a in table.data[:9]:
            _feed(h, a)
        _feed(h, scene.world_light()[0])
    lt = scene.lights
    for name in ("kind", "color", "power", "matrix", "radius", "spot_size", "spot_blend",
                 "angle", "shape", "size_x", "size_y", "spread"):
        _feed(h, getattr(lt, name))
    h.update(json.dumps(options, sort_keys=True, default=str).encode())
    return h.hexdigest()


def get(key):
    return _CACHE.get(key)


def put(key, solution):
    _CACHE.pop(key, None)
    _CACHE[key] = solution
    while len(_CACHE) > MAX_ENTRIES:
        _CACHE.pop(next(iter(_CACHE)))


def clear():
    _CACHE.clear()
