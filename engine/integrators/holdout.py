"""Holdout for the modes other than PATH: the film's alpha cut where camera rays see it.

Cycles (integrator/shade_surface.h, ``integrate_surface_holdout``): with Film ›
Transparent, a camera ray that meets a surface with a Holdout closure of weight
w adds w (times its throughput) to the pixel's transparency: alpha × (1 − w); the
holdout part adds no colour.  PATH does this in its kernel.  For LOCAL, WHITTED,
DISTRIBUTED, RADIOSITY, HYBRID and PREVIEW ``HoldoutPass`` runs after each of
their passes: it traces the same camera rays (``camera_hit``: the same pixel key,
sample index and filter / lens sample as those modes draw) to their first hit and
takes the holdout weight of the material there (the constant row, or the
material's program evaluated at the hit: ``engine.shader.eval_rows``, shading as
seen along the normal, in the prototype's space for instances) off the film's
alpha sum: per sample alpha 1 − w where the mode wrote 1.  The colour needs nothing: the classic rows
(closure.classic_row) carry no part of the holdout weight, so that part is black.
Camera rays are not followed through transparent surfaces here (PATH follows
them, with their throughput): a holdout behind a Transparent BSDF is not cut.
"""
import numba as nb
import numpy as np

from ..bsdf import layout as L
from ..sampling import pixel_key
from .common import camera_hit


@nb.njit(cache=True, error_model="numpy")
def _hits_row(acc, cam, table, W, x0, x1, y, s0, s1, seed, prims, us, vs):
    for x in range(x0, x1):
        key = pixel_key(seed, y * W + x)
        for s in range(s0, s1):
            _dx, _dy, _dz, _tmin, _t, prim, u, v, _inst = camera_hit(acc, cam, table, key, x, y, s)
            prims[x - x0, s - s0] = prim
            us[x - x0, s - s0] = u
            vs[x - x0, s - s0] = v


@nb.njit(cache=True, parallel=True, error_model="numpy")
def camera_hits(acc, cam, table, W, x0, x1, y0, y1, s0, s1, seed, prims, us, vs):
    """First camera hit (prim, -1 on a miss; barycentrics u, v) of every sample
    s0..s1 of the pixels (y0..y1, x0..x1), as camera_hit draws them; arrays
    (y1 - y0, x1 - x0, s1 - s0)."""
    base, top, protos, imats, iproto = acc
    for y in nb.prange(y0, y1):
        _hits_row((base, top, protos, imats, iproto), cam, table, W, x0, x1, y, s0, s1, seed,
                  prims[y - y0], us[y - y0], vs[y - y0])


class HoldoutPass:
    """Cuts the film's alpha for holdout materials after a mode's passes (module doc).

    ``make(ctx)`` returns None when nothing is to do: no transparent film, or no
    material with a holdout weight."""

    def __init__(self, ctx, hold, varying):
        self.ctx, self.hold, self.varying = ctx, hold, varying

    @classmethod
    def make(cls, ctx):
        if not bool((ctx.settings.options or {}).get("film_transparent", False)):
            return None
        table = ctx.scene.shader_table()
        if not table.uses("holdout"):
            return None
        from ..bsdf import pack_materials
        rows = table.bsdf_rows(pack_materials(ctx.scene.materials))
        hold = np.clip(np.nan_to_num(rows[:, L.MT_HOLD]), 0.0, 1.0)
        n = len(table.programs)
        varying = np.zeros(len(hold), bool)
        varying[:n] = table.varying[:n]
        if table.uses("transparent"):
            ctx.left_out.append("holdout: cut at the camera ray's first hit only (not behind "
                                "transparent surfaces, which PATH follows)")
        return cls(ctx, hold, varying)

    def rows(self, y0, y1, s0, s1):
        """Take the holdout weights of samples s0..s1 of rows y0..y1 off the alpha sum;
        returns the camera rays traced."""
        c = self.ctx
        sc, f = c.scene, c.film
        x0, _, x1, _ = c.region
        shape = (y1 - y0, x1 - x0, s1 - s0)
        prims = np.empty(shape, np.int32)
        us = np.empty(shape)
        vs = np.empty(shape)
        camera_hits(c.scene_accel().data, c.cam, f.table, f.width, x0, x1, y0, y1, s0, s1,
                    c.settings.seed, prims, us, vs)
        hit = prims >= 0
        mats = np.where(hit, sc.material[np.maximum(prims, 0)], 0)
        w = np.where(hit, self.hold[mats], 0.0)
        var = hit & self.varying[mats]
        if var.any():
            from ..shader import eval_rows
            r = eval_rows(sc.shader_table(), sc, prims[var], us[var], vs[var])
            w[var] = np.clip(np.nan_to_num(r[:, L.MT_HOLD]), 0.0, 1.0)
        f.sum[y0:y1, x0:x1, 3] -= w.sum(axis=2)
        return int(np.prod(shape))
