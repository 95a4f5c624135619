"""The results reader: the one API through which the report and the task figures read."""

import pickle
import re

import pytest

from bench import cli
from bench.storage.results import Results
from bench.storage.store import CorruptArtifactError, read_runs
from tests.conftest import ROOT, lqr_exp


def test_results_reads_runs_episodes_artifacts_and_the_task(tmp_path, write_exp):
    path = write_exp(lqr_exp(grid={"seed": [0]}))
    assert cli.main(["run", str(path), "--results", str(tmp_path), "--executor", "serial",
                     "--quiet"]) == 0
    results = Results(tmp_path / "t-smoke")
    runs = results.runs()
    assert runs.equals(read_runs(tmp_path / "t-smoke"))
    assert results.experiment()["name"] == "t"
    bc = runs.loc[runs["method"] == "linear-bc", "run_id"].iloc[0]
    assert results.run_spec(bc)["method"] == "linear-bc"
    assert results.run_meta(bc)["status"] == "done"
    assert results.step_times([bc]).size == 20  # 2 episodes x 10 steps, each act() timed
    fitted = results.upstream_artifact(bc, "fit")
    stage = results.run_meta(bc)["upstream"]["fit"]["key"]
    with open(tmp_path / "t-smoke" / "stages" / stage / "artifact.pkl", "rb") as fh:
        assert pickle.dumps(fitted) == pickle.dumps(pickle.load(fh))
    oracle = runs.loc[runs["method"] == "mpc-oracle", "run_id"].iloc[0]
    assert results.upstream_artifact(oracle, "fit") is None  # the oracle has no fit stage
    task = results.task(bc)
    assert task.name == "lqr" and task.params["n"] == 3
    assert results.run_meta("no-such-run") is None and results.episode("no-such-run") is None
    # a damaged artifact is refused, never used
    artifact = tmp_path / "t-smoke" / "stages" / stage / "artifact.pkl"
    artifact.write_bytes(artifact.read_bytes() + b"x")
    with pytest.raises(CorruptArtifactError, match="checksum"):
        results.upstream_artifact(bc, "fit")


def test_the_report_and_the_figures_open_no_store_file_themselves():
    """Only bench/storage/store.py and bench/storage/results.py know the folder layout."""
    sources = [ROOT / "bench" / "reporting" / "report.py",
               ROOT / "bench" / "reporting" / "compare.py",
               *sorted((ROOT / "tasks").glob("**/figures.py"))]
    layout = re.compile(r'"(runs|stages|artifacts)"|artifact\.pkl|meta\.json|spec\.json|'
                        r'episode_\{|step_times\.npy|experiment\.yaml"\)')
    for path in sources:
        hits = [line.strip() for line in path.read_text().splitlines() if layout.search(line)]
        assert not hits, f"{path.relative_to(ROOT)} reads the store's layout: {hits}"
