"""Sphinx configuration of the granudamp documentation.

Build it with one command from the checkout (after ``./scripts/setup.sh``)::

    .venv/bin/python -m sphinx -W --keep-going -b html docs docs/_build/html

The API pages come from the docstrings of the installed package, the command line
from its argparse parser and the namelist reference from the field table of
``granudamp.config``, so none of them can drift from the code.  The examples gallery
runs its scripts at small size on every build.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import granudamp

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))

project = "granudamp"
author = "The granudamp developers"
copyright = "2026, The granudamp developers (MIT licence)"
release = granudamp.__version__
version = release

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "sphinx-mathjax-offline",     # MathJax served from the build: the pages work offline
    "sphinx.ext.intersphinx",
    "numpydoc",
    "sphinx_gallery.gen_gallery",
    "sphinxarg.ext",
    "granudamp_docs",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build", "examples/README.rst", "auto_examples/*.ipynb",
                    "auto_examples/*.py", "auto_examples/*.zip", "auto_examples/*.md5",
                    "auto_examples/*.json", "**/*.codeobj.json"]
root_doc = "index"
templates_path = ["_templates"]

myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist"]
myst_heading_anchors = 3

autodoc_member_order = "bysource"
autodoc_typehints = "none"            # numpydoc shows the types of the docstrings
autosummary_generate = True
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False

intersphinx_mapping = {}               # no network at build time

smartquotes = False                  # keep "--option" as typed in the command-line pages

html_theme = "pydata_sphinx_theme"
html_title = f"granudamp {release}"
html_theme_options = {
    "navigation_depth": 3,
    "show_toc_level": 2,
    "secondary_sidebar_items": ["page-toc"],
    "footer_start": ["copyright"],
    "footer_end": ["sphinx-version"],
}
html_static_path = []
# single pages have no sub-pages to list: no empty section navigation beside them
html_sidebars = {page: [] for page in ("index", "getting-started", "model", "validation",
                                       "performance")}
html_show_sourcelink = False

# the examples gallery: small runs of every kind, executed on each build
sphinx_gallery_conf = {
    "examples_dirs": ["examples"],
    "gallery_dirs": ["auto_examples"],
    "filename_pattern": r"/plot_",
    "download_all_examples": False,
    "remove_config_comments": True,
    "within_subsection_order": "granudamp_docs.ExampleOrder",
    "abort_on_example_error": True,
    "matplotlib_animations": False,
    "show_memory": False,
    "plot_gallery": "True",
}

os.environ.setdefault("MPLBACKEND", "Agg")
