"""Shared fixtures: experiment files in a temporary folder, a session-wide local Ray."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

import bench  # noqa: F401 - first: pins the CPU kernels before a test module loads numpy

ROOT = Path(__file__).resolve().parent.parent
TOY = "tests.plugins.toy"


@pytest.fixture
def write_exp(tmp_path):
    """Write an experiment mapping (or raw text) to a YAML file; returns its path."""

    def write(data, name: str = "exp.yaml") -> Path:
        path = tmp_path / name
        path.write_text(data if isinstance(data, str) else yaml.safe_dump(data, sort_keys=False))
        return path

    return write


def lqr_exp(**overrides):
    """A small valid experiment on the LQR task."""
    data = {
        "name": "t",
        "profile": "smoke",
        "tasks": {"lqr": {"n": 3, "m": 1, "steps": 10}},
        "methods": {"mpc-oracle": {}, "linear-bc": {"n_demos": 1}, "random-search": {}},
        "grid": {"seed": [0, 1]},
        "settings": {"eval_episodes": 2, "demo_episodes": 1},
    }
    data.update(overrides)
    return data


def toy_exp(method: str, seeds=(0, 1, 2), **params):
    """An experiment running one toy method on a tiny LQR task."""
    return {
        "name": f"toy-{method}",
        "profile": "smoke",
        "plugins": [TOY],
        "tasks": {"lqr": {"n": 2, "m": 1, "steps": 5}},
        "methods": {f"toy-{method}": params},
        "grid": {"seed": list(seeds)},
        "settings": {"eval_episodes": 1},
    }


def run_cli(*args: str, cwd: Path = ROOT, timeout: float = 300, **kwargs):
    """Run the ``bench`` command in a subprocess."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", "bench.cli", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=timeout, **kwargs)


@pytest.fixture(scope="session")
def ray_session():
    """One local Ray (2 CPUs) for every in-process Ray test."""
    from bench.engine.execute import init_ray

    ray = init_ray(workers=2)
    yield ray
    ray.shutdown()
