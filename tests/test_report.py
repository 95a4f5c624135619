"""Reports: our numbers beside the paper's, differences, CIs, figures, failures listed."""

import re

import pandas as pd
import pytest
import yaml

from bench import cli
from bench.reporting import report, stats
from bench.storage.store import CorruptArtifactError
from tests.conftest import lqr_exp, toy_exp

REFERENCE = {
    "toy_table": {
        "metrics": {"reward": "higher"},
        "rows": {
            "mpc-oracle": {"reward": [-10.0, 1.0]},
            "linear-bc": {"reward": [-12.5, None]},
        },
    },
}


def _run(tmp_path, data):
    path = tmp_path / "exp.yaml"
    path.write_text(yaml.safe_dump(data))
    results = tmp_path / "results"
    code = cli.main(["run", str(path), "--results", str(results), "--executor", "serial",
                     "--quiet"])
    return code, results / f"{data['name']}-smoke"


def test_report_puts_paper_shares_t_intervals_and_comparisons_beside_ours(tmp_path):
    (tmp_path / "ref.yaml").write_text(yaml.safe_dump(REFERENCE))
    data = lqr_exp(grid={"seed": [0, 1, 2], "demo_noise": [0.0, 0.5]},
                   reference={"table": "toy_table", "file": "ref.yaml"},
                   report={"gap_closed": {"oracle": "mpc-oracle", "original": "random-search",
                                          "learned": "linear-bc"}})
    code, exp_dir = _run(tmp_path, data)
    assert code == 0
    out = tmp_path / "report"
    readme = report.render(exp_dir, out).read_text()
    runs = pd.read_parquet(exp_dir / "runs.parquet")

    oracle = runs.loc[runs["method"] == "mpc-oracle", "reward"].to_numpy()
    s = stats.summarize(oracle)
    line = next(ln for ln in readme.splitlines() if ln.startswith("| mpc-oracle |")
                and "100.0%" in ln)
    assert f"{report.fmt(s.mean)} ± {report.fmt(s.std)} | 3 |" in line
    low, high = stats.t_interval(oracle)  # Student-t, not a bootstrap over 3 values
    assert (s.ci_low, s.ci_high) == (low, high)
    assert f"[{report.fmt(low)}, {report.fmt(high)}]" in line
    assert "IQM" not in line and "| IQM |" not in readme  # n = 3 is too few for an IQM
    # the paper's number only as a share of its oracle: linear-bc -12.5 / -10 = 125.0%
    bc = next(ln for ln in readme.splitlines() if ln.startswith("| linear-bc (demo_noise=0.0)")
              and "%" in ln)
    assert bc.rstrip().endswith("| 125.0% |")
    assert "ours − paper" not in readme
    means = runs.groupby("method")["reward"].mean()
    clean = runs[(runs["method"] == "linear-bc") & (runs["demo_noise"] == 0.0)]["reward"].mean()
    gap = stats.gap_closed(clean, means["random-search"], means["mpc-oracle"])
    # one gap closed per grid point of the learned method
    assert "At demo_noise=0.0: **Gap closed** on reward" in readme
    assert f"**{report.fmt(gap, 3)}**, 95% CI [" in readme
    assert "### Comparisons on reward" in readme
    pair = next(ln for ln in readme.splitlines() if ln.startswith("| linear-bc | random-search"))
    assert re.search(r"\| \d/3 \|", pair)  # wins on the shared seeds
    assert "### Decision time per step" in readme
    oracle_row = next(ln for ln in readme.splitlines()
                      if ln.startswith("| mpc-oracle |") and ln.count("|") == 5)
    assert "| 60 |" in oracle_row  # every step pooled: 3 seeds x 2 episodes x 10 steps
    assert "paper (s)" not in readme  # the paper times no lqr task
    saved = yaml.safe_load((exp_dir / "experiment.yaml").read_text())
    assert saved["reference"]["file"] == str((tmp_path / "ref.yaml").resolve())
    assert (out / "lqr_reward_vs_demo_noise.png").stat().st_size > 1000
    assert (out / "lqr_reward_by_method.png").exists()
    assert "profile **smoke**" in readme and "executor: serial" in readme
    # the table's data beside it, the numbers the markdown shows
    table = pd.read_csv(out / "tables" / "lqr-reward.csv")
    row = table[table["row"] == "mpc-oracle"].iloc[0]
    assert (row["mean"], row["std"], row["n"]) == (s.mean, s.std, 3)
    assert (row["ci_low"], row["ci_high"], row["share"]) == (low, high, 1.0)
    assert table.loc[table["row"] == "linear-bc (demo_noise=0.0)", "paper_share"].iloc[0] \
        == pytest.approx(1.25)
    assert list(table["row"]) == [ln.split(" | ")[0][2:].rstrip("\\*") for ln in
                                  readme.split("### reward", 1)[1].split("\n\n")[1]
                                  .splitlines()[2:]]


