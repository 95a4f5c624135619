"""Report data -> ``README.md`` with tables (paper numbers beside ours) and figures.

:func:`render` collects an experiment folder's data beside the report
(:mod:`bench.reporting.collect`: ``runs.csv``, ``report.json``, ``data/``) and renders from those
files alone (:func:`render_data`, also ``bench report --from REPORT_DIR``). Per task and
metric a table gives mean ± std over seeds, n, the Student-t CI of the mean, the paper's
number as a share of the oracle's beside ours; decision time per step (median, p95) is
tabled for every method. Each table is also written as CSV under ``tables/``. For every grid
axis besides ``seed`` a figure draws each table metric against it with 95% CI bands; tasks
add their own figures (``Task.report_data``, ``Task.report_figures``).
"""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import seaborn as sns  # noqa: E402
import yaml  # noqa: E402

from bench.core import registry  # noqa: E402
from bench.reporting import collect, compare, curves, pivot, printed, stats  # noqa: E402
from bench.reporting.compare import fmt  # noqa: E402
from bench.spec import HARNESS_METRICS  # noqa: E402

SHAPES_RESULTS = False
"""Report rendering only: out of every stage key (:func:`bench.core.registry.shapes_results`)."""

NON_METRICS = {"experiment", "profile", "task", "method", "seed", "status", "run_id", "error",
               "wall_time_s", "time_limit", "eval_episodes_distinct"}


def _entry_text(entry: printed.PrintedNumber | None) -> str:
    if entry is None or entry.mean is None:
        return "–"
    return fmt(entry.mean) + (f" ± {fmt(entry.std)}" if entry.std is not None else "")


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


def metric_frame(df: pd.DataFrame, metric: str, axes: list[str],
                 table: printed.Table | printed.GroupTable | None,
                 oracle: str | None = None, flags: dict[str, list[str]] | None = None
                 ) -> pd.DataFrame:
    """The data of one metric's table, a row per method and grid point: mean, std, n (finite
    values), ``nonfinite`` (the values left out), the Student-t 95% CI, the IQM (NaN below
    its n), and with an ``oracle`` each mean as a share of the oracle's at the same task
    parameters, ours (``share``) and the paper's (``paper_share``, with a comparable
    reference ``table``); ``flagged``: a method marked ``*``."""
    flags = flags or {}
    oracle_rows = df[df["method"] == oracle] if oracle else df.iloc[:0]
    rows = []
    for method, point, group in _groups(df, axes):
        values = group[metric].to_numpy(dtype=float)
        s = stats.summarize(values)
        label = _row_label(method, point)
        row: dict[str, Any] = {"row": label, "method": method, **point,
                               "flagged": label in flags, "mean": s.mean, "std": s.std,
                               "n": s.n, "nonfinite": int(np.sum(~np.isfinite(values))),
                               "ci_low": s.ci_low, "ci_high": s.ci_high, "iqm": s.iqm}
        if oracle:
            same = oracle_rows
            for axis, value in point.items():  # the oracle at the same task parameters
                if axis in same and same[axis].notna().any():
                    same = same[same[axis] == value]
            row["share"] = _ratio(s.mean, same[metric].mean() if len(same) else None)
            if table is not None:
                entry, paper_oracle = (table.entry(method, metric, point),
                                       table.entry(oracle, metric, point))
                row["paper_share"] = _ratio(
                    entry.mean if entry is not None else None,
                    paper_oracle.mean if paper_oracle is not None else None)
        rows.append(row)
    return pd.DataFrame(rows)


