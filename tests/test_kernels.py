"""Pinned CPU kernels: the numbers of a torch stage and a solver stage do not follow the
kernel or thread variables of the calling shell, serial or on Ray, and every stage records
the machine it ran on."""

from __future__ import annotations

import io
import json
import os
import pickle
import subprocess
import sys
import zipfile

import numpy as np
import pandas as pd
import pytest
import yaml

from bench.core import kernels
from bench.engine.provenance import machine, machine_kind
from bench.reporting.report import machine_lines
from tests.conftest import ROOT

PINNABLE = kernels.wanted({}) != {}
needs_pin = pytest.mark.skipif(not PINNABLE, reason=f"this CPU lacks {kernels.LEVEL}")
HOSTILE = {"ATEN_CPU_CAPABILITY": "default", "MKL_CBWR": "COMPATIBLE", "OMP_NUM_THREADS": "2",
           "MKL_NUM_THREADS": "2", "OPENBLAS_NUM_THREADS": "2",
           "OPENBLAS_CORETYPE": "Sandybridge"}
"""What another CPU's kernels, or a user's shell, could bring: torch's non-vector kernels,
MKL's portable code path, several threads, another CPU's OpenBLAS core."""
CLEAN = ("ATEN_CPU_CAPABILITY", "MKL_CBWR", "ONEDNN_MAX_CPU_ISA", "NPY_DISABLE_CPU_FEATURES",
         "OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "OPENBLAS_CORETYPE",
         "BENCH_KERNELS")


def _x86(monkeypatch, flags=("avx2", "fma", "sse4_2")):
    monkeypatch.setattr(kernels.platform, "machine", lambda: "x86_64")
    monkeypatch.setattr(kernels, "cpu_flags", lambda: set(flags))


def test_the_pin_overrides_what_the_shell_set(monkeypatch):
    _x86(monkeypatch)
    environ = {"ATEN_CPU_CAPABILITY": "default", "MKL_CBWR": "COMPATIBLE",
               "OPENBLAS_CORETYPE": "SkylakeX", "HOME": "/h"}
    kernels.pin(environ)
    assert environ["ATEN_CPU_CAPABILITY"] == "avx2" and environ["OPENBLAS_CORETYPE"] == "Haswell"
    assert environ["MKL_CBWR"] == "AVX2,STRICT" and environ["ONEDNN_MAX_CPU_ISA"] == "AVX2"
    assert "X86_V4" in environ["NPY_DISABLE_CPU_FEATURES"].split() or \
        "AVX512F" in environ["NPY_DISABLE_CPU_FEATURES"].split()
    assert environ["HOME"] == "/h"


@pytest.mark.parametrize("arch, flags", [("aarch64", ("fp", "asimd")),
                                         ("x86_64", ("sse4_2", "avx")),  # no AVX2
                                         ("x86_64", None)])  # flags unreadable
def test_a_machine_without_the_level_runs_its_own_kernels(monkeypatch, arch, flags):
    monkeypatch.setattr(kernels.platform, "machine", lambda: arch)
    monkeypatch.setattr(kernels, "cpu_flags", lambda: None if flags is None else set(flags))
    # a Ray worker there inherits the driver's pin: the pinned values go, a user's stay
    environ = {**kernels.pinned_variables(), "ONEDNN_MAX_CPU_ISA": "SSE41"}
    assert kernels.pin(environ) == {}
    assert environ == {"ONEDNN_MAX_CPU_ISA": "SSE41"}


