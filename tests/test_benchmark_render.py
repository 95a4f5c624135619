"""make benchmark's table: each figure beside the committed baseline's as a ratio."""

import json

from tests.bench import render


def _run(medians: dict[str, float]) -> dict:
    return {"machine_info": {"node": "n", "cpu": {"brand_raw": "CPU X", "count": 2},
                             "python_version": "3.11"},
            "commit_info": {"id": "abcdef1234567"}, "datetime": "2026-12-21",
            "benchmarks": [{"name": name, "stats": {"median": m, "min": m * 0.9, "rounds": 3},
                            "extra_info": {}} for name, m in medians.items()]}


def test_a_run_is_kept_as_a_baseline_and_later_runs_show_their_ratio(tmp_path, capsys):
    kept = render.baseline_of(_run({"test_a": 2.0, "test_b": 1.0}))
    assert kept["machine"] == {"cpu": "CPU X", "cores": 2, "python": "3.11"}
    assert kept["benchmarks"]["test_a"] == {"median_s": 2.0, "min_s": 1.8}
    baseline = tmp_path / "baseline.json"
    baseline.write_text(json.dumps(kept))
    latest = tmp_path / "latest.json"
    latest.write_text(json.dumps(_run({"test_a": 1.5, "test_c": 4.0})))
    render.main(str(latest), str(tmp_path / "out"), baseline)
    printed = capsys.readouterr().out
    assert "x0.75 of the baseline" in printed  # test_a: 1.5 against 2.0
    assert "test_c" in printed and "(no baseline)" in printed
    readme = (tmp_path / "out" / "README.md").read_text()
    assert "- baseline: `baseline.json`, commit abcdef1234, CPU X (2 cores)" in readme
    assert "| test_a | 1.5 | 1.35 | 3 | 2 | 0.75 |" in readme
