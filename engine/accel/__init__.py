"""Ray-tracing core: binned-SAH BVH, watertight triangle test, traversal.

``build_bvh(vertices, triangles) -> BVH``; ``BVH.intersect`` / ``BVH.occluded``
trace batches. Integrators call the per-ray njit functions
``traverse.closest_hit(bvh.data, ...)`` / ``traverse.any_hit(bvh.data, ...)``
and ``offset.offset_ray_origin`` directly.
"""
from .bvh import BVH, build_bvh  # noqa: F401

__all__ = ["BVH", "build_bvh"]