def test_the_record_says_which_kernels_ran(monkeypatch):
    monkeypatch.setitem(kernels._state, "variables", kernels.pinned_variables())
    monkeypatch.setattr(kernels, "_torch_capability", lambda: "AVX2")
    assert kernels.in_force()["level"] == kernels.LEVEL
    # torch loaded (and chose) before bench was imported: the record says so
    monkeypatch.setattr(kernels, "_openblas_cores", lambda: {"haswell"})
    assert kernels.in_force()["level"] == kernels.LEVEL
    monkeypatch.setattr(kernels, "_torch_capability", lambda: "AVX512")
    assert kernels.in_force()["level"] == f"{kernels.LEVEL} in part (torch loaded before " \
                                          "the pin)"
    # and numpy's OpenBLAS, loaded before the pin, on its own core
    monkeypatch.setattr(kernels, "_openblas_cores", lambda: {"skylakex", "haswell"})
    assert kernels.in_force()["level"] == f"{kernels.LEVEL} in part (openblas, torch loaded " \
                                          "before the pin)"
    monkeypatch.setitem(kernels._state, "variables", {})
    monkeypatch.setattr(kernels.platform, "machine", lambda: "aarch64")
    assert kernels.in_force()["level"] == f"native (this CPU lacks {kernels.LEVEL}: aarch64)"
    monkeypatch.setenv("BENCH_KERNELS", "native")
    assert kernels.in_force()["level"] == "native (BENCH_KERNELS=native)"


def test_bench_kernels_native_opts_out_and_a_bad_value_is_refused(monkeypatch):
    _x86(monkeypatch)
    environ = {"BENCH_KERNELS": "native", "ATEN_CPU_CAPABILITY": "default"}
    assert kernels.pin(environ) == {} and environ["ATEN_CPU_CAPABILITY"] == "default"
    assert kernels.check_mode({"BENCH_KERNELS": "native"}) is None
    message = kernels.check_mode({"BENCH_KERNELS": "avx512"})
    assert "BENCH_KERNELS='avx512'" in message and "pinned, native" in message
    from bench import cli

    monkeypatch.setenv("BENCH_KERNELS", "avx512")
    assert cli.main(["list"]) == cli.EXIT_BAD_INPUT


@pytest.mark.parametrize("version, names", [("2.4.6", "X86_V4"), ("2.2.1", "AVX512_SKX"),
                                            ("1.26.4", "AVX512F")])
def test_numpy_is_stopped_below_avx512_under_the_names_of_its_version(monkeypatch, version,
                                                                     names):
    monkeypatch.setattr(kernels.importlib.metadata, "version", lambda name: version)
    assert names in kernels.numpy_features_above_v3().split()
    assert "AVX2" not in kernels.numpy_features_above_v3().split()


@needs_pin
def test_this_process_runs_the_pinned_kernels():
    import numpy  # noqa: F401
    import torch

    assert torch.backends.cpu.get_cpu_capability() == "AVX2"
    record = machine()
    assert record["kernels"]["level"] == kernels.LEVEL
    assert record["kernels"]["numpy"] == "X86_V3" and record["kernels"]["torch"] == "AVX2"
    assert record["kernels"]["mkl_cbwr"] == "AVX2,STRICT"
    assert record["kernels"]["openblas_coretype"] == "Haswell"
    # numpy's and scipy's OpenBLAS both run the Haswell core, whatever this CPU is
    import scipy.linalg  # noqa: F401

    cores = {owner: blas for owner, blas in record["blas"].items() if "openblas" in blas}
    cores.update({o: b for o, b in machine()["blas"].items() if "openblas" in b})
    assert {"numpy", "scipy"} <= cores.keys()
    assert all(b.endswith("(Haswell)") for b in cores.values()), cores
    assert record["cores"] == os.cpu_count() and record["cpu"]["arch"] == "x86_64"
    assert "openblas" in record["blas"]["numpy"]


def test_ray_workers_start_with_the_pin(monkeypatch):
    import ray

    seen = {}
    monkeypatch.setattr(ray, "init", lambda **kw: seen.update(kw))
    from bench.engine.execute import init_ray

    init_ray(workers=1)
    env = seen["runtime_env"]["env_vars"]
    assert {k: env[k] for k in kernels.wanted()} == kernels.wanted()
    assert env["OMP_NUM_THREADS"] == env["MKL_NUM_THREADS"] == "1"


def test_machine_kind_names_what_moves_numbers():
    assert machine_kind(None) == "unrecorded"
    record = {"cpu": {"model": "AMD EPYC", "vendor": "AuthenticAMD", "family": "25",
                      "model_number": "1"}, "cores": 2,
              "kernels": {"level": "x86-64-v3"},
              "blas": {"numpy": "openblas 0.3.31 (Haswell)", "torch": "mkl (linked in)"}}
    kind = machine_kind(record)
    assert kind == "AMD EPYC (AuthenticAMD 25/1), kernels x86-64-v3, numpy's BLAS core Haswell"
    assert machine_kind({**record, "cores": 64}) == kind  # threads are pinned: cores do not
    other = {**record, "blas": {"numpy": "openblas 0.3.31 (SkylakeX)"}}
    assert machine_kind(other) != kind


