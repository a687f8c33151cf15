"""Sphinx configuration of slipplan's API reference (built from the docstrings).

Build: ``python -m sphinx -W -b html docs docs/_build/html`` (``pip install ".[docs]"``).
"""

from __future__ import annotations

import importlib.metadata

project = "slipplan"
author = "slipplan developers"
release = importlib.metadata.version("slipplan")
version = release

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.napoleon",
    "sphinx.ext.viewcode",
]
exclude_patterns = ["_build"]
templates_path = ["_templates"]

# Google-style docstrings (Args, Returns, Raises, Attributes) with units in the text.
napoleon_google_docstring = True
napoleon_numpy_docstring = False
napoleon_use_ivar = True
autosummary_generate = True
autosummary_imported_members = False
# Each object is documented once, where it is defined (packages re-export in __all__).
autodoc_default_options = {"members": True, "show-inheritance": True, "ignore-module-all": True}
autodoc_member_order = "bysource"
autodoc_typehints = "description"
# The heavy native libraries are real dependencies and import fine; nothing is mocked.
html_theme = "alabaster"
html_static_path: list[str] = []
nitpicky = False
