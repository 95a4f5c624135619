"""The run store: ``<results>/<experiment-id>/``, written by the driver alone.

Layout::

    experiment.yaml        the validated experiment, as run
    runs.parquet           one row per evaluated cell (status, grid values, metrics)
    stages/<key>/          artifact.pkl, meta.json, log.txt of a finished demos/fit/train stage
    runs/<run-id>/         spec.json, metrics.json, episodes.parquet, artifacts/, log.txt,
                           meta.json (status, error, provenance, wall time)
    .lock                  held (flock) by the one process writing

Every folder is written under ``.tmp/`` and renamed into place, every file is written
to a temporary name and renamed, so a killed run leaves whole entries or none. A stage
is finished iff its ``meta.json`` exists; a rerun skips it.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
import math
import os
import pickle
import shutil
import socket
import time
import uuid
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import yaml

from bench.plan import Plan, Stage

BASE_COLUMNS = ("experiment", "profile", "task", "method", "seed", "status", "run_id")


class LockedError(RuntimeError):
    """Another process is writing this experiment."""


class ArtifactError(RuntimeError):
    """A stored artifact that cannot be read back (its checksum matches, so the file is as
    written: the code that reads it changed under an unchanged stage key)."""


class CorruptArtifactError(ArtifactError):
    """A stored artifact whose bytes no longer match the checksum recorded when written."""


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON serializable: {type(obj).__name__}")


def _clean(obj: Any) -> Any:
    """NaN/inf -> None so that the JSON is standard."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_clean(v) for v in obj]
    return obj