def test_the_report_names_each_kind_of_machine_and_its_runs():
    assert machine_lines({"a": {"r1": ["evaluate"]}}) == []  # one kind: the header says it
    lines = "\n".join(machine_lines({"kind A": {"r1": ["fit", "evaluate"]},
                                     "kind B": {"r1": ["train"], "r2": ["evaluate"]}}))
    assert "2 kinds of machine" in lines
    assert "**kind A**: 1 run" in lines and "`r1`: fit, evaluate" in lines
    assert "**kind B**: 2 runs" in lines and "`r1`: train" in lines


def test_every_stage_records_its_machine_and_the_report_lists_it(tmp_path):
    from bench import cli
    from tests.conftest import lqr_exp

    path = tmp_path / "exp.yaml"
    path.write_text(yaml.safe_dump(lqr_exp(grid={"seed": [0]})))
    assert cli.main(["run", str(path), "--results", str(tmp_path / "r"), "--executor",
                     "serial", "--quiet"]) == 0
    exp_dir = tmp_path / "r" / "t-smoke"
    metas = [json.loads(p.read_text()) for p in exp_dir.glob("stages/*/meta.json")]
    runs = [json.loads(p.read_text()) for p in exp_dir.glob("runs/*/meta.json")]
    assert metas and runs
    here = machine_kind(machine())
    assert {machine_kind(m["machine"]) for m in metas + runs} == {here}
    assert all(machine_kind(up["machine"]) == here
               for r in runs for up in r["upstream"].values())
    assert cli.main(["report", str(exp_dir), "--out", str(tmp_path / "rep")]) == 0
    text = (tmp_path / "rep" / "README.md").read_text()
    assert f"- machine kind: {here}" in text and "## Machines" not in text
    # the report's data: a row per cell with its parameters, stage keys, commit and machines
    data = pd.read_csv(tmp_path / "rep" / "runs.csv")
    table = pd.read_parquet(exp_dir / "runs.parquet")
    assert sorted(data["run_id"]) == sorted(table["run_id"])
    merged = data.merge(table[["run_id", "reward"]], on="run_id", suffixes=("", "_t"))
    assert (merged["reward"] == merged["reward_t"]).all()
    assert set(data["machine.evaluate"]) == {here} and data["key.evaluate"].notna().all()
    bc = data[data["method"] == "linear-bc"].iloc[0]
    assert bc["key.fit"].startswith("fit-") and bc["key.demos"].startswith("demos-")
    assert json.loads(bc["method_params"])["n_demos"] == 1
    assert json.loads(bc["task_params"])["n"] == 3 and bc["commit"] == runs[0]["git"]["commit"]


# -- the same numbers from any shell: child processes, serial and on Ray -------------------

SHELF = {"name": "kernels", "profile": "smoke", "tasks": {"shelf": {}},
         "methods": {"bilevel-learned": {}}, "grid": {"seed": [0]},
         "settings": {"eval_episodes": 1, "demo_episodes": 1}}
"""A fit (Clarabel), a SAC training (torch) and an evaluation through the FOP."""


RUNS = {"clean": ({}, ["--executor", "serial"]),
        "hostile-serial": (HOSTILE, ["--executor", "serial"]),
        "hostile-ray": (HOSTILE, ["--workers", "2"]),
        "hostile-native": ({**HOSTILE, "BENCH_KERNELS": "native"}, ["--executor", "serial"])}
"""The child runs: a clean shell, the hostile one serial and on Ray, and the hostile one
with the pin opted out."""


