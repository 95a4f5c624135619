"""Reports: our numbers beside the paper's, differences, CIs, figures, failures listed."""

import re

import numpy as np
import pandas as pd
import yaml

from bench import cli, report, stats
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


def test_report_puts_paper_numbers_and_differences_beside_ours(tmp_path):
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
                and "± 1.000" in ln)
    assert f"{report.fmt(s.mean)} ± {report.fmt(s.std)} | 3 |" in line
    assert f"[{report.fmt(s.ci_low)}, {report.fmt(s.ci_high)}]" in line
    diff = float(re.search(r"\| ([+-][\d.,e+-]+) \(", line).group(1).replace(",", ""))
    assert diff == np.float64(float(f"{s.mean + 10.0:.4g}"))
    assert "| linear-bc (demo_noise=0.0) |" in readme and "-12.50 |" in readme
    assert "**Gap closed** on reward" in readme
    means = runs.groupby("method")["reward"].mean()
    gap = stats.gap_closed(means["linear-bc"], means["random-search"], means["mpc-oracle"])
    assert f"**{report.fmt(gap, 3)}**" in readme
    assert "### Decision time per step" in readme
    oracle_row = next(ln for ln in readme.splitlines()
                      if ln.startswith("| mpc-oracle |") and ln.count("|") == 6)
    assert "| 60 |" in oracle_row  # every step pooled: 3 seeds x 2 episodes x 10 steps
    saved = yaml.safe_load((exp_dir / "experiment.yaml").read_text())
    assert saved["reference"]["file"] == str((tmp_path / "ref.yaml").resolve())
    assert (out / "lqr_reward_vs_demo_noise.png").stat().st_size > 1000
    assert (out / "lqr_reward_by_method.png").exists()
    assert "profile **smoke**" in readme and "executor: serial" in readme


def test_report_lists_failed_cells(tmp_path):
    data = toy_exp("flaky", seeds=[0, 1], fail_seeds=[1])
    code, exp_dir = _run(tmp_path, data)
    assert code == cli.EXIT_FAILED
    readme = report.render(exp_dir, tmp_path / "rep").read_text()
    assert "## Cells not done" in readme
    assert "planned failure for seed 1" in readme
