"""bench paper: the experiments of a list as one plan, each folder complete, and the index."""

import yaml

from bench import cli, paper, plan
from bench.results import Results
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
    try:
        paper.entries(bad)
    except ValueError as err:
        assert "entry 0 (T): claim must be one of better, flat or none" in str(err)
    else:
        raise AssertionError("accepted a bad claim")


def test_the_shipped_list_names_shipped_experiments_in_every_profile():
    for profile in ("smoke", "quick", "paper"):
        assert len(paper.experiments(profile)) == len({e.experiment for e in paper.entries()})
