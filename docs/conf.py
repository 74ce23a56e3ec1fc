"""Sphinx configuration of rled-control's documentation site (``make docs``).

Why Sphinx (with napoleon, autodoc and myst-nb) and not MkDocs: see ``about.md``. The site is
built offline: MathJax is the file ``_static/mathjax/tex-svg-full.js`` that ``make docs``
unpacks from the npm registry's ``mathjax`` package (never a CDN), and the extension
``_ext/rled_docs.py`` writes the API pages, the design pages and the notebook copies into
``_generated/`` before each build.
"""

from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))
sys.path.insert(0, str(HERE.parent))  # this checkout's rled_control, not an installed one

import rled_control  # noqa: E402

project = "rled-control"
author = "the rled-control authors"
copyright = "the rled-control authors, BSD-3-Clause"  # noqa: A001
release = rled_control.__version__
version = release

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "myst_nb",
    "rled_docs",
]

root_doc = "index"
exclude_patterns = ["_build", "DESIGN.md", "Thumbs.db", ".DS_Store", "**.ipynb_checkpoints"]
source_suffix = {".rst": "restructuredtext", ".md": "myst-nb", ".ipynb": "myst-nb"}

# --- docstrings: Google style (napoleon), maths in .. math:: blocks and :math: roles
napoleon_google_docstring = True
napoleon_numpy_docstring = False
napoleon_use_ivar = True  # an Attributes: section is a field list, not a second description
napoleon_use_rtype = False
autodoc_default_options = {
    "members": True,
    "undoc-members": True,
    "show-inheritance": True,
    "member-order": "bysource",
}
autodoc_typehints = "description"
autodoc_typehints_description_target = "documented_params"
autodoc_class_signature = "separated"
autodoc_preserve_defaults = True
add_module_names = False
python_maximum_signature_line_length = 100

# --- maths, offline: MathJax 3's single-file SVG build, served from _static (see Makefile)
mathjax_path = "mathjax/tex-svg-full.js"
if not (HERE / "_static" / mathjax_path).is_file():
    raise RuntimeError(
        f"{HERE / '_static' / mathjax_path} is missing: build the docs with `make docs`, "
        "which unpacks it from the npm registry's mathjax package"
    )
mathjax3_config = {
    "options": {"enableMenu": False},  # the menu would load its extensions at run time
    "svg": {"fontCache": "global"},
}

# --- notebooks: rendered with their stored outputs; the test suite executes them
nb_execution_mode = "off"
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist"]
myst_heading_anchors = 3

# --- HTML
# alabaster, Sphinx's own theme: Furo rendered the whole navigation tree (160 pages) into every
# page and took 154 s against 45 s for the same build (about.md)
html_theme = "alabaster"
html_theme_options = {
    "description": "SP-ID control of RLED arms",
    "fixed_sidebar": True,
    "sidebar_collapse": True,
    "show_relbars": True,
    "page_width": "1180px",
    "sidebar_width": "260px",
}
html_sidebars = {"**": ["about.html", "searchfield.html", "navigation.html", "relations.html"]}
html_title = f"rled-control {release}"
html_static_path = ["_static"]
html_show_sourcelink = False
html_copy_source = False
