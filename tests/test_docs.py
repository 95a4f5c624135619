"""The docs point at what exists: every relative link of README.md and docs/**/*.md resolves
(a docs page and its anchor, or a committed file such as a reference report), every module
path and dotted module name they give is a real module (or a name it defines), and the
README's layout names every module of bench/. ``mkdocs build --strict`` (``make docs``)
checks the links between docs pages too, but not the links that leave docs/."""

import ast
import re
import unicodedata
from functools import cache
from pathlib import Path

import pytest

from tests.conftest import ROOT

PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
FENCE = re.compile(r"^(```|~~~).*?^\1", re.S | re.M)
LINK = re.compile(r"!?\[([^\]]*)\]\(([^)\s]+)\)")
# dotted names that are no module: entry-point groups, and an experiment field misspelt on
# purpose in an error message
NOT_MODULES = {"bench.methods", "bench.tasks", "tasks.lqr.stepz"}


def _rel(path: Path) -> str:
    return path.relative_to(ROOT).as_posix()


def _prose(path: Path) -> str:
    """The page without its fenced code blocks."""
    return FENCE.sub("", path.read_text())


def _links(path: Path) -> list[str]:
    return [target for _, target in LINK.findall(_prose(path))
            if not re.match(r"^[a-z][a-z0-9+.-]*:", target)]  # no http:, mailto:


def _slug(heading: str) -> str:
    """The anchor of a heading, as MkDocs' toc (and, for these headings, GitHub) makes it."""
    text = re.sub(r"[`*]", "", heading)
    text = unicodedata.normalize("NFKD", text).encode("ascii", "ignore").decode()
    text = re.sub(r"[^\w\s-]", "", text).strip().lower()
    return re.sub(r"[-\s]+", "-", text)


@cache
def _anchors(path: Path) -> set[str]:
    return {_slug(m.group(1)) for m in re.finditer(r"^#{1,6} (.+?)\s*$", _prose(path), re.M)}


@pytest.mark.parametrize("page", PAGES, ids=_rel)
def test_relative_links_resolve(page):
    broken = []
    for target in _links(page):
        path, _, anchor = target.partition("#")
        if target.startswith("/"):
            broken.append(f"{target} (absolute: GitHub and the site read it differently)")
            continue
        resolved = (page.parent / path).resolve() if path else page
        if not resolved.is_relative_to(ROOT) or not resolved.exists():
            broken.append(f"{target} (no such file)")
        elif anchor and resolved.suffix == ".md" and anchor not in _anchors(resolved):
            broken.append(f"{target} (no heading #{anchor} in {_rel(resolved)})")
    assert not broken, f"{_rel(page)}: " + "; ".join(broken)


def test_links_to_committed_reports_exist():
    """The results pages link every reference report's folder."""
    targets = {(page.parent / t.partition("#")[0]).resolve()
               for page in PAGES for t in _links(page)}
    reports = {p.parent for p in (ROOT / "reports" / "reference").glob("*/README.md")}
    assert {p / "README.md" for p in reports} <= targets


def _paths_named() -> list[tuple[str, str]]:
    pattern = re.compile(
        r"(?<![\w/.-])((?:bench|tasks|methods|tests|reports)/[\w/.-]*\w\.(?:py|yaml))")
    return [(_rel(page), m) for page in PAGES for m in pattern.findall(page.read_text())]


def test_module_paths_named_exist():
    named = _paths_named()
    assert any(path.startswith("bench/") and path.endswith(".py") for _, path in named)
    missing = [f"{page}: {path}" for page, path in named if not (ROOT / path).is_file()]
    assert not missing, missing


@cache
def _defined(module: Path) -> frozenset[str]:
    """The names a module's top level binds, and its ``__all__``."""
    names: set[str] = set()
    for node in ast.parse(module.read_text()).body:
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            names.add(node.name)
        elif isinstance(node, ast.Assign | ast.AnnAssign):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            names |= {t.id for t in targets if isinstance(t, ast.Name)}
            if any(getattr(t, "id", None) == "__all__" for t in targets) and node.value:
                names |= {e.value for e in getattr(node.value, "elts", [])
                          if isinstance(e, ast.Constant)}
        elif isinstance(node, ast.Import | ast.ImportFrom):
            names |= {(a.asname or a.name).split(".")[0] for a in node.names}
    return frozenset(names)


def _resolves(dotted: str) -> bool:
    parts, folder = dotted.split("."), ROOT
    for i, part in enumerate(parts):
        if (folder / part / "__init__.py").is_file():
            folder = folder / part
        elif (folder / f"{part}.py").is_file() and i == len(parts) - 1:
            return True
        elif (folder / f"{part}.py").is_file():
            return parts[i + 1] in _defined(folder / f"{part}.py")
        else:
            return i > 0 and part in _defined(folder / "__init__.py")
    return True


def test_dotted_module_names_resolve():
    pattern = re.compile(r"(?<![\w./-])((?:bench|tasks|methods)(?:\.[A-Za-z_]\w*)+)")
    named = {(_rel(page), m) for page in PAGES for m in pattern.findall(page.read_text())
             if m.rsplit(".", 1)[1] not in {"md", "py", "yaml"}}  # a file name, not a module
    assert ("README.md", "bench.run") in named
    wrong = sorted(f"{page}: {name}" for page, name in named
                   if name not in NOT_MODULES and not _resolves(name))
    assert not wrong, wrong


def _layout() -> dict[str, str]:
    """The README's layout block: the text of each bench/ group, by its folder."""
    readme = (ROOT / "README.md").read_text()
    block = readme.split("<!-- --8<-- [start:layout] -->", 1)[1]
    block = block.split("<!-- --8<-- [end:layout] -->", 1)[0]
    groups: dict[str, str] = {}
    current = None
    for line in block.splitlines():
        m = re.match(r"^(\S+/)\s|^  (\S+)\s", line)
        if m:
            folder = m.group(2) or ""
            current = m.group(1) or ("bench/" + folder if folder.endswith("/") else "bench/")
        if current:
            groups[current] = groups.get(current, "") + line + "\n"
    return groups


def test_readme_layout_names_every_bench_module():
    groups = _layout()
    missing = []
    for module in sorted((ROOT / "bench").rglob("*.py")):
        rel = module.relative_to(ROOT / "bench")
        if len(rel.parts) == 1:
            if module.name not in groups.get("bench/", ""):
                missing.append(_rel(module))
        elif module.name != "__init__.py":  # a subpackage's index is its folder's line
            text = groups.get(f"bench/{rel.parts[0]}/", "")
            if not re.search(rf"\b{re.escape(module.stem)}\b", text):
                missing.append(_rel(module))
    for data in ("engine/paper.yaml", "reporting/printed.yaml"):
        if Path(data).name not in groups.get(f"bench/{Path(data).parent}/", ""):
            missing.append(f"bench/{data}")
    assert not missing, f"the README's layout does not name {missing}"
