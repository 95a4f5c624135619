"""Stage keys from what the code means: a comment, a docstring or a reformat moves no key;
a changed constant or line of logic moves exactly the keys of the code that imports it."""

from __future__ import annotations

import importlib
import shutil
import subprocess
import sys
import textwrap

import pytest

from bench.core import registry
from tests.conftest import ROOT


def _write(path, text: str) -> None:
    path.write_text(textwrap.dedent(text))


@pytest.fixture
def two_plugins(tmp_path, monkeypatch):
    """A package whose method ``one`` imports ``shared`` and ``only_one``, and whose method
    ``two`` imports ``shared``; a report module marked as shaping no result."""
    pkg = tmp_path / "keys_pkg"
    pkg.mkdir()
    _write(pkg / "__init__.py", "")
    _write(pkg / "shared.py", '''
        """Shared helpers."""
        SCALE = 1.0


        def scaled(x):
            """x times SCALE."""
            return SCALE * x
    ''')
    _write(pkg / "only_one.py", "OFFSET = 0.5\n")
    _write(pkg / "rendering.py", '''
        import keys_pkg.only_one

        SHAPES_RESULTS = False
        WIDTH = 80
    ''')
    for name, imports in (("one", "from keys_pkg import only_one, rendering, shared"),
                          ("two", "from keys_pkg import shared")):
        _write(pkg / f"{name}.py", f'''
            from bench import Method
            {imports}


            class M(Method):
                name = "keys-{name}"

                def policy(self, task, ctx):
                    return task.expert()
        ''')
    monkeypatch.syspath_prepend(str(tmp_path))
    for name in [m for m in sys.modules if m.split(".")[0] == "keys_pkg"]:
        monkeypatch.delitem(sys.modules, name)

    def versions() -> dict[str, str]:
        registry._code_version.cache_clear()
        out = {}
        for name in ("one", "two"):
            module = importlib.import_module(f"keys_pkg.{name}")
            out[name] = registry.code_version(module.M)
        return out

    return pkg, versions


def test_comments_docstrings_and_layout_move_no_key(two_plugins):
    pkg, versions = two_plugins
    first = versions()
    _write(pkg / "shared.py", '''
        """Shared helpers, documented at length now."""
        # the factor every method scales by
        SCALE = (
            1.0
        )
        """A docstring of the constant."""


        def scaled(x):  # an inline comment
            """x times SCALE, with a longer explanation."""

            return SCALE*x
    ''')
    assert versions() == first


def test_a_changed_constant_moves_exactly_the_keys_that_import_it(two_plugins):
    pkg, versions = two_plugins
    first = versions()
    _write(pkg / "only_one.py", "OFFSET = 0.75\n")
    second = versions()
    assert second["one"] != first["one"] and second["two"] == first["two"]
    _write(pkg / "shared.py", "SCALE = 2.0\n\n\ndef scaled(x):\n    return SCALE * x\n")
    third = versions()
    assert third["one"] != second["one"] and third["two"] != second["two"]


def test_a_module_marked_as_shaping_no_result_is_in_no_key(two_plugins):
    pkg, versions = two_plugins
    from keys_pkg import one

    modules = registry.code_modules(one.M)
    assert "keys_pkg.rendering" not in modules and "keys_pkg.shared" in modules
    first = versions()
    _write(pkg / "rendering.py", "SHAPES_RESULTS = False\nWIDTH = 120\n")
    assert versions() == first
    # without the marker it counts again
    _write(pkg / "rendering.py", "WIDTH = 120\n")
    assert versions()["one"] != first["one"]


def test_the_plugin_version_still_forces_a_bump(two_plugins):
    _, versions = two_plugins
    from keys_pkg import two

    first = registry.code_version(two.M)
    two.M.version = "2"
    registry._code_version.cache_clear()
    assert registry.code_version(two.M) != first


def _reimport(pkg_name: str):
    for name in [m for m in sys.modules if m.split(".")[0] == pkg_name]:
        del sys.modules[name]
    importlib.invalidate_caches()


def test_moving_and_splitting_modules_moves_no_key(tmp_path, monkeypatch):
    """The key hashes what the code says, not where it lives: a module split in two and
    moved into a subpackage, its importer pointed there, gives the same key; a changed
    statement in the new place still moves it."""
    pkg = tmp_path / "lay_pkg"
    pkg.mkdir()
    _write(pkg / "__init__.py", "")
    _write(pkg / "util.py", "def double(x):\n    return 2 * x\n\n\n"
                            "def halve(x):\n    return x / 2\n")
    method = ("from bench import Method\n{imports}\n\n\nclass M(Method):\n"
              "    name = 'lay-m'\n\n    def policy(self, task, ctx):\n"
              "        return double(halve(task.expert()))\n")
    _write(pkg / "m.py", method.format(imports="from lay_pkg.util import double, halve"))
    monkeypatch.syspath_prepend(str(tmp_path))

    def version() -> str:
        _reimport("lay_pkg")
        registry._code_version.cache_clear()
        return registry.code_version(importlib.import_module("lay_pkg.m").M)

    first = version()
    (pkg / "util.py").unlink()
    (pkg / "core").mkdir()
    _write(pkg / "core" / "__init__.py", "")
    _write(pkg / "core" / "twice.py", "def double(x):\n    return 2 * x\n")
    _write(pkg / "core" / "half.py", "def halve(x):\n    return x / 2\n")
    _write(pkg / "m.py", method.format(imports="from lay_pkg.core.twice import double\n"
                                               "from .core.half import halve"))
    moved = version()
    assert {"lay_pkg.core.twice", "lay_pkg.core.half"} <= set(
        registry.code_modules(importlib.import_module("lay_pkg.m").M))
    assert moved == first
    _write(pkg / "core" / "half.py", "def halve(x):\n    return x / 3\n")
    assert version() != first
    _reimport("lay_pkg")


