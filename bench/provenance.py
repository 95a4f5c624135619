"""Provenance of a run: code commit, package and solver versions, host and Python."""

from __future__ import annotations

import functools
import importlib.metadata
import platform
import socket
import subprocess
from pathlib import Path
from typing import Any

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
    """What the machine that ran a stage was: host, platform, Python and versions."""
    return {
        "host": socket.gethostname(),
        "platform": platform.platform(),
        "python": platform.python_version(),
        "versions": package_versions(),
    }


@functools.lru_cache(maxsize=1)
def git_commit() -> dict[str, Any]:
    """The commit of the source tree the harness runs from, and whether it is dirty."""
    root = Path(__file__).resolve().parent.parent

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
