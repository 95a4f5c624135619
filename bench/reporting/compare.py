"""Report sections that say what the seeds can carry: pairwise comparisons, the gap closed
with its interval, flags (the paper's ``*``), wall-clock caps and the fit diagnostics.

Every function takes the runs table of one task (one row per cell, ``done`` cells only)
and returns markdown lines. Stage diagnostics arrive as ``<stage>.<name>`` columns
(:func:`bench.storage.store.stage_columns`).
"""

from __future__ import annotations

import math
import re
from typing import Any

import numpy as np
import pandas as pd

from bench.reporting import stats

SHAPES_RESULTS = False
"""Report sections only: out of every stage key (:func:`bench.core.registry.shapes_results`)."""

DIAGNOSTIC_ORDER = ("solver", "status", "loss", "eps0", "optimality_gap", "distance_bound",
                    "always_active", "terms", "demos", "solve_time_s", "time_capped")
DIAGNOSTIC_TITLES = {
    "loss": "loss", "eps0": "eps0 = max_t eps_t", "optimality_gap": "proven gap",
    "distance_bound": "sqrt(eps0 / l)", "always_active": "terms active on every demo",
    "terms": "K", "demos": "demos", "solve_time_s": "fit time (s)",
    "time_capped": "capped", "residual": "stationarity residual (relative)",
    "baseline_residual": "the same without the fitted terms", "train_r2": "training R^2",
}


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


def by_seed(df: pd.DataFrame, method: str, metric: str) -> dict[int, float]:
    """seed -> the metric of ``method``'s cell (one value a seed; grid points averaged)."""
    rows = df[df["method"] == method]
    if rows.empty or metric not in rows:
        return {}
    values = rows.groupby("seed")[metric].mean()
    return {int(s): float(v) for s, v in values.items()}


def _percent(x: float) -> str:
    return "–" if not np.isfinite(x) else f"{100 * x:+.1f}%"


def comparison_tables(df: pd.DataFrame, method: str, others: list[str], metric: str,
                      higher: bool = True, axes: list[str] | None = None) -> list[str]:
    """:func:`comparison_table` at each grid point (the compared method's own values)."""
    return comparison_lines(comparison_frame(df, method, others, metric, higher, axes))


def comparison_frame(df: pd.DataFrame, method: str, others: list[str], metric: str,
                     higher: bool = True, axes: list[str] | None = None) -> pd.DataFrame:
    """The data of the comparison tables: a row per grid point (``point``, its text) and B
    in ``others``, with :func:`comparison_row`'s statistics."""
    rows = []
    for point in points(df, axes or []):
        here = at_point(df, point)
        a = by_seed(here, method, metric)
        if not a:
            continue
        for other in others:
            b = by_seed(here, other, metric)
            if b:
                rows.append({"point": _point_text(point), "metric": metric,
                             "higher": higher, "A": method, "B": other,
                             **comparison_row(a, b, higher)})
    return pd.DataFrame(rows)


def comparison_row(a: dict[int, float], b: dict[int, float], higher: bool) -> dict[str, Any]:
    """A against B by seed: on how many shared seeds A beats B (k/n), P(A > B) (for
    lower-is-better metrics P(A < B)) with its 95% bootstrap interval, Welch's p-value, the
    difference of the means and the relative difference with its bootstrap interval."""
    xa, xb = np.array(list(a.values())), np.array(list(b.values()))
    if not higher:
        xa, xb = -xa, -xb
    k, n = stats.wins(a, b, higher=higher)
    low, high = stats.probability_of_improvement_ci(xa, xb)
    ra, rb = np.array(list(a.values())), np.array(list(b.values()))
    rel_low, rel_high = stats.relative_difference_ci(ra, rb)
    return {"k": k, "n": n, "p_better": stats.probability_of_improvement(xa, xb),
            "p_better_low": low, "p_better_high": high, "welch_p": stats.welch_p(xa, xb),
            "diff": float(np.nanmean(ra) - np.nanmean(rb)),
            "rel_diff": stats.relative_difference(ra, rb), "rel_diff_low": rel_low,
            "rel_diff_high": rel_high}


