"""An experiment folder -> the data of its report, the files
:mod:`bench.reporting.report` renders from.

Beside the report's markdown:

- ``runs.csv``: a row per cell and seed (:func:`runs_data`);
- ``report.json``: the experiment as run, the provenance of its runs (commits, machines,
  versions), what the registry says of its tasks and methods (metric directions, flags)
  and what only the store or a built task can say (the pivot's described rows);
- ``data/<task>-decision-time.csv``: each row's per-step decision times (median, p95, steps);
- ``data/<task>-curves.csv``: the learning curves' mean and 95% t-band per row;
- ``data/<task>-figure-<name>.csv``: the task's own figures' data (``Task.report_data``).

Nothing here is an artifact: a report's data stays within a few hundred kB, and
``bench report --from REPORT_DIR`` renders the same markdown and figures from it alone.
"""

from __future__ import annotations

import datetime as dt
import json
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from bench.core import registry
from bench.engine.provenance import machine_kind
from bench.reporting import curves, pivot
from bench.spec import profiles
from bench.storage.results import Results
from bench.storage.store import ArtifactError, meta_verified

SHAPES_RESULTS = False
"""Report data only: out of every stage key (:func:`bench.core.registry.shapes_results`)."""

FORMAT = 1
"""The version of the layout above; :func:`load` refuses another."""

CURVE_POINTS = 100
"""The most points a learning curve keeps in the report's data (a smoothed line)."""

DATA_DIRS = ("tables", "data")
"""The folders a collection rewrites whole (a stale file of an earlier render goes)."""


class ReportDataError(ValueError):
    """A report folder without readable data (``runs.csv`` and ``report.json``)."""


def runs_data(df: pd.DataFrame, exp_dir: Path) -> pd.DataFrame:
    """One row per cell and seed: the runs table (task, method, seed, grid values, status,
    every scalar metric and stage diagnostic) with the cell's parameters (as JSON), the key
    of each stage it used, its commit, and the kind of machine and wall time of each stage."""
    results = Results(exp_dir)
    extra = []
    for rid in df["run_id"]:
        spec, meta = results.run_spec(rid) or {}, results.run_meta(rid) or {}
        if meta.get("status") == "corrupt":
            meta = {}
        row: dict[str, Any] = {
            "task_params": json.dumps(spec.get("task_params"), sort_keys=True, default=str),
            "method_params": json.dumps(spec.get("method_params"), sort_keys=True,
                                        default=str),
            "commit": (meta.get("git") or {}).get("commit"),
            "key.evaluate": meta.get("key"),
            "machine.evaluate": machine_kind(meta.get("machine")) if meta else None,
            "wall_s.evaluate": meta.get("wall_s"),
        }
        for kind, up in (meta.get("upstream") or {}).items():
            row[f"key.{kind}"] = up.get("key")
            row[f"machine.{kind}"] = machine_kind(up.get("machine"))
            row[f"wall_s.{kind}"] = up.get("wall_s")
        extra.append(row)
    data = pd.concat([df.reset_index(drop=True), pd.DataFrame(extra)], axis=1)
    return data[[c for c in data.columns if not data[c].map(
        lambda v: isinstance(v, list | dict | np.ndarray)).any()]]


def read_runs_csv(path: Path) -> pd.DataFrame:
    """``runs.csv`` as written (floats to the last digit)."""
    return pd.read_csv(path, low_memory=False)


def provenance(exp_dir: Path, run_ids: list[str]) -> dict[str, Any]:
    """The commits, hosts, executors, Python and package versions of the runs, for each
    kind of machine the runs and stages computed on it, and the runs whose record carries no
    checksum (``unverified``: written before records had one), and every stage a run used
    that ran again after its worker died (``retried``)."""
    out: dict[str, set] = {"commit": set(), "host": set(), "executor": set(), "python": set()}
    versions: dict[str, set] = {}
    machines: dict[str, dict[str, list[str]]] = {}  # kind -> run id -> its stages there
    results = Results(exp_dir)
    unverified: list[str] = []
    retried: list[dict[str, Any]] = []
    for rid in run_ids:
        meta = results.run_meta(rid)
        if meta is None or meta.get("status") == "corrupt":
            continue
        if not meta_verified(meta):
            unverified.append(rid)
        stages = {**(meta.get("upstream") or {}), "evaluate": meta}
        for kind, stage in stages.items():
            machines.setdefault(machine_kind(stage.get("machine")), {}) \
                .setdefault(rid, []).append(kind)
            if stage.get("retries"):
                tries = stage["retries"]
                retried.append({"run": rid, "stage": kind,
                                "key": stage.get("key") or meta.get("key"),
                                "times": len(tries),
                                "error": str((tries[-1] or {}).get("error", ""))[:300]})
        git = meta.get("git") or {}
        if git.get("commit"):
            out["commit"].add(git["commit"][:10] + (" (dirty)" if git.get("dirty") else ""))
        for key in ("host", "executor", "python"):
            if meta.get(key):
                out[key].add(str(meta[key]))
        for name, version in (meta.get("versions") or {}).items():
            versions.setdefault(name, set()).add(version)
    return {**{k: sorted(v) for k, v in out.items()},
            "versions": sorted(f"{k} {'/'.join(sorted(v))}" for k, v in sorted(versions.items())),
            "machines": machines, "unverified": unverified, "retried": retried}


