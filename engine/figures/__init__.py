"""The chapter's figures regenerated from the engine (``illum figures``), each
with the numbers behind it saved as JSON beside the PNG (engine/figures/cli.py)."""