def comparison_table(df: pd.DataFrame, method: str, others: list[str], metric: str,
                     higher: bool = True) -> list[str]:
    """For each B in ``others``: :func:`comparison_row` as one markdown table."""
    return comparison_lines(comparison_frame(df, method, others, metric, higher))


def comparison_lines(frame: pd.DataFrame) -> list[str]:
    """Markdown of a :func:`comparison_frame`: a table per metric and grid point."""
    out: list[str] = []
    if frame.empty:
        return out
    for (metric, point), group in frame.groupby(["metric", "point"], sort=False):
        word = "higher" if bool(group["higher"].iloc[0]) else "lower"
        lines = [f"### Comparisons on {metric} ({word} is better)"
                 + (f" at {point}" if point else ""), "",
                 "k/n counts the seeds both methods ran on; P(A better than B) is the "
                 "probability that a seed of A beats a seed of B (Mann-Whitney), its interval a "
                 "bootstrap over seeds; Welch's t-test asks whether the means differ "
                 "(two-sided); the relative difference of the means has a bootstrap interval "
                 "over the seeds of each.", "",
                 "| A | B | A better on (k/n seeds) | P(A better than B) [95% CI] | "
                 "Welch p | mean A − B | (A − B) / abs(B) [95% CI] |",
                 "|---|---|---|---|---|---|---|"]
        for r in group.to_dict("records"):
            lines.append(
                f"| {r['A']} | {r['B']} | {int(r['k'])}/{int(r['n'])} | {fmt(r['p_better'], 2)} "
                f"[{fmt(r['p_better_low'], 2)}, {fmt(r['p_better_high'], 2)}] | "
                f"{fmt(r['welch_p'], 2)} | {r['diff']:+,.4g} | {_percent(r['rel_diff'])} "
                f"[{_percent(r['rel_diff_low'])}, {_percent(r['rel_diff_high'])}] |")
        out += [*lines, ""]
    return out


def points(df: pd.DataFrame, axes: list[str]) -> list[dict[str, Any]]:
    """The grid points (values of ``axes`` that vary) in the table, or one empty point."""
    used = [a for a in axes if a in df and df[a].dropna().nunique() > 1]
    if not used:
        return [{}]
    rows = df[used].dropna(how="all").drop_duplicates()
    return [{a: v for a, v in row.items() if pd.notna(v)} for _, row in rows.iterrows()]


def at_point(df: pd.DataFrame, point: dict[str, Any]) -> pd.DataFrame:
    """The rows at ``point``: those with its values, or without the axis (a method the axis
    does not apply to serves every point)."""
    keep = pd.Series(True, index=df.index)
    for axis, value in point.items():
        keep &= df[axis].isna() | (df[axis] == value)
    return df[keep]


def _point_text(point: dict[str, Any]) -> str:
    return ", ".join(f"{k}={v}" for k, v in point.items())


def gap_closed_lines(df: pd.DataFrame, cfg: dict[str, str] | None, paper: float | None,
                     axes: list[str] | None = None) -> list[str]:
    """gap closed = (learned − original) / (oracle − original) on the means over seeds, with
    a bootstrap interval over the seeds the three methods share; one line per grid point."""
    return gap_closed_text(gap_closed_frame(df, cfg, paper, axes))


def gap_closed_frame(df: pd.DataFrame, cfg: dict[str, str] | None, paper: float | None,
                     axes: list[str] | None = None) -> pd.DataFrame:
    """The data of the gap-closed lines: a row per grid point with the roles, the value,
    its interval, n and the paper's value (NaN: none)."""
    if not cfg:
        return pd.DataFrame()
    rows = []
    for point in points(df, axes or []):
        value, low, high, n = gap_closed_at(at_point(df, point), cfg)
        rows.append({"point": _point_text(point), "metric": cfg.get("metric", "reward"),
                     "learned": cfg["learned"], "original": cfg["original"],
                     "oracle": cfg["oracle"], "gap_closed": value, "ci_low": low,
                     "ci_high": high, "n": n,
                     "paper": float("nan") if paper is None else paper})
    return pd.DataFrame(rows)


