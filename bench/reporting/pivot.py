"""A metric laid out against one plug-in parameter: rows are its values, columns the methods.

``report.pivot: {rows: PARAM, metric: M}`` (M by default reward) names a parameter that
several methods declare under their own grid axes (``a.PARAM``, ``b.PARAM``): a cell's row
is the value of whichever of those axes it has. Methods without the parameter (an oracle)
do not depend on it, so their value stands in every row. Beside ours, the paper's table is
the reference table whose row names end in the parameter's value (``n100`` for 100), its
columns the methods. The figure draws the metric against the parameter on a log axis with
95% t-bands over seeds.

Two optional keys make the table a summary by row: ``describe: {COLUMN: ATTRIBUTE}`` adds
columns read from the task that a row's runs ran on (a dotted attribute path of the task
object, e.g. ``scenario.n``; a callable is called), and ``gap_closed: true`` adds the
report's gap closed with its bootstrap interval and the seeds on which its learned method
beats its original (k/n), both on that row's runs.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from bench.reporting import printed, stats
from bench.reporting.compare import by_seed, fmt, gap_closed_at


def pivot_axes(axes: list[str], param: str) -> list[str]:
    """The grid axes that set ``param``: the axis itself or ``<plugin>.param``."""
    return [a for a in axes if a == param or a.endswith(f".{param}")]


def row_values(df: pd.DataFrame, axes: list[str], param: str) -> pd.Series:
    """Each run's value of ``param``: the first of its pivot axes it has (else NaN)."""
    out = pd.Series(np.nan, index=df.index, dtype=object)
    for axis in pivot_axes(axes, param):
        if axis in df:
            out = out.where(out.notna(), df[axis])
    # counts stay counts (100, not 100.0) where other methods' empty cells made them float
    return pd.Series([int(v) if isinstance(v, float) and v.is_integer() else v for v in out],
                     index=out.index, dtype=object)


def _column(method: str, point: dict[str, Any]) -> str:
    extra = ", ".join(f"{k.split('.')[-1]}={v}" for k, v in point.items())
    return f"{method} ({extra})" if extra else method


def _columns(df: pd.DataFrame, axes: list[str], param: str) -> list[tuple[str, pd.DataFrame]]:
    """(column label, runs) per method and point of the grid axes other than the pivot's."""
    others = [a for a in axes if a not in pivot_axes(axes, param)]
    out: list[tuple[str, pd.DataFrame]] = []
    for method in dict.fromkeys(df["method"]):
        sub = df[df["method"] == method]
        used = [a for a in others if a in sub and sub[a].notna().any()]
        if not used:
            out.append((method, sub))
            continue
        for values, group in sub.groupby(used, sort=True, dropna=False):
            values = values if isinstance(values, tuple) else (values,)
            out.append((_column(method, dict(zip(used, values, strict=True))), group))
    return out


def _sorted(values) -> list[Any]:
    return sorted(values, key=lambda v: (not isinstance(v, int | float), v))


def _cell(values: np.ndarray, oracle: float | None) -> str:
    s = stats.summarize(values)
    if s.n == 0:
        return "–"
    text = f"{fmt(s.mean)} ± {fmt(s.std)} (n {s.n})"
    return text + (f", {s.mean / oracle:.3f}" if oracle else "")


def _row_value(name: str) -> str:
    """A reference row's parameter value: its name without a letter prefix (n100 -> 100)."""
    match = re.fullmatch(r"[A-Za-z_]*(.+)", str(name))
    return match.group(1) if match else str(name)


def row_runs(df: pd.DataFrame, rows: pd.Series, value: Any) -> pd.DataFrame:
    """The runs of one row: those at ``value`` and those without the parameter."""
    return df[rows.isna() | (rows == value)]


def describe_rows(tdf: pd.DataFrame, cfg: dict[str, Any], axes: list[str],
                  task_of: Callable[[str], Any]) -> dict[Any, dict[str, str]]:
    """value -> {column: text} for ``cfg["describe"]``: each attribute path read from the
    task of the row's first run that sets the parameter (``task_of``: run id -> task)."""
    describe = cfg.get("describe") or {}
    if not describe:
        return {}
    rows = row_values(tdf, axes, cfg["rows"])
    out: dict[Any, dict[str, str]] = {}
    for value in _sorted(dict.fromkeys(v for v in rows if pd.notna(v))):
        try:
            task = task_of(str(tdf.loc[rows == value, "run_id"].iloc[0]))
        except Exception:  # noqa: BLE001 - not buildable here (an input file elsewhere)
            out[value] = {column: "unavailable" for column in describe}
            continue
        out[value] = {column: _text(_attribute(task, path, f"report.pivot.describe.{column}"))
                      for column, path in describe.items()}
    return out