def metric_table(df: pd.DataFrame, metric: str, axes: list[str],
                 table: printed.Table | printed.GroupTable | None,
                 oracle: str | None = None, flags: dict[str, list[str]] | None = None,
                 conditional: str | None = None,
                 frame: pd.DataFrame | None = None) -> list[str]:
    """Markdown rows of one metric (:func:`metric_frame`, or the ``frame`` given): mean ±
    std over seeds, n, the Student-t 95% CI, the IQM where n allows it; with an ``oracle``
    method, each mean as a share of the oracle's, ours and (with a comparable reference
    ``table``) the paper's: shares compare across the scale differences of the two setups.
    ``flags``: methods marked ``*``. A non-finite value is counted beside n: "diverged", or
    for a metric defined only where ``conditional`` holds (e.g. success), "undefined"."""
    data = metric_frame(df, metric, axes, table, oracle, flags) if frame is None else frame
    with_iqm = bool((data["n"] >= stats.IQM_MIN_N).any()) if len(data) else False
    head = "| method | mean ± std | n | 95% CI (t) |" + (" IQM |" if with_iqm else "")
    sep = "|---|---|---|---|" + ("---|" if with_iqm else "")
    if oracle:
        head += " ours / oracle |" + (" paper / oracle |" if "paper_share" in data else "")
        sep += "---|" + ("---|" if "paper_share" in data else "")
    lines = [head, sep]
    for r in data.to_dict("records"):
        star = r"\*" if r["flagged"] else ""
        bad = int(r["nonfinite"])
        n = f"{r['n']}" + (f" ({bad} {'undefined' if conditional else 'diverged'})"
                           if bad else "")
        row = (f"| {r['row']}{star} | {fmt(r['mean'])} ± {fmt(r['std'])} | {n} | "
               f"[{fmt(r['ci_low'])}, {fmt(r['ci_high'])}] |"
               + (f" {fmt(r['iqm'])} |" if with_iqm else ""))
        if oracle:
            row += f" {_percent(r['share'])} |"
            if "paper_share" in r:
                row += f" {_percent(r['paper_share'])} |"
        lines.append(row)
    return lines


def _ratio(value: float | None, oracle: float | None) -> float:
    """value / oracle; NaN where either is missing, zero or not finite."""
    if value is None or oracle is None or not oracle or not math.isfinite(value) \
            or not math.isfinite(oracle):
        return float("nan")
    return value / oracle


def _percent(share: float) -> str:
    return "–" if share is None or not math.isfinite(share) else f"{share:.1%}"


def decision_time_table(times: pd.DataFrame | None, task: str,
                        tables: dict[str, printed.Table], comparable: bool = True
                        ) -> list[str]:
    """Median and p95 of the per-step decision time over every step of every seed (pooled;
    ``times``: ``data/<task>-decision-time.csv``); the paper's column only for a task the
    paper times, in a comparable setting."""
    ref = tables.get("decision_time")
    paper_row = ref.rows.get(task, {}) if ref is not None and comparable else {}
    head = "| method | median (s) | p95 (s) | steps |" + (" paper (s) |" if paper_row else "")
    lines = [head, "|---|---|---|---|" + ("---|" if paper_row else "")]
    for r in ([] if times is None else times.to_dict("records")):
        med, p95 = (None if pd.isna(r[k]) else float(r[k]) for k in ("median_s", "p95_s"))
        row = f"| {r['row']} | {fmt(med, 3)} | {fmt(p95, 3)} | {int(r['steps'])} |"
        if paper_row:
            row += f" {_entry_text(paper_row.get(r['method']))} |"
        lines.append(row)
    return lines


def _figure_axis(df: pd.DataFrame, x: str, y: str, task: str, out: Path,
                 hue: str | None = None) -> Path | None:
    data = df[df[x].notna() & df[y].notna()]
    if data.empty or data[x].nunique() < 2:
        return None
    if hue and hue in data:  # one line per method and value of the hue axis
        data = data.assign(line=data["method"] + " (" + hue.split(".")[-1] + "="
                           + data[hue].astype(str) + ")")
    else:
        data = data.assign(line=data["method"])
    fig, ax = plt.subplots(figsize=(5.5, 3.6))
    sns.lineplot(data=data, x=x, y=y, hue="line", marker="o", errorbar=("ci", 95),
                 seed=0, ax=ax)
    flat = df[df[x].isna() & df[y].notna()]  # methods without this axis: their mean
    for i, (method, group) in enumerate(flat.groupby("method", sort=False)):
        ax.axhline(group[y].mean(), linestyle="--", linewidth=1, color=f"C{i + 5}",
                   label=f"{method} (no {x})")
    ax.legend(fontsize="small")
    ax.set_title(f"{y} against {x} (mean, 95% CI over seeds)")
    fig.tight_layout()
    path = out / (f"{task}_{y}_vs_{x}" + (f"_by_{hue}" if hue else "")).replace(".", "_")
    path = path.with_suffix(".png")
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


