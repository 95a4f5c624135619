"""SIGKILL in the middle of a grid, then rerun: every cell done exactly once, no torn files."""

import json
import os
import signal
import subprocess
import sys
import time

import pandas as pd
import pytest
import yaml

from tests.conftest import ROOT, TOY, toy_exp

CELLS = 8


@pytest.mark.slow
@pytest.mark.parametrize("executor", ["ray", "serial"])
def test_sigkill_then_resume_runs_every_cell_exactly_once(tmp_path, executor):
    count_file = tmp_path / "fits.log"
    data = toy_exp("counting", seeds=list(range(CELLS)), sleep_s=0.6, log_file=str(count_file))
    exp_file = tmp_path / "kill.yaml"
    exp_file.write_text(yaml.safe_dump(data))
    results = tmp_path / "results"
    exp_dir = results / "toy-counting-smoke"
    cmd = [sys.executable, "-m", "bench.cli", "run", str(exp_file), "--results", str(results),
           "--executor", executor, "--workers", "2", "--quiet"]
    env = {**os.environ, "PYTHONPATH": str(ROOT), "BENCH_PLUGINS": TOY}

    proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:  # wait until some, not all, cells are finished
        done = list((exp_dir / "runs").glob("*/meta.json")) if (exp_dir / "runs").exists() else []
        if len(done) >= 2:
            break
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL

    before = {p.parent.name: json.loads(p.read_text())["started_at"]
              for p in (exp_dir / "runs").glob("*/meta.json")}
    assert 2 <= len(before) < CELLS, "the kill must land in the middle of the grid"

    rerun = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert rerun.returncode == 0, rerun.stderr

    table = pd.read_parquet(exp_dir / "runs.parquet")
    assert len(table) == CELLS and table["run_id"].is_unique
    assert (table["status"] == "done").all()
    assert sorted(table["seed"]) == list(range(CELLS))
    after = {p.parent.name: json.loads(p.read_text())["started_at"]
             for p in (exp_dir / "runs").glob("*/meta.json")}
    assert len(after) == CELLS
    for run_id, started in before.items():  # finished cells were not run again
        assert after[run_id] == started
    # each fit ran at most twice (once if it finished before the kill) and every fit that
    # finished before the kill was not repeated
    fits = [int(x) for x in count_file.read_text().split()]
    finished_fits = len(list((exp_dir / "stages").glob("fit-*/meta.json")))
    assert finished_fits == CELLS
    assert len(fits) <= CELLS + 2  # at most the two in flight at the kill were redone
    # nothing half-written: no temporaries, every file parses
    leftovers = [p for p in exp_dir.rglob("*") if ".tmp" in p.name]
    assert not leftovers, leftovers
    for path in exp_dir.rglob("*.json"):
        json.loads(path.read_text())
    for path in exp_dir.rglob("*.parquet"):
        pd.read_parquet(path)


@pytest.mark.slow
def test_sigkill_of_the_driver_leaves_no_ray_process_behind(tmp_path):
    """Ray's agents outlive a SIGKILLed driver by about a minute on their own; the reaper
    kills every process the embedded Ray started within seconds."""
    import psutil

    data = toy_exp("counting", seeds=list(range(CELLS)), sleep_s=0.6,
                   log_file=str(tmp_path / "fits.log"))
    exp_file = tmp_path / "kill.yaml"
    exp_file.write_text(yaml.safe_dump(data))
    exp_dir = tmp_path / "results" / "toy-counting-smoke"
    cmd = [sys.executable, "-m", "bench.cli", "run", str(exp_file), "--results",
           str(tmp_path / "results"), "--workers", "2", "--quiet"]
    env = {**os.environ, "PYTHONPATH": str(ROOT), "BENCH_PLUGINS": TOY}
    proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while not list(exp_dir.glob("runs/*/meta.json")):
        assert proc.poll() is None and time.monotonic() < deadline
        time.sleep(0.05)
    driver = psutil.Process(proc.pid)
    left = [p for p in driver.children(recursive=True)
            if "bench.engine.reaper" not in " ".join(p.cmdline())]
    assert any("ray" in " ".join(p.cmdline()).lower() or p.name().startswith("ray")
               for p in left), "the embedded Ray runs under the driver"
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    gone, alive = psutil.wait_procs(left, timeout=15)
    assert not alive, [(p.pid, p.name()) for p in alive]


def test_the_reaper_kills_what_its_last_look_missed(tmp_path):
    """A process started under the driver's tree after the reaper's last look (as Ray's
    agents start late under the raylet) is killed with the rest once the driver dies."""
    import threading

    import psutil

    from bench.engine.reaper import reap

    go, child_pid = tmp_path / "go", tmp_path / "grandchild.pid"
    middle = (f"import pathlib, subprocess, time\n"
              f"while not pathlib.Path({str(go)!r}).exists(): time.sleep(0.02)\n"
              f"p = subprocess.Popen(['sleep', '120'])\n"
              f"pathlib.Path({str(child_pid)!r}).write_text(str(p.pid))\n"
              f"time.sleep(120)\n")
    driver = subprocess.Popen([sys.executable, "-c",
                               f"import subprocess, sys, time\n"
                               f"subprocess.Popen([sys.executable, '-c', {middle!r}])\n"
                               f"time.sleep(120)\n"])
    deadline = time.monotonic() + 30
    while not psutil.Process(driver.pid).children():
        assert time.monotonic() < deadline
        time.sleep(0.02)
    (mid,) = psutil.Process(driver.pid).children()
    killed: list[int] = []
    reaper = threading.Thread(target=lambda: killed.append(reap(driver.pid, interval=5.0)))
    reaper.start()  # its first look sees the driver and the middle process only
    time.sleep(0.2)
    go.write_text("")
    while not child_pid.exists():
        assert time.monotonic() < deadline
        time.sleep(0.02)
    grandchild = psutil.Process(int(child_pid.read_text()))
    driver.kill()
    driver.wait()
    reaper.join(timeout=30)
    gone, alive = psutil.wait_procs([mid, grandchild], timeout=10)
    assert not alive, alive
    assert killed == [2]