def _attribute(obj: Any, path: str, field: str) -> Any:
    """``obj.a.b`` for the path ``a.b``; a callable at the end is called."""
    value = obj
    for part in path.split("."):
        if not hasattr(value, part):
            raise ValueError(f"{field}: {type(value).__name__} has no attribute {part!r} "
                             f"(path {path!r} on the {type(obj).__name__} task)")
        value = getattr(value, part)
    return value() if callable(value) else value


def _text(value: Any) -> str:
    if isinstance(value, bool | np.bool_):
        return str(bool(value))
    if isinstance(value, int | np.integer):
        return str(int(value))
    if isinstance(value, float | np.floating):
        return fmt(float(value))
    return str(value)


def _gap_cells(df: pd.DataFrame, gap: dict[str, str]) -> list[str]:
    """[gap closed [95% CI], k/n]: on the seeds the gap's three methods share in ``df``."""
    value, low, high, n = gap_closed_at(df, gap)
    metric = gap.get("metric", "reward")
    k, m = stats.wins(by_seed(df, gap["learned"], metric), by_seed(df, gap["original"], metric))
    return [f"{fmt(value, 3)} [{fmt(low, 3)}, {fmt(high, 3)}] (n {n})" if n else "–",
            f"{k}/{m}" if m else "–"]


def pivot_frame(tdf: pd.DataFrame, cfg: dict[str, Any], axes: list[str], oracle: str | None,
                gap: dict[str, str] | None = None,
                described: dict[Any, dict[str, str]] | None = None) -> pd.DataFrame:
    """Our pivot table as data: a row per value of the parameter (its first column), the
    ``described`` columns, then a cell per method column (mean ± std (n seeds), with an
    oracle its share of the oracle's mean in that row), and with ``cfg["gap_closed"]`` the
    gap closed and the wins per row; empty where the metric or the values are missing."""
    param, metric = cfg["rows"], cfg.get("metric", "reward")
    if metric not in tdf:
        return pd.DataFrame()
    rows = row_values(tdf, axes, param)
    values = _sorted(dict.fromkeys(v for v in rows if pd.notna(v)))
    if not values:
        return pd.DataFrame()
    columns = _columns(tdf, axes, param)
    is_oracle = (tdf["method"] == oracle) if oracle else pd.Series(False, index=tdf.index)

    def oracle_at(value: Any) -> float | None:
        """The oracle's mean in this row (at this value, where the oracle has it)."""
        if not is_oracle.any():
            return None
        own = rows[is_oracle]
        picked = tdf[is_oracle] if own.isna().all() else tdf[is_oracle & (rows == value)]
        return float(picked[metric].mean()) if len(picked) else None

    described = described or {}
    extra = list(dict.fromkeys(c for d in described.values() for c in d))
    with_gap = bool(cfg.get("gap_closed") and gap)
    labels = [*extra, *(label for label, _ in columns)]
    if with_gap:
        labels += ["gap closed [95% CI]", f"{gap['learned']} > {gap['original']} (k/n seeds)"]
    body = []
    for value in values:
        cells = [described.get(value, {}).get(c, "–") for c in extra]
        here = oracle_at(value)
        for _, group in columns:
            r = rows.loc[group.index]
            picked = group if r.isna().all() else group[r == value]
            cells.append(_cell(picked[metric].to_numpy(float), here))
        if with_gap:
            cells += _gap_cells(row_runs(tdf, rows, value), gap)
        body.append([value, *cells])
    frame = pd.DataFrame(body, columns=[param, *labels])
    frame.attrs["shares"] = bool(is_oracle.any())
    return frame