@pytest.fixture(scope="module")
def child_runs(tmp_path_factory):
    """Each of :data:`RUNS` as its own ``bench run`` process, all started at once: name ->
    (the runs table's numbers, stage key -> every number of its artifact)."""
    root = tmp_path_factory.mktemp("kernels")
    path = root / "shelf.yaml"
    path.write_text(yaml.safe_dump(SHELF))
    procs = {}
    for name, (extra, executor) in RUNS.items():
        env = {k: v for k, v in os.environ.items() if k not in CLEAN}
        env.update({"PYTHONPATH": str(ROOT), **extra})
        procs[name] = subprocess.Popen(
            [sys.executable, "-m", "bench.cli", "run", str(path), "--quiet", "--results",
             str(root / name), *executor], cwd=ROOT, env=env, stdout=subprocess.PIPE,
            stderr=subprocess.PIPE, text=True)
    out = {}
    for name, proc in procs.items():
        _, err = proc.communicate(timeout=600)
        assert proc.returncode == 0, f"{name}: {err}"
        out[name] = _read(root / name / "kernels-smoke", RUNS[name][1])
    return out


def _read(exp_dir, executor: list[str]):
    table = pd.read_parquet(exp_dir / "runs.parquet")
    numbers = table[["run_id", "reward", "fit.loss", "fit.eps0"]]
    stages = {}
    for meta_path in sorted(exp_dir.glob("stages/*/meta.json")):
        meta = json.loads(meta_path.read_text())
        assert meta["executor"] == ("ray" if "--workers" in executor else "serial")
        with open(meta_path.parent / "artifact.pkl", "rb") as f:
            stages[meta["key"]] = _flatten(pickle.load(f))  # noqa: S301 - our own store
    return numbers, stages


def _flatten(obj, prefix: str = "") -> dict[str, bytes]:
    """Every number of an artifact (the fit's theta and nu, the policy's weights, the
    training curve) as bytes, by path; wall times and a saved model's metadata left out."""
    import torch

    if isinstance(obj, bytes) and obj[:2] == b"PK":  # a saved SB3 model: its weights
        with zipfile.ZipFile(io.BytesIO(obj)) as archive:
            return {k: v for name in archive.namelist() if name.endswith(".pth")
                    for k, v in _flatten(torch.load(io.BytesIO(archive.read(name))),
                                         f"{prefix}/{name}").items()}
    if hasattr(obj, "state_dict"):
        obj = obj.state_dict()
    if isinstance(obj, dict):
        return {k: v for key, value in obj.items() if not str(key).endswith("_s")
                for k, v in _flatten(value, f"{prefix}/{key}").items()}
    if isinstance(obj, list | tuple) and not all(isinstance(x, int | float) for x in obj):
        return {k: v for i, value in enumerate(obj)
                for k, v in _flatten(value, f"{prefix}/{i}").items()}
    if isinstance(obj, torch.Tensor):
        obj = obj.detach().numpy()
    if isinstance(obj, np.ndarray | int | float | list | tuple):
        return {prefix: np.asarray(obj).tobytes()}
    if hasattr(obj, "__dict__"):
        return _flatten(vars(obj), prefix)
    return {prefix: repr(obj).encode()}


@pytest.mark.slow
@needs_pin
@pytest.mark.parametrize("run", ["hostile-serial", "hostile-ray"])
def test_a_hostile_shell_gives_the_same_numbers_serial_and_on_ray(child_runs, run):
    numbers, stages = child_runs[run]
    clean_numbers, clean_stages = child_runs["clean"]
    pd.testing.assert_frame_equal(numbers, clean_numbers, check_exact=True)
    assert stages.keys() == clean_stages.keys() and len(stages) == 3
    for key, values in stages.items():
        assert values.keys() == clean_stages[key].keys()
        assert not [path for path in values if values[path] != clean_stages[key][path]], key


@pytest.mark.slow
@needs_pin
def test_without_the_pin_those_variables_change_the_numbers(child_runs):
    # the check above has teeth: the same shell, with the pin opted out, moves the torch
    # training's bytes on this machine (and the stage keys stay: no key holds the machine)
    _, stages = child_runs["hostile-native"]
    _, clean = child_runs["clean"]
    train = [k for k in stages if k.startswith("train-")]
    assert stages.keys() == clean.keys()
    assert train and any(stages[k] != clean[k] for k in train)
