"""The shading data ``sd`` (float64, SD_SIZE) an integrator fills per hit.

Cycles' ShaderData, reduced to what the nodes read.  Normals face the side the
ray arrived from (Cycles flips N and Ng on back faces and sets ``backfacing``).
``u, v`` are the barycentric weights of corners 1 and 2 (corner 0 has
1 − u − v), the same as the BVH's hit coordinates, so a corner attribute
``cattr[prim, k, a]`` interpolates as Σ_k w_k cattr[prim, k, a].
``dpdu, dpdv`` are the triangle's world edges p1 − p0 and p2 − p0; ``spread``
gives Cycles' compact differential ``sd->dP`` (ray.dP + t · ray.dD): a value
>= 0 is the footprint's growth per unit distance (radians: a perspective
camera's pixel angle), dP = spread · t; a negative value is a constant
footprint, dP = -spread (an orthographic camera's pixel width, which Cycles
does not grow with distance).  The Bump node moves the hit by Filter Width ·
dP along make_orthonormals(Ng), as Cycles' differential_from_compact.
"""
import numba as nb

from .._jit import INLINE

SD_P, SD_N, SD_NG, SD_I = 0, 3, 6, 9
SD_PRIM, SD_U, SD_V, SD_OBJ, SD_BACK, SD_RAY, SD_RAYLEN, SD_DEPTH = 12, 13, 14, 15, 16, 17, 18, 19
SD_DIFF_DEPTH, SD_GLOSSY_DEPTH, SD_TRANSP_DEPTH, SD_TRANS_DEPTH = 20, 21, 22, 23
SD_INST, SD_SPREAD, SD_MAT, SD_DPDU, SD_DPDV, SD_T, SD_SAVE = 24, 25, 26, 27, 30, 33, 34
SD_SIZE = 39      # SD_SAVE: 5 slots where the Bump offsets keep u, v and P

# ray type flags (Light Path node)
RAY_CAMERA, RAY_SHADOW, RAY_DIFFUSE, RAY_GLOSSY, RAY_SINGULAR, RAY_REFLECT, RAY_TRANSMIT = \
    1, 2, 4, 8, 16, 32, 64
# the world's importance-map bake (Cycles' PATH_RAY_IMPORTANCE_BAKE): a Sky Texture leaves
# its sun disc out, which engine/world.py samples on its own (Cycles' sun guiding)
RAY_BAKE = 128


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def fill_sd(sd, verts, tris, prim, u, v, px, py, pz, gx, gy, gz, nx, ny, nz, dx, dy, dz,
            back, obj, inst, mat, ray, t, raylen, spread):
    """Fill ``sd`` for a hit; g and n already face the ray, d is the ray direction."""
    sd[SD_P], sd[SD_P + 1], sd[SD_P + 2] = px, py, pz
    sd[SD_N], sd[SD_N + 1], sd[SD_N + 2] = nx, ny, nz
    sd[SD_NG], sd[SD_NG + 1], sd[SD_NG + 2] = gx, gy, gz
    sd[SD_I], sd[SD_I + 1], sd[SD_I + 2] = -dx, -dy, -dz
    sd[SD_PRIM] = prim
    sd[SD_U] = u
    sd[SD_V] = v
    sd[SD_OBJ] = obj
    sd[SD_BACK] = 1.0 if back else 0.0
    sd[SD_RAY] = ray
    sd[SD_RAYLEN] = raylen
    sd[SD_INST] = inst
    sd[SD_SPREAD] = spread
    sd[SD_MAT] = mat
    sd[SD_T] = t
    i0, i1, i2 = tris[prim, 0], tris[prim, 1], tris[prim, 2]
    for k in range(3):
        sd[SD_DPDU + k] = verts[i1, k] - verts[i0, k]
        sd[SD_DPDV + k] = verts[i2, k] - verts[i0, k]


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def set_depths(sd, depth, diffuse, glossy, transparent, transmission):
    """The Light Path node's bounce counters."""
    sd[SD_DEPTH] = depth
    sd[SD_DIFF_DEPTH] = diffuse
    sd[SD_GLOSSY_DEPTH] = glossy
    sd[SD_TRANSP_DEPTH] = transparent
    sd[SD_TRANS_DEPTH] = transmission


@nb.njit(cache=True, inline=INLINE, error_model="numpy")
def fill_background(sd, dx, dy, dz, ray):
    """Fill ``sd`` for the world seen along the unit direction d (Cycles'
    shader_setup_from_background): P = d, N = Ng = I = -d, no primitive or object
    (prim, obj, inst, mat = -1), ray length FLT_MAX, no footprint."""
    for k in range(SD_SIZE):
        sd[k] = 0.0
    sd[SD_P], sd[SD_P + 1], sd[SD_P + 2] = dx, dy, dz
    sd[SD_N], sd[SD_N + 1], sd[SD_N + 2] = -dx, -dy, -dz
    sd[SD_NG], sd[SD_NG + 1], sd[SD_NG + 2] = -dx, -dy, -dz
    sd[SD_I], sd[SD_I + 1], sd[SD_I + 2] = -dx, -dy, -dz
    sd[SD_PRIM] = -1.0
    sd[SD_OBJ] = -1.0
    sd[SD_INST] = -1.0
    sd[SD_MAT] = -1.0
    sd[SD_RAY] = ray
    sd[SD_RAYLEN] = 3.4028234663852886e38
