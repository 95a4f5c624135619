"""The report data of an experiment run in parts -> the data of the whole.

A grid too long for one machine session runs in parts: one experiment name per part, the
same file, a subset of the grid (``--set "grid={seed: [0, 1], ...}" --set name=<part>``),
each part's report data committed (:mod:`bench.reporting.collect`). :func:`merge` writes the
whole's data from the parts' alone (``bench report --from PART --from PART ... --out DIR``):

- ``runs.csv``: every part's rows, exact; a run in two parts must have the same stage key;
- ``report.json``: the parts' experiment, equal in every field but ``name``, ``grid`` and
  ``overrides``; its grid the union of the parts' values in the order they come; the
  provenance the union of the parts';
- ``data/<task>-curves.csv``: a row trained in one part as it is; a row in several parts
  pooled exactly from each part's curve count n_j, mean m_j and t-band (s_j from the band's
  half width), S^2 = (sum (n_j - 1) s_j^2 + sum n_j (m_j - M)^2) / (N - 1);
- ``data/<task>-decision-time.csv``: a row timed in one part as it is; a row in several
  parts gets the steps-weighted mean of the parts' median and p95, which is not the quantile
  of the pooled steps (their times are not in the data), and the README says so;
- ``data/<task>-figure-<name>.csv``: a frame that is the same in every part once; one that
  differs (a chosen seed's episode, a per-run picture) from the first part that has it, and
  the README says which; a frame that is a function of the runs alone (the gap closed by
  city of AV) the task computes again on the whole's runs (``Task.merged_report_data``).

Stage keys do not depend on the grid, so a part's numbers are those the whole grid would
give on the same machine kind.
"""

from __future__ import annotations

import datetime as dt
import json
import math
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import scipy.stats as sps

from bench.reporting import collect
from bench.reporting.collect import FORMAT, ReportDataError
from bench.reporting.stats import CONFIDENCE

SHAPES_RESULTS = False
"""Report data only: out of every stage key (:func:`bench.core.registry.shapes_results`)."""

PART_FIELDS = ("name", "grid", "overrides")
"""The experiment fields in which the parts of one grid may differ."""


def merge(parts: list[str | Path], out: str | Path, name: str | None = None) -> Path:
    """Write the whole's report data (``runs.csv``, ``report.json``, ``data/``) into ``out``
    from the parts' report folders; returns ``out``. :class:`ReportDataError` names the part
    and the field where the parts are not one grid, before anything is written."""
    parts = [Path(p) for p in parts]
    if len(parts) < 2:
        raise ReportDataError("merge: give two parts or more (one part is a report already)")
    if len({p.resolve() for p in parts}) < len(parts):
        raise ReportDataError("merge: a part is given twice")
    out = Path(out)
    if any(out.resolve() == p.resolve() for p in parts):
        raise ReportDataError(f"merge: the output folder {out} is one of the parts")
    loaded = [collect.load(p) for p in parts]
    spec = _whole_spec(parts, [meta["experiment"] for _, meta in loaded], name)
    runs = _runs(parts, [df for df, _ in loaded], spec["name"])
    meta = _whole_meta(parts, [m for _, m in loaded], spec)
    axes = [a for a in spec["grid"] if a != "seed"]
    by_part = {part: _row_runs(df, m["experiment"], axes)
               for part, (df, m) in zip(parts, loaded, strict=True)}
    whole = _row_runs(runs, spec, axes)
    tasks_runs = _task_runs(runs, spec)
    frames = {}  # data/<file>.csv of the whole, by file stem
    for task, info in meta["tasks"].items():
        rows = {part: tasks.get(task, {}) for part, tasks in by_part.items()}
        order = list(whole.get(task, {}))
        frames[f"{task}-curves"] = _in_order(
            _pooled_curves(parts, f"{task}-curves", rows), order)
        times, pooled = _pooled_times(parts, f"{task}-decision-time", rows)
        frames[f"{task}-decision-time"] = _in_order(times, order)
        info["pooled_decision_times"] = pooled
        info["figures_from"] = {}
        for figure in info["figures"]:
            frame, source = _figure(parts, f"{task}-figure-{figure}")
            frames[f"{task}-figure-{figure}"] = frame
            if source is not None:
                info["figures_from"][figure] = source
        for figure, frame in _merged_figures(task, tasks_runs.get(task), spec,
                                             info).items():
            frames[f"{task}-figure-{figure}"] = frame
            info["figures_from"].pop(figure, None)
            if figure not in info["figures"]:
                info["figures"].append(figure)
    out.mkdir(parents=True, exist_ok=True)
    for stale in collect.DATA_DIRS:
        shutil.rmtree(out / stale, ignore_errors=True)
    (out / "data").mkdir()
    runs.to_csv(out / "runs.csv", index=False)
    for stem, frame in frames.items():
        if frame is not None and not frame.empty:
            frame.to_csv(out / "data" / f"{stem}.csv", index=False, float_format="%.6g"
                         if stem.endswith("-curves") else None)
    (out / "report.json").write_text(json.dumps(meta, indent=1, default=str) + "\n")
    return out


