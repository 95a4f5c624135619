"""Data-first reports: runs.csv, report.json, tables/ and data/ beside the markdown, and
``bench report --from`` rendering the same report from them with the store gone."""

import json
import shutil

import pandas as pd
import pytest
import yaml

from bench import cli
from bench.reporting import collect, report
from tests.conftest import lqr_exp


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    """A two-axis LQR experiment with a trained method, rendered once."""
    root = tmp_path_factory.mktemp("data")
    data = lqr_exp(name="dr", grid={"seed": [0, 1, 2], "demo_noise": [0.0, 0.5]},
                   report={"gap_closed": {"oracle": "mpc-oracle", "original": "random-search",
                                          "learned": "linear-bc"}})
    (root / "exp.yaml").write_text(yaml.safe_dump(data))
    results = root / "results"
    assert cli.main(["run", str(root / "exp.yaml"), "--results", str(results), "--executor",
                     "serial", "--quiet"]) == 0
    out = root / "report"
    report.render(results / "dr-smoke", out)
    return root, results / "dr-smoke", out


def test_the_report_writes_its_data_a_row_per_cell_with_keys_commit_and_machine(rendered):
    _, exp_dir, out = rendered
    runs = pd.read_csv(out / "runs.csv")
    stored = pd.read_parquet(exp_dir / "runs.parquet")
    assert len(runs) == len(stored) == 12  # every cell of the plan, as the store has it
    assert set(runs["run_id"]) == set(stored["run_id"])
    merged = runs.merge(stored[["run_id", "reward"]], on="run_id", suffixes=("", "_store"))
    assert (merged["reward"] == merged["reward_store"]).all()  # to the last digit
    for column in ("key.evaluate", "key.demos", "commit", "machine.evaluate", "wall_s.evaluate",
                   "task_params", "method_params"):
        assert column in runs, column
    assert runs["key.evaluate"].notna().all()
    assert json.loads(runs["task_params"].iloc[0])["n"] == 3
    meta = json.loads((out / "report.json").read_text())
    assert meta["format"] == collect.FORMAT and meta["experiment"]["name"] == "dr"
    assert list(meta["experiment"]["grid"]) == ["seed", "demo_noise"]  # the file's order
    assert meta["directions"]["reward"] == "higher"
    for name in ("lqr-reward", "lqr-gap-closed", "lqr-comparisons", "lqr-decision-time"):
        assert (out / "tables" / f"{name}.csv").is_file(), name
    gap = pd.read_csv(out / "tables" / "lqr-gap-closed.csv")
    assert len(gap) == 2 and set(gap["n"]) == {3}  # one line per demo_noise value
    times = pd.read_csv(out / "data" / "lqr-decision-time.csv")
    assert (times["steps"] > 0).all() and (times["median_s"] <= times["p95_s"]).all()
    size = sum(p.stat().st_size for p in out.rglob("*") if p.suffix in (".csv", ".json"))
    assert size < 300_000


def test_report_from_its_data_alone_renders_the_same_markdown_tables_and_figures(
        rendered, tmp_path):
    root, exp_dir, out = rendered
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    moved = tmp_path / "gone"
    shutil.move(str(root / "results"), moved)  # no store any more
    try:
        again = tmp_path / "again"
        assert cli.main(["report", "--from", str(copy), "--out", str(again)]) == 0
        assert (again / "README.md").read_text() == (out / "README.md").read_text()
        for table in (out / "tables").glob("*.csv"):
            assert (again / "tables" / table.name).read_text() == table.read_text()
        figures = sorted(p.name for p in out.glob("*.png"))
        assert "lqr_learning_curves.png" in figures
        assert figures == sorted(p.name for p in again.glob("*.png"))
        for name in figures:
            assert (again / name).read_bytes() == (out / name).read_bytes(), name
        # in place, too
        assert cli.main(["report", "--from", str(copy)]) == 0
        assert (copy / "README.md").read_text() == (out / "README.md").read_text()
    finally:
        shutil.move(str(moved), root / "results")


def test_report_from_refuses_a_folder_without_data_naming_the_file(tmp_path, capsys):
    assert cli.main(["report", "--from", str(tmp_path)]) == cli.EXIT_BAD_INPUT
    assert f"{tmp_path / 'runs.csv'}: missing" in capsys.readouterr().err
    (tmp_path / "runs.csv").write_text("task,method,seed,status,run_id\n")
    (tmp_path / "report.json").write_text('{"format": 99}')
    assert cli.main(["report", "--from", str(tmp_path)]) == cli.EXIT_BAD_INPUT
    assert "format 99, this version reads format 1" in capsys.readouterr().err
    (tmp_path / "report.json").write_text("{not json")
    assert cli.main(["report", "--from", str(tmp_path)]) == cli.EXIT_BAD_INPUT
    assert "not readable JSON" in capsys.readouterr().err
    assert cli.main(["report"]) == cli.EXIT_BAD_INPUT
    assert "one of the two" in capsys.readouterr().err


def test_a_rerender_drops_the_tables_of_an_earlier_render(rendered, tmp_path):
    _, _, out = rendered
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    (copy / "tables" / "lqr-old-metric.csv").write_text("x\n1\n")
    assert cli.main(["report", "--from", str(copy)]) == 0
    assert not (copy / "tables" / "lqr-old-metric.csv").exists()
    assert (copy / "tables" / "lqr-reward.csv").exists()


def test_a_report_whose_reference_file_is_elsewhere_renders_without_it(tmp_path):
    (tmp_path / "ref.yaml").write_text(yaml.safe_dump({"toy": {
        "metrics": {"reward": "higher"}, "rows": {"mpc-oracle": {"reward": [-10.0, 1.0]}}}}))
    data = lqr_exp(name="rf", reference={"table": "toy", "file": str(tmp_path / "ref.yaml")},
                   report={"oracle": "mpc-oracle"})
    (tmp_path / "exp.yaml").write_text(yaml.safe_dump(data))
    assert cli.main(["run", str(tmp_path / "exp.yaml"), "--results", str(tmp_path / "res"),
                     "--executor", "serial", "--quiet"]) == 0
    out = tmp_path / "rep"
    assert "paper / oracle" in report.render(tmp_path / "res" / "rf-smoke", out).read_text()
    (tmp_path / "ref.yaml").unlink()
    readme = report.render_data(out).read_text()
    assert f"- reference: `toy` left out: its file {tmp_path / 'ref.yaml'} is not on this " \
           "machine" in readme
    assert "paper / oracle" not in readme