def machine_lines(machines: dict[str, dict[str, list[str]]]) -> list[str]:
    """A section naming, for each kind of machine, the runs and stages computed on it (only
    where an experiment's stages come from more than one kind)."""
    if len(machines) <= 1:
        return []
    lines = ["## Machines", "",
             f"The stages of this experiment ran on {len(machines)} kinds of machine; a "
             "stage's numbers can differ in the last digits between kinds (README, "
             "*Same numbers on every machine*). Each run, and its stages computed on each:",
             ""]
    for kind, runs in sorted(machines.items()):
        lines += [f"- **{kind}**: {len(runs)} run{'s' if len(runs) != 1 else ''}", ""]
        lines += [f"  - `{rid}`: {', '.join(stages)}" for rid, stages in sorted(runs.items())]
        lines.append("")
    return lines


def retried_lines(retried: list[dict[str, Any]]) -> list[str]:
    """A section naming each stage a run used that ran again after its worker died (a
    result a reader may want to look at: ``bench show RUN`` has the errors)."""
    if not retried:
        return []
    seen, rows = set(), []
    for r in retried:
        if (r["key"], r["stage"]) in seen:
            continue
        seen.add((r["key"], r["stage"]))
        error = (r["error"].strip().splitlines() or ["?"])[-1].replace("|", "\\|")[:160]
        rows.append(f"| {r['stage']} `{r['key']}` | `{r['run']}` | {r['times']} | {error} |")
    return ["## Retried stages", "",
            f"{len(rows)} stage{'s' if len(rows) != 1 else ''} ran again after a worker or node "
            "died (the harness retries such a stage up to its `retries`); the numbers are "
            "those of the attempt that finished:", "",
            "| stage | first run using it | deaths | last error |", "|---|---|---|---|",
            *rows, ""]


def instance_overrides(spec: dict[str, Any]) -> list[str]:
    """The ``--set`` items that changed a task's parameters, directly (``tasks...``) or
    through a grid axis that sets one (the instance run is not the file's, so its
    description and the paper's numbers no longer apply)."""
    tasks = spec.get("tasks") or {}
    task_params = set()
    for name in tasks:
        try:
            task_params |= set(registry.get_task(name).parameters)
        except registry.UnknownPluginError:
            continue

    def targets_a_task(axis: str) -> bool:
        head, _, param = axis.partition(".")
        return (head in tasks and bool(param)) or axis in task_params

    out = []
    for item in spec.get("overrides") or []:
        key, _, raw = item.partition("=")
        if key == "tasks" or key.startswith("tasks."):
            out.append(item)
        elif key.startswith("grid.") and targets_a_task(key[len("grid."):]):
            out.append(item)
        elif key == "grid":
            axes = yaml.safe_load(raw) or {}
            if isinstance(axes, dict) and any(targets_a_task(str(a)) for a in axes):
                out.append(item)
    return out