def _whole_spec(parts: list[Path], specs: list[dict[str, Any]],
                name: str | None) -> dict[str, Any]:
    """The parts' experiment with the grid of all of them; the parts must agree elsewhere."""
    first = specs[0]
    for part, spec in zip(parts[1:], specs[1:], strict=True):
        for key in sorted(set(first) | set(spec)):
            if key not in PART_FIELDS and first.get(key) != spec.get(key):
                raise ReportDataError(f"merge: {part}: field `{key}` differs from {parts[0]}'s "
                                      f"({spec.get(key)!r} against {first.get(key)!r}); the "
                                      f"parts of one grid differ only in "
                                      f"{', '.join(PART_FIELDS)}")
        if set(spec["grid"]) != set(first["grid"]):
            raise ReportDataError(f"merge: {part}: grid axes {sorted(spec['grid'])} against "
                                  f"{parts[0]}'s {sorted(first['grid'])}")
    names = {spec["name"] for spec in specs}
    if name is None and len(names) > 1:
        raise ReportDataError(f"merge: the parts are named {', '.join(sorted(names))}; give "
                              f"the whole's name (--name)")
    grid = {axis: list(dict.fromkeys(v for spec in specs for v in spec["grid"][axis]))
            for axis in first["grid"]}
    common = [o for o in first.get("overrides") or [] if not o.startswith(("grid", "name"))
              and all(o in (spec.get("overrides") or []) for spec in specs)]
    whole = {k: v for k, v in first.items() if k != "overrides"}
    return {**whole, "name": name or first["name"], "grid": grid,
            **({"overrides": common} if common else {})}


def _runs(parts: list[Path], frames: list[pd.DataFrame], name: str) -> pd.DataFrame:
    """All the parts' rows; a run in two parts once, where its evaluation key agrees."""
    rows = pd.concat([df.assign(_part=str(p)) for p, df in zip(parts, frames, strict=True)],
                     ignore_index=True)
    twice = rows[rows.duplicated("run_id", keep=False)]
    for rid, group in twice.groupby("run_id"):
        keys = set(group["key.evaluate"].dropna()) if "key.evaluate" in group else set()
        if len(keys) > 1:
            raise ReportDataError(f"merge: run {rid} is in {', '.join(group['_part'])} with "
                                  f"different evaluation keys ({', '.join(sorted(keys))})")
    rows = rows.drop_duplicates("run_id").drop(columns="_part")
    if "experiment" in rows:
        rows["experiment"] = name
    return rows.reset_index(drop=True)


