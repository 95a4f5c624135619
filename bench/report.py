"""Results folder -> ``README.md`` with tables (paper numbers beside ours) and figures.

Per task and metric a table gives mean ± std over seeds, n, the 95% bootstrap CI of the
mean, the paper's number and ours − paper. Decision time per step (median, p95) is
tabled for every method. For every grid axis besides ``seed`` a figure draws each table
metric against it with 95% CI bands. Tasks may add their own figures through
``Task.report_figures``.
"""

from __future__ import annotations

import datetime as dt
import json
import math
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import seaborn as sns  # noqa: E402
import yaml  # noqa: E402

from bench import reference, registry, stats  # noqa: E402
from bench.spec import HARNESS_METRICS  # noqa: E402
from bench.store import read_runs  # noqa: E402

NON_METRICS = {"experiment", "profile", "task", "method", "seed", "status", "run_id", "error",
               "wall_time_s"}


def fmt(x: float | None, digits: int = 4) -> str:
    """A number with ``digits`` significant digits; '–' for missing."""
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "–"
    if x == 0:
        return "0"
    if abs(x) < 1e-3 or abs(x) >= 1e7:
        return f"{x:.{digits - 1}e}"
    magnitude = math.floor(math.log10(abs(x)))
    decimals = max(0, digits - 1 - magnitude)
    return f"{x:,.{decimals}f}" if abs(x) >= 1000 else f"{x:.{decimals}f}"


def _entry_text(entry: reference.Entry | None) -> str:
    if entry is None or entry.mean is None:
        return "–"
    return fmt(entry.mean) + (f" ± {fmt(entry.std)}" if entry.std is not None else "")


def _directions(tasks: list[str]) -> dict[str, str]:
    out = dict(HARNESS_METRICS)
    for name in tasks:
        try:
            out.update(registry.get_task(name).metrics)
        except registry.UnknownPluginError:
            continue
    return out


def _row_label(method: str, axes: dict[str, Any]) -> str:
    extra = ", ".join(f"{k}={v}" for k, v in axes.items())
    return f"{method} ({extra})" if extra else method


def _groups(df: pd.DataFrame, axes: list[str]):
    """(method, {axis: value}) -> rows, in the order methods appear."""
    for method in dict.fromkeys(df["method"]):
        sub = df[df["method"] == method]
        used = [a for a in axes if a in sub and sub[a].notna().any()]
        if not used:
            yield method, {}, sub
            continue
        for values, group in sub.groupby(used, sort=True, dropna=False):
            values = values if isinstance(values, tuple) else (values,)
            yield method, dict(zip(used, values, strict=True)), group


def metric_table(df: pd.DataFrame, metric: str, axes: list[str],
                 table: reference.Table | reference.GroupTable | None,
                 oracle: str | None = None) -> list[str]:
    """Markdown rows of one metric: ours, n, CI, paper, ours − paper; with an ``oracle``
    method, each mean as a share of the oracle's (ours and the paper's), which compares
    across the scale differences of the two setups."""
    head = ["| method | ours (mean ± std) | n | 95% CI | IQM |"]
    sep = ["|---|---|---|---|---|"]
    if table is not None:
        head[0] += " paper | ours − paper |"
        sep[0] += "---|---|"
    oracle_rows = df[df["method"] == oracle] if oracle else df.iloc[:0]
    if oracle:
        head[0] += " ours / oracle |" + (" paper / oracle |" if table is not None else "")
        sep[0] += "---|" + ("---|" if table is not None else "")
    lines = head + sep
    for method, point, group in _groups(df, axes):
        s = stats.summarize(group[metric].to_numpy(dtype=float))
        row = (f"| {_row_label(method, point)} | {fmt(s.mean)} ± {fmt(s.std)} | {s.n} | "
               f"[{fmt(s.ci_low)}, {fmt(s.ci_high)}] | {fmt(s.iqm)} |")
        if table is not None:
            entry = table.entry(method, metric, point)
            diff = "–"
            if entry is not None and entry.mean is not None and math.isfinite(s.mean):
                d = s.mean - entry.mean
                rel = f" ({d / abs(entry.mean):+.1%})" if entry.mean else ""
                diff = f"{d:+,.4g}{rel}"
            row += f" {_entry_text(entry)} | {diff} |"
        if oracle:
            same = oracle_rows
            for axis, value in point.items():  # the oracle at the same task parameters
                if axis in same and same[axis].notna().any():
                    same = same[same[axis] == value]
            row += f" {_share(s.mean, same[metric].mean() if len(same) else None)} |"
            if table is not None:
                entry = table.entry(method, metric, point)
                paper_oracle = table.entry(oracle, metric, point)
                row += (f" {_share(entry.mean, paper_oracle.mean)} |"
                        if entry is not None and entry.mean is not None
                        and paper_oracle is not None and paper_oracle.mean else " – |")
        lines.append(row)
    return lines


def _share(value: float | None, oracle: float | None) -> str:
    if value is None or oracle is None or not oracle or not math.isfinite(value) \
            or not math.isfinite(oracle):
        return "–"
    return f"{value / oracle:.1%}"


