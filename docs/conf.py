"""Sphinx configuration of the dp_gym documentation site (Furo theme, MyST Markdown, autodoc + napoleon).

Build: ``python -m sphinx -W -b html docs docs/_build/html`` (``-W``: every warning is an error).
The env pages and the API pages are generated at build time by
``docs/generate.py`` into ``docs/_generated/`` (git-ignored).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(ROOT))  # document this checkout, not whatever dp_gym is installed
sys.path.insert(0, str(DOCS))
os.environ.setdefault("MPLBACKEND", "Agg")

import generate  # noqa: E402  (docs/generate.py)

import dp_gym  # noqa: E402

project = "dp_gym"
author = "dp_gym contributors"
copyright = "2026, dp_gym contributors"
release = dp_gym.__version__
version = release

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = [
    "_build",
    "figures/**",  # figure folders: their Markdown tables are included by pages, not pages themselves
    "README_front.md",  # the repository front page (links are relative to the repository root)
    "benchmark_score.md",  # included by benchmark.md
]
myst_enable_extensions = ["dollarmath", "colon_fence"]
myst_heading_anchors = 3

html_theme = "furo"
html_title = f"dp_gym {release}"

autodoc_default_options = {
    "members": True,
    "show-inheritance": True,
    "ignore-module-all": True,  # document each object where it is defined (no duplicates from re-exports)
}
autodoc_member_order = "bysource"
autodoc_typehints = "description"
napoleon_google_docstring = True
napoleon_numpy_docstring = False
napoleon_use_ivar = True  # "Attributes:" of dataclasses as fields, not duplicate attribute entries
napoleon_attr_annotations = True


# Docstrings that are not valid reStructuredText (plain-text tables, ``|x|`` read as a substitution, section
# titles napoleon does not know) and so fail the -W build. They are rendered verbatim (a literal block) instead
# of being parsed, named here one by one (qualified-name suffixes, so a module move does not break the entry);
# every other docstring must parse cleanly. Fixing one in the code means deleting its entry here.
VERBATIM_DOCSTRINGS: tuple[str, ...] = (
    "baselines.reproduce",  # |tau| (a substitution reference)
    "baselines.reproduce.metrics",  # |tau|
    "rl.policy",  # indented continuation lines in a definition list
    "metrics.settling_times",  # a ``...`` literal broken over a line
    "envs.config.DPEnvConfig",  # section titles napoleon does not know ("Vessel and integration:")
    "DPEnv.step",  # indented continuation lines in a definition list
    "envs.observation",  # a simple table whose first column is narrower than "eta_r_dot"
)


def _matches(name: str, entries: tuple[str, ...]) -> bool:
    return any(name == e or name.endswith("." + e) for e in entries)


def _verbatim_docstring(app, what, name, obj, options, lines) -> None:  # autodoc-process-docstring
    if not _matches(name, VERBATIM_DOCSTRINGS):
        return
    import inspect

    doc = inspect.getdoc(obj) or ""
    lines[:] = ["::", ""] + ["    " + line for line in doc.splitlines()] + [""]


def _generate(app) -> None:  # builder-inited
    frames = os.environ.get("DP_GYM_DOCS_FRAMES", "1") != "0"
    generate.generate(generate.GENERATED, frames=frames)


def setup(app):
    app.connect("builder-inited", _generate)
    app.connect("autodoc-process-docstring", _verbatim_docstring, priority=600)  # after napoleon (500)
    return {"parallel_read_safe": True}
