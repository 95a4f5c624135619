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


def test_a_full_disk_is_one_line_with_its_own_exit_code_and_the_resume_is_whole(
        store, tmp_path, capsys, monkeypatch):
    import errno

    import pandas as pd

    from bench.storage.store import Store

    original, calls = Store.write_run, []

    def full_after_two(self, *args, **kwargs):
        calls.append(1)
        if len(calls) > 2:
            raise OSError(errno.ENOSPC, "No space left on device", str(self.dir / "x.tmp"))
        return original(self, *args, **kwargs)

    monkeypatch.setattr(Store, "write_run", full_after_two)
    code, exp_dir = _run(tmp_path, lqr_exp(name="three"))
    assert code == cli.EXIT_DISK_FULL == 4
    err = capsys.readouterr().err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert f"{tmp_path / 'results'}: no space left on its device (" in err and "MB free" in err
    assert not Store(exp_dir.parent, exp_dir.name).is_locked()
    monkeypatch.setattr(Store, "write_run", original)
    code, _ = _run(tmp_path, lqr_exp(name="three"))
    assert code == 0
    _, whole = store
    mine = pd.read_parquet(exp_dir / "runs.parquet").set_index("run_id")["reward"]
    theirs = pd.read_parquet(whole / "runs.parquet").set_index("run_id")["reward"]
    assert mine.sort_index().equals(theirs.sort_index())  # bit for bit, the same keys


def test_an_experiment_name_past_the_limit_is_refused_with_it(tmp_path, capsys):
    code, _ = _run(tmp_path, lqr_exp(name="a" * 300), "--dry-run")
    assert code == cli.EXIT_BAD_INPUT
    assert "name: 300 characters, at most 100" in capsys.readouterr().err


@pytest.mark.parametrize("items", [["name=aaa", "name=bbb"],
                                   ["tasks.lqr.steps=10", "tasks.lqr.steps=20"],
                                   ["tasks.lqr={steps: 10}", "tasks.lqr.steps=20"]])
def test_a_field_set_twice_is_refused_naming_both(tmp_path, capsys, items):
    sets = [arg for item in items for arg in ("--set", item)]
    code, _ = _run(tmp_path, lqr_exp(), "--dry-run", *sets)
    assert code == cli.EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert f"{items[0]!r} and {items[1]!r} set the same field" in err


def test_setting_the_overrides_themselves_is_refused(tmp_path, capsys):
    code, _ = _run(tmp_path, lqr_exp(), "--dry-run", "--set", "overrides=5")
    assert code == cli.EXIT_BAD_INPUT
    assert "the overrides are the --set items themselves" in capsys.readouterr().err


def test_an_alias_bomb_and_a_recursive_alias_are_refused_before_they_expand(tmp_path, capsys):
    levels = ["a: &a [x, x, x, x, x, x, x, x, x, x]"]
    for i, name in enumerate("bcdefghi"):
        prev = "abcdefghi"[i]
        levels.append(f"{name}: &{name} [" + ", ".join([f"*{prev}"] * 10) + "]")
    bomb = "\n".join(["name: bomb", "profile: smoke", "junk:", *(f"  {lv}" for lv in levels),
                      "tasks: {lqr: {n: 2, m: 1, steps: 4}}",
                      "methods: {linear-bc: {n_demos: *i}}", "grid: {seed: [0]}"])
    path = tmp_path / "bomb.yaml"
    path.write_text(bomb)
    assert len(bomb) < 1000
    assert cli.main(["run", str(path), "--dry-run"]) == cli.EXIT_BAD_INPUT
    assert "expands to more than 100,000 values" in capsys.readouterr().err
    path.write_text("name: loop\nprofile: smoke\ntasks: &t {lqr: [*t]}\n")
    assert cli.main(["run", str(path), "--dry-run"]) == cli.EXIT_BAD_INPUT
    assert "a value that contains itself" in capsys.readouterr().err


