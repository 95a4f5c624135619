"""The command line: list, run, status, show, report."""

import json
import re

import pytest
import yaml

from bench import cli
from tests.conftest import lqr_exp, run_cli


def test_list_prints_every_plugin_with_parameters_and_defaults():
    proc = run_cli("list")
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    for name in ("lqr", "mpc-oracle", "linear-bc", "random-search"):
        assert f"  {name}  [" in out
    assert "steps: int = 30  -- episode length" in out
    assert "demo_noise: float = 0.0" in out
    assert "stages: demos -> fit -> evaluate" in out
    assert "budget keys: iterations" in out


def _finished(tmp_path):
    path = tmp_path / "exp.yaml"
    path.write_text(yaml.safe_dump(lqr_exp()))
    results = tmp_path / "results"
    code = cli.main(["run", str(path), "--results", str(results), "--executor", "serial",
                     "--quiet", "--report", "--out", str(tmp_path / "rep")])
    assert code == 0
    return path, results


def test_status_show_and_report(tmp_path, capsys):
    path, results = _finished(tmp_path)
    assert (tmp_path / "rep" / "README.md").exists()
    capsys.readouterr()

    assert cli.main(["status", str(results / "t-smoke")]) == 0
    out = capsys.readouterr().out
    assert "6 cells, stages 12/12 in store; no writer running" in out
    assert "linear-bc" in out and "done" in out

    assert cli.main(["status", str(path), "--results", str(results)]) == 0

    run_id = next((results / "t-smoke" / "runs").iterdir()).name
    assert cli.main(["show", run_id[:-3], "--results", str(results)]) == 0
    out = capsys.readouterr().out
    assert "status: done" in out and "reward:" in out and "provenance: commit" in out
    trained = next(p.name for p in (results / "t-smoke" / "runs").iterdir()
                   if ".random-search." in p.name)
    assert cli.main(["show", trained, "--results", str(results)]) == 0
    out = capsys.readouterr().out
    assert re.search(r"training: 15 episodes, best reward -?[\d.]+, mean of the last 10", out)
    assert re.search(r"last episode: reward -?[\d.]+", out)  # the harness's channel

    assert cli.main(["report", str(results / "t-smoke"), "--out", str(tmp_path / "r2")]) == 0
    assert (tmp_path / "r2" / "README.md").read_text().startswith("# t")


def test_show_and_report_refuse_what_does_not_exist(tmp_path, capsys):
    assert cli.main(["show", "nothing", "--results", str(tmp_path)]) == cli.EXIT_BAD_INPUT
    assert cli.main(["report", str(tmp_path / "none")]) == cli.EXIT_BAD_INPUT
    assert "no experiment.yaml" in capsys.readouterr().err


def test_failed_show_prints_the_traceback(tmp_path, capsys):
    from tests.conftest import toy_exp

    path = tmp_path / "exp.yaml"
    path.write_text(yaml.safe_dump(toy_exp("flaky", seeds=[1], fail_seeds=[1])))
    assert cli.main(["run", str(path), "--results", str(tmp_path), "--executor", "serial",
                     "--quiet"]) == cli.EXIT_FAILED
    run_dir = next((tmp_path / "toy-flaky-smoke" / "runs").iterdir())
    assert json.loads((run_dir / "meta.json").read_text())["status"] == "failed"
    capsys.readouterr()
    assert cli.main(["show", str(run_dir)]) == 0
    out = capsys.readouterr().out
    assert "status: failed" in out and "RuntimeError: planned failure for seed 1" in out


def test_export_saves_a_policy_that_loads_and_acts_as_the_run_did(tmp_path, capsys):
    import numpy as np

    from bench.engine.policies import load_policy, read_manifest
    from bench.storage.results import Results

    path = tmp_path / "exp.yaml"
    path.write_text(yaml.safe_dump(lqr_exp(name="exported")))
    results = tmp_path / "results"
    assert cli.main(["run", str(path), "--results", str(results), "--executor", "serial",
                     "--quiet"]) == 0
    run = next(p.name for p in (results / "exported-smoke" / "runs").iterdir()
               if ".linear-bc." in p.name)
    out = tmp_path / "bc"
    assert cli.main(["export", run, "--results", str(results), "--out", str(out)]) == 0
    assert "bc.zip" in capsys.readouterr().out
    manifest = read_manifest(tmp_path / "bc.zip")
    assert manifest["method"] == "linear-bc" and manifest["task"] == "lqr"
    policy, task = load_policy(tmp_path / "bc.zip")
    obs, _ = task.make_env(0).reset(seed=0)
    weights = Results(results / "exported-smoke").upstream_artifact(run, "fit")["weights"]
    np.testing.assert_array_equal(policy.act(obs), np.clip(np.append(obs, 1.0) @ weights,
                                                           -task.params["u_max"],
                                                           task.params["u_max"]))
    (tmp_path / "bad.zip").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="bad.zip: not a saved policy"):
        read_manifest(tmp_path / "bad.zip")
