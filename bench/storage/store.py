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
is finished iff its ``meta.json`` exists; a rerun skips it. ``bench prune`` drops the
artifacts of finished stages that nothing still to run needs (:meth:`Store.prune`); a run
recomputes a pruned stage only when a stage still to run needs it. A stage that another
experiment of the same results folder finished (the same key) is copied from there
(:meth:`Store.adopt`) instead of being computed again.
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

from bench.core.errors import LockedError
from bench.engine.plan import Plan, Stage
from bench.storage import moved

EPISODES = "training.parquet"
"""The per-episode scalars of a training stage (``Context.log_episode``), beside its artifact."""

BASE_COLUMNS = ("experiment", "profile", "task", "method", "seed", "status", "run_id")


class ArtifactError(RuntimeError):
    """A stored artifact that cannot be read back (its checksum matches, so the file is as
    written: the code that reads it changed under an unchanged stage key)."""


class CorruptArtifactError(ArtifactError):
    """A stored artifact whose bytes no longer match the checksum recorded when written."""


class PrunedArtifactError(ArtifactError):
    """The artifact of a finished stage that :meth:`Store.prune` removed (its meta, log and
    training record are kept; a run recomputes it when a stage still to run needs it)."""


def is_pruned(meta: dict[str, Any] | None) -> bool:
    """Whether a stage's meta records that its artifact was pruned."""
    return bool((meta or {}).get("pruned"))


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON serializable: {type(obj).__name__}")


NON_FINITE = {"nan": float("nan"), "inf": float("inf"), "-inf": float("-inf")}


def _clean(obj: Any) -> Any:
    """NaN/inf -> "nan" / "inf" / "-inf" so that the JSON is standard and a diverged value
    is kept, not lost (:func:`read_metrics` turns them back into floats)."""
    if isinstance(obj, float | np.floating) and not math.isfinite(obj):
        return "nan" if math.isnan(obj) else ("inf" if obj > 0 else "-inf")
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_clean(v) for v in obj]
    return obj


def write_json(path: Path, data: Any) -> None:
    """Write JSON atomically (temporary file + rename)."""
    atomic_write_bytes(path, json.dumps(_clean(data), indent=2, default=_json_default,
                                        sort_keys=True).encode())


META_SUM = "meta_sha256"
"""The key of a ``meta.json``'s checksum of its own content (:func:`write_meta`)."""


def _meta_digest(meta: dict[str, Any]) -> str:
    """sha256 of a meta's content as JSON reads it back, its own checksum left out."""
    body = {k: v for k, v in meta.items() if k != META_SUM}
    text = json.dumps(body, sort_keys=True, separators=(",", ":"), ensure_ascii=True)
    return hashlib.sha256(text.encode()).hexdigest()


def write_meta(path: Path, meta: dict[str, Any]) -> None:
    """Write a stage's or run's ``meta.json`` (atomic) with the sha256 of its own content
    under :data:`META_SUM`, so that an edit or damage shows (:func:`meta_problem`)."""
    plain = json.loads(json.dumps(_clean(meta), default=_json_default))
    write_json(path, {**plain, META_SUM: _meta_digest(plain)})


def meta_problem(meta: dict[str, Any], path: Path) -> str | None:
    """Why a read ``meta.json`` cannot be trusted (its content differs from its checksum),
    None if it matches; a meta written before the checksum passes as ``unverified``
    (:func:`meta_verified`)."""
    recorded = meta.get(META_SUM)
    if recorded is not None and recorded != _meta_digest(meta):
        return (f"{path}: its content differs from the checksum recorded when it was written "
                f"(an edited or damaged meta.json)")
    return None


def meta_verified(meta: dict[str, Any] | None) -> bool:
    """Whether a meta carries its checksum (stores before it was written: unverified)."""
    return bool(meta) and META_SUM in meta


def read_metrics(path: Path) -> dict[str, Any]:
    """A metrics.json with its non-finite values restored (None, from older stores: NaN)."""
    data = json.loads(path.read_text())
    return {k: (float("nan") if v is None else NON_FINITE.get(v, v) if isinstance(v, str)
                else v) for k, v in data.items()}


