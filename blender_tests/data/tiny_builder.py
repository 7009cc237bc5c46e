"""A tiny scene builder for the loader tests: build() builds into reset bpy data."""
import bpy


def build(scene=None):
    if scene is None:
        bpy.ops.wm.read_factory_settings(use_empty=True)
        scene = bpy.context.scene
    scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = 32, 24, 100
    me = bpy.data.meshes.new("Tri")
    me.from_pydata([(0, 0, 0), (1, 0, 0), (0, 1, 0)], [], [(0, 1, 2)])
    ob = bpy.data.objects.new("Tri", me)
    scene.collection.objects.link(ob)
    cd = bpy.data.cameras.new("Cam")
    cam = bpy.data.objects.new("Cam", cd)
    cam.location = (0.3, 0.3, 4)
    scene.collection.objects.link(cam)
    scene.camera = cam
    ld = bpy.data.lights.new("Sun", "SUN")
    ld.energy = 2.5
    scene.collection.objects.link(bpy.data.objects.new("Sun", ld))
    if hasattr(scene, "illum"):
        scene.illum.mode = "PREVIEW"
        scene.illum.samples = 3
    return scene
