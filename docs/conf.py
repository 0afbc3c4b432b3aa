"""Sphinx configuration of pmcam's documentation: ``sphinx-build -W docs docs/_build``."""

import os

os.environ.setdefault("SOURCE_DATE_EPOCH", "0")       # the gallery's plans are reproducible

project = "pmcam"
author = "the pmcam developers"
copyright = "2026, the pmcam developers"
release = "0.1.0"

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "sphinx_click",
    "sphinx_gallery.gen_gallery",
]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build", "examples", "Thumbs.db", ".DS_Store"]
myst_heading_anchors = 3
myst_enable_extensions = ["dollarmath"]

autosummary_generate = True
autodoc_default_options = {"members": True, "ignore-module-all": True}   # a face's re-exports are documented where they live
autodoc_typehints = "none"           # the docstrings say the shapes and units
autodoc_mock_imports = []
# numpy-style roles in docstrings that name objects Sphinx cannot resolve stay literal text
nitpicky = False
suppress_warnings = ["autosummary.import_cycle", "myst.xref_missing"]

sphinx_gallery_conf = {
    "examples_dirs": "examples",
    "gallery_dirs": "gallery",
    "filename_pattern": r"/plot_",
    "ignore_pattern": r"__init__\.py",
    "download_all_examples": False,
    "remove_config_comments": True,
    "within_subsection_order": "FileNameSortKey",
}

html_theme = "alabaster"
html_static_path = []
html_theme_options = {"description": "Trajectory planning for a redundant parallel machining manipulator"}


def _escape_bars(app, what, name, obj, options, lines):
    """pmcam's docstrings write |x| for an absolute value or a norm, which reStructuredText
    would read as a substitution: escape the bars outside ``literals``."""
    for i, line in enumerate(lines):
        parts = line.split("``")
        lines[i] = "``".join(part.replace("|", "\\|") if k % 2 == 0 else part for k, part in enumerate(parts))


def setup(app):
    app.connect("autodoc-process-docstring", _escape_bars)
