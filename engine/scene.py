"""The renderer's only input: a validated scene of flat arrays.

Everything is in Blender's units and conventions: metres, Watts, scene-linear
Rec.709 RGB, right-handed world with +Z up, cameras looking down their local -Z
with +Y up.  Geometry is in world space at the frame time; objects that move
inside the shutter carry delta transforms (see ``Scene.object_motion``).

Instancing (``Scene.instances``): the triangles of a PROTOTYPE object are
stored once, in the prototype's own frame, and are drawn only through its
instances — (N,) prototype object ids with (N,4,4) object-to-world matrices.
``Scene.flattened()`` expands them into plain world-space triangles (the
exporter's flattening rule: normals by the inverse transpose, winding flipped
for a mirroring matrix), for modes that need per-instance data and as the
test oracle.

Construction validates every array and raises ``ValueError`` naming the field
and the first bad index (NaN/Inf, index out of range, negative power, zero
resolution, zero-length normals, ...).  Degenerate (zero-area) triangles are
dropped and counted in ``Scene.dropped_degenerate``.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field

import numba as nb
import numpy as np

# ---------------------------------------------------------------- light kinds
LIGHT_AMBIENT = 0   # uniform ambient Ia, adds to the world for the classic models
LIGHT_SUN = 1       # directional (homogeneous w = 0): strength is irradiance W/m^2
LIGHT_POINT = 2     # point (w = 1), optional radius: power in W
LIGHT_SPOT = 3      # point with a cone: size (full angle, rad) and blend
LIGHT_AREA = 4      # rectangle / disk emitting along local -Z: power in W
LIGHT_TYPES = {"AMBIENT": LIGHT_AMBIENT, "SUN": LIGHT_SUN, "POINT": LIGHT_POINT,
               "SPOT": LIGHT_SPOT, "AREA": LIGHT_AREA}

AREA_SQUARE, AREA_RECTANGLE, AREA_DISK, AREA_ELLIPSE = 0, 1, 2, 3
AREA_SHAPES = {"SQUARE": AREA_SQUARE, "RECTANGLE": AREA_RECTANGLE,
               "DISK": AREA_DISK, "ELLIPSE": AREA_ELLIPSE}

CAMERA_PERSP, CAMERA_ORTHO = 0, 1
SENSOR_FITS = ("AUTO", "HORIZONTAL", "VERTICAL")


# ------------------------------------------------------------------ kernels
# Validation of a million triangles must cost a fraction of a second (the
# export budget is 1 s per million), so the per-triangle checks are numba loops.
@nb.njit(cache=True, parallel=True)
def _nondegenerate(v, t):
    """(T,) bool: |(v1-v0) x (v2-v0)| > 1e-12 x the longest squared edge (float64)."""
    keep = np.empty(t.shape[0], np.bool_)
    for i in nb.prange(t.shape[0]):
        a, b, c = t[i, 0], t[i, 1], t[i, 2]
        e1 = np.empty(3)
        e2 = np.empty(3)
        e3 = np.empty(3)
        for k in range(3):
            e1[k] = np.float64(v[b, k]) - v[a, k]
            e2[k] = np.float64(v[c, k]) - v[a, k]
            e3[k] = np.float64(v[c, k]) - v[b, k]
        cx = e1[1] * e2[2] - e1[2] * e2[1]
        cy = e1[2] * e2[0] - e1[0] * e2[2]
        cz = e1[0] * e2[1] - e1[1] * e2[0]
        area2 = np.sqrt(cx * cx + cy * cy + cz * cz)
        l1 = e1[0] * e1[0] + e1[1] * e1[1] + e1[2] * e1[2]
        l2 = e2[0] * e2[0] + e2[1] * e2[1] + e2[2] * e2[2]
        l3 = e3[0] * e3[0] + e3[1] * e3[1] + e3[2] * e3[2]
        keep[i] = area2 > 1e-12 * max(l1, l2, l3)
    return keep


@nb.njit(cache=True, parallel=True)
def _normalize_corners(n):
    """Normalise (T,3,3) corner normals in place (float64 arithmetic); returns
    a (T,) array with the first zero-length corner per row, or -1."""
    bad = np.full(n.shape[0], -1, np.int64)
    for i in nb.prange(n.shape[0]):
        for j in range(3):
            x, y, z = np.float64(n[i, j, 0]), np.float64(n[i, j, 1]), np.float64(n[i, j, 2])
            ln = np.sqrt(x * x + y * y + z * z)
            if not (ln >= 1e-12):
                if bad[i] < 0:
                    bad[i] = j
                continue
            n[i, j, 0] = x / ln
            n[i, j, 1] = y / ln
            n[i, j, 2] = z / ln
    return bad


# ------------------------------------------------------------------ helpers
def _named(exc, prefix, what, names):
    """``exc`` ("materials.kd[2, 0] is negative ...") with the row's name first
    ("material 'Red': materials.kd[2, 0] ..."), the name a Blender user knows."""
    m = re.match(re.escape(prefix) + r"\w+\[(\d+)", str(exc))
    if m is None or not names:
        return exc
    i = int(m.group(1))
    return ValueError(f"{what} {names[i]!r}: {exc}") if 0 <= i < len(names) else exc


def _arr(name, value, dtype, shape_tail, allow_empty=True):
    """Convert ``value`` to a C-contiguous array of ``dtype`` with trailing shape."""
    try:
        a = np.ascontiguousarray(np.asarray(value, dtype=dtype))
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: cannot convert to {np.dtype(dtype).name} array ({exc})") from None
    if shape_tail is not None:
        if a.ndim == 1 and len(shape_tail) > 0 and a.size == 0:
            a = a.reshape((0,) + tuple(shape_tail))
        if a.shape[1:] != tuple(shape_tail) or a.ndim != 1 + len(shape_tail):
            raise ValueError(f"{name}: expected shape (N, {', '.join(map(str, shape_tail))}) "
                             f"but got {a.shape}" if shape_tail else
                             f"{name}: expected shape (N,) but got {a.shape}")
    if not allow_empty and a.shape[0] == 0:
        raise ValueError(f"{name}: must not be empty")
    return a


def _finite(name, a):
    if a.dtype.kind == "f":
        bad = ~np.isfinite(a)
        if bad.any():
            idx = np.argwhere(bad)[0]
            raise ValueError(f"{name}[{', '.join(map(str, idx))}] is not finite ({a[tuple(idx)]})")


def _affine_defects(bottom, linear):
    """First index (a tuple) of a matrix whose bottom row (..., 4) is not
    (0, 0, 0, 1), first index of one whose linear part (..., 3, 3) is singular
    relative to its scale (or None each), and the determinants."""
    def first(bad):
        return tuple(int(x) for x in np.argwhere(bad)[0]) if bad.any() else None
    det = np.linalg.det(linear)
    scale = np.abs(linear).max(axis=(-2, -1))
    singular = ~(np.abs(det) > 1e-12 * scale ** 3) | ~(np.abs(det) > 1e-300)
    return first(np.abs(bottom - np.array([0.0, 0.0, 0.0, 1.0])).max(axis=-1) > 1e-9), first(singular), det


def _nonneg(name, a):
    bad = a < 0
    if np.any(bad):
        idx = np.argwhere(bad)[0]
        raise ValueError(f"{name}[{', '.join(map(str, idx))}] is negative ({a[tuple(idx)]})")


def _range(name, a, lo, hi):
    bad = (a < lo) | (a > hi)
    if np.any(bad):
        idx = np.argwhere(bad)[0]
        raise ValueError(f"{name}[{', '.join(map(str, idx))}] = {a[tuple(idx)]} is outside [{lo}, {hi}]")


def _per_row(name, value, n, default, dtype, tail=()):
    """A per-row table column: ``None`` → ``default`` broadcast to n rows."""
    if value is None:
        value = np.array(np.broadcast_to(np.asarray(default, dtype=dtype), (n,) + tail))  # writable copy
    a = _arr(name, value, dtype, tail)
    if a.shape[0] != n:
        raise ValueError(f"{name}: has {a.shape[0]} rows but the table has {n}")
    _finite(name, a)
    return a


# ---------------------------------------------------------------- materials
@dataclass
class Materials:
    """Material table, one row per material id.

    Classic (Phong 1975) coefficients, per RGB channel where it matters:
      ka (M,3) ambient, kd (M,3) diffuse, ks (M,3) specular, n (M,) exponent,
      mirror (M,3) ideal reflectance r_r, transmittance (M,3) r_b, ior (M,).
    Physically based parameters for the Monte Carlo modes:
      base_color (M,3), roughness (M,) in [0,1] (GGX alpha = roughness^2),
      metallic (M,) in [0,1], specular (M,) Principled "Specular IOR Level"
      (0.5 = IOR-derived F0), transmission (M,) weight in [0,1],
      multiscatter (M,) 0 or 1: Cycles' "Multiscatter GGX" energy compensation
      of the metal and specular lobes (1; the exporter reads the node's
      distribution, Cycles' default) or single-scatter GGX (0, the default here).
    emission (M,3): emitted radiance W/(sr m^2) (Blender's colour x strength),
      two-sided like Cycles' mesh emission.
    names: for messages.
    """
    ka: np.ndarray
    kd: np.ndarray
    ks: np.ndarray
    n: np.ndarray
    mirror: np.ndarray
    transmittance: np.ndarray
    ior: np.ndarray
    emission: np.ndarray
    base_color: np.ndarray
    roughness: np.ndarray
    metallic: np.ndarray
    specular: np.ndarray
    transmission: np.ndarray
    multiscatter: np.ndarray = None
    names: list = field(default_factory=list)

    @property
    def count(self):
        return self.kd.shape[0]

    @classmethod
    def make(cls, count=None, *, kd=None, ka=None, ks=None, n=None, mirror=None,
             transmittance=None, ior=None, emission=None, base_color=None,
             roughness=None, metallic=None, specular=None, transmission=None, multiscatter=None,
             names=None):
        """Build and validate a material table; omitted columns take defaults.

        Defaults: kd = base_color = 0.8 grey, ka = ks = mirror = transmittance = 0,
        n = 32, ior = 1.5, roughness = 0.5, metallic = transmission = 0,
        specular = 0.5, emission = 0, multiscatter = 0.  ``kd`` or ``base_color``
        alone fills both.
        """
        if count is None:
            for v in (kd, base_color, emission, ks):
                if v is not None:
                    count = len(v)
                    break
            else:
                count = 1
        if kd is None and base_color is not None:
            kd = base_color
        if base_color is None and kd is not None:
            base_color = kd
        f32 = np.float32
        m = cls(
            ka=_per_row("materials.ka", ka, count, (0, 0, 0), f32, (3,)),
            kd=_per_row("materials.kd", kd, count, (0.8, 0.8, 0.8), f32, (3,)),
            ks=_per_row("materials.ks", ks, count, (0, 0, 0), f32, (3,)),
            n=_per_row("materials.n", n, count, 32.0, f32),
            mirror=_per_row("materials.mirror", mirror, count, (0, 0, 0), f32, (3,)),
            transmittance=_per_row("materials.transmittance", transmittance, count, (0, 0, 0), f32, (3,)),
            ior=_per_row("materials.ior", ior, count, 1.5, f32),
            emission=_per_row("materials.emission", emission, count, (0, 0, 0), f32, (3,)),
            base_color=_per_row("materials.base_color", base_color, count, (0.8, 0.8, 0.8), f32, (3,)),
            roughness=_per_row("materials.roughness", roughness, count, 0.5, f32),
            metallic=_per_row("materials.metallic", metallic, count, 0.0, f32),
            specular=_per_row("materials.specular", specular, count, 0.5, f32),
            transmission=_per_row("materials.transmission", transmission, count, 0.0, f32),
            multiscatter=_per_row("materials.multiscatter", multiscatter, count, 0.0, f32),
            names=list(names) if names is not None else [f"material{i}" for i in range(count)],
        )
        m.validate()
        return m

    def validate(self):
        try:
            self._validate()
        except ValueError as exc:
            raise _named(exc, "materials.", "material", self.names) from None

    def _validate(self):
        for name in ("ka", "kd", "ks", "n", "mirror", "transmittance", "emission",
                     "base_color", "specular"):
            _nonneg(f"materials.{name}", getattr(self, name))
        if self.multiscatter is None:
            self.multiscatter = np.zeros(self.count, np.float32)
        for name in ("roughness", "metallic", "transmission", "multiscatter"):
            _range(f"materials.{name}", getattr(self, name), 0.0, 1.0)
        bad = self.ior <= 0
        if bad.any():
            i = int(np.argmax(bad))
            raise ValueError(f"materials.ior[{i}] = {self.ior[i]} must be > 0")
        if len(self.names) != self.count:
            raise ValueError(f"materials.names: has {len(self.names)} names for {self.count} materials")


def a_lin_t(a_mat):
    """Transpose of a 4x4 matrix's linear part: row vectors @ it map directions."""
    return np.asarray(a_mat, np.float64)[:3, :3].T


# ------------------------------------------------------------------- lights
@dataclass
class Lights:
    """Light table, one row per light, in Cycles' units (shared/CYCLES.md).

    kind (L,) int: LIGHT_* above.  color (L,3) linear RGB; power (L,):
      POINT/SPOT/AREA: Watts; SUN: irradiance strength W/m^2; AMBIENT: radiance.
    matrix (L,4,4): the light object's world matrix (position = column 3,
      emission along local -Z; spot cones and area sizes live in this frame, so
      object scale squashes cones and scales areas as in Cycles).
    radius (L,): point/spot radius m; soft_falloff (L,) bool (Cycles 5.0 default on).
    spot_size (L,) full cone angle rad; spot_blend (L,) in [0,1].
    angle (L,): sun angular diameter rad.
    shape (L,) AREA_*; size_x, size_y (L,) m (square/disk use size_x for both).
    spread (L,): area spread angle rad (pi = no spread).
    names: for messages.
    """
    kind: np.ndarray
    color: np.ndarray
    power: np.ndarray
    matrix: np.ndarray
    radius: np.ndarray
    soft_falloff: np.ndarray
    spot_size: np.ndarray
    spot_blend: np.ndarray
    angle: np.ndarray
    shape: np.ndarray
    size_x: np.ndarray
    size_y: np.ndarray
    spread: np.ndarray
    names: list = field(default_factory=list)

    @property
    def count(self):
        return self.kind.shape[0]

    @property
    def position(self):
        """(L,3) world positions."""
        return np.ascontiguousarray(self.matrix[:, :3, 3])

    @property
    def direction(self):
        """(L,3) unit emission directions (world image of local -Z)."""
        d = -self.matrix[:, :3, 2]
        ln = np.linalg.norm(d, axis=1, keepdims=True)
        return np.ascontiguousarray(d / np.where(ln > 0, ln, 1.0))

    @property
    def intensity(self):
        """(L,3) colour x power."""
        return self.color * self.power[:, None]

    @classmethod
    def empty(cls):
        return cls.make([])

    @classmethod
    def make(cls, kind, *, color=None, power=None, matrix=None, position=None,
             radius=None, soft_falloff=None, spot_size=None, spot_blend=None, angle=None,
             shape=None, size_x=None, size_y=None, spread=None, names=None):
        """Build and validate a light table.

        ``kind`` is a list of LIGHT_* ints or names ("POINT", ...).  ``position``
        (L,3) may be given instead of ``matrix`` for lights that need no
        orientation.  Defaults follow Blender: power 1000 W (sun 1 W/m^2),
        radius 0.1 m → 0 here unless given, spot size 45 deg, blend 0.15,
        sun angle 0.526 deg, area square 1 m, spread pi.
        """
        kind = [LIGHT_TYPES[k] if isinstance(k, str) else k for k in kind]
        kind = _arr("lights.kind", kind, np.int32, ())
        L = kind.shape[0]
        bad = (kind < 0) | (kind > LIGHT_AREA)
        if bad.any():
            i = int(np.argmax(bad))
            raise ValueError(f"lights.kind[{i}] = {kind[i]} is not a light type")
        if matrix is None:
            matrix = np.broadcast_to(np.eye(4), (L, 4, 4)).copy()
            if position is not None:
                pos = _arr("lights.position", position, np.float64, (3,))
                if pos.shape[0] != L:
                    raise ValueError(f"lights.position: has {pos.shape[0]} rows for {L} lights")
                _finite("lights.position", pos)
                matrix[:, :3, 3] = pos
        if shape is not None:
            shape = [AREA_SHAPES[s] if isinstance(s, str) else s for s in shape]
        if power is None:
            power = np.where(kind == LIGHT_SUN, 1.0, 1000.0)
        lt = cls(
            kind=kind,
            color=_per_row("lights.color", color, L, (1, 1, 1), np.float32, (3,)),
            power=_per_row("lights.power", power, L, 1000.0, np.float64),
            matrix=_per_row("lights.matrix", matrix, L, np.eye(4), np.float64, (4, 4)),
            radius=_per_row("lights.radius", radius, L, 0.0, np.float64),
            soft_falloff=_per_row("lights.soft_falloff", soft_falloff, L, True, np.bool_),
            spot_size=_per_row("lights.spot_size", spot_size, L, np.radians(45.0), np.float64),
            spot_blend=_per_row("lights.spot_blend", spot_blend, L, 0.15, np.float64),
            angle=_per_row("lights.angle", angle, L, np.radians(0.526), np.float64),
            shape=_per_row("lights.shape", shape, L, AREA_SQUARE, np.int32),
            size_x=_per_row("lights.size_x", size_x, L, 1.0, np.float64),
            size_y=_per_row("lights.size_y", size_y, L, 1.0, np.float64),
            spread=_per_row("lights.spread", spread, L, np.pi, np.float64),
            names=list(names) if names is not None else [f"light{i}" for i in range(L)],
        )
        lt.validate()
        return lt

    def validate(self):
        try:
            self._validate()
        except ValueError as exc:
            raise _named(exc, "lights.", "light", self.names) from None

    def _validate(self):
        for name in ("color", "power", "radius", "size_x", "size_y", "angle"):
            _nonneg(f"lights.{name}", getattr(self, name))
        _range("lights.spot_size", self.spot_size, 0.0, np.pi)
        _range("lights.spot_blend", self.spot_blend, 0.0, 1.0)
        _range("lights.spread", self.spread, 0.0, np.pi)
        _range("lights.shape", self.shape, 0, AREA_ELLIPSE)
        if len(self.names) != self.count:
            raise ValueError(f"lights.names: has {len(self.names)} names for {self.count} lights")
        # A light's frame must be invertible where it defines a direction or an area.
        for i in range(self.count):
            if self.kind[i] in (LIGHT_SUN, LIGHT_SPOT, LIGHT_AREA):
                if abs(np.linalg.det(self.matrix[i, :3, :3])) < 1e-300:
                    raise ValueError(f"lights.matrix[{i}] ({self.names[i]}) is singular: "
                                     "a sun, spot or area light needs an orientation")


# ------------------------------------------------------------------- camera
@dataclass
class Camera:
    """A Blender camera.

    kind: CAMERA_PERSP or CAMERA_ORTHO.  matrix (4,4): camera-to-world (the
    camera looks down local -Z, +Y up; scale is ignored).  lens_mm: focal
    length; sensor_width/height mm and sensor_fit as in Blender; ortho_scale m
    (the larger image side for AUTO fit); shift_x/y in units of the larger
    image side; width/height: pixels after the resolution percentage; pixel
    aspect (pixel_aspect_x / pixel_aspect_y); clip_start/end m;
    aperture_radius m (0 = pinhole), focus_distance m along the view axis,
    aperture_blades (0 = disk), aperture_rotation rad, aperture_ratio;
    shutter (t0, t1): open/close times in frames relative to the frame;
    border (xmin, ymin, xmax, ymax) in [0,1], from the bottom-left like Blender.
    """
    width: int = 640
    height: int = 480
    kind: int = CAMERA_PERSP
    matrix: np.ndarray = field(default_factory=lambda: np.eye(4))
    lens_mm: float = 50.0
    sensor_width: float = 36.0
    sensor_height: float = 24.0
    sensor_fit: str = "AUTO"
    ortho_scale: float = 6.0
    shift_x: float = 0.0
    shift_y: float = 0.0
    pixel_aspect: float = 1.0
    clip_start: float = 0.1
    clip_end: float = 1000.0
    aperture_radius: float = 0.0
    focus_distance: float = 10.0
    aperture_blades: int = 0
    aperture_rotation: float = 0.0
    aperture_ratio: float = 1.0
    shutter: tuple = (0.0, 0.0)
    border: tuple = (0.0, 0.0, 1.0, 1.0)

    def validate(self):
        for name in ("width", "height"):
            v = getattr(self, name)
            if int(v) != v or v < 1:
                raise ValueError(f"camera.{name} = {v}: the resolution must be a positive integer")
        self.width, self.height = int(self.width), int(self.height)
        if self.width * self.height > 2 ** 28:
            raise ValueError(f"camera: resolution {self.width}x{self.height} is too large")
        self.matrix = _arr("camera.matrix", self.matrix, np.float64, (4,))
        if self.matrix.shape != (4, 4):
            raise ValueError(f"camera.matrix: expected shape (4, 4) but got {self.matrix.shape}")
        _finite("camera.matrix", self.matrix)
        if abs(np.linalg.det(self.matrix[:3, :3])) < 1e-300:
            raise ValueError("camera.matrix is singular")
        for name in ("lens_mm", "sensor_width", "sensor_height", "ortho_scale",
                     "pixel_aspect", "aperture_ratio"):
            v = float(getattr(self, name))
            if not np.isfinite(v) or v <= 0:
                raise ValueError(f"camera.{name} = {v} must be positive and finite")
        for name in ("shift_x", "shift_y", "clip_start", "clip_end", "aperture_radius",
                     "focus_distance", "aperture_rotation"):
            v = float(getattr(self, name))
            if not np.isfinite(v):
                raise ValueError(f"camera.{name} = {v} is not finite")
        if self.sensor_fit not in SENSOR_FITS:
            raise ValueError(f"camera.sensor_fit = {self.sensor_fit!r}: expected one of {SENSOR_FITS}")
        if self.kind not in (CAMERA_PERSP, CAMERA_ORTHO):
            raise ValueError(f"camera.kind = {self.kind}: expected CAMERA_PERSP or CAMERA_ORTHO")
        if self.clip_start < 0 or self.clip_end <= self.clip_start:
            raise ValueError(f"camera: clip range [{self.clip_start}, {self.clip_end}] is empty")
        if self.aperture_radius < 0:
            raise ValueError(f"camera.aperture_radius = {self.aperture_radius} is negative")
        if self.aperture_radius > 0 and self.focus_distance <= 0:
            raise ValueError(f"camera.focus_distance = {self.focus_distance} must be > 0 with depth of field")
        t0, t1 = map(float, self.shutter)
        if not (np.isfinite(t0) and np.isfinite(t1)) or t1 < t0:
            raise ValueError(f"camera.shutter = {self.shutter}: needs finite open <= close")
        self.shutter = (t0, t1)
        b = np.asarray(self.border, dtype=np.float64)
        if b.shape != (4,) or not np.all(np.isfinite(b)) or b.min() < 0 or b.max() > 1 \
                or b[2] <= b[0] or b[3] <= b[1]:
            raise ValueError(f"camera.border = {tuple(self.border)}: needs 0 <= min < max <= 1")
        self.border = tuple(float(x) for x in b)



OI_SIZE = 21      # an Object Info row's width (engine/shader/svm.py OI_*)

# ---------------------------------------------------------------- instances
@dataclass
class Instances:
    """Instances of prototype objects (two-level instancing).

    object (N,) int32: prototype object id (``Scene.object_index``) per instance.
    matrix (N,4,4) float64: maps the prototype's STORED geometry to world space
      (affine: bottom row 0 0 0 1; invertible).
    names: per instance, for messages (default "<prototype>[i]").
    motion: None, or (N,K,4,4) float64 delta transforms over the shutter, as
      ``Scene.object_motion``: instance i's world geometry at shutter sample k
      is motion[i, k] @ matrix[i] @ stored geometry (times: Scene.motion_times).
      A moving instance still shares its prototype's triangles (engine/motion.py).
    object_info: None, or (N,21) float32 Object Info rows per instance, laid out
      as ``Scene.object_info`` (location, colour, alpha, pass index, random,
      world-to-object 3x4): what the Object Info node and Object coordinates read
      on instance i (Cycles gives every instance its own random and location).
      None: each instance takes its prototype's colour, alpha, pass index and
      random, with its own location and inverse matrix from ``matrix``.
    """
    object: np.ndarray
    matrix: np.ndarray
    names: list = field(default_factory=list)
    motion: np.ndarray | None = None
    object_info: np.ndarray | None = None

    @property
    def count(self):
        return self.object.shape[0]

    @classmethod
    def make(cls, object, matrix, names=None, motion=None, object_info=None):
        """Build an instance table (validated against a scene by ``Scene``)."""
        return cls(object=object, matrix=matrix, names=list(names) if names is not None else [],
                   motion=motion, object_info=object_info)

    def moving(self):
        """(N,) bool: instance i's delta differs from the identity at some sample."""
        if self.motion is None:
            return np.zeros(self.count, bool)
        return np.abs(self.motion - np.eye(4)).max(axis=(1, 2, 3)) > 1e-12

    def validate(self):
        self.object = _arr("instances.object", self.object, np.int32, ())
        N = self.object.shape[0]
        self.matrix = _arr("instances.matrix", self.matrix, np.float64, (4, 4))
        if self.matrix.shape[0] != N:
            raise ValueError(f"instances.matrix: has {self.matrix.shape[0]} rows for {N} instances")
        _finite("instances.matrix", self.matrix)
        if N:
            bottom, singular, det = _affine_defects(self.matrix[:, 3], self.matrix[:, :3, :3])
            if bottom is not None:
                i, = bottom
                raise ValueError(f"instances.matrix[{i}]: bottom row {self.matrix[i, 3].tolist()} "
                                 "is not (0, 0, 0, 1): only affine matrices")
            if singular is not None:
                i, = singular
                raise ValueError(f"instances.matrix[{i}] is singular (det {det[i]:g}): "
                                 "an instance needs an invertible matrix")
        if self.names and len(self.names) != N:
            raise ValueError(f"instances.names: has {len(self.names)} names for {N} instances")
        if self.object_info is not None:
            self.object_info = _arr("instances.object_info", self.object_info, np.float32, (OI_SIZE,))
            if self.object_info.shape[0] != N:
                raise ValueError(f"instances.object_info: has {self.object_info.shape[0]} rows "
                                 f"for {N} instances")
            _finite("instances.object_info", self.object_info)
        if self.motion is not None:
            self.motion = _arr("instances.motion", self.motion, np.float64, None)
            mo = self.motion
            if mo.ndim != 4 or mo.shape[0] != N or mo.shape[2:] != (4, 4):
                raise ValueError(f"instances.motion: expected shape ({N}, K, 4, 4) but got {mo.shape}")
            _finite("instances.motion", mo)
            bottom, singular, det = _affine_defects(mo[:, :, 3], mo[:, :, :3, :3] @ self.matrix[:, None, :3, :3])
            if bottom is not None:
                i, k = bottom
                raise ValueError(f"instances.motion[{i}, {k}]: bottom row is not (0, 0, 0, 1): "
                                 "only affine deltas")
            if singular is not None:
                i, k = singular
                raise ValueError(f"instances.motion[{i}, {k}] @ instances.matrix[{i}] is singular "
                                 f"(det {det[i, k]:g}): a moving instance needs an invertible "
                                 "matrix at every motion sample")


# -------------------------------------------------------------------- scene
@dataclass
class Scene:
    """A validated scene: triangles in world space plus tables.

    vertices (V,3) float32 world positions.
    triangles (T,3) int32 vertex indices (counter-clockwise = front).
    normals (T,3,3) float32 per-corner shading normals (unit length after
      validation; Blender's split normals), or None → face normals.
    smooth (T,) bool: face is smooth-shaded (use corner normals) or flat.
    material (T,) int32 material id per face.
    object_index (T,) int32 object id per face (for motion, passes, stats).
    object_names: list of object names, for messages.
    object_motion: None, or (O,K,4,4) float64 delta transforms: world position
      at shutter sample k = object_motion[o, k] @ frame-time world position.
    motion_times (K,) float64 in frames relative to the frame, increasing.
    instances: None, or an ``Instances`` table: the objects it names are
      prototypes, drawn only through their instances (module doc); a
      prototype's ``object_motion`` must be the identity — instances move by
      ``instances.motion``.
    world (3,) float32: uniform world background radiance (Blender World colour
      x strength); also the ambient Ia of the classic models.
    shaders: None, or one node-graph description (engine/shader/README.md) or
      None per material row: a graph replaces its row, which is then derived
      from the compiled closure (constant graphs) or its average over the
      material's faces (graphs that vary over the surface).
    images: engine.shader.texture.ImageSpec list the graphs' Image Texture
      nodes index.
    attributes: {key: (T,3,k) float32} corner attributes the graphs read:
      "uv:NAME", "color:NAME", "attr:NAME", "tangent:UVNAME" (k=4, world
      space, sign in w), "generated", "object"; "uv:" / "color:" are the active
      render layers.
    object_info: None or (O,21) float32 per object: location, colour, alpha,
      pass index, random, world-to-object 3x4 (engine/shader/svm.py OI_*).
    world_shader: None, or the World's node graph (engine/shader/README.md; output
      "Surface" -> Background closures; Environment Texture, Mapping, Mix/Add Shader,
      Light Path...).  One that folds to a constant replaces ``world``; one that
      varies is evaluated per ray and importance sampled (engine/world.py), and
      ``world`` becomes its mean radiance.
    world_map_resolution: the world's importance map: -1 automatic (twice
      the largest Environment Texture image, at least 1024 x 512; engine/world.py
      map_size says why, and how that differs from Cycles 5.0's AUTOMATIC), 0 none
      (uniform sphere sampling), N > 0 an N x N/2 map (Cycles' MANUAL).
    """
    vertices: np.ndarray
    triangles: np.ndarray
    materials: Materials
    lights: Lights
    camera: Camera
    normals: np.ndarray | None = None
    smooth: np.ndarray | None = None
    material: np.ndarray | None = None
    object_index: np.ndarray | None = None
    object_names: list = field(default_factory=list)
    object_motion: np.ndarray | None = None
    motion_times: np.ndarray | None = None
    world: np.ndarray = field(default_factory=lambda: np.zeros(3, np.float32))
    instances: Instances | None = None
    shaders: list | None = None
    images: list = field(default_factory=list)
    attributes: dict | None = None
    object_info: np.ndarray | None = None
    world_shader: dict | None = None
    world_map_resolution: int = -1
    name: str = "scene"
    dropped_degenerate: int = 0
    warnings: list = field(default_factory=list)

    def __post_init__(self):
        try:
            self._validate()
        except ValueError as exc:
            raise self._with_object(exc) from None

    def _with_object(self, exc):
        """``exc`` with the Blender object a vertex / triangle row belongs to named first
        (issue 23: "object 'Cube': vertex 3 ..." instead of a flat array index)."""
        msg = str(exc)
        m = re.match(r"(vertices|normals|triangles|material|smooth|object_index)\[(\d+)", msg)
        names = list(self.object_names or [])
        oi = getattr(self, "object_index", None)
        if m is None or not names or not isinstance(oi, np.ndarray) or oi.ndim != 1:
            return exc
        row = int(m.group(2))
        try:
            tris = np.asarray(self.triangles)
            if m.group(1) == "vertices":
                hit = np.argwhere((tris == row).any(axis=1)) if tris.ndim == 2 else np.zeros((0, 1))
                if not hit.size:
                    return exc
                tri = int(hit[0, 0])
                first = int(tris[oi == oi[tri]].min())          # the object's first vertex row
                local = f"vertex {row - first}"
            else:
                tri = row
                first = int(np.argmax(oi == oi[tri]))
                local = f"face {tri - first}"
            obj = int(oi[tri])
        except (IndexError, ValueError, TypeError):
            return exc
        if not 0 <= obj < len(names):
            return exc
        return ValueError(f"object {names[obj]!r}, {local}: {msg}")

    # -- derived ----------------------------------------------------------
    @property
    def triangle_count(self):
        return self.triangles.shape[0]

    def face_normals(self):
        """(T,3) float32 unit geometric normals (counter-clockwise winding)."""
        v = self.vertices.astype(np.float64)
        t = self.triangles
        n = np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]])
        ln = np.linalg.norm(n, axis=1, keepdims=True)
        return (n / np.where(ln > 0, ln, 1.0)).astype(np.float32)

    def bounds(self):
        """((3,), (3,)) world bounds of the geometry (instances included); zeros when empty."""
        if self.vertices.shape[0] == 0 or self.triangles.shape[0] == 0:
            return np.zeros(3), np.zeros(3)
        if self.instances is None:
            used = self.vertices[np.unique(self.triangles)]
            return used.min(axis=0).astype(np.float64), used.max(axis=0).astype(np.float64)
        boxes = [b for b in (self._box(self.triangles[~self.prototype_mask()]),) if b is not None]
        wb = self.instance_bounds()
        if wb.shape[0]:
            boxes.append((wb[:, 0].min(axis=0), wb[:, 1].max(axis=0)))
        if not boxes:
            return np.zeros(3), np.zeros(3)
        return (np.min([b[0] for b in boxes], axis=0), np.max([b[1] for b in boxes], axis=0))

    def _box(self, tris):
        if tris.shape[0] == 0:
            return None
        used = self.vertices[np.unique(tris)].astype(np.float64)
        return used.min(axis=0), used.max(axis=0)

    # -- instancing -------------------------------------------------------
    def prototype_mask(self):
        """(T,) bool: triangles of prototype objects (drawn only through instances)."""
        if self.instances is None:
            return np.zeros(self.triangle_count, np.bool_)
        return np.isin(self.object_index, np.unique(self.instances.object))

    def prototype_bounds(self):
        """{object id: ((3,), (3,))} float64 bounds of each prototype's stored geometry."""
        out = {}
        if self.instances is None:
            return out
        for o in np.unique(self.instances.object):
            out[int(o)] = self._box(self.triangles[self.object_index == o])
        return out

    def instance_bounds(self):
        """(N, 2, 3) float64 world boxes of the instances (the prototype box's 8 corners mapped)."""
        if self.instances is None:
            return np.zeros((0, 2, 3))
        ins = self.instances
        pb = self.prototype_bounds()
        lo = np.array([pb[int(o)][0] for o in ins.object]).reshape(-1, 3)
        hi = np.array([pb[int(o)][1] for o in ins.object]).reshape(-1, 3)
        corners = np.stack([np.where(np.array([(c >> k) & 1 for k in range(3)], bool), hi, lo)
                            for c in range(8)], axis=1)                    # (N, 8, 3)
        a = ins.matrix[:, :3, :3]
        w = np.einsum("nij,nkj->nki", a, corners) + ins.matrix[:, None, :3, 3]
        return np.stack([w.min(axis=1), w.max(axis=1)], axis=1)

    @property
    def flattened_triangle_count(self):
        """Triangles the scene would have with every instance expanded."""
        if self.instances is None:
            return self.triangle_count
        per = np.bincount(self.object_index, minlength=int(self.instances.object.max()) + 1)
        return int((~self.prototype_mask()).sum() + per[self.instances.object].sum())

    def flattened(self):
        """This scene with every instance expanded into world-space triangles.

        Non-instanced triangles keep their order; instance i's triangles follow,
        as a new object (id ``len(object_names) + i``).  Per instance: vertices by
        the matrix A, corner normals by A^-T (renormalised), winding and corner
        order flipped when det A < 0 — exactly addon/export/mesh.MeshData.transformed.
        Returns ``self`` when there are no instances.
        """
        if self.instances is None:
            return self
        ins = self.instances
        proto = self.prototype_mask()
        n_obj = len(self.object_names)
        vparts, tparts, nparts, sparts, mparts, oparts = [self.vertices], [self.triangles[~proto]], \
            [], [self.smooth[~proto]], [self.material[~proto]], [self.object_index[~proto]]
        aparts = {k: [np.asarray(a)[~proto]] for k, a in (self.attributes or {}).items()}
        if self.normals is not None:
            nparts.append(self.normals[~proto])
        per_proto = {}
        for o in np.unique(ins.object):
            sel = np.flatnonzero(self.object_index == o)
            used, inv = np.unique(self.triangles[sel], return_inverse=True)
            per_proto[int(o)] = (sel, used, inv.reshape(-1, 3).astype(np.int32))
        nv = self.vertices.shape[0]
        names = list(self.object_names)
        for i in range(ins.count):
            o = int(ins.object[i])
            sel, used, local = per_proto[o]
            m = ins.matrix[i]
            a = m[:3, :3]
            vparts.append((self.vertices[used].astype(np.float64) @ a.T + m[:3, 3]).astype(np.float32))
            flip = np.linalg.det(a) < 0
            tparts.append((local[:, [0, 2, 1]] if flip else local) + nv)
            if self.normals is not None:
                n = self.normals[sel].astype(np.float64) @ np.linalg.inv(a)
                n /= np.maximum(np.linalg.norm(n, axis=2, keepdims=True), 1e-300)
                nparts.append((n[:, [0, 2, 1]] if flip else n).astype(np.float32))
            sparts.append(self.smooth[sel])
            mparts.append(self.material[sel])
            for k, a in (self.attributes or {}).items():
                c = np.array(np.asarray(a)[sel], np.float32)
                if k.startswith("tangent:"):
                    t = c[:, :, :3].astype(np.float64) @ a_lin_t(a_mat=m)
                    t /= np.maximum(np.linalg.norm(t, axis=2, keepdims=True), 1e-300)
                    c[:, :, :3] = t
                    if flip:                   # a mirror flips the bitangent (MeshData.transformed_attrs)
                        c[:, :, 3] = -c[:, :, 3]
                aparts[k].append(c[:, [0, 2, 1]] if flip else c)
            oparts.append(np.full(sel.shape[0], n_obj + i, np.int32))
            names.append(ins.names[i] if ins.names else f"{self.object_names[o]}[{i}]")
            nv += used.shape[0]
        om = self.object_motion
        if ins.motion is not None:
            base = om[:n_obj] if om is not None else np.broadcast_to(np.eye(4), (n_obj,) + ins.motion.shape[1:])
            om = np.concatenate([base, ins.motion])
        elif om is not None:
            om = np.concatenate([om[:n_obj], np.broadcast_to(np.eye(4), (ins.count,) + om.shape[1:])])
        return Scene(vertices=np.concatenate(vparts), triangles=np.concatenate(tparts),
                     materials=self.materials, lights=self.lights, camera=self.camera,
                     normals=np.concatenate(nparts) if self.normals is not None else None,
                     smooth=np.concatenate(sparts), material=np.concatenate(mparts),
                     object_index=np.concatenate(oparts), object_names=names, object_motion=om,
                     motion_times=self.motion_times, world=self.world, name=self.name,
                     dropped_degenerate=self.dropped_degenerate, warnings=list(self.warnings),
                     shaders=self.shaders, images=self.images,
                     world_shader=self.world_shader, world_map_resolution=self.world_map_resolution,
                     attributes={k: np.concatenate(v) for k, v in aparts.items()} or None,
                     object_info=self.info_rows())

    # -- validation -------------------------------------------------------
    def _validate(self):
        self.vertices = _arr("vertices", self.vertices, np.float32, (3,))
        _finite("vertices", self.vertices)
        self.triangles = _arr("triangles", self.triangles, np.int32, (3,))
        V, T = self.vertices.shape[0], self.triangles.shape[0]
        if T:
            bad = (self.triangles < 0) | (self.triangles >= V)
            if bad.any():
                i, j = np.argwhere(bad)[0]
                raise ValueError(f"triangles[{i}, {j}] = {self.triangles[i, j]} is out of range "
                                 f"for {V} vertices")
        if not isinstance(self.materials, Materials):
            raise ValueError("materials: expected an engine.scene.Materials table")
        if not isinstance(self.lights, Lights):
            raise ValueError("lights: expected an engine.scene.Lights table")
        if not isinstance(self.camera, Camera):
            raise ValueError("camera: expected an engine.scene.Camera")
        self.materials.validate()
        self.lights.validate()
        self.camera.validate()

        self.smooth = (np.zeros(T, np.bool_) if self.smooth is None
                       else _arr("smooth", self.smooth, np.bool_, ()))
        self.material = (np.zeros(T, np.int32) if self.material is None
                         else _arr("material", self.material, np.int32, ()))
        self.object_index = (np.zeros(T, np.int32) if self.object_index is None
                             else _arr("object_index", self.object_index, np.int32, ()))
        for name in ("smooth", "material", "object_index"):
            a = getattr(self, name)
            if a.shape[0] != T:
                raise ValueError(f"{name}: has {a.shape[0]} entries for {T} triangles")
        M = self.materials.count
        if T:
            bad = (self.material < 0) | (self.material >= M)
            if bad.any():
                i = int(np.argmax(bad))
                raise ValueError(f"material[{i}] = {self.material[i]} is out of range for {M} materials")
        n_obj = max(len(self.object_names), int(self.object_index.max()) + 1 if T else 0)
        if T and self.object_index.min() < 0:
            i = int(np.argmin(self.object_index))
            raise ValueError(f"object_index[{i}] = {self.object_index[i]} is negative")
        if len(self.object_names) < n_obj:
            self.object_names = list(self.object_names) + [
                f"object{i}" for i in range(len(self.object_names), n_obj)]
        if self.object_info is not None:
            self.object_info = _arr("object_info", self.object_info, np.float32, (OI_SIZE,))
            _finite("object_info", self.object_info)
            n_obj = len(self.object_names)
            if self.object_info.shape[0] < n_obj:
                raise ValueError(f"object_info: has {self.object_info.shape[0]} rows for "
                                 f"{n_obj} objects")

        if self.normals is not None:
            given = self.normals
            self.normals = _arr("normals", self.normals, np.float32, (3, 3))
            if self.normals.shape[0] != T:
                raise ValueError(f"normals: has {self.normals.shape[0]} rows for {T} triangles")
            _finite("normals", self.normals)
            if self.normals is given or not self.normals.flags.writeable:
                self.normals = self.normals.copy()      # normalised in place: never the caller's array
            bad = _normalize_corners(self.normals)
            if np.any(bad >= 0):
                i = int(np.argmax(bad >= 0))
                raise ValueError(f"normals[{i}, {bad[i]}] has zero length")

        self.world = _arr("world", np.asarray(self.world).reshape(3), np.float32, None)
        _finite("world", self.world)
        _nonneg("world", self.world)

        if self.object_motion is not None:
            self.object_motion = _arr("object_motion", self.object_motion, np.float64, None)
            om = self.object_motion
            if om.ndim != 4 or om.shape[2:] != (4, 4) or om.shape[0] < n_obj:
                raise ValueError(f"object_motion: expected shape ({n_obj}, K, 4, 4) but got {om.shape}")
            _finite("object_motion", om)
            self._validate_motion_times("object_motion", om.shape[1])

        self._drop_degenerate()
        if self.instances is not None:
            self._validate_instances()
        self._shader_table = None
        self._world_light = None
        if self.world_shader is not None and not isinstance(self.world_shader, dict):
            raise ValueError(f"world_shader: expected a node-graph dict, got {type(self.world_shader).__name__}")
        r = self.world_map_resolution
        if isinstance(r, bool) or not isinstance(r, (int, np.integer)) or r < -1:
            raise ValueError(f"world_map_resolution: expected an int >= -1 (-1 automatic, 0 none), got {r!r}")
        self.world_map_resolution = int(r)
        if self.shaders is not None or self.world_shader is not None:
            self._compile_shaders()

    # -- node materials ---------------------------------------------------
    def _compile_shaders(self):
        from .shader import build_table, derive_material_rows
        M = self.materials.count
        if self.shaders is not None and len(self.shaders) != M:
            raise ValueError(f"shaders: has {len(self.shaders)} entries for {M} materials")
        table, _keys = build_table(self.shaders, M, self.images, self.attributes, self.info_rows(),
                                   self.triangles, self.materials.names, self.object_index,
                                   camera=self.camera, world=self.world_shader,
                                   instance_base=None if self.instances is None
                                   else len(self.object_names))
        self.warnings.extend(w for w in table.warnings if w not in self.warnings)
        self._shader_table = table
        derive_material_rows(self, table)
        if table.world_const is not None:
            c = table.world_const
            if np.any(c < 0):
                self.warnings.append("world: negative background radiance clipped to 0")
            self.world = np.clip(c, 0, None).astype(np.float32)
        elif table.world_index >= 0:
            from .world import build_world
            packed, mean, info = build_world(self, table, self.world_map_resolution)
            self._world_light = (packed, info)
            self.world = mean.astype(np.float32)

    def world_light(self):
        """(packed world array (engine/world.py), info dict): what every mode reads
        of the world; a uniform world when there is no varying world program."""
        if self._world_light is None:            # from ``world`` as it is now (not memoised)
            from .world import uniform_world
            return uniform_world(np.asarray(self.world, np.float64).reshape(3)), {"kind": "uniform"}
        return self._world_light

    @property
    def world_varies(self):
        """The world is a program evaluated per ray (not one colour)."""
        return self._world_light is not None

    def shader_table(self):
        """engine.shader.ShaderTable of the node materials; without graphs an
        empty table (every material constant: integrators evaluate nothing)."""
        if self._shader_table is None:
            from .shader import build_table
            self._shader_table, _ = build_table(None, self.materials.count, triangles=self.triangles)
        return self._shader_table

    def _validate_motion_times(self, what, k):
        if self.motion_times is None:
            raise ValueError(f"motion_times: required with {what}")
        self.motion_times = _arr("motion_times", self.motion_times, np.float64, ())
        _finite("motion_times", self.motion_times)
        if self.motion_times.shape[0] != k:
            raise ValueError(f"motion_times: has {self.motion_times.shape[0]} entries for "
                             f"{k} motion samples ({what})")
        if np.any(np.diff(self.motion_times) <= 0):
            raise ValueError("motion_times: must be strictly increasing")

    @property
    def has_motion(self):
        """Motion samples are given (object_motion or instances.motion), moving or not."""
        return self.object_motion is not None or (self.instances is not None
                                                  and self.instances.motion is not None)

    def info_rows(self):
        """(O + N, 21) float32 Object Info rows: the objects' (``object_info``, zeros
        where it is None), then one per instance (``instances.object_info``, or
        derived from its prototype's row and its matrix) — the rows of the
        flattened scene's objects, and of the shader table (an instance hit reads
        row O + instance).  None when there are neither rows nor instances."""
        ins = self.instances
        n_obj = len(self.object_names)
        if self.object_info is None and ins is None:
            return None
        obj = np.zeros((n_obj, OI_SIZE), np.float32) if self.object_info is None else \
            self.object_info[:n_obj]
        if ins is None:
            return obj
        if ins.object_info is not None:
            rows = ins.object_info
        else:
            rows = obj[ins.object].copy() if n_obj else np.zeros((ins.count, OI_SIZE), np.float32)
            rows[:, 0:3] = ins.matrix[:, :3, 3]
            rows[:, 9:21] = np.linalg.inv(ins.matrix)[:, :3, :4].reshape(-1, 12)
        return np.ascontiguousarray(np.concatenate([obj, rows]), np.float32)

    def _validate_instances(self):
        ins = self.instances
        if not isinstance(ins, Instances):
            raise ValueError("instances: expected an engine.scene.Instances table")
        ins.validate()
        if ins.motion is not None:
            self._validate_motion_times("instances.motion", ins.motion.shape[1])
        present = np.unique(self.object_index)
        bad = ~np.isin(ins.object, present)
        if bad.any():
            i = int(np.argmax(bad))
            raise ValueError(f"instances.object[{i}] = {ins.object[i]} names no object with triangles")
        if self.object_motion is not None:
            eye = np.eye(4)
            for o in np.unique(ins.object):
                if np.abs(self.object_motion[o] - eye).max() > 1e-12:
                    raise ValueError(f"object_motion[{o}]: object {self.object_names[o]!r} is an "
                                     "instance prototype and cannot move (move its instances: "
                                     "instances.motion)")
        if ins.count == 0:
            self.instances = None

    def _drop_degenerate(self):
        """Remove zero-area triangles (they can never be hit, and break normals)."""
        T = self.triangles.shape[0]
        if T == 0:
            return
        # Relative to the edge lengths so that tiny but well-shaped triangles survive.
        keep = _nondegenerate(self.vertices, self.triangles)
        dropped = int(T - keep.sum())
        if dropped:
            self.dropped_degenerate += dropped
            self.warnings.append(f"dropped {dropped} degenerate triangle(s)")
            self.triangles = np.ascontiguousarray(self.triangles[keep])
            self.smooth = np.ascontiguousarray(self.smooth[keep])
            self.material = np.ascontiguousarray(self.material[keep])
            self.object_index = np.ascontiguousarray(self.object_index[keep])
            if self.normals is not None:
                self.normals = np.ascontiguousarray(self.normals[keep])
            if self.attributes:
                self.attributes = {k: np.ascontiguousarray(np.asarray(a)[keep])
                                   for k, a in self.attributes.items()}

    def shading_normals(self):
        """(T,3,3) float32 corner normals: given normals on smooth faces, face normals on flat."""
        fn = self.face_normals()
        out = np.repeat(fn[:, None, :], 3, axis=1)
        if self.normals is not None:
            out[self.smooth] = self.normals[self.smooth]
        return np.ascontiguousarray(out)