def gap_closed_text(frame: pd.DataFrame) -> list[str]:
    """Markdown of a :func:`gap_closed_frame`: a line per grid point."""
    out: list[str] = []
    for r in frame.to_dict("records"):
        line = (f"**Gap closed** on {r['metric']} = ({r['learned']} − {r['original']}) / "
                f"({r['oracle']} − {r['original']}) = **{fmt(r['gap_closed'], 3)}**, 95% CI "
                f"[{fmt(r['ci_low'], 3)}, {fmt(r['ci_high'], 3)}] (bootstrap over "
                f"n = {int(r['n'])} seeds)")
        if pd.notna(r["paper"]):
            line += f"; the paper: {fmt(r['paper'], 3)}"
        out += [f"At {r['point']}: " + line if r["point"] else line, ""]
    return out


def gap_closed_at(df: pd.DataFrame, cfg: dict[str, str]) -> tuple[float, float, float, int]:
    """(gap closed, its 95% bootstrap interval, n): on the seeds that the three methods of
    ``cfg`` (oracle, original, learned; metric) share in ``df``."""
    metric = cfg.get("metric", "reward")
    seeds = {role: {s: v for s, v in by_seed(df, cfg[role], metric).items() if np.isfinite(v)}
             for role in ("oracle", "original", "learned")}
    shared = sorted(set(seeds["learned"]) & set(seeds["original"]) & set(seeds["oracle"]))
    means = {role: (float(np.mean([v[s] for s in shared])) if shared else float("nan"))
             for role, v in seeds.items()}  # the point and its interval on the same seeds
    value = stats.gap_closed(means["learned"], means["original"], means["oracle"])
    low, high = stats.gap_closed_ci(seeds["learned"], seeds["original"], seeds["oracle"])
    return value, low, high, len(shared)


def flagged(groups, flags: dict[str, tuple[str, float, str]]) -> dict[str, list[str]]:
    """row label -> what its runs did that the task flags, e.g. ``collided on 1 of 5 seeds``
    (``groups``: (label, grid point, rows) per method and grid point)."""
    out: dict[str, list[str]] = {}
    for label, _, rows in groups:
        for metric, (op, threshold, meaning) in flags.items():
            if metric not in rows:
                continue
            values = rows[metric].to_numpy(dtype=float)
            hit = values > threshold if op == ">" else values < threshold
            if hit.any():
                seeds = rows["seed"].to_numpy()
                out.setdefault(label, []).append(
                    f"{meaning} on {len(set(seeds[hit]))} of {len(set(seeds))} seeds")
    return out


def flag_lines(flags: dict[str, list[str]]) -> list[str]:
    """The footnote of the ``*`` marks."""
    if not flags:
        return []
    return ["\\* " + "; ".join(f"{m}: {', '.join(what)}" for m, what in flags.items())
            + " (the paper marks such methods with *).", ""]


def time_limit_lines(df: pd.DataFrame) -> list[str]:
    """Cells whose result a wall-clock safety cap cut short (budgets are deterministic; a cap
    that fires makes the cell depend on the machine)."""
    if "time_limit" not in df:
        return []
    hit = df[df["time_limit"].fillna(0) > 0]
    if hit.empty:
        return []
    return [f"**Wall-clock caps hit** in {len(hit)} cells: "
            + ", ".join(f"`{r}`" for r in hit["run_id"])
            + ". Their results were cut short and depend on the machine's load; "
              "`bench show RUN` has the log.", ""]