def recorded_sums(meta: dict[str, Any]) -> dict[str, str]:
    """file name -> the sha256 recorded in a stage's meta when its files were written (the
    ``artifact_sha256`` of stores written before ``files`` covered artifacts too)."""
    sums = dict(meta.get("files") or {})
    if "artifact_sha256" in meta:
        sums.setdefault("artifact.pkl", meta["artifact_sha256"])
    return sums


def file_sha256(path: Path) -> str:
    """The sha256 of a file's bytes."""
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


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
        self._sums: dict[Path, tuple[int, int, str]] = {}
        """path -> (size, mtime_ns, sha256) of files already hashed: a file is hashed again
        only when its size or modification time changed."""

    def _sha256(self, path: Path) -> str:
        st = path.stat()
        known = self._sums.get(path)
        if known is not None and known[:2] == (st.st_size, st.st_mtime_ns):
            return known[2]
        digest = file_sha256(path)
        self._sums[path] = (st.st_size, st.st_mtime_ns, digest)
        return digest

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
        try:  # read-only: asking needs no write access (a store on a read-only mount)
            fd = os.open(path, os.O_RDONLY)
        except OSError:
            return False
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            return True
        finally:
            os.close(fd)  # closing releases a lock this call took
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
        """The stage's meta.json; None if absent; ``{"status": "corrupt", ...}`` if it does
        not parse (a damaged file never crashes a reader)."""
        path = self.stage_dir(stage) / "meta.json"
        if not path.exists():
            return None
        try:
            meta = json.loads(path.read_text())
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
            return {"status": "corrupt", "error": f"{path}: unreadable meta.json: {err}"}
        if not isinstance(meta, dict):
            return {"status": "corrupt", "error": f"{path}: meta.json is not a mapping"}
        problem = meta_problem(meta, path)
        if problem:
            return {"status": "corrupt", "error": problem}
        return meta

    def problems(self, stage: Stage, meta: dict[str, Any] | None = None) -> list[str]:
        """Why a stored entry cannot be trusted: an unreadable meta.json, a missing file or
        one whose sha256 differs from the one recorded when it was written."""
        meta = self.read_meta(stage) if meta is None else meta
        if meta is None:
            return []
        if meta.get("status") == "corrupt":
            return [meta["error"]]
        folder = self.stage_dir(stage)
        out = []
        for name, expected in recorded_sums(meta).items():
            path = folder / name
            if not path.exists():
                out.append(f"{path}: missing")
            elif self._sha256(path) != expected:
                out.append(f"{path}: its checksum differs from the one recorded when it was "
                           f"written (a damaged or edited file)")
        return out

    def is_done(self, stage: Stage) -> bool:
        """Finished and intact (a damaged entry is not done: it runs again)."""
        meta = self.read_meta(stage)
        return meta is not None and meta.get("status") == "done" and not self.problems(
            stage, meta)

    def damaged(self, stages) -> dict[str, list[str]]:
        """key -> problems of every stored entry among ``stages`` that fails its checks."""
        out = {}
        for stage in stages:
            problems = self.problems(stage)
            if problems:
                out[stage.key] = problems
        return out

    def load_artifact(self, stage: Stage) -> Any:
        """The stored artifact. CorruptArtifactError if it is missing or its bytes differ
        from the checksum in meta.json (damage: run the stage again); ArtifactError naming
        the stage and the reason if intact bytes no longer unpickle."""
        return self._load_artifact(self.stage_dir(stage), self.read_meta(stage),
                                   f"{stage.key} ({stage.label})")

    def load_stage_artifact(self, key: str) -> Any:
        """The artifact of the demos / fit / train stage ``key``, checked as
        :meth:`load_artifact` checks it (for readers that know only the key)."""
        folder = self.dir / "stages" / key
        meta = json.loads((folder / "meta.json").read_text())
        return self._load_artifact(folder, meta, key)

    def _load_artifact(self, folder: Path, meta: dict[str, Any] | None, name: str) -> Any:
        path = folder / "artifact.pkl"
        if is_pruned(meta):
            raise PrunedArtifactError(
                f"the artifact of stage {name} was pruned (`bench prune`): its meta, log and "
                f"training record are kept, its {meta['pruned']['bytes']} bytes are not. "
                f"`bench run` recomputes it (same key, same numbers) when a stage still to "
                f"run needs it; to rebuild it now, delete {folder} and run the experiment "
                f"again")
        try:
            expected = recorded_sums(meta or {}).get("artifact.pkl")
            if expected is not None and self._sha256(path) != expected:  # cached if checked
                raise CorruptArtifactError(f"{path}: its checksum differs from the one "
                                           f"recorded when it was written (a damaged file)")
            blob = path.read_bytes()
        except OSError as err:
            raise CorruptArtifactError(f"{path}: {type(err).__name__}: {err}") from err
        try:
            return moved.loads(blob)  # our own store, written by this or an older layout
        except Exception as err:  # noqa: BLE001 - reported with the stage, never hidden
            raise ArtifactError(
                f"the stored artifact of stage {name} no longer loads: "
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

    def adopt(self, stages, copy: bool = True) -> dict[str, str]:
        """Copy every stage of ``stages`` that is not done here but is done and intact in a
        sibling experiment of the same results folder (same key: same numbers, whichever
        experiment computed it). Returns key -> the experiment it came from. Each folder is
        copied under ``.tmp/`` and renamed into place, so this store stays self-contained;
        ``copy=False`` only says what would be copied."""
        if not self.dir.parent.is_dir():
            return {}
        siblings = sorted(p for p in self.dir.parent.iterdir()
                          if p.is_dir() and p != self.dir and (p / "experiment.yaml").exists())
        stores = [Store(p.parent, p.name) for p in siblings]
        out: dict[str, str] = {}
        for stage in stages:
            if self.is_done(stage):
                continue
            # an intact copy first: a pruned one serves only while nothing needs its artifact
            for other in sorted(stores, key=lambda o: is_pruned(o.read_meta(stage))):
                if not other.is_done(stage):
                    continue
                out[stage.key] = other.experiment_id
                if not copy:
                    break
                tmp = self.dir / ".tmp" / uuid.uuid4().hex
                tmp.parent.mkdir(parents=True, exist_ok=True)
                shutil.copytree(other.stage_dir(stage), tmp)
                self._publish(tmp, self.stage_dir(stage))
                if not self.is_done(stage):  # the sibling replaced it meanwhile: compute it
                    self.discard(stage)
                    del out[stage.key]
                break
        return out

    def prune(self, stage: Stage) -> int:
        """Drop the artifact of a finished, intact demos / fit / train stage, keeping its
        meta (marked ``pruned``), log and training record; returns the bytes freed (0 if
        there is nothing to drop). The meta is rewritten before the file goes, so a killed
        prune leaves the entry whole, pruned or not."""
        if stage.kind == "evaluate":
            raise ValueError(f"{stage.key}: an evaluation is a run's record, never pruned")
        meta = self.read_meta(stage)
        if meta is None or meta.get("status") != "done" or is_pruned(meta) or \
                self.problems(stage, meta):
            return 0
        path = self.stage_dir(stage) / "artifact.pkl"
        files = dict(meta.get("files") or {})
        sha = files.pop("artifact.pkl", None) or meta.pop("artifact_sha256", None)
        size = path.stat().st_size
        write_meta(path.parent / "meta.json",
                   {**meta, "files": files, "pruned": {"artifact.pkl": sha, "bytes": size}})
        path.unlink()
        return size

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
        episodes = meta.get("episodes")
        meta = {k: v for k, v in meta.items() if k not in ("log", "episodes")}
        meta["files"] = {"artifact.pkl": hashlib.sha256(blob).hexdigest()}
        if episodes:
            pd.DataFrame(episodes).to_parquet(tmp / EPISODES, index=False)
            meta["files"][EPISODES] = file_sha256(tmp / EPISODES)
            meta["episodes"] = len(episodes)
        write_meta(tmp / "meta.json", {**meta, "label": stage.label, "spec": stage.payload(),
                                       "code": stage.code})
        self._publish(tmp, self.stage_dir(stage))

    def load_episodes(self, key: str) -> pd.DataFrame | None:
        """The per-episode scalars a training stage logged (``Context.log_episode``), one
        row an episode; None if it logged none. CorruptArtifactError if the file differs
        from its recorded checksum."""
        folder = self.dir / "stages" / key
        path = folder / EPISODES
        if not path.exists():
            return None
        try:
            meta = json.loads((folder / "meta.json").read_text())
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
            raise CorruptArtifactError(f"{folder / 'meta.json'}: unreadable ({err})") from None
        if (problem := meta_problem(meta, folder / "meta.json")) is not None:
            raise CorruptArtifactError(problem)
        expected = recorded_sums(meta).get(EPISODES)
        if expected is not None and self._sha256(path) != expected:
            raise CorruptArtifactError(f"{path}: its checksum differs from the one recorded "
                                       f"when it was written (a damaged file)")
        return pd.read_parquet(path)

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
        meta["files"] = {p.relative_to(tmp).as_posix(): file_sha256(p)
                         for p in sorted(tmp.rglob("*")) if p.is_file() and p.name != "log.txt"}
        write_meta(tmp / "meta.json", {**meta, "run_id": run_id(stage), "upstream": upstream,
                                       "code": stage.code})
        self._publish(tmp, self.stage_dir(stage))

    # -- the runs table ------------------------------------------------------------------
    def runs_table(self, plan: Plan) -> pd.DataFrame:
        """One row per cell of ``plan``: status, grid values and metrics (from the folders)."""
        exp = plan.experiment
        return pd.DataFrame([
            self._row(plan.stages[key], {"experiment": exp.name, "profile": exp.profile,
                                         "task": cell.task, "method": cell.method,
                                         "seed": cell.seed, "axes": cell.axes}, list(exp.grid))
            for cell, key in zip(plan.cells, plan.cell_keys, strict=True)])

    def stored_runs_table(self, axes: list[str]) -> pd.DataFrame:
        """One row per run folder, read from the folder alone (its ``spec.json`` names the
        cell): no plan, no task built, no input file read. Where several folders hold one
        cell (runs at different code), the one that started last stands for it."""
        rows = []
        for folder in sorted(p for p in (self.dir / "runs").glob("*") if p.is_dir()):
            try:
                cell = json.loads((folder / "spec.json").read_text())
                payload = cell["stage"]
                stage = Stage("evaluate", payload["key"], payload["task"], {},
                              payload["seed"], payload["method"])
            except (OSError, UnicodeDecodeError, ValueError, KeyError, TypeError) as err:
                rows.append({"experiment": self.experiment_id, "run_id": folder.name,
                             "status": "corrupt", "error": f"{folder}/spec.json: {err}"})
                continue
            row = self._row(stage, cell, axes)
            row["_started"] = (self.read_meta(stage) or {}).get("started_at") or 0.0
            rows.append(row)
        table = pd.DataFrame(rows)
        if table.empty or "_started" not in table:
            return table.drop(columns="_started", errors="ignore")
        cell_of = table[["task", "method", "seed", *[a for a in axes if a in table]]]
        cell = ["|".join(map(str, values)) for values in cell_of.itertuples(index=False)]
        latest = table.assign(_cell=cell).sort_values("_started", kind="stable")
        latest = latest.drop_duplicates("_cell", keep="last").sort_index()
        return latest.drop(columns=["_cell", "_started"]).reset_index(drop=True)

    def _row(self, stage: Stage, cell: dict[str, Any], axes: list[str]) -> dict[str, Any]:
        """A cell's row: its status, grid values and metrics, from its run folder."""
        row: dict[str, Any] = {
            "experiment": cell.get("experiment"), "profile": cell.get("profile"),
            "task": cell.get("task"), "method": cell.get("method"), "seed": cell.get("seed"),
            "status": "pending", "run_id": run_id(stage),
        }
        given = {**axes_of_stage(cell.get("stage") or {}, axes), **(cell.get("axes") or {})}
        for axis in axes:  # empty: the axis does not apply; "null": it sets None
            row[axis] = "null" if axis in given and given[axis] is None else given.get(axis)
        meta = self.read_meta(stage)
        if meta is None:
            return row
        problems = self.problems(stage, meta)
        if problems:  # never use a damaged entry; the next run repeats it
            row["status"], row["error"] = "corrupt", problems[0]
            return row
        row["status"] = meta.get("status", "corrupt")
        row["error"] = (meta.get("error") or "").strip().splitlines()[-1:] or [None]
        row["error"] = row["error"][0]
        row["wall_time_s"] = meta.get("wall_s")
        metrics_path = self.stage_dir(stage) / "metrics.json"
        if row["status"] == "done" and metrics_path.exists():
            try:
                row.update(read_metrics(metrics_path))
            except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
                row["status"] = "corrupt"
                row["error"] = f"{metrics_path}: unreadable: {err}"
        row.update(stage_columns(meta))
        return row

    def write_runs_table(self, plan: Plan) -> pd.DataFrame:
        """Rebuild ``runs.parquet`` from the run folders (atomic)."""
        table = _uniform_axes(self.runs_table(plan), plan.experiment.grid)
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
            if isinstance(value, str):
                value = NON_FINITE.get(value, value)
            row[f"{kind}.{name}"] = float("nan") if value is None else value
        row["time_limit"] += bool(info.get("time_limit"))
    return row


def read_runs(exp_dir: str | Path) -> pd.DataFrame:
    """The runs table of an experiment folder at the code checked out now: the plan's cells,
    each the run of its current key (pending where there is none): progress, what a
    ``bench run`` would leave to do. :func:`stored_runs` is what the store holds (what
    ``bench status`` and the report read).

    Where the experiment cannot be planned here (a task's input file is not on this
    machine, a plug-in is gone) or none of its run folders has a key of that plan (the code
    changed since), the table is :func:`stored_runs`'s, with the reason in
    ``attrs["read_from_folders"]``."""
    from bench import spec
    from bench.engine.plan import build

    exp_dir = Path(exp_dir)
    saved_spec = _saved_experiment(exp_dir)
    store = Store(exp_dir.parent, exp_dir.name)
    try:
        plan = build(spec.load(exp_dir / "experiment.yaml"))
    except spec.SpecError as err:
        table = stored_runs(exp_dir)
        table.attrs["read_from_folders"] = f"the experiment cannot be planned here ({err})"
        return table
    table = _uniform_axes(store.runs_table(plan), plan.experiment.grid)
    folders = list((exp_dir / "runs").glob("*/meta.json"))
    if folders and (table["status"] == "pending").all():
        table = stored_runs(exp_dir, saved_spec)
        table.attrs["read_from_folders"] = ("none of its run folders has a stage key of the "
                                            "code checked out now (`bench verify` names what "
                                            "changed)")
    return table


def _saved_experiment(exp_dir: Path) -> dict[str, Any]:
    saved = exp_dir / "experiment.yaml"
    if not saved.exists():
        raise FileNotFoundError(f"{exp_dir} holds no experiment.yaml: run the experiment "
                                f"first (bench run FILE --results {exp_dir.parent})")
    return yaml.safe_load(saved.read_text()) or {}


def axes_of_stage(payload: dict[str, Any], axes: list[str]) -> dict[str, Any]:
    """The value of each grid axis that applies to a stage, read from its payload (the
    parameters its key was made of): ``plugin.param`` from that task's or method's
    parameters, a bare ``param`` from the method's, else the task's. A run folder copied from
    another experiment (:meth:`Store.adopt`, same key) names the axes of that experiment in
    its spec; its payload holds every value."""
    out: dict[str, Any] = {}
    task_params = payload.get("task_params") or {}
    method_params = payload.get("method_params") or {}
    for axis in axes:
        plugin, _, param = axis.rpartition(".")
        if plugin:
            params = task_params if plugin == payload.get("task") else \
                method_params if plugin == payload.get("method") else {}
        else:
            params = method_params if param in method_params else task_params
        if param in params:
            out[axis] = params[param]
    return out


def stored_runs(exp_dir: str | Path, saved_spec: dict[str, Any] | None = None) -> pd.DataFrame:
    """The runs table of what an experiment folder holds, read from the store alone (no
    plan, no task built, no input file read; what ``bench report`` reads): a row per cell of
    the saved experiment that has a run folder (:meth:`Store.stored_runs_table`: the newest
    run of a cell stands for it), then the cells that ``runs.parquet`` lists as pending;
    cells of an earlier grid are left out; in the experiment's order (its tasks and
    methods as listed, then the grid's values, then the seeds). Whether a run is current at
    the code checked out now is ``bench verify``'s question."""
    exp_dir = Path(exp_dir)
    saved_spec = _saved_experiment(exp_dir) if saved_spec is None else saved_spec
    grid = {a: v for a, v in (saved_spec.get("grid") or {}).items()}
    axes = [a for a in grid if a != "seed"]
    store = Store(exp_dir.parent, exp_dir.name)
    table = store.stored_runs_table(axes)
    pending = _pending_cells(exp_dir, table, axes)
    if not pending.empty:
        table = pd.concat([table, pending], ignore_index=True)
    if table.empty or "method" not in table:
        return _uniform_axes(table, [a for a in axes if a in table])
    table = table[_in_experiment(table, saved_spec, axes)]
    order = {"task": list(saved_spec.get("tasks") or {}),
             "method": list(saved_spec.get("methods") or {}),
             **{a: list(v) for a, v in grid.items() if isinstance(v, list)}}

    def rank(column: pd.Series) -> pd.Series:
        known = order.get(str(column.name))
        if known is None:
            return column
        return column.map(lambda v: known.index(v) if v in known else len(known))

    by = [c for c in ("task", "method", *axes, "seed") if c in table]
    table = table.sort_values(by, key=rank, kind="stable").reset_index(drop=True)
    return _uniform_axes(table, [a for a in axes if a in table])


def _in_experiment(table: pd.DataFrame, saved_spec: dict[str, Any], axes: list[str]
                   ) -> pd.Series:
    """Which rows are cells of the saved experiment (a corrupt folder, which names no cell,
    is kept so that the report lists it)."""
    grid = saved_spec.get("grid") or {}

    def within(column: str, allowed) -> pd.Series:
        if column not in table or allowed is None:
            return pd.Series(True, index=table.index)
        allowed = list(allowed)

        def ok(v: Any) -> bool:
            if v is None or (isinstance(v, float) and math.isnan(v)):
                return True  # the axis does not apply to this method
            return (None in allowed) if v == "null" else (v in allowed or str(v) in
                                                           map(str, allowed))
        return table[column].map(ok)

    keep = within("task", saved_spec.get("tasks")) & within("method", saved_spec.get("methods"))
    keep &= within("seed", grid.get("seed"))
    for axis in axes:
        values = grid.get(axis)
        keep &= within(axis, values if isinstance(values, list) else None)
    return keep | (table["status"] == "corrupt")


def _pending_cells(exp_dir: Path, folders: pd.DataFrame, axes: list[str]) -> pd.DataFrame:
    """The cells that ``runs.parquet`` lists (those the last run planned) and no run folder
    holds, as pending: never reached, or their folder is gone (the file is a convenience
    copy; its metrics are not used). A cell whose run of an earlier code a folder holds is
    that run. None where the file is missing or unreadable."""
    path = exp_dir / "runs.parquet"
    try:
        saved = pd.read_parquet(path) if path.exists() else None
    except (OSError, ValueError):
        return pd.DataFrame()
    if saved is None or not {"status", "run_id", "task", "method", "seed"} <= set(saved):
        return pd.DataFrame()
    columns = [c for c in ("experiment", "profile", "task", "method", "seed", "run_id", *axes)
               if c in saved]
    rows = saved[columns].assign(status="pending")
    if folders.empty or "method" not in folders:
        return rows.reset_index(drop=True)
    identity = ["task", "method", "seed", *(a for a in axes if a in rows and a in folders)]

    def cells(frame: pd.DataFrame) -> list[str]:
        return ["|".join("" if pd.isna(v) else str(v) for v in values)
                for values in frame[identity].itertuples(index=False)]

    held = set(cells(folders[folders["status"] != "corrupt"]))
    return rows[[c not in held for c in cells(rows)]].reset_index(drop=True)


def _uniform_axes(table: pd.DataFrame, grid) -> pd.DataFrame:
    """An axis setting parameters of several types becomes text (parquet needs one type);
    the cells the axis does not apply to stay empty."""
    def missing(v: Any) -> bool:  # a method the axis does not apply to
        return v is None or (isinstance(v, float) and math.isnan(v))

    for axis in grid:
        kinds = {type(v) for v in table[axis] if not missing(v)}
        if len(kinds) > 1 and not kinds <= {int, float}:
            table[axis] = [None if missing(v) else str(v) for v in table[axis]]
    return table
