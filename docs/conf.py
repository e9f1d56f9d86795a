"""Sphinx configuration of symfall's documentation site.

Build it from the repository (the ``docs`` extra installs what it needs):

    python -m pip install '.[docs]'
    python -m sphinx -W --keep-going -b html docs docs/_build/html

``-W`` makes every warning an error: a broken cross-reference, a docstring numpydoc cannot
read, an example that raises.  The pages are the Markdown files of this folder (MyST), the API
reference generated from the docstrings (autodoc and numpydoc, :mod:`symfall_api` in
``_ext``), and a gallery of examples (sphinx-gallery) that are executed when the site is built,
their figures and printed output kept on their pages.  The site loads nothing from the network.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))

import symfall  # noqa: E402  (after the path: the extension beside this file)

project = "symfall"
author = "symfall's authors"
copyright = "symfall's authors, MIT licence"
version = release = symfall.__version__

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "numpydoc",
    "sphinx_gallery.gen_gallery",
    "symfall_api",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "examples/README.rst", "examples/*.py", "Thumbs.db", ".DS_Store"]
suppress_warnings = ["myst.xref_missing"] if os.environ.get("SYMFALL_DOCS_LAX") else []

# MyST: the Markdown pages as they are on GitHub; headings get anchors so that
# "paper.md#…" links resolve, and links to files outside the site are external.
myst_heading_anchors = 3
myst_enable_extensions = ["colon_fence"]

# autodoc + numpydoc: the API reference from the docstrings, members in source order.
autodoc_member_order = "bysource"
autodoc_typehints = "none"          # the signatures carry them; numpydoc's sections say the rest
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_validation_checks: set = set()

# sphinx-gallery: each docs/examples/plot_*.py is run when the site is built.
sphinx_gallery_conf = {
    "examples_dirs": ["examples"],
    "gallery_dirs": ["gallery"],
    "filename_pattern": r"/plot_",
    "download_all_examples": False,
    "remove_config_comments": True,
    "abort_on_example_error": True,
    "only_warn_on_example_error": False,
    "within_subsection_order": "FileNameSortKey",
    "matplotlib_animations": False,
    "image_scrapers": ("matplotlib", "figure_scraper"),   # symfall's Figures: _ext/
    "ignore_repr_types": r"matplotlib\.(figure|axes|text)",
    "reset_modules": ("matplotlib",),
    "show_memory": False,
    "show_signature": False,
    "write_computation_times": False,
}

html_theme = "pydata_sphinx_theme"
html_title = f"symfall {release}"
html_theme_options = {
    "navigation_with_keys": False,
    "show_toc_level": 2,
    "footer_start": ["copyright"],
    "footer_end": ["sphinx-version"],
    "secondary_sidebar_items": ["page-toc"],
    "use_edit_page_button": False,
}
html_static_path: list = []
html_show_sourcelink = False
html_copy_source = False
