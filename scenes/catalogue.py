"""The scene catalogue: ``SCENES = {name: description}``, ``MODES``, ``build(name)``.

Each scene is a builder module ``scenes/NAME.py`` with ``build(scene=None)``;
``build(name)`` imports it (as ``scenes.NAME`` or from this folder when run as
plain scripts) and returns the built ``bpy.types.Scene``.  The render engine is
left to the caller.
"""
import importlib
import os
import sys

SCENES = {
    "cornell_box": "The Cornell box from the published measurements (mm -> m): diffuse walls "
                   "(white 0.73, red, green), two blocks, a 130 x 105 mm area light under the "
                   "ceiling, the published camera (35 mm lens, 25 mm sensor, fov 39.3 deg)",
    "spheres": "A mirror sphere and a glass sphere (IOR 1.5) over a checker floor; two point "
               "lights, a sun and a dim world",
    "spotlight": "A spot light whose whole cone falls inside one of the two ground triangles: "
                 "Gouraud misses it, Phong shading catches it",
    "smooth_vs_flat": "A UV sphere and a torus, a flat-shaded and a smooth-shaded copy of each, "
                      "one point light",
    "soft_shadows": "Three floating blockers: under a rectangle area light, under a point light "
                    "of radius 0.5 m, and in a 10 deg sun",
    "dof": "Seven spheres receding; camera at f/1.4 focused on the middle one",
    "motion_blur": "A cube moving 1.5 m per frame along X, motion blur on, shutter 0.5 frames",
    "radiosity_room": "A closed room lit by an area light outside shining in through a window; "
                      "diffuse only",
    "stiff_box": "A closed box seen from inside, every surface albedo 0.99, a small emissive "
                 "patch: a slowly converging radiosity system",
    "large_mesh": "A displaced grid of 1,036,800 triangles, one sun",
    "instances": "10,000 vertex instances of one small cube, one sun",
    "textured": "Generated, packed image textures as users wire them: a checker PNG through a "
                "UV map, a tangent-space normal map, an HDR EXR on an emissive strip, a colour "
                "attribute, Layer Weight car paint and alpha-cut leaves casting shadows",
    "veach_plates": "Veach's MIS plates: four metal plates, roughness 0.05 to 0.45, reflecting four "
                    "emissive-mesh spheres of radii 0.03 to 0.9 m and equal power",
}

# Which illum modes each scene is meant to exercise (README.md's table says the same).
MODES = {
    "cornell_box": ("RADIOSITY", "HYBRID", "PATH", "AUTO"),
    "spheres": ("WHITTED", "DISTRIBUTED", "PATH"),
    "spotlight": ("LOCAL",),
    "smooth_vs_flat": ("LOCAL", "WHITTED"),
    "soft_shadows": ("DISTRIBUTED", "PATH"),
    "dof": ("DISTRIBUTED", "PATH"),
    "motion_blur": ("DISTRIBUTED", "PATH"),
    "radiosity_room": ("RADIOSITY", "HYBRID", "PATH"),
    "stiff_box": ("RADIOSITY", "PATH"),
    "large_mesh": ("LOCAL", "WHITTED", "PATH"),
    "instances": ("LOCAL", "WHITTED", "PATH"),
    "textured": ("PATH", "DISTRIBUTED", "WHITTED", "LOCAL", "HYBRID"),
    "veach_plates": ("PATH", "DISTRIBUTED"),
}


def module(name):
    """The builder module of scene ``name``."""
    if name not in SCENES:
        raise KeyError(f"unknown scene {name!r}; one of {sorted(SCENES)}")
    if __package__:
        return importlib.import_module(f"{__package__}.{name}")
    here = os.path.dirname(os.path.abspath(__file__))
    if here not in sys.path:
        sys.path.insert(0, here)
    return importlib.import_module(name)


def build(name, scene=None, **kwargs):
    """Reset the file, build scene ``name`` and return it (``kwargs``: e.g. variant=)."""
    return module(name).build(scene, **kwargs)


def path(name):
    """The builder script's path (what ``illum render`` accepts)."""
    return os.path.join(os.path.dirname(os.path.abspath(__file__)), name + ".py")
