"""bench paper: the experiments of a list as one plan, each folder complete, and the index."""

import re

import pandas as pd
import pytest
import yaml

from bench import cli, spec
from bench.engine import paper, plan
from bench.storage.results import Results
from tests.conftest import lqr_exp


def _write(tmp_path):
    a = lqr_exp(name="pa", methods={"mpc-oracle": {}, "linear-bc": {"n_demos": 1}})
    b = lqr_exp(name="pb", methods={"mpc-oracle": {}, "random-search": {}})
    for data in (a, b):
        (tmp_path / f"{data['name']}.yaml").write_text(yaml.safe_dump(data))
    entries = [
        {"title": "Table A", "experiment": str(tmp_path / "pa.yaml"),
         "claim": {"better": {"a": "mpc-oracle", "b": "linear-bc", "metric": "reward"}}},
        {"title": "Figure B", "experiment": str(tmp_path / "pb.yaml"),
         "claim": {"none": "what to read in it"}},
    ]
    listing = tmp_path / "list.yaml"
    listing.write_text(yaml.safe_dump(entries))
    return listing


def test_paper_runs_shared_stages_once_and_fills_every_folder(tmp_path, capsys):
    listing = _write(tmp_path)
    results, out = tmp_path / "results", tmp_path / "index"
    base = ["paper", "--profile", "smoke", "--list", str(listing), "--results", str(results)]
    assert cli.main([*base, "--dry-run"]) == 0
    assert "in all:" in capsys.readouterr().out
    exps = paper.experiments("smoke", listing)
    plans = [plan.build(e) for e in exps]
    distinct = len(paper.merged_plan(plans).stages)
    assert distinct < sum(len(p.stages) for p in plans)  # the oracle's cells are shared
    assert cli.main([*base, "--executor", "serial", "--quiet", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert f"{distinct} stages run" in printed
    for exp in exps:  # each folder is a complete experiment of its own
        runs = Results(results / exp.id).runs()
        assert (runs["status"] == "done").all() and set(runs["experiment"]) == {exp.name}
    index = (out / "README.md").read_text()
    assert index.index("## Table A") < index.index("## Figure B")
    assert "Claim: mpc-oracle ahead of linear-bc on reward" in index
    assert "**holds**" in index or "**not shown**" in index or "**does not hold**" in index
    assert "No claim to test: what to read in it." in index
    assert (out / "pa-smoke" / "README.md").exists()
    # resumable: a second call runs nothing
    assert cli.main([*base, "--executor", "serial", "--quiet", "--out", str(out)]) == 0
    assert "0 stages run" in capsys.readouterr().out


def test_a_bad_list_entry_is_refused_with_its_position(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump([{"title": "T", "experiment": "x", "claim": {"maybe": 1}}]))
    with pytest.raises(ValueError, match=re.escape(
            "entry 0 (T): claim must be one of better, flat or none")):
        paper.entries(bad)


def test_a_claim_by_an_axis_is_tested_at_each_value_as_well_as_pooled():
    """a is ahead of b by 10 at x = 1 on every seed and behind by 1 at x = 2: pooled it
    holds, at x = 2 it does not."""
    rows = [{"method": m, "seed": s, "x": x, "reward": 100.0 + s + d}
            for s in range(5) for x, lead in ((1.0, 10.0), (2.0, -1.0))
            for m, d in (("a", lead), ("b", 0.0))]
    claim = {"better": {"a": "a", "b": "b", "metric": "reward", "by": "x"}}
    line = paper.claim_line(pd.DataFrame(rows), claim, {})
    pooled, at_1, at_2 = line.split("; at ")[0], *line.split("; at ")[1:3]
    assert "pooled over x: **holds**; a ahead on 5/5" in pooled
    assert at_1.startswith("x = 1: **holds**; a ahead on 5/5")
    assert at_2.startswith("x = 2: **does not hold**; a ahead on 0/5")
    no_axis = paper.claim_line(pd.DataFrame(rows).drop(columns="x"), claim, {})
    assert "no column x to split it by" in no_axis


def test_a_claims_by_that_is_not_a_name_is_refused(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump([{"title": "T", "experiment": "x", "claim": {
        "better": {"a": "a", "b": "b", "metric": "reward", "by": ["x"]}}}]))
    with pytest.raises(ValueError, match=re.escape(
            "entry 0 (T): claim's by must be the name of a grid axis")):
        paper.entries(bad)


def test_the_shipped_list_names_shipped_experiments_in_every_profile():
    names = {e.experiment for e in paper.entries()}
    for profile in ("smoke", "quick", "paper"):
        for name in names:
            path, named = spec.resolve(f"{profile}/{name}")
            assert path.is_file() and named == profile, (profile, name)
    for entry in paper.entries():  # a claim split by an axis names one of the grid's
        by = next(iter(entry.claim.values())).get("by") if "better" in entry.claim else None
        if by is not None:
            assert by in spec.load(f"quick/{entry.experiment}").grid, (entry.title, by)
    shipped = {p.stem for p in spec.PACKAGED_EXPERIMENTS.glob("*.yaml")}
    assert shipped and shipped <= names, \
        f"experiments the index leaves out: {sorted(shipped - names)}"


def test_the_index_is_assembled_from_the_reports_data_alone(tmp_path, capsys):
    """One report with data (its claim, table and paper numbers), one without (``no data``),
    one never run (in the missing parts with its stages); a changed key marks it stale."""
    import shutil

    import pandas as pd

    from bench.reporting import report

    listing = _write(tmp_path)
    entries = yaml.safe_load(listing.read_text())
    c = lqr_exp(name="pc", methods={"mpc-oracle": {}})
    (tmp_path / "pc.yaml").write_text(yaml.safe_dump(c))
    entries.append({"title": "Figure C", "experiment": str(tmp_path / "pc.yaml"),
                    "claim": {"none": "never run"}})
    listing.write_text(yaml.safe_dump(entries))
    results = tmp_path / "results"
    assert cli.main(["run", str(tmp_path / "pa.yaml"), "--results", str(results),
                     "--executor", "serial", "--quiet"]) == 0
    reports = tmp_path / "reports"
    report.render(results / "pa-smoke", reports / "pa-smoke")
    (reports / "pb-smoke").mkdir()
    (reports / "pb-smoke" / "README.md").write_text("# pb, rendered before reports had data\n")
    shutil.rmtree(results)  # the index reads the reports, not the store
    out = tmp_path / "index"
    base = ["paper", "--profile", "smoke", "--list", str(listing), "--index",
            "--reports", str(reports), "--out", str(out), "--results", str(results)]
    assert cli.main(base) == 0
    index = (out / "README.md").read_text()
    assert index.index("## Table A") < index.index("## Figure B") < index.index("## Figure C")
    assert "Claim: mpc-oracle ahead of linear-bc on reward" in index
    assert "| Table A | [`pa-smoke`](../reports/pa-smoke/README.md) | data |" in index
    assert "| Figure B | [`pb-smoke`](../reports/pb-smoke/README.md) | no data |" in index
    assert "| Figure C | `pc-smoke` | not run |" in index
    runs = pd.read_csv(reports / "pa-smoke" / "runs.csv")
    oracle = runs[runs["method"] == "mpc-oracle"]["reward"]
    assert f"| mpc-oracle | {report.fmt(oracle.mean())} ± {report.fmt(oracle.std())} (2) |" \
        in index
    assert "current." in index and "stale" not in index.split("## Table A")[1].split("##")[0]
    missing = index.split("## Parts with no data yet")[1]
    assert "| `pb-smoke` | no data |" in missing and "| `pc-smoke` | not run |" in missing
    # the stage times of a results folder are kept beside the index: the same estimate
    # without that folder
    timed = tmp_path / "timed"
    assert cli.main(["run", str(tmp_path / "pc.yaml"), "--results", str(timed),
                     "--executor", "serial", "--quiet"]) == 0
    assert cli.main([*base[:-1], str(timed)]) == 0
    with_times = (out / "README.md").read_text().split("## Parts with no data yet")[1]
    assert (out / "stage-times.csv.gz").is_file()
    assert cli.main(base) == 0  # base names the results folder that is gone
    assert (out / "README.md").read_text().split("## Parts with no data yet")[1] == with_times
    # another folder's times add to the kept ones, never replace them
    kept = pd.read_csv(out / "stage-times.csv.gz", dtype=str, keep_default_na=False)
    other = tmp_path / "other"
    assert cli.main(["run", str(tmp_path / "pa.yaml"), "--results", str(other),
                     "--executor", "serial", "--quiet"]) == 0
    assert cli.main([*base[:-1], str(other)]) == 0
    merged = pd.read_csv(out / "stage-times.csv.gz", dtype=str, keep_default_na=False)
    assert len(merged) > len(kept)
    assert len(kept.merge(merged)) == len(kept)  # every kept row is still there
    assert set(merged["method"]) >= {"mpc-oracle", "linear-bc"}
    # a cell whose key the code checked out no longer gives would rerun: stale
    runs.loc[0, "key.evaluate"] = "evaluate-0000000000000000dead"
    runs.to_csv(reports / "pa-smoke" / "runs.csv", index=False)
    assert cli.main(base) == 0
    assert f"**stale** (1 of {len(runs)} cells)" in (out / "README.md").read_text()