def _step_times(exp_dir: Path, run_ids) -> np.ndarray:
    parts = [np.load(p) for rid in run_ids
             if (p := exp_dir / "runs" / rid / "step_times.npy").exists()]
    return np.concatenate(parts) if parts else np.zeros(0)


def decision_time_table(df: pd.DataFrame, task: str, axes: list[str],
                        tables: dict[str, reference.Table], exp_dir: Path) -> list[str]:
    """Median and p95 of the per-step decision time over every step of every seed (pooled),
    with the paper's number where it has one."""
    ref = tables.get("decision_time")
    paper_row = ref.rows.get(task, {}) if ref is not None else {}
    lines = ["| method | median (s) | p95 (s) | steps | paper (s) |", "|---|---|---|---|---|"]
    for method, point, group in _groups(df, axes):
        times = _step_times(exp_dir, group["run_id"])
        med = float(np.median(times)) if times.size else None
        p95 = float(np.percentile(times, 95)) if times.size else None
        entry = paper_row.get(method)
        lines.append(f"| {_row_label(method, point)} | {fmt(med, 3)} | {fmt(p95, 3)} | "
                     f"{times.size} | {_entry_text(entry)} |")
    return lines


def _figure_axis(df: pd.DataFrame, x: str, y: str, task: str, out: Path) -> Path | None:
    data = df[df[x].notna() & df[y].notna()]
    if data.empty or data[x].nunique() < 2:
        return None
    fig, ax = plt.subplots(figsize=(5.5, 3.6))
    sns.lineplot(data=data, x=x, y=y, hue="method", marker="o", errorbar=("ci", 95),
                 seed=0, ax=ax)
    flat = df[df[x].isna() & df[y].notna()]  # methods without this axis: their mean
    for i, (method, group) in enumerate(flat.groupby("method", sort=False)):
        ax.axhline(group[y].mean(), linestyle="--", linewidth=1, color=f"C{i + 5}",
                   label=f"{method} (no {x})")
    ax.legend(fontsize="small")
    ax.set_title(f"{y} against {x} (mean, 95% CI over seeds)")
    fig.tight_layout()
    path = out / f"{task}_{y}_vs_{x.replace('.', '_')}.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _figure_methods(df: pd.DataFrame, y: str, task: str, out: Path) -> Path | None:
    data = df[df[y].notna()]
    if data.empty:
        return None
    fig, ax = plt.subplots(figsize=(5.5, 3.6))
    sns.pointplot(data=data, x="method", y=y, errorbar=("ci", 95), seed=0, linestyle="none",
                  capsize=0.15, ax=ax)
    ax.set_title(f"{task}: {y} by method (mean, 95% CI over seeds)")
    ax.tick_params(axis="x", labelrotation=20)
    fig.tight_layout()
    path = out / f"{task}_{y}_by_method.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _provenance(exp_dir: Path, run_ids: list[str]) -> dict[str, set]:
    out: dict[str, set] = {"commit": set(), "host": set(), "executor": set(), "python": set()}
    versions: dict[str, set] = {}
    for rid in run_ids:
        path = exp_dir / "runs" / rid / "meta.json"
        if not path.exists():
            continue
        meta = json.loads(path.read_text())
        git = meta.get("git") or {}
        if git.get("commit"):
            out["commit"].add(git["commit"][:10] + (" (dirty)" if git.get("dirty") else ""))
        for key in ("host", "executor", "python"):
            if meta.get(key):
                out[key].add(str(meta[key]))
        for name, version in (meta.get("versions") or {}).items():
            versions.setdefault(name, set()).add(version)
    out["versions"] = {f"{k} {'/'.join(sorted(v))}" for k, v in sorted(versions.items())}
    return out


