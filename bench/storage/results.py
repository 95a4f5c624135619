"""Reading an experiment's results folder: the one reader API that the report and the task
figures use (nothing else opens the store's files).

``Results(exp_dir)`` gives the runs table (read from the run folders alone), the experiment as
run, each run's meta, spec, recorded episodes and step times, the artifact of a stage a run
used (checked against the checksum recorded when it was written) and the run's task.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import yaml

from bench.storage.store import PrunedArtifactError, Store, meta_problem, stored_runs


class Results:
    """Read-only view of ``<results>/<experiment-id>/``."""

    def __init__(self, exp_dir: str | Path) -> None:
        self.dir = Path(exp_dir)
        self._store = Store(self.dir.parent, self.dir.name)

    def runs(self) -> pd.DataFrame:
        """One row per cell that the store holds, read from it alone, no plan rebuilt (see
        :func:`bench.storage.store.stored_runs`)."""
        return stored_runs(self.dir)

    def experiment(self) -> dict[str, Any]:
        """The validated experiment as it ran (``experiment.yaml``)."""
        return yaml.safe_load((self.dir / "experiment.yaml").read_text())

    def _json(self, run_id: str, name: str) -> dict[str, Any] | None:
        path = self.dir / "runs" / run_id / name
        if not path.exists():
            return None
        try:
            return json.loads(path.read_text())
        except (OSError, UnicodeDecodeError, json.JSONDecodeError):
            return None

    def run_meta(self, run_id: str) -> dict[str, Any] | None:
        """A run's meta.json: status, provenance, wall time, the stages it used; checked
        against its own checksum (``{"status": "corrupt", "error": ...}`` where it does not
        match or parse: a damaged record is never read as a result)."""
        path = self.dir / "runs" / run_id / "meta.json"
        if not path.exists():
            return None
        meta = self._json(run_id, "meta.json")
        if not isinstance(meta, dict):
            return {"status": "corrupt", "error": f"{path}: unreadable meta.json"}
        problem = meta_problem(meta, path)
        return {"status": "corrupt", "error": problem} if problem else meta

    def run_spec(self, run_id: str) -> dict[str, Any] | None:
        """A run's spec.json: task, method, their parameters, seed, grid values."""
        return self._json(run_id, "spec.json")

    def episode(self, run_id: str, index: int = 0) -> dict[str, np.ndarray] | None:
        """The arrays ``Task.record`` kept of evaluation episode ``index`` (None: none)."""
        path = self.dir / "runs" / run_id / "artifacts" / f"episode_{index}.npz"
        if not path.exists():
            return None
        with np.load(path) as data:
            return {k: data[k] for k in data.files}

    def step_times(self, run_ids) -> np.ndarray:
        """Every timed act() of the given runs, pooled (seconds)."""
        parts = [np.load(p) for rid in run_ids
                 if (p := self.dir / "runs" / rid / "step_times.npy").exists()]
        return np.concatenate(parts) if parts else np.zeros(0)

    def upstream_artifact(self, run_id: str, kind: str) -> Any | None:
        """The artifact of the ``kind`` stage (``fit``, ``train``, ...) that a run used; None
        if it has none. CorruptArtifactError if its bytes differ from the recorded sum."""
        key = self.upstream_key(run_id, kind)
        return None if key is None else self._store.load_stage_artifact(key)

    def upstream_key(self, run_id: str, kind: str) -> str | None:
        """The key of the ``kind`` stage a run used, if it is in this store."""
        key = ((self.run_meta(run_id) or {}).get("upstream") or {}).get(kind, {}).get("key")
        if not key or not (self.dir / "stages" / str(key) / "meta.json").exists():
            return None
        return str(key)

    def training_episodes(self, run_id: str):
        """The per-episode scalars (a DataFrame, one row an episode) that the training
        stage of a run logged; None if it has none."""
        key = self.upstream_key(run_id, "train")
        return None if key is None else self._store.load_episodes(key)

    def outputs(self, run_id: str) -> dict[str, Any]:
        """The named results the run's method declares (``Method.outputs``) from the stages
        the run used; empty if it declares none. A stage artifact that ``bench prune``
        removed reaches the method as None."""
        from bench.engine import policies

        spec = self.run_spec(run_id) or {}
        return policies.outputs(spec["method"], self._kept_artifact(run_id, "fit"),
                                self._kept_artifact(run_id, "train"))

    def _kept_artifact(self, run_id: str, kind: str) -> Any | None:
        """:meth:`upstream_artifact`, with None for one that ``bench prune`` removed."""
        try:
            return self.upstream_artifact(run_id, kind)
        except PrunedArtifactError:
            return None

    def save_policy(self, run_id: str, path: str | Path) -> Path:
        """The run's trained policy as one archive (:func:`bench.engine.policies.save_policy`);
        :func:`bench.engine.policies.load_policy` gives it back."""
        from bench.engine import policies

        stage = (self.run_spec(run_id) or {}).get("stage")
        if not stage:
            raise ValueError(f"run {run_id!r}: no spec.json with its stage in {self.dir}")
        return policies.save_policy(
            path, task=stage["task"], task_params=stage["task_params"],
            method=stage["method"], method_params=stage["method_params"],
            seed=stage["seed"], profile=stage["profile"], budget=stage["budget"],
            fitted=self.upstream_artifact(run_id, "fit"),
            trained=self.upstream_artifact(run_id, "train"), plugins=stage.get("plugins"))

    def task(self, run_id: str):
        """The run's task, built with the parameters it ran with."""
        from bench.core import registry

        spec = self.run_spec(run_id) or {}
        return registry.get_task(spec["task"])(**spec["task_params"])
