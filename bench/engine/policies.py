"""Saving and loading a trained policy: one file, rebuilt through its method's ``policy``.

A saved policy is a zip archive (as stable-baselines3 saves its models) holding
``manifest.json`` (format version, the task and the method with their parameters, seed,
profile, budget, plug-in modules and the package versions it was trained with) and
``fitted.pkl`` / ``trained.pkl``, the artifacts of the method's stages. :func:`load_policy`
rebuilds the task and the method from the manifest and calls ``Method.policy`` on those
artifacts, so a loaded policy acts exactly as the one the harness evaluated. Nothing
outside the method reads the artifacts' layout: :func:`outputs` asks the method.
"""

from __future__ import annotations

import json
import pickle
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from bench.storage import moved

FORMAT = 1
"""Version of the archive layout; :func:`load_policy` refuses other versions."""


def save_policy(path: str | Path, *, task: str, task_params: dict[str, Any], method: str,
                method_params: dict[str, Any], seed: int, profile: str,
                budget: dict[str, Any], fitted: Any = None, trained: Any = None,
                plugins: list[str] | None = None) -> Path:
    """Write the archive; returns its path (``.zip`` added when missing)."""
    from bench.engine.provenance import package_versions

    path = Path(path)
    if path.suffix != ".zip":
        path = path.with_suffix(path.suffix + ".zip")
    path.parent.mkdir(parents=True, exist_ok=True)
    manifest = {"format": FORMAT, "task": task, "task_params": task_params, "method": method,
                "method_params": method_params, "seed": int(seed), "profile": profile,
                "budget": budget, "plugins": list(plugins or []), "versions": package_versions()}
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("manifest.json", json.dumps(manifest, indent=2, sort_keys=True,
                                                     default=str))
        archive.writestr("fitted.pkl", pickle.dumps(fitted, protocol=pickle.HIGHEST_PROTOCOL))
        archive.writestr("trained.pkl", pickle.dumps(trained,
                                                     protocol=pickle.HIGHEST_PROTOCOL))
    return path


def read_manifest(path: str | Path) -> dict[str, Any]:
    """The archive's manifest; ValueError naming the file if it is not a saved policy."""
    try:
        with zipfile.ZipFile(path) as archive:
            manifest = json.loads(archive.read("manifest.json"))
    except (OSError, KeyError, zipfile.BadZipFile, json.JSONDecodeError) as err:
        raise ValueError(f"{path}: not a saved policy ({type(err).__name__}: {err})") from None
    if manifest.get("format") != FORMAT:
        raise ValueError(f"{path}: saved policy format {manifest.get('format')!r}, this "
                         f"harness reads format {FORMAT}")
    return manifest


def load_policy(path: str | Path):
    """(policy, task) rebuilt from the archive: the task and method with their saved
    parameters, ``Method.policy`` on the saved artifacts."""
    manifest = read_manifest(path)
    with zipfile.ZipFile(path) as archive:
        fitted = moved.loads(archive.read("fitted.pkl"))  # our own archive, of any layout
        trained = moved.loads(archive.read("trained.pkl"))
    return build_policy(manifest, fitted, trained)


def build_policy(spec: dict[str, Any], fitted: Any, trained: Any):
    """(policy, task): ``Method.policy`` of the method and task that ``spec`` names (a
    manifest, or a run's stage spec) on the given artifacts, as the evaluate stage calls
    it."""
    import logging

    from bench.core import registry
    from bench.core.api import Context
    from bench.engine.stages import stream_seed

    registry.discover()
    registry.import_plugins(spec.get("plugins") or [])
    task = registry.get_task(spec["task"])(**spec["task_params"])
    method = registry.get_method(spec["method"])(**spec["method_params"])
    seed = spec["seed"]
    ctx = Context(params=method.params, seed=seed, profile=spec["profile"],
                  budget=spec["budget"],
                  rng=np.random.default_rng(stream_seed(seed, "evaluate")),
                  log=logging.getLogger("bench.policy"), fitted=fitted, trained=trained)
    return method.policy(task, ctx), task


def outputs(method: str, fitted: Any, trained: Any) -> dict[str, Any]:
    """The named results the method declares for other code (figures) to read."""
    from bench.core import registry

    return registry.get_method(method).outputs(fitted, trained)
