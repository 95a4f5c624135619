"""bench verify: from the store alone, each stage current or stale at the code checked out
now, naming the module that changed."""

from __future__ import annotations

import json
import sys
import textwrap

import pytest
import yaml

from bench import cli
from bench.core import registry


@pytest.fixture
def plugin_store(tmp_path, monkeypatch, capsys):
    """A finished one-cell store of a method from a package that imports a helper."""
    registry.discover()
    monkeypatch.setattr(registry, "_TASKS", dict(registry._TASKS))
    monkeypatch.setattr(registry, "_METHODS", dict(registry._METHODS))
    monkeypatch.setattr(registry, "_IMPORTED_EXTRA", set(registry._IMPORTED_EXTRA))
    pkg = tmp_path / "verify_pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "helper.py").write_text("GAIN = 0.0\n")
    (pkg / "plug.py").write_text(textwrap.dedent('''
        """A method that fits nothing and acts through the helper's gain."""
        import numpy as np

        from bench import Method, method
        from verify_pkg import helper


        class Zero:
            def act(self, obs):
                return np.full(1, helper.GAIN)


        @method
        class Plug(Method):
            name = "verify-plug"

            def fit(self, task, ctx):
                return {"gain": helper.GAIN}

            def policy(self, task, ctx):
                return Zero()
    '''))
    monkeypatch.syspath_prepend(str(tmp_path))
    for name in [m for m in sys.modules if m.split(".")[0] == "verify_pkg"]:
        monkeypatch.delitem(sys.modules, name)
    exp = {"name": "verify", "profile": "smoke", "plugins": ["verify_pkg.plug"],
           "tasks": {"lqr": {"n": 2, "m": 1, "steps": 3}},
           "methods": {"verify-plug": {}, "mpc-oracle": {}}, "grid": {"seed": [0]},
           "settings": {"eval_episodes": 1}}
    path = tmp_path / "exp.yaml"
    path.write_text(yaml.safe_dump(exp))
    assert cli.main(["run", str(path), "--results", str(tmp_path / "r"), "--executor",
                     "serial", "--quiet"]) == 0
    capsys.readouterr()

    def verify() -> tuple[int, str]:
        registry.code_record.cache_clear()
        code = cli.main(["verify", str(tmp_path / "r" / "verify-smoke")])
        return code, capsys.readouterr().out

    yield pkg, tmp_path / "r" / "verify-smoke", verify
    registry.code_record.cache_clear()


def test_a_fresh_store_is_current_and_every_stage_recorded_its_code(plugin_store):
    _, exp_dir, verify = plugin_store
    code, out = verify()
    assert code == 0, out
    assert "3 stages, 3 current" in out  # the fit and two evaluations
    meta = json.loads(next(exp_dir.glob("stages/fit-*/meta.json")).read_text())
    assert {"harness", "task", "method"} == set(meta["code"])
    assert "verify_pkg.helper" in meta["code"]["method"]
    assert "bench.engine.stages" in meta["code"]["harness"]


def test_a_comment_keeps_it_current_a_changed_constant_names_the_module(plugin_store):
    pkg, _, verify = plugin_store
    (pkg / "helper.py").write_text("# the gain of the toy policy\nGAIN = 0.0\n")
    assert verify()[0] == 0
    (pkg / "helper.py").write_text("GAIN = 0.5\n")
    code, out = verify()
    assert code == 1
    lines = [ln for ln in out.splitlines() if "verify-plug" in ln or "verify_plug" in ln]
    assert lines and all("stale" in ln and "method 'verify-plug': verify_pkg.helper changed"
                         in ln for ln in lines), out
    oracle = [ln for ln in out.splitlines() if "mpc-oracle" in ln]
    assert oracle and all(ln.strip().startswith("current") for ln in oracle)


def test_a_new_import_and_a_version_bump_are_named(plugin_store):
    pkg, _, verify = plugin_store
    (pkg / "extra.py").write_text("X = 1\n")
    text = (pkg / "plug.py").read_text()
    (pkg / "plug.py").write_text(text.replace("from verify_pkg import helper",
                                              "from verify_pkg import extra, helper"))
    code, out = verify()
    assert code == 1 and "verify_pkg.extra is newly imported" in out
    assert "verify_pkg.plug changed" in out
    registry.get_method("verify-plug").version = "2"
    assert "its version is '2', was '1'" in verify()[1]