def _header(spec: dict[str, Any], df: pd.DataFrame, meta: dict[str, Any],
            ref_name: str | None, comparable: bool, changed: list[str],
            distinct: pd.Series | None) -> list[str]:
    prov = meta["provenance"]
    cfg = spec.get("report") or {}
    axes = [a for a in (spec.get("grid") or {}) if a != "seed"]
    lines = [f"# {cfg.get('title') or spec['name']}", ""]
    described = any(o.startswith("description=") for o in spec.get("overrides") or [])
    if changed and not described:
        lines += [f"A run of the `{spec['name']}` experiment file with its task parameters "
                  f"changed on the command line ({', '.join(f'`{o}`' for o in changed)}): "
                  f"the file's own description does not apply. Task parameters as run: "
                  + "; ".join(f"`{t}`: {json.dumps(p, default=str)}"
                              for t, p in (spec.get("tasks") or {}).items()) + ".", ""]
    elif spec.get("description"):
        lines += [spec["description"].strip(), ""]
    seeds = spec["grid"]["seed"]
    counts = df["status"].value_counts().to_dict()
    lines += [
        f"- experiment: `{spec['name']}`, profile **{spec['profile']}**, "
        f"{len(seeds)} seed{'s' if len(seeds) != 1 else ''} {seeds}"
        + (f", axes {', '.join(axes)}" if axes else ""),
        f"- cells: {len(df)} ({', '.join(f'{v} {k}' for k, v in sorted(counts.items()))})",
        f"- commit: {', '.join(sorted(prov['commit'])) or 'unknown'}; "
        f"machine: {', '.join(sorted(prov['host'])) or 'unknown'}; "
        f"executor: {', '.join(sorted(prov['executor'])) or 'unknown'}",
        f"- machine kind{'s' if len(prov['machines']) != 1 else ''}: "
        + ("; ".join(sorted(prov["machines"])) or "unrecorded")
        + (" (which runs came from which: *Machines* below)"
           if len(prov["machines"]) > 1 else ""),
    ]
    unverified = prov.get("unverified") or []
    if unverified:
        lines.append(f"- unverified: {len(unverified)} run record"
                     f"{'s' if len(unverified) != 1 else ''} without a checksum (written before "
                     f"records had one), read as they are: "
                     + ", ".join(f"`{r}`" for r in unverified[:5])
                     + (f" and {len(unverified) - 5} more" if len(unverified) > 5 else ""))
    if spec.get("budget"):
        lines.append("- budget: " + ", ".join(f"{k} = {v}" for k, v in spec["budget"].items())
                     + f" for every method that has the key; the rest is the "
                       f"{spec['profile']} profile's")
    for item in spec.get("skipped") or []:
        lines.append(f"- skipped: {item['method']} on {item['task']} ({item['reason']})")
    if meta.get("reference_missing"):
        lines.append(f"- reference: {meta['reference_missing']}")
    elif ref_name and comparable:
        lines.append(f"- reference: `{ref_name}` (the paper's printed numbers, as shares of "
                     f"the oracle)")
    elif ref_name:
        lines.append(f"- reference: `{ref_name}` left out: the instance differs from the "
                     f"file's, so the paper's numbers are not comparable")
    else:
        lines.append("- reference: none (the paper prints no numbers for this experiment)")
    if distinct is not None and distinct.notna().any():
        episodes = {meta["tasks"].get(t, {}).get("eval_episodes")
                    for t in spec.get("tasks") or {}}
        episodes = episodes.pop() if len(episodes) == 1 else None
        low, high = int(distinct.min()), int(distinct.max())
        span = f"{low}" if low == high else f"{low}–{high}"
        lines.append(f"- distinct evaluation episodes per cell: {span}"
                     + (f" of {episodes}" if episodes else "")
                     + " (identical copies, a deterministic policy on a fixed instance, "
                       "count once)")
    if meta.get("parts"):
        lines.append(f"- rendered from the data of {len(meta['parts'])} parts "
                     "(`bench report --from PART --from PART ...`): "
                     + "; ".join(f"`{p['folder']}` ({', '.join(p['commits']) or '?'}, "
                                 + ", ".join(f"{k} {v}" for k, v in p["grid"].items()) + ")"
                                 for p in meta["parts"]))
    lines += [
        "- statistics: mean ± std over seeds; n = seeds with a finite value; 95% CI: "
        f"Student-t over seeds; IQM only where n >= {stats.IQM_MIN_N}",
        f"- generated: {meta['generated']}",
        "",
    ]
    return lines


def _paper_gap(cfg: dict[str, str] | None, table) -> float | None:
    if not cfg or table is None:
        return None
    metric = cfg.get("metric", "reward")
    e = {role: table.entry(cfg[role], metric) for role in ("oracle", "original", "learned")}
    if all(x is not None and x.mean is not None for x in e.values()):
        return stats.gap_closed(e["learned"].mean, e["original"].mean, e["oracle"].mean)
    return None


