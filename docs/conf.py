"""Sphinx configuration of the granmc documentation site.

Build:  python -m sphinx -W --keep-going -b html docs docs/_build/html
(``pip install ".[docs]"`` first).  Set ``GRANMC_DOCS_NO_GALLERY=1`` to build
without running the gallery scripts (the test suite does; it runs each script
in its own test instead).
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
os.environ.setdefault("MPLBACKEND", "Agg")
os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import granmc  # noqa: E402

project = "granmc"
author = "the granmc authors"
copyright = "2026, the granmc authors"
release = version = granmc.__version__

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "numpydoc",
    "sphinx.ext.mathjax",
    "sphinx_gallery.gen_gallery",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "Thumbs.db", ".DS_Store", "gallery/*.ipynb",
                    "gallery/*.py", "gallery/*.zip", "gallery/*.md5", "gallery/*.json"]

myst_enable_extensions = ["dollarmath", "colon_fence"]
myst_heading_anchors = 3
suppress_warnings = ["myst.header"]  # pages start at level 1 and may skip levels below it

# API: numpydoc renders the docstrings; autodoc imports them.
autodoc_member_order = "bysource"
autodoc_typehints = "none"           # the numpydoc Parameters sections carry the types
numpydoc_show_class_members = False  # classes list their members through autodoc
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False

# Gallery: every figure is produced by running its script at build time.
_no_gallery = os.environ.get("GRANMC_DOCS_NO_GALLERY", "") not in ("", "0")
sphinx_gallery_conf = {
    "examples_dirs": str(ROOT / "examples"),
    "gallery_dirs": "gallery",
    "filename_pattern": r"/plot_",
    "plot_gallery": "False" if _no_gallery else "True",
    "download_all_examples": False,
    "remove_config_comments": True,
    "within_subsection_order": "FileNameSortKey",
    "show_memory": False,
}

html_theme = "furo"
html_title = f"granmc {release}"
highlight_language = "text"          # unmarked blocks are commands and their output: no guessed colours