def _whole_meta(parts: list[Path], metas: list[dict[str, Any]],
                spec: dict[str, Any]) -> dict[str, Any]:
    provs = [m["provenance"] for m in metas]
    prov: dict[str, Any] = {
        key: sorted({v for p in provs for v in p.get(key) or []})
        for key in ("commit", "host", "executor", "python", "versions")}
    machines: dict[str, dict[str, list[str]]] = {}
    for p in provs:
        for kind, runs in (p.get("machines") or {}).items():
            machines.setdefault(kind, {}).update(runs)
    prov["machines"] = machines
    prov["unverified"] = sorted({r for p in provs for r in p.get("unverified") or []})
    prov["retried"] = [r for p in provs for r in p.get("retried") or []]
    directions: dict[str, Any] = {}
    tasks: dict[str, dict[str, Any]] = {}
    for meta in metas:
        directions.update(meta.get("directions") or {})
        for task, info in (meta.get("tasks") or {}).items():
            whole = tasks.setdefault(task, {**info, "described": [], "curves_damaged": [],
                                            "figures": [], "figures_note": None})
            seen = {json.dumps(v[0], default=str) for v in whole["described"]}
            whole["described"] += [v for v in info.get("described") or []
                                   if json.dumps(v[0], default=str) not in seen]
            whole["curves_damaged"] += info.get("curves_damaged") or []
            whole["figures"] += [f for f in info.get("figures") or []
                                 if f not in whole["figures"]]
            whole["figures_note"] = whole["figures_note"] or info.get("figures_note")
    return {"format": FORMAT, "experiment": spec, "provenance": prov,
            "generated": dt.datetime.now(dt.UTC).strftime("%Y-%m-%d %H:%M UTC"),
            "directions": directions, "tasks": tasks,
            "parts": [{"folder": p.name, "experiment": m["experiment"]["name"],
                       "grid": m["experiment"]["grid"], "generated": m.get("generated"),
                       "commits": m["provenance"].get("commit") or []}
                      for p, m in zip(parts, metas, strict=True)]}


def _row_runs(df: pd.DataFrame, spec: dict[str, Any],
              axes: list[str]) -> dict[str, dict[str, frozenset[str]]]:
    """Per task, each report row of the runs table ``df`` and the runs it holds, in the
    order its report has the rows."""
    from bench.reporting.report import label_groups, prepared, task_frames

    return {task: {label: frozenset(group["run_id"])
                   for label, _, group in label_groups(tdf, axes)}
            for task, tdf in task_frames(prepared(df, spec)) if not tdf.empty}


def _task_runs(df: pd.DataFrame, spec: dict[str, Any]) -> dict[str, pd.DataFrame]:
    """The whole's runs of each task, prepared as the report reads them."""
    from bench.reporting.report import prepared, task_frames

    return {task: tdf for task, tdf in task_frames(prepared(df, spec)) if not tdf.empty}


def _merged_figures(task: str, runs: pd.DataFrame | None, spec: dict[str, Any],
                    info: dict[str, Any]) -> dict[str, pd.DataFrame]:
    """``Task.merged_report_data`` on the whole's runs of ``task`` (none for a task not
    registered here, or without runs)."""
    from bench.core import registry

    if runs is None:
        return {}
    try:
        plugin = registry.get_task(task)
    except registry.UnknownPluginError:
        return {}
    described = {value: texts for value, texts in info.get("described") or []}
    try:
        frames = plugin.merged_report_data(runs, spec, described)
    except ValueError as err:  # the parts' data cannot give the frame: say so, write nothing
        raise ReportDataError(f"merge: task {task}: {err}") from err
    return {name: frame for name, frame in frames.items()
            if frame is not None and len(frame)}


def _in_order(frame: pd.DataFrame | None, order: list[str]) -> pd.DataFrame | None:
    """``frame``'s rows by their ``row`` in ``order`` (stable within a row)."""
    if frame is None or frame.empty:
        return frame
    rank = {label: i for i, label in enumerate(order)}
    return frame.iloc[np.argsort([rank.get(r, len(rank)) for r in frame["row"]],
                                 kind="stable")].reset_index(drop=True)


