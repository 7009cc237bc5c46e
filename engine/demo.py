"""The embedded demo scene: a Cornell-style box with a mirror-ish sphere and a
block, built from arrays so that it renders with no Blender at all.

Units as everywhere: metres, Watts.  The box is 2 m wide, camera on the
open side looking +Y (Blender's front view), Z up.
"""
import numpy as np

from .scene import AREA_RECTANGLE, LIGHT_AREA, LIGHT_POINT, Camera, Lights, Materials, Scene


def quad(p0, p1, p2, p3):
    """Two triangles (vertices (4,3), triangles (2,3)) for a counter-clockwise quad."""
    return np.array([p0, p1, p2, p3], np.float64), np.array([[0, 1, 2], [0, 2, 3]], np.int32)


def uv_sphere(center, radius, segments=48, rings=24):
    """A UV sphere: vertices (V,3), triangles (T,3), per-vertex unit normals (V,3)."""
    th = np.linspace(0, np.pi, rings + 1)
    ph = np.linspace(0, 2 * np.pi, segments, endpoint=False)
    T, P = np.meshgrid(th, ph, indexing="ij")
    n = np.stack([np.sin(T) * np.cos(P), np.sin(T) * np.sin(P), np.cos(T)], axis=-1).reshape(-1, 3)
    v = np.asarray(center) + radius * n
    tris = []
    for i in range(rings):
        for j in range(segments):
            a = i * segments + j
            b = i * segments + (j + 1) % segments
            c = (i + 1) * segments + j
            d = (i + 1) * segments + (j + 1) % segments
            # counter-clockwise seen from outside: e_theta x e_phi = e_r
            if i != 0:
                tris.append([a, d, b])
            if i != rings - 1:
                tris.append([a, c, d])
    return v, np.array(tris, np.int32), n


def box(lo, hi):
    """An axis-aligned closed box, faces pointing outward: vertices (8,3), triangles (12,3)."""
    x0, y0, z0 = lo
    x1, y1, z1 = hi
    v = np.array([[x0, y0, z0], [x1, y0, z0], [x1, y1, z0], [x0, y1, z0],
                  [x0, y0, z1], [x1, y0, z1], [x1, y1, z1], [x0, y1, z1]], np.float64)
    t = np.array([[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4],
                  [1, 2, 6], [1, 6, 5], [2, 3, 7], [2, 7, 6], [3, 0, 4], [3, 4, 7]], np.int32)
    return v, t


def look_at(eye, target, up=(0, 0, 1)):
    """Camera-to-world matrix looking from ``eye`` at ``target`` (camera -Z forward, +Y up)."""
    eye, target, up = (np.asarray(a, np.float64) for a in (eye, target, up))
    f = target - eye
    f /= np.linalg.norm(f)
    r = np.cross(f, up)
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = r, u, -f, eye
    return m


def demo_scene(width=320, height=240):
    """The README's demo: white/red/green box, a glossy sphere, a white block,
    a ceiling area light and a point light."""
    parts = []   # (vertices, triangles, material, smooth, normals or None)
    W = 1.0
    # Walls, normals facing into the box. Floor z=0, ceiling z=2, back y=2, left x=-1, right x=1.
    walls = [
        (quad([-W, 0, 0], [W, 0, 0], [W, 2, 0], [-W, 2, 0]), 0),        # floor (up)
        (quad([-W, 0, 2], [-W, 2, 2], [W, 2, 2], [W, 0, 2]), 0),        # ceiling (down)
        (quad([-W, 2, 0], [W, 2, 0], [W, 2, 2], [-W, 2, 2]), 0),        # back (-y)
        (quad([-W, 0, 0], [-W, 2, 0], [-W, 2, 2], [-W, 0, 2]), 1),      # left red (+x)
        (quad([W, 0, 0], [W, 0, 2], [W, 2, 2], [W, 2, 0]), 2),          # right green (-x)
    ]
    for (v, t), m in walls:
        parts.append((v, t, m, False, None))
    bv, bt = box([0.05, 0.9, 0.0], [0.65, 1.5, 1.1])
    parts.append((bv, bt, 0, False, None))
    sv, st, sn = uv_sphere([-0.45, 0.8, 0.4], 0.4)
    parts.append((sv, st, 3, True, sn))

    geo = join_parts(parts)
    materials = Materials.make(
        kd=[(0.73, 0.73, 0.73), (0.63, 0.065, 0.05), (0.14, 0.45, 0.091), (0.8, 0.8, 0.85)],
        ks=[(0, 0, 0), (0, 0, 0), (0, 0, 0), (0.4, 0.4, 0.4)],
        n=[1, 1, 1, 80],
        roughness=[1.0, 1.0, 1.0, 0.2],
        names=["white", "red", "green", "glossy"])
    light_m = np.eye(4)
    light_m[:3, 3] = (0.0, 1.0, 1.98)      # emits along local -Z = down
    lights = Lights.make(["AREA", "POINT"], power=[30.0, 10.0],
                         matrix=[light_m, np.eye(4)], shape=[AREA_RECTANGLE, 0],
                         size_x=[0.5, 1], size_y=[0.4, 1], radius=[0.0, 0.05],
                         names=["ceiling_light", "fill"])
    lights.matrix[1, :3, 3] = (0.6, 0.3, 1.6)
    cam = Camera(width=width, height=height, matrix=look_at([0, -1.7, 1.0], [0, 1.0, 1.0]),
                 lens_mm=35.0, clip_start=0.05, clip_end=100.0)
    geo.pop("object_index")
    return Scene(**geo, materials=materials, lights=lights, camera=cam,
                 world=np.array([0.02, 0.02, 0.025], np.float32), name="demo")