def test_report_of_a_changed_instance_drops_the_description_and_the_paper(tmp_path):
    (tmp_path / "ref.yaml").write_text(yaml.safe_dump(REFERENCE))
    data = lqr_exp(reference={"table": "toy_table", "file": "ref.yaml"},
                   description="The shipped four-state regulator.",
                   report={"oracle": "mpc-oracle"})
    path = tmp_path / "exp.yaml"
    path.write_text(yaml.safe_dump(data))
    results = tmp_path / "results"
    assert cli.main(["run", str(path), "--results", str(results), "--executor", "serial",
                     "--quiet", "--set", "tasks.lqr.steps=8"]) == 0
    readme = report.render(results / f"{data['name']}-smoke", tmp_path / "rep").read_text()
    assert "The shipped four-state regulator." not in readme
    assert "`tasks.lqr.steps=8`" in readme and "does not apply" in readme
    assert "paper / oracle" not in readme and "not comparable" in readme


def test_report_lists_failed_cells(tmp_path):
    data = toy_exp("flaky", seeds=[0, 1], fail_seeds=[1])
    code, exp_dir = _run(tmp_path, data)
    assert code == cli.EXIT_FAILED
    readme = report.render(exp_dir, tmp_path / "rep").read_text()
    assert "## Cells not done" in readme
    assert "planned failure for seed 1" in readme


def test_flags_mark_methods_whose_runs_cross_the_tasks_thresholds():
    from bench.reporting import compare

    df = pd.DataFrame({"method": ["a", "a", "b", "b"], "seed": [0, 1, 0, 1],
                       "collisions": [0.0, 2.0, 0.0, 0.0], "success": [1.0, 1.0, 0.5, 1.0]})
    flags = compare.flagged(list(report.label_groups(df, [])),
                            {"collisions": (">", 0.0, "collided"),
                             "success": ("<", 1.0, "missed the goal")})
    assert flags == {"a": ["collided on 1 of 2 seeds"], "b": ["missed the goal on 1 of 2 seeds"]}
    table = report.metric_table(df, "success", [], None, None, flags)
    assert any(line.startswith("| a\\* |") for line in table)


def test_an_axis_that_sets_a_task_parameter_changes_the_instance():
    spec = {"tasks": {"lqr": {}}, "overrides": ["grid.seed=[0, 1]", "grid.lqr.noise=[0.2]",
                                                 "name=x", "grid.noise=[0.1]",
                                                 "tasks={lqr: {steps: 3}}"]}
    assert report.instance_overrides(spec) == ["grid.lqr.noise=[0.2]", "grid.noise=[0.1]",
                                               "tasks={lqr: {steps: 3}}"]


def test_a_text_axis_of_one_method_leaves_the_other_methods_unlabelled():
    """An axis of text values (an inverse solver) that applies to one method: the methods
    it does not apply to keep an empty value (not the text "nan"), so their rows carry no
    axis label and serve every grid point of the gap closed."""
    from bench.storage.store import _uniform_axes

    table = pd.DataFrame({
        "method": ["oracle", "original", "learned", "learned"] * 2, "seed": [0] * 4 + [1] * 4,
        "learned.solver": [float("nan"), float("nan"), "scip", "bigm"] * 2,
        "reward": [10.0, 4.0, 7.0, 5.0, 12.0, 6.0, 9.0, 6.0], "status": "done"})
    table = _uniform_axes(table, ["learned.solver"])
    assert table["learned.solver"].isna().sum() == 4
    labels = [m + str(p) for m, p, _ in report._groups(table, ["learned.solver"])]
    assert labels == ["oracle{}", "original{}", "learned{'learned.solver': 'bigm'}",
                      "learned{'learned.solver': 'scip'}"]
    lines = report.compare.gap_closed_lines(
        table, {"oracle": "oracle", "original": "original", "learned": "learned"}, None,
        ["learned.solver"])
    text = "\n".join(lines)
    # scip: mean learned 8, original 5, oracle 11 -> 0.5; bigm: (5.5 - 5) / 6
    assert "At learned.solver=scip: **Gap closed** on reward" in text and "**0.500**" in text
    assert "At learned.solver=bigm" in text and "**0.0833**" in text


