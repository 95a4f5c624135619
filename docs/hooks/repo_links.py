"""MkDocs hook: links from a docs page to a repository file outside ``docs/``.

The pages link to committed files the way GitHub reads them, by relative path
(``../../reports/reference/av-main-quick/README.md``), so the links work on GitHub and in
an editor. MkDocs would call each one "not found among documentation files" (a warning,
so ``--strict`` fails), while a link between docs pages must stay checked. This hook
handles the links that leave ``docs/`` before MkDocs sees them:

- a target that does not exist in the repository is a warning (so ``--strict`` fails);
- with ``repo_url`` set in ``mkdocs.yml`` the link becomes
  ``<repo_url>/blob/<extra.repo_branch, default main>/<path>``;
- without it the site keeps the link's text and drops the link (nothing to point at).

Links between docs pages, and their anchors, are left to MkDocs' own validation.
"""

from __future__ import annotations

import logging
import re
from pathlib import Path
from urllib.parse import unquote

log = logging.getLogger("mkdocs.hooks.repo_links")

LINK = re.compile(r"(!?)\[([^\]\n]*)\]\(([^)\s]+)\)")
FENCE = re.compile(r"^\s*(```|~~~)")


def _is_external(target: str) -> bool:
    return target.startswith(("#", "/", "mailto:")) or re.match(r"^[a-z][a-z0-9+.-]*:", target) \
        is not None


def on_page_markdown(markdown, page, config, files):
    """Check and rewrite the page's links that leave docs/ (outside fenced code)."""
    docs = Path(config["docs_dir"]).resolve()
    root = Path(config["config_file_path"]).parent.resolve()
    here = Path(page.file.abs_src_path).parent
    repo_url = (config.get("repo_url") or "").rstrip("/")
    branch = (config.get("extra") or {}).get("repo_branch", "main")

    def rewrite(match: re.Match) -> str:
        bang, text, target = match.groups()
        if _is_external(target):
            return match.group(0)
        path, _, anchor = target.partition("#")
        resolved = (here / unquote(path)).resolve()
        if resolved.is_relative_to(docs):
            return match.group(0)  # a docs page: MkDocs validates it
        if not resolved.is_relative_to(root):
            log.warning("Doc file '%s' links to '%s', outside the repository",
                        page.file.src_uri, target)
            return match.group(0)
        rel = resolved.relative_to(root).as_posix()
        if not resolved.exists():
            log.warning("Doc file '%s' links to '%s', but the repository has no '%s'",
                        page.file.src_uri, target, rel)
            return match.group(0)
        if not repo_url:
            log.debug("Doc file '%s': '%s' left as text (no repo_url)", page.file.src_uri, rel)
            return text
        kind = "tree" if resolved.is_dir() else "blob"
        url = f"{repo_url}/{kind}/{branch}/{rel}" + (f"#{anchor}" if anchor else "")
        return f"{bang}[{text}]({url})"

    out, fenced = [], False
    for line in markdown.split("\n"):
        if FENCE.match(line):
            fenced = not fenced
        out.append(line if fenced else LINK.sub(rewrite, line))
    return "\n".join(out)
