"""Matplotlib figures, one module per family; every function returns a ``Figure`` (no pyplot)."""
