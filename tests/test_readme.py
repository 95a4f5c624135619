"""The README's promises: its examples are the real files, its commands are what CI runs."""

import re

from bench.core import registry
from bench.engine.check import check_method, check_task
from tests.conftest import ROOT

README = (ROOT / "README.md").read_text()


def _embedded_files() -> dict[str, str]:
    pattern = re.compile(r"<!-- file: (\S+) -->\n```python\n(.*?)\n```", re.S)
    return dict(pattern.findall(README))


def test_readme_examples_are_the_files_verbatim():
    files = _embedded_files()
    assert set(files) == {"methods/linear_bc.py", "tasks/lqr/__init__.py",
                          "tasks/shelf/__init__.py"}
    for path, code in files.items():
        assert code == (ROOT / path).read_text().rstrip("\n"), f"README copy of {path} is stale"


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


def test_readme_fop_example_runs_and_says_what_it_gives():
    block = next(b for b in re.findall(r"```python\n(.*?)\n```", README, re.S)
                 if "from methods.structured import FOP" in b)
    scope: dict = {}
    exec(block, scope)  # noqa: S102 - the README's own example
    assert scope["result"].status == "optimal"
    assert scope["result"].u.tolist() == [0.5, 1.0, 0.5]