def test_verify_in_a_fresh_process_imports_the_experiments_plugins(plugin_store):
    import os
    import subprocess

    from tests.conftest import ROOT

    pkg, exp_dir, _ = plugin_store
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), str(pkg.parent)])}
    done = subprocess.run([sys.executable, "-m", "bench.cli", "verify", str(exp_dir)],
                          env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "3 current" in done.stdout


def test_a_store_from_before_the_record_and_a_damaged_meta_are_said(plugin_store):
    _, exp_dir, verify = plugin_store
    path = next(exp_dir.glob("stages/fit-*/meta.json"))
    meta = json.loads(path.read_text())
    meta.pop("code")
    meta.pop("meta_sha256")  # a store from before either record
    path.write_text(json.dumps(meta))
    run_meta = next(exp_dir.glob("runs/*/meta.json"))
    run_meta.write_text("{truncated")
    code, out = verify()
    assert code == 1
    assert "unrecorded" in out and "predates the code record" in out
    assert "unreadable" in out and str(run_meta) in out


def test_a_store_reads_from_its_folders_alone_after_its_input_file_moved(tmp_path, monkeypatch,
                                                                        capsys):
    """status, report and verify need neither the task's input file nor a plan."""
    registry.discover()
    monkeypatch.setattr(registry, "_TASKS", dict(registry._TASKS))
    monkeypatch.setattr(registry, "_IMPORTED_EXTRA", set(registry._IMPORTED_EXTRA))
    pkg = tmp_path / "filed_pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text(textwrap.dedent('''
        import json

        from bench import Param, task
        from tasks.lqr import LQR


        @task
        class FiledLQR(LQR):
            """LQR whose input weight is read from a file."""

            name = "filed-lqr"
            parameters = {**LQR.parameters, "path": Param("", "the input file")}

            def __init__(self, **params):
                with open(params["path"]) as f:  # refused where the file is not
                    params = {**params, "r": json.load(f)["r"]}
                super().__init__(**params)
    '''))
    monkeypatch.syspath_prepend(str(tmp_path))
    for name in [m for m in sys.modules if m.split(".")[0] == "filed_pkg"]:
        monkeypatch.delitem(sys.modules, name)
    data = tmp_path / "input.json"
    data.write_text(json.dumps({"r": 0.5}))
    exp = {"name": "filed", "profile": "smoke", "plugins": ["filed_pkg"],
           "tasks": {"filed-lqr": {"path": str(data), "n": 2, "m": 1, "steps": 4}},
           "methods": {"mpc-oracle": {}, "random-search": {}}, "grid": {"seed": [0, 1]},
           "settings": {"eval_episodes": 1}}
    path = tmp_path / "exp.yaml"
    path.write_text(yaml.safe_dump(exp))
    results = tmp_path / "r"
    assert cli.main(["run", str(path), "--results", str(results), "--executor", "serial",
                     "--quiet"]) == 0
    exp_dir = results / "filed-smoke"
    assert cli.main(["report", str(exp_dir), "--out", str(tmp_path / "before")]) == 0
    data.rename(tmp_path / "elsewhere.json")
    capsys.readouterr()

    assert cli.main(["status", str(exp_dir)]) == 0
    out = capsys.readouterr().out
    assert "4 cells in its run folders, read from them alone" in out
    assert "cannot be planned here" in out and "input.json" in out
    assert cli.main(["report", str(exp_dir), "--out", str(tmp_path / "after")]) == 0
    def body(folder: str) -> list[str]:  # the report, but for when it was generated
        text = (tmp_path / folder / "README.md").read_text()
        return [line for line in text.splitlines() if not line.startswith("- generated:")]

    assert body("after") == body("before")  # the report never needed the plan or the file
    import pandas as pd

    before = pd.read_csv(tmp_path / "before" / "runs.csv").sort_values("run_id")
    after = pd.read_csv(tmp_path / "after" / "runs.csv").sort_values("run_id")
    assert list(before["reward"]) == list(after["reward"]) and len(after) == 4
    assert list(after["method"]) == list(before["method"])
    capsys.readouterr()
    assert cli.main(["verify", str(exp_dir)]) == 0
    assert "current" in capsys.readouterr().out
