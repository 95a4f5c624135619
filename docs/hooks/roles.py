"""MkDocs hook: the docstrings' Sphinx roles in the API reference, rendered as code.

The docstrings name objects the Sphinx way (``:class:`Task```, ``:mod:`~tasks.fop```),
which Markdown renders as ``:class:<code>Task</code>``. This hook drops the role and, as
Sphinx does for ``~``, keeps the last component of the name.
"""

from __future__ import annotations

import re

ROLE = re.compile(r":(?:py:)?(?:class|func|meth|mod|attr|data|exc|obj|const|ref):"
                  r"(<code>)(~?)([^<]*)(</code>)")


def _name(match: re.Match) -> str:
    opening, tilde, name, closing = match.groups()
    if tilde:
        name = name.rsplit(".", 1)[-1] or name
    return f"{opening}{name}{closing}"


def on_page_content(html, page, config, files):
    """Drop the Sphinx roles of an API reference page's HTML."""
    if not page.file.src_uri.startswith("reference/"):
        return html
    return ROLE.sub(_name, html)
