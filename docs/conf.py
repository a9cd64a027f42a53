"""Sphinx configuration of the selfcal API reference (``make docs``).

The reference is built from the docstrings (numpydoc style) of the public namespaces; one page
per namespace in ``api/``, one for each namespace listed in :data:`NAMESPACES` (the build fails
when one is missing).
"""

from __future__ import annotations

import importlib
from pathlib import Path

import selfcal

project = "selfcal"
author = "selfcal contributors"
release = version = selfcal.__version__

#: The public namespaces, in the order of the reference.
NAMESPACES = (
    "selfcal",
    "selfcal.geometry",
    "selfcal.images",
    "selfcal.exact",
    "selfcal.precise",
    "selfcal.audit",
    "selfcal.beyond",
    "selfcal.kernels",
    "selfcal.testing",
    "selfcal.datasets",
)

extensions = ["sphinx.ext.autodoc", "sphinx.ext.mathjax", "numpydoc"]

autodoc_default_options = {"members": True, "undoc-members": True, "show-inheritance": True}
autodoc_typehints = "none"  # the numpydoc sections state the types
autodoc_member_order = "bysource"
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False

exclude_patterns = ["_build"]
html_theme = "alabaster"
html_static_path: list[str] = []


def _check_api_pages() -> None:
    """Every public namespace has its page in ``api/`` (the build never writes into the tree)."""
    api = Path(__file__).resolve().parent / "api"
    missing = [name for name in NAMESPACES if not (api / f"{name}.rst").exists()]
    if missing:
        raise RuntimeError(f"docs/api: expected a page per public namespace; missing {missing}")
    for name in NAMESPACES:
        importlib.import_module(name)


_check_api_pages()