def _plugin_info(tasks: list[str], methods: list[str], spec: dict[str, Any]) -> dict[str, Any]:
    """What the registry declares that the report uses: metric directions, and per task its
    flags (the paper's ``*``), its conditional metrics and the evaluation episodes."""
    from bench.spec import HARNESS_METRICS

    directions = dict(HARNESS_METRICS)
    info: dict[str, Any] = {}
    for name in tasks:
        try:
            cls = registry.get_task(name)
        except registry.UnknownPluginError:
            info[name] = {"flags": {}, "conditional": {}, "eval_episodes": None}
            continue
        directions.update(cls.metrics)
        info[name] = {"flags": {k: list(v) for k, v in cls.flags.items()},
                      "conditional": dict(cls.conditional_metrics),
                      "eval_episodes": profiles.settings_for(
                          spec["profile"], cls.settings, spec.get("settings"))["eval_episodes"]}
    for name in methods:
        try:
            directions.update(registry.get_method(name).metrics)
        except registry.UnknownPluginError:
            continue
    return {"directions": directions, "tasks": info}


def _decision_times(tdf: pd.DataFrame, axes: list[str], results: Results) -> pd.DataFrame:
    """Per row of the report: median and p95 of every timed ``act()`` of its runs (pooled)."""
    from bench.reporting.report import label_groups

    rows = []
    for label, point, group in label_groups(tdf, axes):
        times = results.step_times(group["run_id"])
        rows.append({"row": label, "method": group["method"].iloc[0], **point,
                     "median_s": float(np.median(times)) if times.size else np.nan,
                     "p95_s": float(np.percentile(times, 95)) if times.size else np.nan,
                     "steps": int(times.size)})
    return pd.DataFrame(rows)


