"""The README's and the docs' promises: their examples are the real files, their commands are
what CI runs."""

import re

from bench.core import registry
from bench.engine.check import check_method, check_task
from tests.conftest import ROOT

README = (ROOT / "README.md").read_text()
PAGES = {"README.md": README} | {
    path.relative_to(ROOT).as_posix(): path.read_text()
    for path in sorted((ROOT / "docs").rglob("*.md"))
}
EMBEDDED = {"methods/linear_bc.py", "tasks/lqr/__init__.py", "tasks/shelf/__init__.py"}


def _embedded_files() -> list[tuple[str, str, str]]:
    """Every ``<!-- file: PATH -->`` embed: (page, path, code)."""
    pattern = re.compile(r"<!-- file: (\S+) -->\n```python\n(.*?)\n```", re.S)
    return [(page, path, code) for page, text in PAGES.items()
            for path, code in pattern.findall(text)]


def test_readme_examples_are_the_files_verbatim():
    embeds = _embedded_files()
    assert {path for _, path, _ in embeds} == EMBEDDED
    for page, path, code in embeds:
        assert code == (ROOT / path).read_text().rstrip("\n"), f"{page}'s copy of {path} is stale"


def test_every_file_marker_is_an_embed():
    """A marker the pattern above misses (a typo, another fence) would go unchecked."""
    markers = sum(text.count("<!-- file: ") for text in PAGES.values())
    assert markers == len(_embedded_files())


def test_readme_examples_run():
    check_task(registry.get_task("lqr"))
    metrics = check_method(registry.get_method("linear-bc"), registry.get_task("lqr"))
    assert abs(metrics["regret"]) < 1e-3  # clean demos of a linear expert: the oracle's gain


def test_ci_runs_the_readme_commands():
    ci = (ROOT / ".ci" / "run").read_text()
    for command in ("make smoke", "make test"):
        assert command in README
        assert command in ci
    makefile = (ROOT / "Makefile").read_text()
    assert "pytest" in makefile.split("test: $(STAMP)")[1].splitlines()[1]


def test_ci_builds_the_docs_strictly():
    assert "make docs" in (ROOT / ".ci" / "run").read_text()
    makefile = (ROOT / "Makefile").read_text()
    assert "mkdocs build --strict" in makefile.split("docs: $(STAMP)")[1].splitlines()[1]


def test_readme_fop_example_runs_and_says_what_it_gives():
    blocks = [block for text in PAGES.values()
              for block in re.findall(r"```python\n(.*?)\n```", text, re.S)
              if "from methods.structured import FOP" in block]
    assert len(blocks) == 1
    scope: dict = {}
    exec(blocks[0], scope)  # noqa: S102 - the docs' own example
    assert scope["result"].status == "optimal"
    assert scope["result"].u.tolist() == [0.5, 1.0, 0.5]


def test_readme_stays_short():
    assert len(README.splitlines()) <= 150, "the README points to docs/; put the detail there"
