"""Sphinx configuration of the dynid documentation.

Build: ``pip install ".[docs]"`` then ``python -m sphinx -W -b html docs OUT_DIR``. Pages are
Markdown (MyST); the API reference comes from the docstrings (autodoc, Google style through
napoleon); every command page shows its ``--help`` as the installed parser prints it
(``_ext/dynid_help.py``), so the flags cannot drift from the code.
"""

from __future__ import annotations

import os
import re
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))
# The checkout's sources come first, so that the docs describe the code beside them even when
# another copy of dynid is installed.
sys.path.insert(0, str(HERE.parent / "src"))
# argparse wraps --help at the terminal's width: fix it so that the pages do not depend on it.
os.environ["COLUMNS"] = "92"

from dynid import __version__  # noqa: E402

project = "dynid"
author = "dynid developers"
copyright = "dynid developers"
release = __version__
version = __version__

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "dynid_help",
]

source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
root_doc = "index"
exclude_patterns = ["_build", "img/*.html"]
templates_path: list[str] = []

# MyST: `$...$` maths, ```{directive}``` fences, anchors for headings down to level 3 (so that
# pages can link to `page.md#a-section`).
myst_enable_extensions = ["dollarmath", "colon_fence", "deflist"]
myst_heading_anchors = 3

# autodoc + napoleon: the docstrings are Google style (ruff's pydocstyle convention) and use
# Sphinx roles. Signatures keep the annotations; their types are not cross-referenced strictly
# (nitpicky off): many are numpy or Pinocchio types that have no target here.
autodoc_default_options: dict[str, object] = {}
autodoc_member_order = "bysource"
autodoc_typehints = "signature"
autodoc_preserve_defaults = True
# Long signatures one parameter per line; objects stay out of the sidebar's table of contents.
python_maximum_signature_line_length = 88
toc_object_entries = False
napoleon_google_docstring = True
napoleon_numpy_docstring = False
napoleon_use_rtype = False
nitpicky = False

# The docstrings write absolute values as plain text (|λ|max, max |θ̂ − θ|), which reStructuredText
# would read as substitution references. Outside inline literals, roles, tables, literal blocks and
# directives (``.. math::`` keeps |x| as LaTeX), a bar is escaped before the docstring is parsed.
_INLINE = re.compile(r"(``.+?``|:[\w:.-]+:`[^`]*`|`[^`]*`_{0,2})")


def _escape_bars(line: str) -> str:
    parts = _INLINE.split(line)
    return "".join(p if i % 2 else p.replace("|", r"\|") for i, p in enumerate(parts))


_VERBATIM = re.compile(r"\.\. (math|code|code-block|sourcecode|parsed-literal|highlight)::")


def _plain_bars(app, what, name, obj, options, lines: list[str]) -> None:
    """Escape the bars of one docstring in place (Sphinx's ``autodoc-process-docstring``)."""
    block = None  # indentation of the line that opened a literal block or a verbatim directive
    for i, line in enumerate(lines):
        stripped = line.strip()
        indent = len(line) - len(line.lstrip())
        if block is not None and (not stripped or indent > block):
            continue
        block = None
        keep = stripped.startswith((".. ", "|", "+", ":type", ":rtype", ":vartype"))
        if "|" in line and not keep:
            lines[i] = _escape_bars(line)
        if _VERBATIM.match(stripped) or stripped.endswith("::"):
            block = indent


def setup(app):  # noqa: D103
    app.connect("autodoc-process-docstring", _plain_bars)


html_theme = "alabaster"
# Wide enough for the 100-column code blocks and the commands' --help.
html_theme_options = {"page_width": "1280px", "sidebar_width": "250px"}
html_title = f"dynid {version}"
html_static_path: list[str] = []
