"""The command line's own time (pytest-benchmark; ``make benchmark``): ``bench --help``,
``bench list`` and a resume of the AV smoke grid with every stage in its store, each a fresh
process as a user starts it."""

import os
import subprocess
import sys

import pytest

BENCH = [sys.executable, "-c", "import sys; from bench.cli import main; sys.exit(main())"]


def _run(*args: str, cwd=None) -> None:
    done = subprocess.run([*BENCH, *args], capture_output=True, text=True, timeout=600,
                          cwd=cwd, env={**os.environ})
    assert done.returncode == 0, done.stdout + done.stderr


def test_cli_help(benchmark):
    benchmark.pedantic(_run, args=("--help",), rounds=5, iterations=1)


def test_cli_list(benchmark):
    benchmark.pedantic(_run, args=("list",), rounds=3, iterations=1)


@pytest.fixture(scope="module")
def smoke_store(tmp_path_factory):
    results = tmp_path_factory.mktemp("cli") / "results"
    _run("run", "smoke/av-main", "--results", str(results), "--quiet")
    return results


def test_cli_noop_resume(benchmark, smoke_store):
    benchmark.pedantic(_run, args=("run", "smoke/av-main", "--results", str(smoke_store),
                                   "--quiet"), rounds=3, iterations=1)