def pivot_lines(tdf: pd.DataFrame, cfg: dict[str, Any], axes: list[str],
                table: printed.Table | None, oracle: str | None,
                gap: dict[str, str] | None = None,
                described: dict[Any, dict[str, str]] | None = None,
                frame: pd.DataFrame | None = None) -> list[str]:
    """Markdown: ours (:func:`pivot_frame`, or the ``frame`` given; rows: the parameter's
    values, columns: methods), then the paper's in the same layout with each cell's share
    of the oracle's."""
    param, metric = cfg["rows"], cfg.get("metric", "reward")
    if frame is None:
        frame = pivot_frame(tdf, cfg, axes, oracle, gap, described)
    if frame.empty:
        return []
    shares = frame.attrs.get("shares", False)
    with_gap = bool(cfg.get("gap_closed") and gap)
    labels = list(frame.columns[1:])
    head = f"| {param} | " + " | ".join(labels) + " |"
    lines = [f"### {metric} against {param}", "",
             "Mean ± std over seeds (n seeds)" + (f", and as a share of {oracle}'s mean "
                                                   "in the same row" if shares else "")
             + f". A method without `{param}` stands in every row."
             + (f" The gap closed on {gap.get('metric', 'reward')} = ({gap['learned']} − "
                f"{gap['original']}) / ({gap['oracle']} − {gap['original']}) on the row's "
                "runs, with its bootstrap interval over the seeds the three share."
                if with_gap else ""), "",
             head, "|---|" + "---|" * len(labels)]
    for row in frame.itertuples(index=False):
        lines.append(f"| {row[0]} | " + " | ".join(str(c) for c in row[1:]) + " |")
    lines.append("")
    if table is not None and table.rows:
        names = list(dict.fromkeys(m for row in table.rows.values() for m in row))
        oracle_ref = next((row[oracle].mean for row in table.rows.values()
                           if oracle in row), None) if oracle else None
        lines += [f"The paper's table (`{table.path}`), in the same layout:", "",
                  f"| {param} | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
        for name, row in table.rows.items():
            cells = []
            for method in names:
                e = row.get(method)
                if e is None or e.mean is None:
                    cells.append("–")
                    continue
                text = fmt(e.mean) + (f" ± {fmt(e.std)}" if e.std is not None else "")
                cells.append(text + (f", {e.mean / oracle_ref:.3f}" if oracle_ref else ""))
            lines.append(f"| {_row_value(name)} | " + " | ".join(cells) + " |")
        lines.append("")
    return lines


def pivot_figure(tdf: pd.DataFrame, cfg: dict[str, Any], axes: list[str], task: str,
                 out: Path) -> Path | None:
    """The metric against a numeric parameter (log axis), one line per column with its 95%
    t-band; methods without the parameter as a dashed level with their band."""
    param, metric = cfg["rows"], cfg.get("metric", "reward")
    if metric not in tdf:
        return None
    rows = row_values(tdf, axes, param)
    values = rows.dropna()
    if values.nunique() < 2 or not all(isinstance(v, int | float) for v in values):
        return None  # one value, or names (the table alone)
    fig, ax = plt.subplots(figsize=(6, 3.8))
    for i, (label, group) in enumerate(_columns(tdf, axes, param)):
        r = rows.loc[group.index]
        color = f"C{i % 10}"
        if r.isna().all():
            s = stats.summarize(group[metric].to_numpy(float))
            ax.axhline(s.mean, color=color, linestyle="--", linewidth=1, label=label)
            if np.isfinite(s.ci_low) and np.isfinite(s.ci_high):
                ax.axhspan(s.ci_low, s.ci_high, color=color, alpha=0.12)
            continue
        xs = _sorted(dict.fromkeys(r.dropna()))
        summ = [stats.summarize(group.loc[r == x, metric].to_numpy(float)) for x in xs]
        x = np.asarray(xs, float)
        ax.plot(x, [s.mean for s in summ], marker="o", color=color, label=label)
        ax.fill_between(x, [s.ci_low for s in summ], [s.ci_high for s in summ],
                        color=color, alpha=0.15)
    ax.set_xscale("log")
    ax.set_xlabel(f"{param} (log scale)")
    ax.set_ylabel(metric)
    ax.set_title(f"{task}: {metric} against {param} (mean, 95% t-band over seeds)")
    ax.legend(fontsize="x-small")
    fig.tight_layout()
    path = out / f"{task}_{metric}_vs_{param}.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
