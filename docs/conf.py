"""Sphinx configuration: the guides in docs/*.md (through MyST) and an API reference generated
from the docstrings of every module of ``blind_cli``.

Build: ``sphinx-build -b html docs out/docs`` (offline; ``tests/test_docs.py`` does it in CI).
"""

from __future__ import annotations

import importlib
import pkgutil
import re

from docutils import nodes
from docutils.statemachine import StringList
from sphinx.util.docutils import SphinxDirective
from sphinx.util.nodes import nested_parse_with_titles

import blind_cli

project = "blind"
author = "the blind developers"
release = version = blind_cli.__version__
extensions = ["sphinx.ext.autodoc", "myst_parser"]
source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
root_doc = "index"
exclude_patterns = ["_build"]
html_theme = "alabaster"
myst_heading_anchors = 3
autodoc_member_order = "bysource"
autodoc_default_options = {"members": True, "undoc-members": False, "show-inheritance": True}
autodoc_typehints = "description"
suppress_warnings = ["myst.xref_missing"]  # the guides link to files outside docs/ (README, source files)


def blind_modules() -> list[str]:
    """Every module and package under blind_cli, sorted: the reference follows the tree as it is."""
    names = [blind_cli.__name__]
    for info in pkgutil.walk_packages(blind_cli.__path__, prefix=f"{blind_cli.__name__}."):
        names.append(info.name)
    return sorted(names)


class AllModules(SphinxDirective):
    """``.. blind-modules::`` — one section with an ``automodule`` per module of blind_cli."""

    def run(self):
        lines = []
        for name in blind_modules():
            importlib.import_module(name)  # fail loudly here rather than as an autodoc warning
            lines += [name, "-" * len(name), "", f".. automodule:: {name}", ""]
        container = nodes.section()
        container.document = self.state.document
        nested_parse_with_titles(self.state, StringList(lines, source="blind-modules"), container)
        return container.children


_LITERAL = re.compile(r"(``.*?``)")


def escape_bars(app, what, name, obj, options, lines):
    """The docstrings write norms and absolute values as |x| (plain text, as in the paper), which
    reStructuredText would read as substitutions: escape every bar outside inline and block literals."""
    block_indent = None
    for i, line in enumerate(lines):
        indent = len(line) - len(line.lstrip())
        if block_indent is not None:
            if line.strip() and indent <= block_indent:
                block_indent = None
            else:
                continue
        if "|" in line:
            lines[i] = "".join(
                part if part.startswith("``") else part.replace("|", "\\|") for part in _LITERAL.split(line)
            )
        if line.rstrip().endswith("::"):
            block_indent = indent


def setup(app):
    app.add_directive("blind-modules", AllModules)
    app.connect("autodoc-process-docstring", escape_bars)
