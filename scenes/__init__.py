"""Scene builders of illum (bpy scripts); see README.md and ``scenes.catalogue``."""
