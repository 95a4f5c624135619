"""A grid run in parts: ``bench report --from PART --from PART --out WHOLE`` renders the whole
from the parts' data alone, with the numbers the whole grid gives."""

import json

import numpy as np
import pandas as pd
import pytest
import yaml

from bench import cli
from bench.core import registry
from bench.reporting import report
from bench.reporting.collect import ReportDataError
from bench.reporting.merge import merge
from tests.conftest import lqr_exp

GRID = {"seed": [0, 1, 2], "demo_noise": [0.0, 0.5]}
REPORT = {"gap_closed": {"oracle": "mpc-oracle", "original": "random-search",
                         "learned": "linear-bc"}}


def _run(root, name, grid, results):
    path = root / f"{name}.yaml"
    path.write_text(yaml.safe_dump(lqr_exp(name=name, grid=grid, report=REPORT)))
    assert cli.main(["run", str(path), "--results", str(results), "--executor", "serial",
                     "--quiet"]) == 0
    out = root / f"{name}-report"
    report.render(results / f"{name}-smoke", out)
    return out


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """The whole grid, and the same grid in parts by seeds and by demo noise, each part in a
    results folder of its own (as on another machine: nothing copied from the whole)."""
    root = tmp_path_factory.mktemp("merge")
    whole = _run(root, "dr", GRID, root / "results")
    seeds = [_run(root, f"dr-s{i}", {**GRID, "seed": s}, root / f"r-s{i}")
             for i, s in enumerate(([0, 1], [2]))]
    noise = [_run(root, f"dr-n{i}", {**GRID, "demo_noise": [v]}, root / f"r-n{i}")
             for i, v in enumerate(GRID["demo_noise"])]
    return root, whole, seeds, noise


def _sorted(frame):
    return frame.sort_values(list(frame.columns[:2])).reset_index(drop=True)


@pytest.mark.parametrize("split", ["seeds", "noise"])
def test_the_whole_from_its_parts_has_the_whole_grid_s_numbers(runs, split):
    root, whole, seeds, noise = runs
    parts = seeds if split == "seeds" else noise
    out = root / f"whole-{split}"
    assert cli.main(["report", *sum((["--from", str(p)] for p in parts), []), "--out", str(out),
                     "--name", "dr"]) == 0
    a, b = pd.read_csv(whole / "runs.csv"), pd.read_csv(out / "runs.csv")
    assert len(a) == len(b) == 12 and set(a["run_id"]) == set(b["run_id"])
    both = a.merge(b, on="run_id", suffixes=("", "_merged"))
    assert (both["reward"] == both["reward_merged"]).all()  # to the last digit
    assert (both["key.evaluate"] == both["key.evaluate_merged"]).all()
    meta = json.loads((out / "report.json").read_text())
    assert meta["experiment"]["name"] == "dr"
    assert meta["experiment"]["grid"] == {"seed": [0, 1, 2], "demo_noise": [0.0, 0.5]}
    assert [p["folder"] for p in meta["parts"]] == [p.name for p in parts]
    # every table computed from the runs is the whole's, cell for cell
    for name in ("lqr-reward", "lqr-gap-closed", "lqr-comparisons"):
        pd.testing.assert_frame_equal(_sorted(pd.read_csv(out / "tables" / f"{name}.csv")),
                                      _sorted(pd.read_csv(whole / "tables" / f"{name}.csv")))
    # the learning curves pooled over the parts: the whole's band, to the data's 6 digits
    ca, cb = (pd.read_csv(d / "data" / "lqr-curves.csv") for d in (whole, out))
    ca, cb = (c.sort_values(["row", "episode"]).reset_index(drop=True) for c in (ca, cb))
    assert (ca[["row", "episode", "curves"]].to_numpy() == cb[["row", "episode", "curves"]]
            .to_numpy()).all()
    for column in ("mean", "low", "high"):
        np.testing.assert_allclose(cb[column], ca[column], rtol=1e-4, atol=1e-6)
    readme = (out / "README.md").read_text()
    assert "rendered from the data of 2 parts" in readme
    assert "lqr_learning_curves.png" in readme and (out / "lqr_learning_curves.png").is_file()
    pooled = meta["tasks"]["lqr"]["pooled_decision_times"]
    if split == "seeds":  # every row timed in both parts: steps summed, said so
        assert pooled and "not the quantiles of the pooled steps" in readme
        times = pd.read_csv(out / "data" / "lqr-decision-time.csv")
        assert (times["steps"] == pd.read_csv(whole / "data" / "lqr-decision-time.csv")
                .set_index("row").loc[times["row"], "steps"].to_numpy()).all()
    else:  # each row in one part: its times as that part measured them
        assert pooled == [] and "pooled steps" not in readme


