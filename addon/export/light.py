"""Blender lights → ``engine.Lights`` rows, in Cycles' units (shared/CYCLES.md).

strength colour = color × 2^exposure (5.0) × blackbody colour when
``use_temperature`` (5.0); power = energy (W; sun: irradiance W/m²).
point/spot radius = ``shadow_soft_size``; soft falloff = ``use_soft_falloff``
(5.0; absent in 3.4 → False, a sphere light as in 3.x Cycles).  Spot: size
(full angle) and blend.  Sun: angle.  Area: shape, size, size_y, spread.  An
area light with ``normalize`` off (5.0) emits energy per unit area: its
power is multiplied by the area so that the engine's P / (π A) is the same.
"""
import math

import numpy as np

LIGHT_KINDS = {"POINT": "POINT", "SPOT": "SPOT", "SUN": "SUN", "AREA": "AREA"}


def light_row(light, matrix, name):
    """One light datablock at world ``matrix`` → dict of ``Lights.make`` columns."""
    color = np.array(light.color[:3], np.float64)
    if hasattr(light, "exposure"):
        color = color * 2.0 ** float(light.exposure)
    if getattr(light, "use_temperature", False) and hasattr(light, "temperature_color"):
        color = color * np.array(light.temperature_color[:3], np.float64)
    row = dict(kind=light.type, color=color, power=float(light.energy),
               matrix=np.array(matrix, np.float64), radius=0.0,
               soft_falloff=bool(getattr(light, "use_soft_falloff", False)),
               spot_size=math.radians(45.0), spot_blend=0.15, angle=math.radians(0.526),
               shape="SQUARE", size_x=1.0, size_y=1.0, spread=math.pi, name=name)
    t = light.type
    if t in ("POINT", "SPOT"):
        row["radius"] = float(light.shadow_soft_size)
    if t == "SPOT":
        row["spot_size"] = float(light.spot_size)
        row["spot_blend"] = float(light.spot_blend)
    elif t == "SUN":
        row["angle"] = float(light.angle)
    elif t == "AREA":
        row["shape"] = light.shape
        row["size_x"] = float(light.size)
        row["size_y"] = float(light.size_y) if light.shape in ("RECTANGLE", "ELLIPSE") else float(light.size)
        row["spread"] = float(min(max(getattr(light, "spread", math.pi), 0.0), math.pi))
        if not getattr(light, "normalize", True):
            m = row["matrix"]
            area = row["size_x"] * row["size_y"] * (math.pi / 4 if light.shape in ("DISK", "ELLIPSE") else 1)
            area *= np.linalg.norm(m[:3, 0]) * np.linalg.norm(m[:3, 1])
            row["power"] *= area
    return row


def build_lights(engine, rows):
    """``engine.Lights`` from a list of ``light_row`` dicts."""
    if not rows:
        return engine.Lights.empty()
    col = lambda k: [r[k] for r in rows]  # noqa: E731
    return engine.Lights.make(
        col("kind"), color=np.array(col("color"), np.float32), power=col("power"),
        matrix=np.array(col("matrix")), radius=col("radius"), soft_falloff=col("soft_falloff"),
        spot_size=col("spot_size"), spot_blend=col("spot_blend"), angle=col("angle"),
        shape=col("shape"), size_x=col("size_x"), size_y=col("size_y"), spread=col("spread"),
        names=col("name"))