def test_a_merge_key_is_yaml_s_own_and_a_key_beside_it_overrides(tmp_path):
    from bench import spec

    text = ("name: merged\nprofile: smoke\n"
            "tasks:\n  lqr: &base {n: 3, m: 1, steps: 10}\n"
            "methods:\n  mpc-oracle: {}\n"
            "grid: {seed: [0]}\n"
            "settings:\n  <<: {eval_episodes: 3, demo_episodes: 2}\n  eval_episodes: 1\n")
    path = tmp_path / "merged.yaml"
    path.write_text(text)
    exp = spec.load(path)
    assert exp.settings["eval_episodes"] == 1 and exp.settings["demo_episodes"] == 2
    path.write_text(text.replace("  lqr: &base {n: 3, m: 1, steps: 10}",
                                 "  lqr: {n: 3, m: 1, steps: 10, steps: 12}"))
    with pytest.raises(spec.SpecError, match="duplicate key 'steps'"):
        spec.load(path)  # the keys a mapping writes itself stay unique


def test_an_unknown_bench_plugins_module_is_refused_like_an_unknown_plugin(tmp_path, capsys,
                                                                           monkeypatch):
    monkeypatch.setenv("BENCH_PLUGINS", "no_such.mod")
    code, _ = _run(tmp_path, lqr_exp(), "--dry-run")
    assert code == cli.EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "BENCH_PLUGINS: cannot import 'no_such.mod'" in err and "No module named" in err


def test_status_of_a_read_only_store_asks_for_no_write_access(store, tmp_path, capsys,
                                                              monkeypatch):
    import builtins
    import os

    exp_dir = _copy(store, tmp_path)
    (exp_dir / ".lock").touch()
    real_open, real_os_open = builtins.open, os.open

    def no_write_open(file, mode="r", *args, **kwargs):
        if str(file).endswith(".lock") and any(c in mode for c in "aw+x"):
            raise PermissionError(13, "Permission denied", str(file))
        return real_open(file, mode, *args, **kwargs)

    def no_write_os_open(path, flags, *args, **kwargs):
        if str(path).endswith(".lock") and flags & (os.O_WRONLY | os.O_RDWR | os.O_CREAT):
            raise PermissionError(13, "Permission denied", str(path))
        return real_os_open(path, flags, *args, **kwargs)

    monkeypatch.setattr(builtins, "open", no_write_open)
    monkeypatch.setattr(os, "open", no_write_os_open)
    assert cli.main(["status", str(exp_dir)]) == 0
    out = capsys.readouterr().out
    assert "6 cells" in out and "no writer running" in out


def test_more_workers_than_cores_are_capped_and_said(monkeypatch, capsys):
    import os

    from bench.engine import execute

    monkeypatch.setattr(os, "cpu_count", lambda: 2)
    assert execute.local_workers(100_000) == (
        2, "--workers 100000: this machine has 2 cores; running 2 workers")
    assert execute.local_workers(1) == (1, None) and execute.local_workers(None) == (2, None)
    seen = {}

    class FakeRay:
        @staticmethod
        def init(**kwargs):
            seen.update(kwargs)

    monkeypatch.setitem(__import__("sys").modules, "ray", FakeRay)
    execute.init_ray(workers=100_000)
    assert seen["num_cpus"] == 2  # never 100000 Ray workers on 2 cores


def test_a_cluster_address_where_nothing_listens_stops_at_once_and_frees_the_lock(
        tmp_path, capsys):
    import socket

    from bench.engine import execute
    from bench.storage.store import Store

    with socket.socket() as probe:  # a port nothing listens on
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    with pytest.raises(execute.ClusterUnreachableError, match="nothing accepts a connection"):
        execute.check_address(f"127.0.0.1:{port}", timeout=2)
    code, exp_dir = _run_ray(tmp_path, "--address", f"127.0.0.1:{port}")
    assert code == cli.EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert f"--address 127.0.0.1:{port}: nothing accepts a connection" in err
    assert not Store(exp_dir.parent, exp_dir.name).is_locked()
    with pytest.raises(execute.ClusterUnreachableError, match="expected HOST:PORT"):
        execute.check_address("headnode")


def _run_ray(tmp_path, *extra):
    path = tmp_path / "exp.yaml"
    data = lqr_exp(name="addr")
    path.write_text(yaml.safe_dump(data))
    results = tmp_path / "results"
    code = cli.main(["run", str(path), "--results", str(results), "--quiet", *extra])
    return code, results / "addr-smoke"