def write_json(path: Path, data: Any) -> None:
    """Write JSON atomically (temporary file + rename)."""
    atomic_write_bytes(path, json.dumps(_clean(data), indent=2, default=_json_default,
                                        sort_keys=True).encode())


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write bytes to ``path`` through a temporary sibling and ``os.replace``."""
    tmp = path.with_name(f".{path.name}.tmp-{uuid.uuid4().hex[:8]}")
    with open(tmp, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def run_id(stage: Stage) -> str:
    """The folder name of an evaluated cell: readable prefix + the stage hash."""
    return f"{stage.task}.{stage.method}.s{stage.seed}.{stage.key.split('-')[-1][:10]}"


class Store:
    """The results folder of one experiment."""

    def __init__(self, root: str | Path, experiment_id: str) -> None:
        self.dir = Path(root) / experiment_id
        self.experiment_id = experiment_id
        self._lock_fh = None

    # -- locking ---------------------------------------------------------------------
    def lock(self) -> None:
        """Take the single-writer lock; LockedError names who holds it."""
        self.dir.mkdir(parents=True, exist_ok=True)
        path = self.dir / ".lock"
        fh = open(path, "a+")
        for attempt in range(20):  # `bench status` holds it for an instant to probe
            try:
                fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                if attempt < 19:
                    time.sleep(0.1)
        else:
            fh.seek(0)
            holder = fh.read().strip() or "another process"
            fh.close()
            raise LockedError(
                f"{self.dir} is being written by {holder}; wait for it to finish or "
                f"use another --results folder"
            ) from None
        fh.seek(0)
        fh.truncate()
        fh.write(f"pid {os.getpid()} on {socket.gethostname()}")
        fh.flush()
        self._lock_fh = fh
        shutil.rmtree(self.dir / ".tmp", ignore_errors=True)  # leftovers of a killed run
        for leftover in self.dir.glob(".*.tmp-*"):
            leftover.unlink(missing_ok=True)

    def unlock(self) -> None:
        if self._lock_fh is not None:
            shutil.rmtree(self.dir / ".tmp", ignore_errors=True)
            self._lock_fh.seek(0)
            self._lock_fh.truncate()
            fcntl.flock(self._lock_fh, fcntl.LOCK_UN)
            self._lock_fh.close()
            self._lock_fh = None

    def is_locked(self) -> bool:
        """Whether some process holds the writer lock now."""
        path = self.dir / ".lock"
        if not path.exists():
            return False
        with open(path, "a+") as fh:
            try:
                fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                return True
            fcntl.flock(fh, fcntl.LOCK_UN)
        return False

    @contextlib.contextmanager
    def locked(self):
        self.lock()
        try:
            yield self
        finally:
            self.unlock()

    # -- folders -----------------------------------------------------------------------
    def _new_tmp_dir(self) -> Path:
        tmp = self.dir / ".tmp" / uuid.uuid4().hex
        tmp.mkdir(parents=True)
        return tmp

    def _publish(self, tmp: Path, final: Path) -> None:
        """Move a completed folder into place, replacing an older one (a failed run)."""
        final.parent.mkdir(parents=True, exist_ok=True)
        if final.exists():
            trash = self.dir / ".tmp" / f"old-{uuid.uuid4().hex}"
            os.rename(final, trash)
            os.rename(tmp, final)
            shutil.rmtree(trash, ignore_errors=True)
        else:
            os.rename(tmp, final)

    def stage_dir(self, stage: Stage) -> Path:
        if stage.kind == "evaluate":
            return self.dir / "runs" / run_id(stage)
        return self.dir / "stages" / stage.key

    def read_meta(self, stage: Stage) -> dict[str, Any] | None:
        path = self.stage_dir(stage) / "meta.json"
        if not path.exists():
            return None
        return json.loads(path.read_text())

    def is_done(self, stage: Stage) -> bool:
        meta = self.read_meta(stage)
        return meta is not None and meta.get("status") == "done"

    def load_artifact(self, stage: Stage) -> Any:
        """The stored artifact. CorruptArtifactError if it is missing or its bytes differ
        from the checksum in meta.json (damage: run the stage again); ArtifactError naming
        the stage and the reason if intact bytes no longer unpickle."""
        path = self.stage_dir(stage) / "artifact.pkl"
        try:
            blob = path.read_bytes()
        except OSError as err:
            raise CorruptArtifactError(f"{path}: {type(err).__name__}: {err}") from err
        expected = (self.read_meta(stage) or {}).get("artifact_sha256")
        if expected is not None and hashlib.sha256(blob).hexdigest() != expected:
            raise CorruptArtifactError(f"{path}: its checksum differs from the one recorded "
                                       f"when it was written (a damaged file)")
        try:
            return pickle.loads(blob)  # noqa: S301 - our own store
        except Exception as err:  # noqa: BLE001 - reported with the stage, never hidden
            raise ArtifactError(
                f"the stored artifact of stage {stage.key} ({stage.label}) no longer loads: "
                f"{type(err).__name__}: {err}. Its bytes are as written, so code that shapes "
                f"it changed without changing the stage key; delete {path.parent} to "
                f"recompute it") from err

    def discard(self, stage: Stage) -> None:
        """Remove a stage's folder (a damaged entry) so that it runs again."""
        folder = self.stage_dir(stage)
        if folder.exists():
            trash = self.dir / ".tmp" / f"bad-{uuid.uuid4().hex}"
            trash.parent.mkdir(parents=True, exist_ok=True)
            os.rename(folder, trash)
            shutil.rmtree(trash, ignore_errors=True)

    # -- writing -----------------------------------------------------------------------
    def write_experiment(self, spec: dict[str, Any]) -> None:
        self.dir.mkdir(parents=True, exist_ok=True)
        atomic_write_bytes(self.dir / "experiment.yaml",
                           yaml.safe_dump(spec, sort_keys=False).encode())

    def write_stage(self, stage: Stage, meta: dict[str, Any], artifact: Any) -> None:
        """Store a finished demos/fit/train stage."""
        tmp = self._new_tmp_dir()
        blob = pickle.dumps(artifact, protocol=pickle.HIGHEST_PROTOCOL)
        with open(tmp / "artifact.pkl", "wb") as fh:
            fh.write(blob)
            fh.flush()
            os.fsync(fh.fileno())
        (tmp / "log.txt").write_text(meta.get("log", ""))
        meta = {k: v for k, v in meta.items() if k != "log"}
        meta["artifact_sha256"] = hashlib.sha256(blob).hexdigest()
        write_json(tmp / "meta.json", {**meta, "label": stage.label, "spec": stage.payload()})
        self._publish(tmp, self.stage_dir(stage))

    def write_run(self, stage: Stage, meta: dict[str, Any], result: dict[str, Any] | None,
                  cell: dict[str, Any], upstream: dict[str, Any]) -> None:
        """Store an evaluated (or failed) cell: its spec, metrics, episodes, arrays, log."""
        tmp = self._new_tmp_dir()
        write_json(tmp / "spec.json", {**cell, "stage": stage.payload()})
        logs = [meta.get("log", "")]
        if result is not None:
            write_json(tmp / "metrics.json", result["metrics"])
            episodes = pd.DataFrame(result["episodes"])
            episodes.to_parquet(tmp / "episodes.parquet", index=False)
            (tmp / "artifacts").mkdir()
            if result.get("step_times") is not None:
                np.save(tmp / "step_times.npy", np.asarray(result["step_times"]))
            for i, record in enumerate(result.get("records") or []):
                if record:
                    np.savez_compressed(tmp / "artifacts" / f"episode_{i}.npz", **record)
        (tmp / "log.txt").write_text("\n".join(x for x in logs if x))
        meta = {k: v for k, v in meta.items() if k != "log"}
        write_json(tmp / "meta.json", {**meta, "run_id": run_id(stage), "upstream": upstream})
        self._publish(tmp, self.stage_dir(stage))

    # -- the runs table ------------------------------------------------------------------
    def runs_table(self, plan: Plan) -> pd.DataFrame:
        """One row per cell of ``plan``: status, grid values and metrics (from the folders)."""
        exp = plan.experiment
        axes = list(exp.grid)
        rows = []
        for cell, key in zip(plan.cells, plan.cell_keys, strict=True):
            stage = plan.stages[key]
            row: dict[str, Any] = {
                "experiment": exp.name, "profile": exp.profile, "task": cell.task,
                "method": cell.method, "seed": cell.seed, "status": "pending",
                "run_id": run_id(stage),
            }
            for axis in axes:
                row[axis] = cell.axes.get(axis)
            meta = self.read_meta(stage)
            if meta is not None:
                row["status"] = meta["status"]
                row["error"] = (meta.get("error") or "").strip().splitlines()[-1:] or [None]
                row["error"] = row["error"][0]
                row["wall_time_s"] = meta.get("wall_s")
                metrics_path = self.stage_dir(stage) / "metrics.json"
                if meta["status"] == "done" and metrics_path.exists():
                    for name, value in json.loads(metrics_path.read_text()).items():
                        row[name] = float("nan") if value is None else value
                row.update(stage_columns(meta))
            rows.append(row)
        return pd.DataFrame(rows)

    def write_runs_table(self, plan: Plan) -> pd.DataFrame:
        """Rebuild ``runs.parquet`` from the run folders (atomic)."""
        table = self.runs_table(plan)
        for axis in plan.experiment.grid:  # one axis setting parameters of several types
            kinds = {type(v) for v in table[axis] if v is not None}
            if len(kinds) > 1 and not kinds <= {int, float}:
                table[axis] = [None if v is None else str(v) for v in table[axis]]
        tmp = self.dir / f".runs.parquet.tmp-{uuid.uuid4().hex[:8]}"
        table.to_parquet(tmp, index=False)
        os.replace(tmp, self.dir / "runs.parquet")
        return table


def stage_columns(meta: dict[str, Any]) -> dict[str, Any]:
    """A run's columns from the stages it used: ``<stage>.<name>`` for each diagnostic a
    stage recorded, and ``time_limit``: how many of its stages a wall-clock cap cut short."""
    stages = {**(meta.get("upstream") or {}), "evaluate": meta}
    row: dict[str, Any] = {"time_limit": 0}
    for kind, info in stages.items():
        info = info or {}
        for name, value in (info.get("diagnostics") or {}).items():
            row[f"{kind}.{name}"] = float("nan") if value is None else value
        row["time_limit"] += bool(info.get("time_limit"))
    return row


def read_runs(exp_dir: str | Path) -> pd.DataFrame:
    """The runs table of an experiment folder."""
    path = Path(exp_dir) / "runs.parquet"
    if not path.exists():
        raise FileNotFoundError(f"{path} does not exist: run the experiment first "
                                f"(bench run FILE --results {Path(exp_dir).parent})")
    return pd.read_parquet(path)
