"""Cycles as the reference illum is measured against (needs Blender's ``bpy``).

``reference.cycles`` renders an ``engine.Scene`` (or the builder / .blend it came from)
with Cycles configured for comparability, cached by content; ``reference.compare`` is
``illum compare`` (error against run time, illum's modes versus Cycles).  This package sits
beside ``engine`` and ``addon``: it imports both, and neither imports it (the engine
never imports Blender or the add-on; the add-on ships without it).
"""