def join_parts(parts):
    """Scene geometry keywords (vertices, triangles, normals, smooth, material,
    object_index) of ``parts``: (vertices, triangles, material id, smooth,
    per-vertex normals or None for face normals) each, object i = part i."""
    verts, tris, mats, smooth, normals, obj = [], [], [], [], [], []
    off = 0
    for i, (v, t, m, sm, vn) in enumerate(parts):
        verts.append(v)
        tris.append(t + off)
        mats.append(np.full(len(t), m, np.int32))
        smooth.append(np.full(len(t), sm))
        obj.append(np.full(len(t), i, np.int32))
        if vn is None:
            fn = np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]])
            fn /= np.linalg.norm(fn, axis=1, keepdims=True)
            normals.append(np.repeat(fn[:, None, :], 3, axis=1))
        else:
            normals.append(vn[t])
        off += len(v)
    return dict(vertices=np.concatenate(verts).astype(np.float32), triangles=np.concatenate(tris),
                normals=np.concatenate(normals).astype(np.float32), smooth=np.concatenate(smooth),
                material=np.concatenate(mats), object_index=np.concatenate(obj))


def sphere_on_plane(material, lights=None, world=(0.3, 0.3, 0.35), camera=None, w=32, h=24):
    """A sphere of ``material`` (a dict of Materials columns) on a Lambert floor
    (the scene of the PATH contracts against Cycles): an area light unless
    ``lights`` are given, a uniform ``world``."""
    fv, ft = quad([-3, -3, 0], [3, -3, 0], [3, 3, 0], [-3, 3, 0])
    sv, st, sn = uv_sphere([0, 0, 0.7], 0.7, 32, 16)
    v = np.concatenate([fv, sv]).astype(np.float32)
    t = np.concatenate([ft, st + len(fv)])
    fn = np.repeat(np.array([[[0, 0, 1]] * 3], np.float32), 2, axis=0)
    normals = np.concatenate([fn, sn[st].astype(np.float32)])
    smooth = np.concatenate([np.zeros(2, bool), np.ones(len(st), bool)])
    cols = {"kd": [[0.7, 0.7, 0.7], [0.8, 0.8, 0.8]], "specular": [0.0, 0.5], "roughness": [1.0, 0.5]}
    for k, val in material.items():
        base = Materials.make(1).__dict__[k][0]
        cols[k] = [cols[k][0] if k in cols else base, val]
    if lights is None:
        lm = np.eye(4)
        lm[:3, 3] = (1.5, -1.0, 3.0)
        lights = Lights.make(["AREA"], power=[300.0], matrix=[lm], size_x=[1.0], size_y=[1.0])
    cam = camera or Camera(width=w, height=h, matrix=look_at([0, -4.5, 2.2], [0, 0, 0.6]), lens_mm=40,
                           clip_start=0.05, clip_end=100)
    return Scene(vertices=v, triangles=t, normals=normals, smooth=smooth,
                 material=np.concatenate([np.zeros(2, np.int32), np.ones(len(st), np.int32)]),
                 materials=Materials.make(2, **cols), lights=lights, camera=cam,
                 world=np.array(world, np.float32), name="sphere_on_plane")
