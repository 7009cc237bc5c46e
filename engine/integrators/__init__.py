"""Integrators, one module per mode; each registers itself with engine.render.register_mode."""
