"""PREVIEW: a clay headlight look — base colour x |N·V| at the first hit.

Not an illumination model: it shows geometry, normals and the camera before
any light is considered, and is the fastest way to check an export.  It is
also the template every integrator follows: one numba kernel over rows,
camera ray -> closest hit -> shade -> film, all streams deterministic.
"""
import numba as nb

from ..camera import camera_forward
from ..film import film_add
from ..render import register_mode
from ..sampling import pixel_key
from .common import camera_hit, hit_frame, instance_row


@nb.njit(cache=True, error_model="numpy")
def _preview_row(acc, cam, table, verts, tris, shn, smooth, mat, base_color, world,
                 W, x0, x1, y, s0, s1, seed, fwx, fwy, fwz,
                 fsum, fsq, fcount, nonfinite, depth, nsum):
    for x in range(x0, x1):
        key = pixel_key(seed, y * W + x)
        for s in range(s0, s1):
            dx, dy, dz, tmin, t, prim, u, v, inst = camera_hit(acc, cam, table, key, x, y, s)
            if prim < 0:
                film_add(fsum, fsq, fcount, nonfinite, y, x, world[0], world[1], world[2], 0.0)
                continue
            _, _, _, _, _, _, nx, ny, nz = hit_frame(verts, tris, shn, smooth, prim, u, v,
                                                     instance_row(acc, inst), inst)
            c = abs(nx * dx + ny * dy + nz * dz)
            m = mat[prim]
            film_add(fsum, fsq, fcount, nonfinite, y, x, base_color[m, 0] * c,
                     base_color[m, 1] * c, base_color[m, 2] * c, 1.0)
            nsum[y, x, 0] += nx
            nsum[y, x, 1] += ny
            nsum[y, x, 2] += nz
            if s == 0:
                depth[y, x] = (t + tmin) * (dx * fwx + dy * fwy + dz * fwz)


@nb.njit(cache=True, parallel=True, error_model="numpy")
def _preview_rows(acc, cam, table, verts, tris, shn, smooth, mat, base_color, world,
                  W, x0, x1, y0, y1, s0, s1, seed,
                  fsum, fsq, fcount, nonfinite, depth, nsum):
    fwx, fwy, fwz = camera_forward(cam)
    base, top, protos, imats, iproto = acc       # parfors cannot pass nested tuples: unpack
    for y in nb.prange(y0, y1):
        # the row is its own (non-parallel) function: the parfor pass then never
        # sees the inlined traversal (numba 0.56's array analysis fails on its
        # tuple indexing, and analysing it costs compile time in every version)
        _preview_row((base, top, protos, imats, iproto), cam, table, verts, tris, shn, smooth, mat,
                     base_color, world, W, x0, x1, y, s0, s1, seed, fwx, fwy, fwz,
                     fsum, fsq, fcount, nonfinite, depth, nsum)


class Preview:
    """Integrator object for the render loop (see engine.render)."""

    def __init__(self, ctx):
        self.ctx = ctx
        sc = ctx.scene
        self.shn = sc.shading_normals()
        ctx.left_out.append("lights, shadows and materials other than base colour (PREVIEW is a clay view)")

    def render_rows(self, y0, y1, s0, s1):
        c = self.ctx
        sc, f = c.scene, c.film
        x0, _, x1, _ = c.region
        _preview_rows(c.scene_accel().data, c.cam, f.table, sc.vertices, sc.triangles, self.shn, sc.smooth,
                      sc.material, sc.materials.base_color, sc.world, f.width, x0, x1, y0, y1,
                      s0, s1, c.settings.seed, f.sum, f.sum_sq, f.count, f.nonfinite, f.depth,
                      f.normal_sum)
        return (x1 - x0) * (y1 - y0) * (s1 - s0)


register_mode("PREVIEW", Preview)
