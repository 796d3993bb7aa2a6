"""Sphinx configuration of the tqbot-drake site (`make docs`; a test builds it with warnings as
errors). Sphinx with autodoc and MyST, as pydrake's own reference: the pages are Markdown, the
API reference comes from the docstrings (Google style, through napoleon)."""

import sys
from pathlib import Path

from docutils import nodes
from docutils.parsers.rst import Directive

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

project = "tqbot-drake"
author = "the tqbot-drake developers"
# The installed package's version (pyproject.toml), on every page: the sidebar's title and
# the footer, which also names the licence (LICENSE, BSD-3-Clause as Drake's own).
try:
    from importlib.metadata import PackageNotFoundError
    from importlib.metadata import version as _version
    release = version = _version("tqbot-drake")
except PackageNotFoundError:  # a checkout that was never installed
    release = version = "unreleased"
copyright = f"2026, {author} · tqbot-drake {release} · BSD-3-Clause licence"
extensions = ["myst_parser", "sphinx.ext.autodoc", "sphinx.ext.napoleon",
              "sphinx.ext.mathjax"]
source_suffix = {".md": "markdown"}
exclude_patterns = ["_build"]
html_theme = "furo"
html_title = f"tqbot-drake {release}"
myst_enable_extensions = ["dollarmath", "colon_fence"]
myst_heading_anchors = 3
autodoc_member_order = "bysource"
autodoc_default_options = {"members": True, "undoc-members": False, "show-inheritance": False}
autodoc_typehints = "description"
autodoc_mock_imports = []
napoleon_google_docstring = True
napoleon_numpy_docstring = False
napoleon_use_ivar = True  # dataclass "Attributes:" as fields, not a second description
autodoc_inherit_docstrings = False  # gymnasium's and Drake's own docstrings are theirs
suppress_warnings = ["myst.header"]


class PydrakeSystem(Directive):
    """Drake's ``.. pydrake_system::`` block (a system's name and ports, YAML), shown as a
    small port table, as in pydrake's own reference."""

    has_content = True

    def run(self):
        import yaml
        data = yaml.safe_load("\n".join(self.content)) or {}
        lines = [f"**{data.get('name', 'System')}**"]
        for key, label in (("input_ports", "inputs"), ("output_ports", "outputs")):
            ports = data.get(key) or []
            if ports:
                lines.append(f"{label}: " + ", ".join(f"``{p}``" for p in ports))
        block = nodes.container(classes=["pydrake-system"])
        for text in lines:
            paragraph = nodes.paragraph()
            self.state.nested_parse(
                __import__("docutils").statemachine.StringList([text]), 0, paragraph)
            block += paragraph
        return [block]


def _absolute_values(app, what, name, obj, options, lines):
    """The docstrings write |x| for absolute values and norms, never reST substitutions."""
    lines[:] = [line.replace("|", "\\|") for line in lines]


def setup(app):
    app.add_directive("pydrake_system", PydrakeSystem)
    app.connect("autodoc-process-docstring", _absolute_values)