def _comparisons(tdf: pd.DataFrame, cfg: dict[str, Any], table_metrics: list[str],
                 directions: dict[str, str], axes: list[str]) -> pd.DataFrame:
    """The learned method against every other method but the oracle, on the compared
    metrics (``report.compare``: {method, metrics}; default: gap_closed's learned method and
    metric, else the first table metric):
    :func:`bench.reporting.compare.comparison_frame`'s rows."""
    gap = cfg.get("gap_closed") or {}
    comp = cfg.get("compare") or {}
    method = comp.get("method") or gap.get("learned")
    if not method or method not in set(tdf["method"]):
        return pd.DataFrame()
    default = [gap.get("metric", "reward")] if gap else table_metrics[:1]
    metrics = comp.get("metrics") or default
    oracle = cfg.get("oracle") or gap.get("oracle")
    others = [m for m in dict.fromkeys(tdf["method"]) if m not in (method, oracle)]
    frames = [compare.comparison_frame(tdf, method, others, metric,
                                       higher=directions.get(metric) != "lower", axes=axes)
              for metric in metrics if metric in tdf]
    frames = [f for f in frames if not f.empty]
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()


def _applies(df: pd.DataFrame, axis: str, spec: dict[str, Any]) -> pd.Series:
    """The rows an axis sets a parameter of: its task's (``<task>.<param>``), its method's
    (``<method>.<param>``), or every row."""
    head = axis.partition(".")[0]
    if head in (spec.get("tasks") or {}):
        return df["task"] == head
    if head in (spec.get("methods") or {}):
        return df["method"] == head
    return pd.Series(True, index=df.index)


def _grid_text(value: Any, values: list[Any]) -> str:
    """A value of an axis as the grid spells it ("null" for the default, 5 not 5.0)."""
    if value is None or (isinstance(value, float) and np.isnan(value)):
        return "null"
    return str(next((g for g in values if g is not None and g == value), value))


def prepared(df: pd.DataFrame, spec: dict[str, Any]) -> pd.DataFrame:
    """The runs table as the report groups it: list-valued grid values as their text,
    counts as counts (20, not 20.0, where empty cells made the column float), and on an
    axis that lists ``null`` (the parameter's default) every value as the grid's text, so
    that the default is a grid point of its own ("null"), apart from the rows the axis does
    not apply to (an empty value: they serve every point)."""
    df = df.copy()
    for axis in (a for a in (spec.get("grid") or {}) if a != "seed"):
        if axis in df and df[axis].map(lambda v: isinstance(v, list | dict | np.ndarray)).any():
            df[axis] = df[axis].map(lambda v: None if v is None else str(v))
        values = (spec.get("grid") or {}).get(axis) or []
        if axis in df and values and all(type(v) is int for v in values):
            df[axis] = pd.Series([v if pd.isna(v) else int(v) for v in df[axis]],
                                 index=df.index, dtype=object)
        elif axis in df and any(v is None for v in values):
            df[axis] = pd.Series([_grid_text(v, values) if on else None
                                  for v, on in zip(df[axis], _applies(df, axis, spec),
                                                   strict=True)],
                                 index=df.index, dtype=object)
    return df


def task_frames(df: pd.DataFrame):
    """(task, its done rows) per task, in the experiment's order."""
    done = df[df["status"] == "done"]
    for task in dict.fromkeys(df["task"]):
        yield task, done[done["task"] == task]


def render(exp_dir: str | Path, out_dir: str | Path | None = None) -> Path:
    """Collect the data of an experiment folder into the report folder
    (:func:`bench.reporting.collect.collect`) and render it (:func:`render_data`); returns
    the README path."""
    exp_dir = Path(exp_dir)
    out = Path(out_dir) if out_dir else Path("reports") / exp_dir.name
    collect.collect(exp_dir, out)
    return render_data(out)