def _cell_text(values: pd.Series) -> str:
    values = values.dropna()
    if values.empty:
        return "–"
    if values.map(lambda v: isinstance(v, str | bool | np.bool_)).all():
        counts = values.astype(str).value_counts()
        return ", ".join(f"{k} ×{v}" if v > 1 else k for k, v in counts.items())
    x = values.to_numpy(dtype=float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return "–"
    show = (lambda v: f"{int(v)}") if np.all(x == np.round(x)) and np.abs(x).max() < 1e7 \
        else (lambda v: fmt(float(v)))
    if x.size == 1 or np.all(x == x[0]):
        return show(x[0])
    return f"{fmt(float(np.median(x)))} ({show(x.min())}–{show(x.max())})"


def diagnostics_frame(df: pd.DataFrame,
                      groups: list[tuple[str, dict[str, Any], pd.DataFrame]],
                      stage: str = "fit") -> pd.DataFrame:
    """The diagnostics table's data: a row per method (and grid point) with ``<stage>.*``
    columns, each diagnostic over the seeds as text (the values with counts; numbers:
    median (min–max)); its columns in :data:`DIAGNOSTIC_ORDER`, titled."""
    prefix = f"{stage}."
    names = [c[len(prefix):] for c in df.columns if c.startswith(prefix)]
    names = [n for n in DIAGNOSTIC_ORDER if n in names] + sorted(
        n for n in names if n not in DIAGNOSTIC_ORDER and n != "warning")
    rows = []
    for label, _, group in groups:
        cols = [c for c in (prefix + n for n in names) if c in group]
        if not cols or group[cols].isna().all().all():
            continue
        rows.append({"method": label, "n": len(group),
                     **{DIAGNOSTIC_TITLES.get(n, n): _cell_text(group[prefix + n])
                        if prefix + n in group else "–" for n in names}})
    return pd.DataFrame(rows, columns=["method", "n",
                                       *(DIAGNOSTIC_TITLES.get(n, n) for n in names)])


NUMBER = re.compile(r"-?\d+(?:\.\d+)?(?:e[-+]?\d+)?")
"""A number inside a note (an integer, a decimal, scientific notation)."""


def grouped_notes(notes: pd.Series) -> list[str]:
    """The distinct notes, those that differ only in their numbers said once, "(n fits)"
    after it, each number that varies over them as its range "lo to hi"."""
    groups: dict[str, list[list[str]]] = {}
    for note in (str(v) for v in notes):
        template = NUMBER.sub("{}", note.replace("{", "{{").replace("}", "}}"))
        groups.setdefault(template, []).append(NUMBER.findall(note))
    out = []
    for template, numbers in groups.items():
        values = []
        for column in zip(*numbers, strict=True):
            lo, hi = min(column, key=float), max(column, key=float)
            values.append(lo if float(lo) == float(hi) else f"{lo} to {hi}")
        out.append(template.format(*values)
                   + (f" ({len(numbers)} fits)" if len(numbers) > 1 else ""))
    return sorted(out)


def diagnostics_table(df: pd.DataFrame, groups: list[tuple[str, dict[str, Any], pd.DataFrame]],
                      stage: str = "fit", frame: pd.DataFrame | None = None) -> list[str]:
    """Markdown of :func:`diagnostics_frame` (or the ``frame`` given), with the fits'
    warnings."""
    prefix = f"{stage}."
    frame = diagnostics_frame(df, groups, stage) if frame is None else frame
    if frame.empty:
        return []
    notes = grouped_notes(df[prefix + "warning"].dropna()) if prefix + "warning" in df else []
    lines = ["| " + " | ".join(frame.columns) + " |", "|---|---|" + "---|" * (
        len(frame.columns) - 2)]
    lines += ["| " + " | ".join(str(v) for v in row) + " |"
              for row in frame.itertuples(index=False)]
    return ["### Inverse-fit diagnostics", "",
            "Per cell of each learned method, over its seeds (median (min–max)). eps0 is the "
            "largest per-demo duality gap; Proposition 3.9 bounds the distance of the fitted "
            "FOP's decision to each demo by sqrt(eps0 / l). The proven gap is the exact "
            "solver's (SCIP) optimality gap, '–' for the heuristics. A term active on every "
            "demo acts there as a plain linear correction theta'u of the cost, not as a kink.",
            "", *lines, "", *[f"- **Warning** from the fit: {w}" for w in notes],
            *([""] if notes else [])]