def test_a_null_grid_value_is_a_grid_point_of_its_own():
    """An axis of a task parameter that lists null (its default) beside a value: the
    default's rows are the point "null", with the oracle's share and the gap closed of that
    point, not rows without the axis that pool both points; a method axis's null applies to
    its method only."""
    spec = {"tasks": {"t": {}}, "methods": {"oracle": {}, "original": {}, "learned": {}},
            "grid": {"seed": [0, 1], "t.cost": [None, 1.0], "learned.k": [None, 3]}}
    nan = float("nan")
    table = pd.DataFrame({
        "task": "t", "status": "done", "seed": [0] * 6 + [1] * 6,
        "method": ["oracle", "original", "learned"] * 4,
        "t.cost": [nan, nan, nan, 1.0, 1.0, 1.0] * 2,
        "learned.k": [nan, nan, 3.0] * 4,
        "reward": [10.0, 4.0, 7.0, 20.0, 2.0, 14.0, 12.0, 6.0, 9.0, 22.0, 4.0, 16.0]})
    df = report.prepared(table, spec)
    assert list(df["t.cost"][:3]) == ["null"] * 3 and df["t.cost"][3] == "1.0"
    assert df["learned.k"].isna().sum() == 8 and set(df["learned.k"].dropna()) == {"3"}
    frame = report.metric_frame(df, "reward", ["t.cost"], None, oracle="oracle")
    share = dict(zip(frame["row"], frame["share"], strict=True))
    assert share["learned (t.cost=null)"] == pytest.approx(8 / 11)
    assert share["learned (t.cost=1.0)"] == pytest.approx(15 / 21)
    text = "\n".join(report.compare.gap_closed_lines(
        df, {"oracle": "oracle", "original": "original", "learned": "learned"}, None,
        ["t.cost"]))
    # null: (8 - 5) / (11 - 5) = 0.5; 1.0: (15 - 3) / (21 - 3) = 0.667 (pooled: 0.6)
    assert re.search(r"At t.cost=null: \*\*Gap closed\*\* on reward .* \*\*0\.500\*\*", text)
    assert re.search(r"At t.cost=1.0: \*\*Gap closed\*\* on reward .* \*\*0\.667\*\*", text)


def test_learning_curves_reach_the_report_with_a_t_band(tmp_path):
    """The training reward per episode of every method that trained (random-search keeps
    its curve), mean over seeds with a Student-t band; a method that does not train has no
    line."""
    import numpy as np

    from bench.reporting import curves
    from bench.storage.results import Results

    mean, low, high = curves.band([np.array([1.0, 2.0, 3.0, 4.0]),
                                   np.array([3.0, 4.0, 5.0, 6.0])], window=2)
    np.testing.assert_allclose(mean, [2.5, 3.5, 4.5])  # moving averages 1.5.. and 3.5..
    half = stats.t_interval([1.5, 3.5])[1] - 2.5
    np.testing.assert_allclose(high - mean, half)
    single = curves.band([np.array([1.0, 2.0])], window=1)
    assert np.isnan(single[1]).all()

    code, exp_dir = _run(tmp_path, lqr_exp(name="curves", grid={"seed": [0, 1]}))
    assert code == 0
    runs = Results(exp_dir).runs()
    trained = curves.training_curves(Results(exp_dir),
                                     runs.loc[runs["method"] == "random-search", "run_id"])
    assert len(trained) == 2 and all(c.size == 15 for c in trained)  # 15 iterations a seed
    assert curves.training_curves(Results(exp_dir),
                                  runs.loc[runs["method"] == "linear-bc", "run_id"]) == []
    # the curve comes through the harness's channel, checked like every stored file
    rid = runs.loc[runs["method"] == "random-search", "run_id"].iloc[0]
    episodes = Results(exp_dir).training_episodes(rid)
    assert list(episodes.columns) == ["reward"] and len(episodes) == 15
    np.testing.assert_array_equal(episodes["reward"].to_numpy(), trained[0])
    readme = report.render(exp_dir, tmp_path / "out").read_text()
    assert "![training reward per episode (learning curves)](lqr_learning_curves.png)" in readme
    assert (tmp_path / "out" / "lqr_learning_curves.png").stat().st_size > 1000
    key = Results(exp_dir).upstream_key(rid, "train")
    (exp_dir / "stages" / key / "training.parquet").write_bytes(b"damaged")
    with pytest.raises(CorruptArtifactError, match="checksum differs"):
        Results(exp_dir).training_episodes(rid)


def test_fit_warnings_that_differ_only_in_numbers_are_said_once_with_their_range():
    from bench.reporting.compare import grouped_notes

    notes = pd.Series(["Proposition 3.10: gap 1.2e-07 {x}", "Proposition 3.10: gap 9e-10 {x}",
                       "Proposition 3.10: gap 4e-08 {x}", "the fit stopped", "the fit stopped",
                       "alone at 5"])
    assert grouped_notes(notes) == [
        "Proposition 3.10: gap 9e-10 to 1.2e-07 {x} (3 fits)",  # the constant kept as written
        "alone at 5",
        "the fit stopped (2 fits)",
    ]
    assert grouped_notes(pd.Series([], dtype=object)) == []