def test_an_import_from_another_package_keeps_its_module(tmp_path):
    """Only the project's own imports lose their module: which library a name comes
    from is part of what the code means."""
    a, b = tmp_path / "a.py", tmp_path / "b.py"
    _write(a, "from math import sqrt\nfrom keys_pkg.x import f\n")
    _write(b, "from numpy import sqrt\nfrom keys_pkg.y.z import f\n")
    packages = frozenset({"keys_pkg"})
    sa, sb = registry.statements(a, packages), registry.statements(b, packages)
    assert sa[0] != sb[0] and sa[1] == sb[1]


@pytest.fixture(scope="module")
def formatted_tree(tmp_path_factory):
    """A copy of bench/, tasks/ and methods/ after ``ruff format`` (the project is not
    ruff-formatted, so most files change)."""
    copy = tmp_path_factory.mktemp("formatted")
    for folder in ("bench", "tasks", "methods"):
        shutil.copytree(ROOT / folder, copy / folder)
    shutil.copy(ROOT / "pyproject.toml", copy / "pyproject.toml")
    done = subprocess.run([sys.executable, "-m", "ruff", "format", "bench", "tasks",
                           "methods"], cwd=copy, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert "reformatted" in done.stdout
    return copy


def test_ruff_format_of_the_whole_tree_changes_no_module_meaning(formatted_tree):
    files = [p for folder in ("bench", "tasks", "methods") for p in (ROOT / folder).rglob("*.py")]
    mirror = {p: formatted_tree / p.relative_to(ROOT) for p in files}
    assert sum(p.read_bytes() != q.read_bytes() for p, q in mirror.items()) > len(files) / 2
    assert [str(p) for p, q in mirror.items() if registry.meaning(p) != registry.meaning(q)] \
        == []


def test_ruff_format_of_the_whole_tree_moves_no_stage_key(formatted_tree):
    # each key (the harness, every shipped plug-in) hashed from the formatted copies
    def from_copy(modules):  # a module outside the copied folders (a test plug-in) as it is
        copied = {name: formatted_tree / path.relative_to(ROOT) for name, path in
                  modules.items() if path.is_relative_to(ROOT)}
        return {name: copied[name] if name in copied and copied[name].exists() else path
                for name, path in modules.items()}

    harness = registry.source_closure(list(registry.HARNESS_ROOTS), {"bench"})
    assert registry._hash_modules("harness", from_copy(harness)) == registry.harness_version()
    plugins = [*registry.tasks().values(), *registry.methods().values()]
    assert len(plugins) > 10
    for cls in plugins:
        again = registry._hash_modules(f"{cls.name}:{cls.version}",
                                       from_copy(registry.code_modules(cls)))
        assert again == registry.code_version(cls), cls.name


def test_a_docstring_edit_of_a_shipped_method_moves_nothing_a_logic_edit_does(tmp_path):
    text = (ROOT / "methods" / "linear_bc.py").read_text()
    edited = tmp_path / "linear_bc.py"
    edited.write_text(text.replace('"""Behaviour cloning', '"""Edited: behaviour cloning', 1)
                      + "\n# a trailing comment\n")
    assert edited.read_text() != text
    assert registry.meaning(edited) == registry.meaning(ROOT / "methods" / "linear_bc.py")
    edited.write_text(text.replace("rcond=None", "rcond=1e-12"))
    assert registry.meaning(edited) != registry.meaning(ROOT / "methods" / "linear_bc.py")


def test_a_task_s_report_hooks_are_no_part_of_its_meaning(tmp_path):
    """report_data and report_figures run in `bench report` alone: editing them moves no
    key; the same edit to a method a stage calls does."""
    source = '''
        class T:
            def step(self, x):
                return x + 1

            @classmethod
            def report_data(cls, runs, exp_dir):
                return {"a": runs}

            @classmethod
            def report_figures(cls, data, out_dir):
                return []
    '''
    path = tmp_path / "task_mod.py"

    def meaning_of(text: str) -> str:
        _write(path, text)
        return registry._meaning(path.read_bytes(), str(path))

    base = meaning_of(source)
    assert meaning_of(source.replace('{"a": runs}', '{"b": runs, "c": 2}')) == base
    assert meaning_of(source.replace("return []", "return [1]")) == base
    assert meaning_of(source.replace("return x + 1", "return x + 2")) != base
    # a function of these names outside a class is code like any other
    assert meaning_of("def report_data():\n    return 1\n") != \
        meaning_of("def report_data():\n    return 2\n")


def test_bench_s_package_indexes_add_nothing_to_a_key():
    # bench/ became subpackages without moving a key: each index holds a docstring and the
    # marker alone (an empty module would add a Pass() to every closure that reaches it),
    # and the spec facade, which has code, is in no closure
    import ast

    for init in sorted((ROOT / "bench").glob("*/__init__.py")):
        package = f"bench.{init.parent.name}"
        if package == "bench.spec":
            continue
        body = [s for s in ast.parse(init.read_text()).body
                if not (isinstance(s, ast.Expr) and isinstance(s.value, ast.Constant))]
        assert len(body) == 1 and not registry.shapes_results(init), package
    closures = [registry.source_closure(list(registry.HARNESS_ROOTS), {"bench"})]
    closures += [registry.code_modules(cls) for cls in
                 [*registry.tasks().values(), *registry.methods().values()]]
    reached = {name for closure in closures for name in closure}
    assert {"bench.core.api", "bench.engine.stages"} <= reached
    assert not {n for n in reached if n.split(".")[:2] == ["bench", "spec"]}
    assert not {"bench.core", "bench.engine", "bench.storage", "bench.reporting"} & reached
