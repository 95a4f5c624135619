"""``bench prune``: a finished grid's stage artifacts go, its runs and report stay, and a
later run recomputes a pruned stage only when a stage still to run needs it."""

import json

import pandas as pd
import pytest

from bench import cli, spec
from bench.engine import plan as planner
from bench.storage.results import Results
from bench.storage.store import PrunedArtifactError, Store
from tests.conftest import lqr_exp

TIMING = ("step_time_median_s", "step_time_p95_s", "wall_time_s")


def _run(path, results, *extra):
    return cli.main(["run", str(path), "--results", str(results), "--executor", "serial",
                     "--quiet", *extra])


def _table(results, path):
    plan = planner.build(spec.load(path))
    table = Store(results, plan.experiment.id).runs_table(plan)
    return table.drop(columns=[c for c in TIMING if c in table]), plan


def test_a_pruned_grid_keeps_its_runs_and_reruns_nothing(tmp_path, write_exp, capsys):
    path, results = write_exp(lqr_exp()), tmp_path / "results"
    assert _run(path, results) == 0
    before, plan = _table(results, path)
    store = Store(results, plan.experiment.id)
    capsys.readouterr()
    assert cli.main(["prune", str(store.dir), "--kind", "demos", "--kind", "fit",
                     "--kind", "train", "--dry-run"]) == 0
    assert "would prune 6 stages" in capsys.readouterr().out
    assert len(list(store.dir.glob("stages/*/artifact.pkl"))) == 6  # a dry run removes none
    assert cli.main(["prune", str(store.dir), "--kind", "demos", "--kind", "fit",
                     "--kind", "train"]) == 0
    assert "pruned 6 stages" in capsys.readouterr().out
    assert not list(store.dir.glob("stages/*/artifact.pkl"))
    assert len(list(store.dir.glob("stages/*/meta.json"))) == 6
    assert cli.main(["status", str(store.dir)]) == 0
    assert "damaged" not in capsys.readouterr().out  # a pruned entry is not damage
    assert _run(path, results) == 0
    out = capsys.readouterr().out
    assert "0 stages run" in out and "12 from the store" in out
    after, _ = _table(results, path)
    pd.testing.assert_frame_equal(before, after)
    assert cli.main(["prune", str(store.dir)]) == 0  # again: nothing left to prune
    assert "pruned 0 stages" in capsys.readouterr().out


def test_a_stage_still_to_run_recomputes_the_pruned_inputs_it_needs_with_the_same_bytes(
        tmp_path, write_exp, capsys):
    """A widened grid needs the pruned demos again: they run again (the same key, so the same
    bytes as before the prune), and the finished cells keep their numbers."""
    path, results = write_exp(lqr_exp(grid={"seed": [0, 1]})), tmp_path / "results"
    assert _run(path, results) == 0
    before, plan = _table(results, path)
    store = Store(results, plan.experiment.id)
    demos = [s for s in plan.stages.values() if s.kind == "demos"]
    sums = {s.key: json.loads((store.stage_dir(s) / "meta.json").read_text())["files"]
            ["artifact.pkl"] for s in demos}
    assert cli.main(["prune", str(store.dir)]) == 0  # demos and train; the fits stay
    assert all(not (store.stage_dir(s) / "artifact.pkl").exists() for s in demos)
    wider = write_exp(lqr_exp(methods={"mpc-oracle": {}, "linear-bc": {"n_demos": 1},
                                       "random-search": {}},
                              grid={"seed": [0, 1], "linear-bc.demo_noise": [0.0, 0.5]}),
                      "wider.yaml")
    capsys.readouterr()
    assert _run(wider, results, "--force", "--no-reuse") == 0
    # the two pruned demos and the two new cells' fits and evaluations
    assert "6 stages run" in capsys.readouterr().out
    for s in demos:
        meta = json.loads((store.stage_dir(s) / "meta.json").read_text())
        assert "pruned" not in meta and meta["files"]["artifact.pkl"] == sums[s.key]
    after, _ = _table(results, wider)
    old = after[after["linear-bc.demo_noise"].isin([0.0]) | after["method"].ne("linear-bc")]
    merged = before.merge(old, on=["method", "seed"], suffixes=("", "_after"))
    assert len(merged) == len(before)
    assert (merged["reward"] == merged["reward_after"]).all()


def test_a_pruned_artifact_is_refused_by_name_and_outputs_see_none(tmp_path, write_exp,
                                                                     capsys):
    path, results = write_exp(lqr_exp()), tmp_path / "results"
    assert _run(path, results) == 0
    _, plan = _table(results, path)
    store = Store(results, plan.experiment.id)
    train = next(s for s in plan.stages.values() if s.kind == "train")
    freed = store.prune(train)
    assert freed > 0 and store.is_done(train)
    with pytest.raises(PrunedArtifactError, match=rf"{train.key}.*pruned.*{freed} bytes"):
        store.load_artifact(train)
    with pytest.raises(ValueError, match="never pruned"):
        store.prune(plan.stages[plan.cell_keys[0]])
    run_id = Results(store.dir).runs().query("method == 'random-search'")["run_id"].iloc[0]
    assert Results(store.dir).outputs(run_id) == {}
    capsys.readouterr()
    assert cli.main(["export", run_id, "--results", str(store.dir.parent),
                     "--out", str(tmp_path / "p.zip")]) == cli.EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "was pruned" in err and f"delete {store.stage_dir(train)}" in err
    assert not (tmp_path / "p.zip").exists()


def test_a_sibling_is_copied_intact_in_preference_to_a_pruned_copy(tmp_path, write_exp,
                                                                   capsys):
    results = tmp_path / "results"
    a = write_exp(lqr_exp(name="a"), "a.yaml")
    b = write_exp(lqr_exp(name="b"), "b.yaml")
    assert _run(a, results) == 0 and _run(b, results, "--no-reuse") == 0
    assert cli.main(["prune", str(results / "a-smoke")]) == 0
    # c needs the demos of seed 0 for a new cell: b's intact copy serves it, nothing reruns
    c = write_exp(lqr_exp(name="c", methods={"linear-bc": {"n_demos": 1, "ridge": 0.5}}),
                  "c.yaml")
    capsys.readouterr()
    assert _run(c, results) == 0
    out = capsys.readouterr().out
    assert "stages copied from b-smoke" in out and "a-smoke" not in out
    assert "4 stages run" in out  # the new fits and evaluations only