def _curves(tdf: pd.DataFrame, axes: list[str], results: Results) -> pd.DataFrame:
    """Per row that trained: the distinct training curves' mean and 95% t-band, each curve
    first smoothed over ``length // 50`` episodes (:func:`bench.reporting.curves.band`), at
    :data:`CURVE_POINTS` evenly spaced episodes at most (the first and the last among them)."""
    from bench.reporting.report import label_groups

    parts, damaged = [], []
    for label, _, group in label_groups(tdf, axes):
        try:
            found = curves.training_curves(results, group["run_id"])
        except ArtifactError as err:  # that row's curve is left out, named; the rest drawn
            damaged.append(f"{label}: {err}")
            continue
        if not found:
            continue
        length = min(c.size for c in found)
        window = max(1, length // 50)
        mean, low, high = curves.band(found, window)
        keep = np.unique(np.linspace(0, mean.size - 1, min(mean.size, CURVE_POINTS))
                         .round().astype(int))  # the figure's points, not every episode
        parts.append(pd.DataFrame({"row": label, "curves": len(found),
                                   "episode": np.arange(window, length + 1)[keep],
                                   "mean": mean[keep], "low": low[keep],
                                   "high": high[keep]}))
    frame = pd.concat(parts, ignore_index=True) if parts else pd.DataFrame()
    frame.attrs["damaged"] = damaged
    return frame


def _described(tdf: pd.DataFrame, spec: dict[str, Any], axes: list[str],
               results: Results) -> list[list[Any]]:
    """The pivot's ``describe`` columns per row value, read from the built task: [[value,
    {column: text}], ...] (empty without a pivot that describes)."""
    cfg = (spec.get("report") or {}).get("pivot")
    if not cfg or not cfg.get("describe"):
        return []
    described = pivot.describe_rows(tdf, cfg, axes, results.task)
    return [[_plain(v), texts] for v, texts in described.items()]


def _plain(value: Any) -> Any:
    return value.item() if isinstance(value, np.generic) else value


def collect(exp_dir: str | Path, out: str | Path) -> Path:
    """Write the report data of the experiment folder ``exp_dir`` into ``out`` (the files of
    the module's docstring); returns ``out``."""
    from bench.reporting.report import prepared, task_frames

    exp_dir, out = Path(exp_dir), Path(out)
    results = Results(exp_dir)
    df, spec = results.runs(), results.experiment()
    out.mkdir(parents=True, exist_ok=True)
    for name in DATA_DIRS:
        shutil.rmtree(out / name, ignore_errors=True)
    (out / "data").mkdir()
    runs_data(prepared(df, spec), exp_dir).to_csv(out / "runs.csv", index=False)
    # the groups below are those the renderer forms from runs.csv as read back
    read = prepared(read_runs_csv(out / "runs.csv"), spec)
    axes = [a for a in (spec.get("grid") or {}) if a != "seed"]
    tasks = list(dict.fromkeys(read["task"]))
    meta: dict[str, Any] = {
        "format": FORMAT, "experiment": spec,
        "provenance": provenance(exp_dir, list(df["run_id"])),
        "generated": dt.datetime.now(dt.UTC).strftime("%Y-%m-%d %H:%M UTC"),
        **_plugin_info(tasks, list(dict.fromkeys(read["method"])), spec),
    }
    for task, tdf in task_frames(read):
        info = meta["tasks"][task]
        if tdf.empty:
            continue
        info["described"] = _described(tdf, spec, axes, results)
        _decision_times(tdf, axes, results).to_csv(
            out / "data" / f"{task}-decision-time.csv", index=False)
        frame = _curves(tdf, axes, results)
        info["curves_damaged"] = frame.attrs.get("damaged", [])
        if not frame.empty:
            frame.to_csv(out / "data" / f"{task}-curves.csv", index=False, float_format="%.6g")
        info["figures"], info["figures_note"] = [], None
        try:
            data = registry.get_task(task).report_data(tdf, exp_dir)
        except registry.UnknownPluginError:
            data = {}
        except Exception as err:  # noqa: BLE001 - a task not buildable here (an input file)
            data = {}
            info["figures_note"] = (f"{type(err).__name__}: "
                                    f"{str(err).splitlines()[0] if str(err) else ''}")
        for name, frame in data.items():
            frame.to_csv(out / "data" / f"{task}-figure-{name}.csv", index=False)
            info["figures"].append(name)
    (out / "report.json").write_text(json.dumps(meta, indent=1, default=str)
                                     + "\n")
    return out


def load(report_dir: str | Path) -> tuple[pd.DataFrame, dict[str, Any]]:
    """(runs.csv, report.json) of a report folder; :class:`ReportDataError` naming the file
    and the reason where either is missing, unreadable or of another format."""
    report_dir = Path(report_dir)
    meta_file, runs_file = report_dir / "report.json", report_dir / "runs.csv"
    for path in (runs_file, meta_file):
        if not path.is_file():
            raise ReportDataError(f"{path}: missing (a report folder holds the data of "
                                  f"`bench report`: runs.csv and report.json)")
    try:
        meta = json.loads(meta_file.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise ReportDataError(f"{meta_file}: not readable JSON ({err})") from err
    found = meta.get("format") if isinstance(meta, dict) else None
    if found != FORMAT:
        raise ReportDataError(f"{meta_file}: format {found!r}, this version reads format "
                              f"{FORMAT}")
    try:
        df = read_runs_csv(runs_file)
    except (OSError, UnicodeDecodeError, pd.errors.ParserError,
            pd.errors.EmptyDataError) as err:
        raise ReportDataError(f"{runs_file}: not a readable CSV table ({err})") from err
    missing = {"task", "method", "seed", "status", "run_id"} - set(df.columns)
    if missing:
        raise ReportDataError(f"{runs_file}: no column {', '.join(sorted(missing))}")
    return df, meta


def frame(report_dir: Path, name: str) -> pd.DataFrame | None:
    """``data/<name>.csv`` of a report folder (None: not there)."""
    path = Path(report_dir) / "data" / f"{name}.csv"
    if not path.is_file():
        return None
    try:
        return pd.read_csv(path)
    except pd.errors.EmptyDataError:
        return pd.DataFrame()