def render(exp_dir: str | Path, out_dir: str | Path | None = None) -> Path:
    """Write ``README.md`` and PNG figures for an experiment folder; returns the README path."""
    exp_dir = Path(exp_dir)
    df = read_runs(exp_dir)
    spec = yaml.safe_load((exp_dir / "experiment.yaml").read_text())
    out = Path(out_dir) if out_dir else Path("reports") / exp_dir.name
    out.mkdir(parents=True, exist_ok=True)
    cfg = spec.get("report") or {}
    axes = [a for a in (spec.get("grid") or {}) if a != "seed"]
    ref_spec = spec.get("reference")
    ref_name = ref_spec.get("table") if isinstance(ref_spec, dict) else ref_spec
    ref_file = ref_spec.get("file") if isinstance(ref_spec, dict) else None
    tables = reference.load_tables(ref_file)
    ref_table = reference.load_reference(ref_file).get(ref_name) if ref_name else None

    for axis in axes:  # list-valued parameters: group and plot by their text
        if axis in df and df[axis].map(lambda v: isinstance(v, list | dict | np.ndarray)).any():
            df[axis] = df[axis].map(lambda v: None if v is None else str(v))
    done = df[df["status"] == "done"]
    metrics = [c for c in df.columns if c not in NON_METRICS and c not in axes
               and pd.api.types.is_numeric_dtype(df[c])]
    directions = _directions(list(dict.fromkeys(df["task"])))
    table_metrics = cfg.get("table") or (
        [m for m in ref_table.directions if m in metrics] if ref_table else []
    ) or [m for m in metrics if m not in HARNESS_METRICS]

    prov = _provenance(exp_dir, list(df["run_id"]))
    counts = df["status"].value_counts().to_dict()
    lines = [f"# {cfg.get('title') or spec['name']}", ""]
    if spec.get("description"):
        lines += [spec["description"].strip(), ""]
    lines += [
        f"- experiment: `{spec['name']}`, profile **{spec['profile']}**, "
        f"seeds {spec['grid']['seed']}" + (f", axes {', '.join(axes)}" if axes else ""),
        f"- cells: {len(df)} ({', '.join(f'{v} {k}' for k, v in sorted(counts.items()))})",
        f"- commit: {', '.join(sorted(prov['commit'])) or 'unknown'}; "
        f"machine: {', '.join(sorted(prov['host'])) or 'unknown'}; "
        f"executor: {', '.join(sorted(prov['executor'])) or 'unknown'}",
        f"- reference: `{ref_name}` (the paper's printed numbers)" if ref_name
        else "- reference: none (the paper prints no numbers for this experiment)",
        f"- generated: {dt.datetime.now(dt.UTC).strftime('%Y-%m-%d %H:%M UTC')}",
        "",
    ]
    for task in dict.fromkeys(df["task"]):
        tdf = done[done["task"] == task]
        lines += [f"## Task `{task}`", ""]
        if tdf.empty:
            lines += ["No finished cells.", ""]
            continue
        for metric in table_metrics:
            if metric not in tdf:
                continue
            better = directions.get(metric)
            lines += [f"### {metric}" + (f" ({better} is better)" if better else ""), ""]
            oracle = (cfg.get("gap_closed") or {}).get("oracle")
            lines += metric_table(tdf, metric, axes, ref_table, oracle) + [""]
        lines += gap_closed_lines(tdf, cfg.get("gap_closed"), ref_table)
        lines += ["### Decision time per step", "",
                  "Wall time of each `act()` during evaluation, timed by the harness.", ""]
        lines += decision_time_table(tdf, task, axes, tables, exp_dir) + [""]
        figures: list[tuple[str, Path]] = []
        explicit = cfg.get("figures") or []
        pairs = [(f["x"], f.get("y")) for f in explicit] or [(a, None) for a in axes]
        for x, y in pairs:
            for metric in [y] if y else table_metrics:
                if metric in tdf and x in tdf and (p := _figure_axis(tdf, x, metric, task, out)):
                    figures.append((f"{metric} against {x}", p))
        for metric in table_metrics:
            if metric in tdf and (p := _figure_methods(tdf, metric, task, out)):
                figures.append((f"{metric} by method", p))
        try:
            task_cls = registry.get_task(task)
            figures += [(t, Path(p)) for t, p in task_cls.report_figures(tdf, exp_dir, out)]
        except registry.UnknownPluginError:
            pass
        if figures:
            lines += ["### Figures", ""]
            lines += [f"![{title}]({p.name})" for title, p in figures] + [""]
    failed = df[df["status"] != "done"]
    if not failed.empty:
        lines += ["## Cells not done", "", "| run | status | error |", "|---|---|---|"]
        for _, row in failed.iterrows():
            err = str(row.get("error") or "").replace("|", "\\|")[:200]
            lines.append(f"| `{row['run_id']}` | {row['status']} | {err} |")
        lines += ["", "`bench show RUN` prints a run's full traceback and log.", ""]
    lines += ["## Provenance", "", f"- Python {', '.join(sorted(prov['python'])) or '?'}",
              f"- packages: {'; '.join(sorted(prov['versions'])) or 'unknown'}", ""]
    path = out / "README.md"
    path.write_text("\n".join(lines))
    return path


def gap_closed_lines(df: pd.DataFrame, cfg: dict[str, str] | None,
                     ref_table: reference.Table | None) -> list[str]:
    """gap closed = (learned − original) / (oracle − original) on the means over seeds."""
    if not cfg:
        return []
    metric = cfg.get("metric", "reward")
    means = {role: df.loc[df["method"] == cfg[role], metric].mean()
             for role in ("oracle", "original", "learned")}
    value = stats.gap_closed(means["learned"], means["original"], means["oracle"])
    line = (f"**Gap closed** on {metric} = ({cfg['learned']} − {cfg['original']}) / "
            f"({cfg['oracle']} − {cfg['original']}) = **{fmt(value, 3)}**")
    if ref_table is not None:
        e = {role: ref_table.entry(cfg[role], metric) for role in means}
        if all(x is not None and x.mean is not None for x in e.values()):
            paper = stats.gap_closed(e["learned"].mean, e["original"].mean, e["oracle"].mean)
            line += f" (paper: {fmt(paper, 3)})"
    return [line, ""]