def test_parts_that_are_not_one_grid_are_refused_naming_the_field(runs, tmp_path):
    root, whole, seeds, _ = runs
    with pytest.raises(ReportDataError, match="named dr-s0, dr-s1; give the whole's name"):
        merge(seeds, tmp_path / "w")
    other = tmp_path / "other"
    other.mkdir()
    for name in ("runs.csv", "report.json"):
        (other / name).write_bytes((seeds[1] / name).read_bytes())
    meta = json.loads((other / "report.json").read_text())
    meta["experiment"]["methods"] = {"mpc-oracle": {}}
    (other / "report.json").write_text(json.dumps(meta))
    with pytest.raises(ReportDataError, match="field `methods` differs"):
        merge([seeds[0], other], tmp_path / "w", name="dr")
    with pytest.raises(ReportDataError, match="two parts or more"):
        merge([seeds[0]], tmp_path / "w")
    with pytest.raises(ReportDataError, match="is one of the parts"):
        merge(seeds, seeds[0], name="dr")
    assert not (tmp_path / "w").exists()  # nothing written by a refused merge
    # on the command line: a clear error, and --out is required
    assert cli.main(["report", "--from", str(seeds[0]), "--from", str(seeds[1])]) == 2
    assert cli.main(["report", "--from", str(seeds[0]), "--name", "x"]) == 2


def test_a_frame_of_the_runs_alone_is_computed_again_on_the_whole(runs, tmp_path,
                                                                   monkeypatch):
    """Task.merged_report_data: a figure frame that is a function of the runs (one row per
    noise level here) replaces the parts' (one level each), in the data and the figure list."""
    root, whole, _, noise = runs
    seen = {}

    def per_level(cls, task_runs, experiment, described):
        seen["experiment"] = experiment["name"]
        return {"levels": task_runs.groupby("demo_noise", as_index=False)["reward"].mean()}

    monkeypatch.setattr(registry.get_task("lqr"), "merged_report_data",
                        classmethod(per_level))
    out = merge(noise, tmp_path / "whole", name="dr")
    frame = pd.read_csv(out / "data" / "lqr-figure-levels.csv")
    assert list(frame["demo_noise"]) == [0.0, 0.5] and seen["experiment"] == "dr"
    rewards = pd.read_csv(whole / "runs.csv").groupby("demo_noise")["reward"].mean()
    np.testing.assert_allclose(frame["reward"], rewards.to_numpy())
    meta = json.loads((out / "report.json").read_text())
    assert "levels" in meta["tasks"]["lqr"]["figures"]
    assert "levels" not in meta["tasks"]["lqr"]["figures_from"]


def test_a_task_that_cannot_compute_its_frame_on_the_whole_stops_the_merge(runs, tmp_path,
                                                                           monkeypatch):
    _, _, _, noise = runs

    def refuse(cls, task_runs, experiment, described):
        raise ValueError("city 'x' has no regions and fleet")

    monkeypatch.setattr(registry.get_task("lqr"), "merged_report_data", classmethod(refuse))
    with pytest.raises(ReportDataError, match="merge: task lqr: city 'x' has no regions"):
        merge(noise, tmp_path / "whole", name="dr")
    assert not (tmp_path / "whole").exists()  # nothing written
