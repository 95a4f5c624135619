"""Reliability, round three: every store file the report reads is under a checksum, damaged
records are named, not crashed on; bad overrides and hostile inputs are refused."""

import json

import pytest
import yaml

from bench import cli
from tests.conftest import lqr_exp


def _run(tmp_path, data, *extra):
    path = tmp_path / "exp.yaml"
    path.write_text(yaml.safe_dump(data))
    results = tmp_path / "results"
    code = cli.main(["run", str(path), "--results", str(results), "--executor", "serial",
                     "--quiet", *extra])
    return code, results / f"{data['name']}-smoke"


@pytest.fixture(scope="module")
def store(tmp_path_factory):
    """A finished LQR experiment: the oracle, linear-bc (demos) and random-search (trains)."""
    root = tmp_path_factory.mktemp("three")
    code, exp_dir = _run(root, lqr_exp(name="three"))
    assert code == 0
    return root, exp_dir


def _copy(store, tmp_path):
    import shutil

    _, exp_dir = store
    target = tmp_path / "results" / exp_dir.name
    shutil.copytree(exp_dir, target)
    return target


def _run_of(exp_dir, method):
    for folder in sorted((exp_dir / "runs").iterdir()):
        if json.loads((folder / "spec.json").read_text())["method"] == method:
            return folder
    raise AssertionError(method)


@pytest.mark.parametrize("edit", ["status", "upstream"])
def test_an_edited_meta_json_is_damage_named_by_status_and_kept_out_of_the_report(
        store, tmp_path, capsys, edit):
    exp_dir = _copy(store, tmp_path)
    run = _run_of(exp_dir, "linear-bc")
    meta = json.loads((run / "meta.json").read_text())
    if edit == "status":
        meta["status"] = "failed"
    else:
        meta["upstream"]["demos"]["wall_s"] = 777.125
    (run / "meta.json").write_text(json.dumps(meta, indent=2))
    assert cli.main(["status", str(exp_dir)]) == 0
    out = capsys.readouterr().out
    assert "differs from the checksum recorded when it was written" in out
    assert f"{run / 'meta.json'}" in out
    assert cli.main(["report", str(exp_dir), "--out", str(tmp_path / "rep")]) == 0
    readme = (tmp_path / "rep" / "README.md").read_text()
    assert "777.125" not in (tmp_path / "rep" / "runs.csv").read_text()
    assert f"`{run.name}` | corrupt |" in readme  # listed among the cells not done
    assert cli.main(["verify", str(exp_dir)]) == 1
    assert "differs from the checksum" in capsys.readouterr().out
    # the next run computes the cell again, and the record is whole
    code, _ = _run(tmp_path, lqr_exp(name="three"))
    assert code == 0
    capsys.readouterr()
    assert cli.main(["status", str(exp_dir)]) == 0
    assert "differs from the checksum" not in capsys.readouterr().out


def test_a_record_from_before_the_checksum_is_read_and_named_unverified(store, tmp_path):
    exp_dir = _copy(store, tmp_path)
    run = _run_of(exp_dir, "mpc-oracle")
    meta = json.loads((run / "meta.json").read_text())
    del meta["meta_sha256"]
    (run / "meta.json").write_text(json.dumps(meta))
    assert cli.main(["report", str(exp_dir), "--out", str(tmp_path / "rep")]) == 0
    readme = (tmp_path / "rep" / "README.md").read_text()
    assert "- unverified: 1 run record without a checksum" in readme and run.name in readme
    assert "corrupt" not in readme


def test_a_flipped_byte_in_a_training_record_leaves_out_that_curve_and_names_the_file(
        store, tmp_path, capsys):
    exp_dir = _copy(store, tmp_path)
    records = sorted(exp_dir.glob("stages/train-*/training.parquet"))
    assert records, "random-search logs its episodes"
    data = bytearray(records[0].read_bytes())
    data[len(data) // 2] ^= 0xFF
    records[0].write_bytes(bytes(data))
    assert cli.main(["report", str(exp_dir), "--out", str(tmp_path / "rep")]) == 0
    readme = (tmp_path / "rep" / "README.md").read_text()
    assert "**Learning curve left out**" in readme and str(records[0]) in readme
    assert "### reward" in readme and "### Decision time per step" in readme


@pytest.mark.parametrize("name", ["meta.json", "metrics.json", "spec.json"])
def test_show_and_export_name_a_truncated_record_instead_of_a_traceback(store, tmp_path, capsys,
                                                                        name):
    exp_dir = _copy(store, tmp_path)
    run = _run_of(exp_dir, "random-search")
    (run / name).write_text((run / name).read_text()[:25])
    results = str(exp_dir.parent)
    assert cli.main(["show", run.name, "--results", results]) == cli.EXIT_BAD_INPUT
    captured = capsys.readouterr()
    assert f"damaged: {run / name}" in captured.err and "Traceback" not in captured.err
    assert f"run {run}" in captured.out  # the rest is still shown
    if name == "meta.json":
        code = cli.main(["export", run.name, "--results", results, "--out",
                         str(tmp_path / "policy.zip")])
        assert code == cli.EXIT_BAD_INPUT
        assert f"damaged: {run / name}" in capsys.readouterr().err