def render_data(report_dir: str | Path) -> Path:
    """Write ``README.md``, ``tables/*.csv`` and the PNG figures of a report folder from its
    data alone (``runs.csv``, ``report.json``, ``data/``); returns the README path.
    :class:`bench.reporting.collect.ReportDataError` where the data is missing or unreadable."""
    out = Path(report_dir)
    raw, meta = collect.load(out)
    spec = meta["experiment"]
    df = prepared(raw, spec)
    cfg = spec.get("report") or {}
    axes = [a for a in (spec.get("grid") or {}) if a != "seed"]
    ref_spec = spec.get("reference")
    ref_name = ref_spec.get("table") if isinstance(ref_spec, dict) else ref_spec
    ref_file = ref_spec.get("file") if isinstance(ref_spec, dict) else None
    changed = instance_overrides(spec)
    comparable = not changed
    if ref_file and not Path(ref_file).is_file():  # a report re-rendered on another machine
        meta = {**meta, "reference_missing": f"`{ref_name}` left out: its file {ref_file} is "
                                             f"not on this machine"}
        ref_name = ref_file = None
    tables = printed.load_tables(ref_file)
    ref_table = printed.load_reference(ref_file).get(ref_name) if ref_name else None
    shown_table = ref_table if comparable else None
    pivot_cfg = cfg.get("pivot")
    # a pivot's reference rows are parameter values, not methods
    row_table = None if pivot_cfg else shown_table

    done = df[df["status"] == "done"]
    metrics = [c for c in df.columns if c not in NON_METRICS and c not in axes
               and "." not in c and pd.api.types.is_numeric_dtype(df[c])
               and c not in DATA_COLUMNS]
    directions = meta["directions"]
    table_metrics = cfg.get("table") or (
        [m for m in ref_table.directions if m in metrics] if ref_table else []
    ) or [m for m in metrics if m not in HARNESS_METRICS]
    oracle = cfg.get("oracle") or (cfg.get("gap_closed") or {}).get("oracle")

    shutil.rmtree(out / "tables", ignore_errors=True)
    (out / "tables").mkdir()
    lines = _header(spec, df, meta, ref_name, comparable, changed,
                    done.get("eval_episodes_distinct"))
    for task, tdf in task_frames(df):
        lines += [f"## Task `{task}`", ""]
        if tdf.empty:
            lines += ["No finished cells.", ""]
            continue
        info = meta["tasks"].get(task) or {}
        task_flags, conditional = info.get("flags") or {}, info.get("conditional") or {}
        groups = list(label_groups(tdf, axes))
        flags = compare.flagged(groups, task_flags)
        for metric in table_metrics:
            if metric not in tdf:
                continue
            better = directions.get(metric)
            lines += [f"### {metric}" + (f" ({better} is better)" if better else ""), ""]
            frame = metric_frame(tdf, metric, axes, row_table, oracle, flags)
            _table(out, f"{task}-{metric}", frame)
            lines += metric_table(tdf, metric, axes, row_table, oracle, flags,
                                  conditional.get(metric), frame) + [""]
        lines += compare.flag_lines(flags)
        if pivot_cfg:
            described = {value: texts for value, texts in info.get("described") or []}
            frame = pivot.pivot_frame(tdf, pivot_cfg, axes, oracle, cfg.get("gap_closed"),
                                      described)
            _table(out, f"{task}-pivot", frame)
            lines += pivot.pivot_lines(tdf, pivot_cfg, axes,
                                       shown_table if isinstance(shown_table, printed.Table)
                                       else None, oracle, cfg.get("gap_closed"), frame=frame)
        frame = compare.gap_closed_frame(tdf, cfg.get("gap_closed"),
                                         _paper_gap(cfg.get("gap_closed"), shown_table), axes)
        _table(out, f"{task}-gap-closed", frame)
        lines += compare.gap_closed_text(frame)
        frame = _comparisons(tdf, cfg, table_metrics, directions, axes)
        _table(out, f"{task}-comparisons", frame)
        lines += compare.comparison_lines(frame)
        frame = compare.diagnostics_frame(tdf, groups)
        _table(out, f"{task}-diagnostics", frame)
        lines += compare.diagnostics_table(tdf, groups, frame=frame)
        lines += compare.time_limit_lines(tdf)
        times = collect.frame(out, f"{task}-decision-time")
        _table(out, f"{task}-decision-time", times)
        lines += ["### Decision time per step", "",
                  "Wall time of each `act()` during evaluation, timed by the harness.", ""]
        lines += decision_time_table(times, task, tables, comparable) + [""]
        if info.get("pooled_decision_times"):
            lines += ["Rows timed in more than one part (" + ", ".join(
                f"`{r}`" for r in info["pooled_decision_times"]) + "): the steps-weighted mean "
                "of the parts' median and p95, not the quantiles of the pooled steps.", ""]
        lines += _figures(tdf, task, axes, cfg, table_metrics, out, info)
    lines += machine_lines(meta["provenance"]["machines"])
    lines += retried_lines(meta["provenance"].get("retried") or [])
    failed = df[df["status"] != "done"]
    if not failed.empty:
        lines += ["## Cells not done", "", "| run | status | error |", "|---|---|---|"]
        for _, row in failed.iterrows():
            error = row.get("error")
            err = ("" if pd.isna(error) else str(error)).replace("|", "\\|")[:200]
            lines.append(f"| `{row['run_id']}` | {row['status']} | {err} |")
        lines += ["", "`bench show RUN` prints a run's full traceback and log.", ""]
    prov = meta["provenance"]
    lines += ["## Provenance", "", f"- Python {', '.join(prov['python']) or '?'}",
              f"- packages: {'; '.join(prov['versions']) or 'unknown'}", ""]
    path = out / "README.md"
    path.write_text("\n".join(lines))
    return path


