"""Ray-tracing core: binned-SAH BVH (with a 4-wide copy for any-hit rays,
wide.py), watertight triangle test, traversal.

``build_bvh(vertices, triangles) -> BVH``; ``BVH.intersect`` / ``BVH.occluded``
trace batches. Integrators call the per-ray njit functions
``traverse.closest_hit(bvh.data, ...)`` / ``traverse.any_hit(bvh.data, ...)``
and ``offset.spawn`` (the scene-scaled ``offset_ray_origin``) directly.

Instancing (``instance.py``): ``SceneAccel.build(scene)`` adds a top-level BVH
over instance boxes and one BVH per prototype; integrators trace the whole
scene with ``instance.closest(accel.data, ...)`` -> (t, prim, u, v, instance)
and ``instance.occluded(accel.data, ...)``; ``xform.py`` holds the (24,)
transform rows that instances and moving objects (engine/motion.py) share.
"""
from .bvh import BVH, build_bvh  # noqa: F401

__all__ = ["BVH", "build_bvh"]
