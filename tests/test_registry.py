"""Discovery: built-ins, entry points of outside packages, broken modules, name clashes."""

import textwrap

import pytest

from bench import Method
from bench.core import registry


@pytest.fixture
def clean_registry(monkeypatch):
    registry.discover()  # snapshot a complete registry; the test's changes are undone after
    monkeypatch.setattr(registry, "_TASKS", dict(registry._TASKS))
    monkeypatch.setattr(registry, "_METHODS", dict(registry._METHODS))
    monkeypatch.setattr(registry, "_BROKEN", dict(registry._BROKEN))
    monkeypatch.setattr(registry, "ENTRY_POINT_GROUPS",
                        {"bench.tasks": registry._TASKS, "bench.methods": registry._METHODS})


def test_outside_package_registers_through_entry_points(tmp_path, monkeypatch, clean_registry):
    pkg = tmp_path / "outside_pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text(textwrap.dedent('''
        from bench import Method, Param

        class Outside(Method):
            """A method from another distribution."""
            name = "outside-method"
            parameters = {"k": Param(2, "a parameter")}

            def policy(self, task, ctx):
                return task.expert()
    '''))
    dist = tmp_path / "outside_pkg-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: outside-pkg\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text("[bench.methods]\noutside = outside_pkg:Outside\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    registry._load_entry_points()
    cls = registry.get_method("outside-method")
    assert cls.parameters["k"].default == 2


def test_a_plugin_module_registers_through_the_hierbench_plugins_group(tmp_path, monkeypatch,
                                                                       clean_registry):
    """An installed package names one module in ``hierbench.plugins``; importing it
    registers its task and method with the decorators, as ``plugins:`` would."""
    pkg = tmp_path / "plugged_pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "plugins.py").write_text(textwrap.dedent('''
        from bench import Method, method
        from tasks.lqr import LQR
        from bench import task

        @task
        class Plugged(LQR):
            name = "plugged-task"

        @method
        class PluggedMethod(Method):
            name = "plugged-method"

            def policy(self, task, ctx):
                return task.expert()
    '''))
    dist = tmp_path / "plugged_pkg-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: plugged-pkg\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text("[hierbench.plugins]\nplugged = plugged_pkg.plugins\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.raises(registry.UnknownPluginError):
        registry.get_method("plugged-method")
    registry._load_entry_points()
    assert registry.get_task("plugged-task").name == "plugged-task"
    assert registry.get_method("plugged-method").name == "plugged-method"
    # a plug-in module that fails to import is recorded, not fatal
    (dist / "entry_points.txt").write_text("[hierbench.plugins]\nbad = plugged_pkg.missing\n")
    registry._load_entry_points()
    assert "hierbench.plugins:bad" in registry.broken()


def test_broken_module_is_recorded_not_fatal(tmp_path, monkeypatch, clean_registry, capsys):
    (tmp_path / "broken_plugin.py").write_text("raise ImportError('needs a missing solver')\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setenv("BENCH_PLUGINS", "broken_plugin")
    monkeypatch.setattr(registry, "_IMPORTED_EXTRA", set())
    registry.discover(force=True)
    assert "needs a missing solver" in registry.broken()["broken_plugin"]
    assert "lqr" in registry.tasks()
    with pytest.raises(registry.UnknownPluginError, match="failed to import: .*broken_plugin"):
        registry.get_method("nonexistent")


def test_unknown_name_suggests_the_close_one():
    with pytest.raises(registry.UnknownPluginError, match="did you mean 'linear-bc'"):
        registry.get_method("linear-cb")


def test_a_name_registered_twice_by_different_classes_is_refused(clean_registry):
    class A(Method):
        name = "linear-bc"

        def policy(self, task, ctx):
            return task.expert()

    with pytest.raises(ValueError, match="registered twice"):
        registry.method(A)


def test_code_version_follows_the_source(tmp_path, monkeypatch, clean_registry):
    mod = tmp_path / "versioned_plugin.py"
    body = ('from bench import Method, method\n@method\nclass V(Method):\n    name = "v-{n}"\n'
            '    def policy(self, task, ctx):\n        return task.expert()\n')
    mod.write_text(body.format(n=1))
    monkeypatch.syspath_prepend(str(tmp_path))
    import importlib

    import versioned_plugin

    first = registry.code_version(versioned_plugin.V)
    mod.write_text(body.format(n=1) + "# an edit\n")  # a comment: what the code means stays
    importlib.reload(versioned_plugin)
    assert registry.code_version(versioned_plugin.V) == first
    mod.write_text(body.format(n=1).replace("task.expert()", "task.expert() or None"))
    importlib.reload(versioned_plugin)
    assert registry.code_version(versioned_plugin.V) != first


def test_entry_point_with_a_clashing_name_is_recorded(tmp_path, monkeypatch, clean_registry):
    pkg = tmp_path / "clash_pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text(
        "from bench import Task\nclass Clash(Task):\n    name = 'lqr'\n")
    dist = tmp_path / "clash_pkg-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: clash-pkg\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text("[bench.tasks]\nclash = clash_pkg:Clash\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    registry._load_entry_points()
    assert "registered twice" in registry.broken()["bench.tasks:clash"]
    assert registry.get_task("lqr").__module__ == "tasks.lqr"


def test_code_version_covers_every_project_module_a_plugin_imports(tmp_path, monkeypatch,
                                                                  clean_registry):
    # a helper imported inside a function, two modules away, is found by reading the imports
    pkg = tmp_path / "closure_pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "helper.py").write_text("SCALE = 1.0\n")
    (pkg / "middle.py").write_text("def scale():\n    from closure_pkg.helper import SCALE\n"
                                   "    return SCALE\n")
    (pkg / "plug.py").write_text("from bench import Method\nfrom . import middle\n"
                                 "class P(Method):\n    name = 'closure-p'\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    from closure_pkg import plug

    files = {p.name for p in registry.code_files(plug.P)}
    assert {"plug.py", "middle.py", "helper.py", "api.py"} <= files
    first = registry.code_version(plug.P)
    (pkg / "helper.py").write_text("SCALE = 2.0\n")
    registry._code_version.cache_clear()
    assert registry.code_version(plug.P) != first


def test_builtin_keys_cover_the_feasibility_checks_and_the_stage_runner():
    av = {str(p).replace("\\", "/") for p in registry.code_files(registry.get_task("av"))}
    assert any(p.endswith("tasks/spaces.py") for p in av)  # imported, listed nowhere
    learned = {p.name for p in registry.code_files(registry.get_method("bilevel-learned"))}
    assert {"alternating.py", "scip.py", "forward.py", "a2c_gnn.py"} <= learned
    harness = registry.source_closure(list(registry.HARNESS_ROOTS), {"bench"})
    assert {"bench.engine.stages", "bench.core.api"} <= set(harness)
    assert "bench.reporting.report" not in harness


def test_report_only_code_is_in_no_key():
    for cls in [*registry.tasks().values(), *registry.methods().values()]:
        names = {str(p).replace("\\", "/") for p in registry.code_files(cls)}
        assert not any(n.endswith(("figures.py", "bench/reporting/stats.py",
                                   "bench/reporting/report.py", "bench/engine/provenance.py"))
                       for n in names), cls.name


def test_a_method_without_policy_is_refused_at_registration_naming_the_hook():
    from bench import Method, method

    with pytest.raises(TypeError, match=r"does not define policy\(self, task, ctx\).*'polcy'"
                       r"|polcy looks like a misspelling"):
        @method
        class Typo(Method):
            name = "typo-method"

            def polcy(self, task, ctx):
                return None

    with pytest.raises(TypeError, match="does not define policy"):
        @method
        class Empty(Method):
            name = "empty-method"

    from bench.core import registry

    assert "typo-method" not in registry.methods() and "empty-method" not in registry.methods()