DATA_COLUMNS = {"commit", "task_params", "method_params"}
"""Columns of ``runs.csv`` that describe a run, not measure it."""


def _table(out: Path, name: str, frame: pd.DataFrame | None) -> None:
    """A rendered table's data as ``tables/<name>.csv`` (nothing for an empty one)."""
    if frame is not None and not frame.empty:
        frame.to_csv(out / "tables" / f"{name}.csv", index=False)


def label_groups(df: pd.DataFrame, axes: list[str]):
    """(row label, grid point, rows) per method and grid point."""
    for method, point, group in _groups(df, axes):
        yield _row_label(method, point), point, group


def _figures(tdf: pd.DataFrame, task: str, axes: list[str], cfg: dict[str, Any],
             table_metrics: list[str], out: Path, info: dict[str, Any]) -> list[str]:
    figures: list[tuple[str, Path]] = []
    explicit = cfg.get("figures") or []
    pairs = [(f["x"], f.get("y"), f.get("hue")) for f in explicit] or [
        (a, None, None) for a in axes]
    for x, y, hue in pairs:
        for metric in [y] if y else table_metrics:
            if metric in tdf and x in tdf and (
                    p := _figure_axis(tdf, x, metric, task, out, hue)):
                figures.append((f"{metric} against {x}" + (f" by {hue}" if hue else ""), p))
    piv = cfg.get("pivot")
    if piv and (p := pivot.pivot_figure(tdf, piv, axes, task, out)):
        figures.append((f"{piv.get('metric', 'reward')} against {piv['rows']}", p))
    for metric in table_metrics:
        if metric in tdf and (p := _figure_methods(tdf, metric, task, out)):
            figures.append((f"{metric} by method", p))
    if (p := curves.learning_curves_figure(collect.frame(out, f"{task}-curves"), task, out)):
        figures.append(("training reward per episode (learning curves)", p))
    note = [f"**Learning curve left out** (a damaged file; `bench run` computes the stage "
            f"again): {problem}" for problem in info.get("curves_damaged") or []]
    note += [""] if note else []
    if info.get("figures_note"):
        note += [f"The task's own figures are left out: {info['figures_note']}", ""]
    if info.get("figures_from"):
        note += ["Drawn from one part's data only (the parts' differ): " + ", ".join(
            f"{name} from `{part}`" for name, part in info["figures_from"].items()) + ".", ""]
    data = {name: frame for name in info.get("figures") or []
            if (frame := collect.frame(out, f"{task}-figure-{name}")) is not None}
    if data:
        try:
            figures += [(t, Path(p)) for t, p in
                        registry.get_task(task).report_figures(data, out)]
        except registry.UnknownPluginError:
            note += [f"The task's own figures are left out: the `{task}` plug-in is not "
                     "installed here.", ""]
    if not figures and not note:
        return []
    return ["### Figures", "", *[f"![{title}]({p.name})" for title, p in figures], "", *note]