def _frames(parts: list[Path], stem: str,
            rows: dict[Path, dict[str, frozenset[str]]]) -> list[tuple[Path, pd.DataFrame]]:
    """Each part's ``data/<stem>.csv`` without the rows whose runs an earlier part gave; a
    row that shares some runs with an earlier part's, not all, is refused."""
    seen: dict[str, tuple[Path, frozenset[str]]] = {}
    out = []
    for part in parts:
        frame = collect.frame(part, stem)
        if frame is None or frame.empty:
            continue
        dropped = set()
        for label in dict.fromkeys(frame["row"]):
            runs = rows[part].get(label)
            if not runs:
                raise ReportDataError(f"merge: {part}: data/{stem}.csv has a row {label!r} "
                                      f"that no done run of its runs.csv makes")
            if label not in seen:
                seen[label] = (part, runs)
                continue
            first, before = seen[label]
            if runs <= before:
                dropped.add(label)  # the same runs as an earlier part's: one copy
            elif runs & before:
                raise ReportDataError(f"merge: row {label!r} holds some of the same runs in "
                                      f"{first} and {part}, not all; the parts of one grid "
                                      f"share a cell whole or not at all")
            else:
                seen[label] = (part, before | runs)
        out.append((part, frame[~frame["row"].isin(dropped)]))
    return [(p, f) for p, f in out if not f.empty]


def _pooled_curves(parts: list[Path], stem: str,
                   rows: dict[Path, dict[str, frozenset[str]]]) -> pd.DataFrame | None:
    """Each row's curve band over the curves of every part (exact, see the module)."""
    found = _frames(parts, stem, rows)
    if not found:
        return None
    frame = pd.concat([f for _, f in found], ignore_index=True)
    out = []
    for row, group in frame.groupby("row", sort=False):
        if group.groupby("episode").size().max() == 1:
            out.append(group)
            continue
        pooled = []
        for episode, at in group.groupby("episode", sort=False):
            n = at["curves"].to_numpy(int)
            mean = at["mean"].to_numpy(float)
            half = (at["high"] - at["mean"]).to_numpy(float)
            s = np.where(n > 1, np.nan_to_num(half) * np.sqrt(n)
                         / sps.t.ppf(0.5 + CONFIDENCE / 2, np.maximum(n - 1, 1)), 0.0)
            N, M = int(n.sum()), float((n * mean).sum() / n.sum())
            var = (((n - 1) * s**2).sum() + (n * (mean - M) ** 2).sum()) / (N - 1)
            h = sps.t.ppf(0.5 + CONFIDENCE / 2, N - 1) * math.sqrt(var) / math.sqrt(N)
            pooled.append({"row": row, "curves": N, "episode": episode, "mean": M,
                           "low": M - h, "high": M + h})
        counts = {p["curves"] for p in pooled}
        if len(counts) > 1:  # the parts sampled other episodes: their curves differ in length
            raise ReportDataError(f"merge: {stem}: row {row!r} has curves of other lengths in "
                                  f"the parts; the parts' trainings are not one budget")
        out.append(pd.DataFrame(pooled))
    return pd.concat(out, ignore_index=True)


def _pooled_times(parts: list[Path], stem: str, rows: dict[Path, dict[str, frozenset[str]]]
                  ) -> tuple[pd.DataFrame | None, list[str]]:
    """Each row's decision time; a row in several parts steps-weighted (see the module)."""
    found = _frames(parts, stem, rows)
    if not found:
        return None, []
    frame = pd.concat([f for _, f in found], ignore_index=True)
    out, pooled = [], []
    for row, group in frame.groupby("row", sort=False):
        if len(group) == 1:
            out.append(group.iloc[0].to_dict())
            continue
        steps = group["steps"].to_numpy(float)
        weights = steps / steps.sum() if steps.sum() else np.full(len(group), 1 / len(group))
        out.append({**group.iloc[0].to_dict(),
                    "median_s": float((group["median_s"] * weights).sum()),
                    "p95_s": float((group["p95_s"] * weights).sum()),
                    "steps": int(steps.sum())})
        pooled.append(str(row))
    return pd.DataFrame(out, columns=frame.columns), pooled


def _figure(parts: list[Path], stem: str) -> tuple[pd.DataFrame | None, str | None]:
    """The frame if every part that has it has the same; else the first part's, and its name."""
    found = [(p, f) for p in parts if (f := collect.frame(p, stem)) is not None and not f.empty]
    if not found:
        return None, None
    first_part, first = found[0]
    same = all(f.shape == first.shape and f.reset_index(drop=True).equals(
        first.reset_index(drop=True)) for _, f in found[1:])
    return first, (None if same else first_part.name)
