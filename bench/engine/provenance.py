"""Provenance of a run: code commit, package and solver versions, host, Python and the
machine (CPU, kernels in force, BLAS)."""

from __future__ import annotations

import functools
import importlib.metadata
import os
import platform
import socket
import subprocess
import sys
from pathlib import Path
from typing import Any

SHAPES_RESULTS = False
"""Provenance records only: out of every stage key (:func:`bench.core.registry.shapes_results`)."""

TRACKED_PACKAGES = (
    "hierbench", "numpy", "scipy", "pandas", "pyarrow", "ray", "gymnasium", "torch",
    "torch_geometric", "stable-baselines3", "cvxpy", "cvxpylayers", "clarabel", "highspy",
    "pyscipopt", "casadi", "optuna", "seaborn",
)


@functools.lru_cache(maxsize=1)
def package_versions() -> dict[str, str]:
    """Installed versions of the packages results depend on (missing ones omitted)."""
    out = {}
    for name in TRACKED_PACKAGES:
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            continue
    return out


@functools.lru_cache(maxsize=1)
def worker_provenance() -> dict[str, Any]:
    """What ran a stage: host, platform, Python and versions (the machine: :func:`machine`)."""
    return {
        "host": socket.gethostname(),
        "platform": platform.platform(),
        "python": platform.python_version(),
        "versions": package_versions(),
    }


@functools.lru_cache(maxsize=1)
def cpu() -> dict[str, str]:
    """The CPU: model name, vendor, family and model numbers (Linux's ``/proc/cpuinfo``,
    its first processor), and the architecture."""
    out = {"arch": platform.machine(), "model": platform.processor() or "unknown"}
    try:
        block = Path("/proc/cpuinfo").read_text().split("\n\n")[0]
    except OSError:
        return out
    fields = dict((k.strip(), v.strip()) for k, _, v in
                  (line.partition(":") for line in block.splitlines()))
    for name, key in (("model", "model name"), ("vendor", "vendor_id"),
                      ("family", "cpu family"), ("model_number", "model")):
        if fields.get(key):
            out[name] = fields[key]
    return out


def blas() -> dict[str, str]:
    """The BLAS and OpenMP libraries loaded in this process: the package that ships each
    (``numpy``, ``scipy``, ``torch``, ...) -> ``api version (core)``."""
    from threadpoolctl import threadpool_info

    out = {}
    for lib in threadpool_info():
        owner = Path(lib.get("filepath") or "?").parent.name.removesuffix(".libs")
        owner = "torch" if owner == "lib" and "torch" in str(lib.get("filepath")) else owner
        version, core = lib.get("version"), lib.get("architecture")
        name = str(lib.get("internal_api")) + (f" {version}" if version else "") \
            + (f" ({core})" if core else "")
        out[owner] = name if owner not in out else f"{out[owner]}, {name}"
    torch = sys.modules.get("torch")
    if torch is not None and torch.backends.mkl.is_available():
        out["torch"] = ", ".join(x for x in (out.get("torch"), "mkl (linked in)") if x)
    return out


def machine() -> dict[str, Any]:
    """The machine a stage ran on, as far as it can move numbers: CPU, cores, the kernels
    in force (:func:`bench.core.kernels.in_force`) and the BLAS in use. Never in a stage key."""
    from bench.core.kernels import in_force

    return {"cpu": cpu(), "cores": os.cpu_count(), "kernels": in_force(), "blas": blas()}


def machine_kind(record: dict[str, Any] | None) -> str:
    """A one-line name of a machine record: what two machines must share to give the same
    numbers (CPU model, kernel level, numpy's OpenBLAS core type, which OpenBLAS picks from
    the CPU); ``unrecorded`` for an older store."""
    if not record:
        return "unrecorded"
    c = record.get("cpu") or {}
    ident = "/".join(str(c[k]) for k in ("family", "model_number") if c.get(k))
    name = f"{c.get('model', 'unknown')}" + (f" ({c.get('vendor')} {ident})" if ident else "")
    level = (record.get("kernels") or {}).get("level", "unknown")
    numpy_blas = (record.get("blas") or {}).get("numpy", "")
    core = numpy_blas.rpartition("(")[2].rstrip(")") if "(" in numpy_blas else None
    return f"{name}, kernels {level}" + (f", numpy's BLAS core {core}" if core else "")


@functools.lru_cache(maxsize=1)
def git_commit() -> dict[str, Any]:
    """The commit of the source tree the harness runs from, and whether it is dirty."""
    root = Path(__file__).resolve().parents[2]

    def git(*args: str) -> str | None:
        try:
            out = subprocess.run(["git", "-C", str(root), *args], capture_output=True,
                                 text=True, timeout=10, check=True)
        except (OSError, subprocess.SubprocessError):
            return None
        return out.stdout.strip()

    commit = git("rev-parse", "HEAD")
    status = git("status", "--porcelain", "--untracked-files=all")
    return {"commit": commit, "dirty": is_dirty(status) if status is not None else None}


CODE_FOLDERS = ("bench/", "tasks/", "methods/")
"""Folders whose untracked files (a new plug-in, say) can change results."""


def is_dirty(porcelain: str) -> bool:
    """Dirty: a tracked file changed anywhere, or an untracked file under the code folders."""
    for line in porcelain.splitlines():
        code, path = line[:2], line[3:].strip().strip('"')
        if code != "??" or path.startswith(CODE_FOLDERS):
            return True
    return False
