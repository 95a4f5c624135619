"""Report sections that say what the seeds can carry: pairwise comparisons, the gap closed
with its interval, flags (the paper's ``*``), wall-clock caps and the fit diagnostics.

Every function takes the runs table of one task (one row per cell, ``done`` cells only)
and returns markdown lines. Stage diagnostics arrive as ``<stage>.<name>`` columns
(:func:`bench.store.stage_columns`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd

from bench import stats

SHAPES_RESULTS = False
"""Report sections only: out of every stage key (:func:`bench.registry.shapes_results`)."""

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
    out: list[str] = []
    for point in points(df, axes or []):
        lines = comparison_table(at_point(df, point), method, others, metric, higher)
        if point and lines:
            lines[0] += f" at {_point_text(point)}"
        out += lines
    return out


def comparison_table(df: pd.DataFrame, method: str, others: list[str], metric: str,
                     higher: bool = True) -> list[str]:
    """For each B in ``others``: on how many shared seeds ``method`` beats B (k/n), P(A > B)
    (for lower-is-better metrics P(A < B)) with its 95% bootstrap interval, Welch's p-value
    and the difference of the means."""
    a = by_seed(df, method, metric)
    if not a:
        return []
    word = "higher" if higher else "lower"
    lines = ["| A | B | A better on (k/n seeds) | P(A better than B) [95% CI] | "
             "Welch p | mean A − B | (A − B) / abs(B) [95% CI] |",
             "|---|---|---|---|---|---|---|"]
    for other in others:
        b = by_seed(df, other, metric)
        if not b:
            continue
        xa, xb = np.array(list(a.values())), np.array(list(b.values()))
        if not higher:
            xa, xb = -xa, -xb
        k, n = stats.wins(a, b, higher=higher)
        poi = stats.probability_of_improvement(xa, xb)
        low, high = stats.probability_of_improvement_ci(xa, xb)
        diff = float(np.nanmean(list(a.values())) - np.nanmean(list(b.values())))
        ra, rb = np.array(list(a.values())), np.array(list(b.values()))
        rel = stats.relative_difference(ra, rb)
        rel_low, rel_high = stats.relative_difference_ci(ra, rb)
        lines.append(f"| {method} | {other} | {k}/{n} | {fmt(poi, 2)} [{fmt(low, 2)}, "
                     f"{fmt(high, 2)}] | {fmt(stats.welch_p(xa, xb), 2)} | {diff:+,.4g} | "
                     f"{_percent(rel)} [{_percent(rel_low)}, {_percent(rel_high)}] |")
    if len(lines) == 2:
        return []
    return [f"### Comparisons on {metric} ({word} is better)", "",
            "k/n counts the seeds both methods ran on; P(A better than B) is the probability "
            "that a seed of A beats a seed of B (Mann-Whitney), its interval a bootstrap over "
            "seeds; Welch's t-test asks whether the means differ (two-sided); the relative "
            "difference of the means has a bootstrap interval over the seeds of each.", "",
            *lines, ""]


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
    if not cfg:
        return []
    out: list[str] = []
    for point in points(df, axes or []):
        lines = _gap_closed_at(at_point(df, point), cfg, paper)
        if point and lines:
            lines[0] = f"At {_point_text(point)}: " + lines[0]
        out += lines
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


def _gap_closed_at(df: pd.DataFrame, cfg: dict[str, str], paper: float | None) -> list[str]:
    metric = cfg.get("metric", "reward")
    value, low, high, n = gap_closed_at(df, cfg)
    line = (f"**Gap closed** on {metric} = ({cfg['learned']} − {cfg['original']}) / "
            f"({cfg['oracle']} − {cfg['original']}) = **{fmt(value, 3)}**, 95% CI "
            f"[{fmt(low, 3)}, {fmt(high, 3)}] (bootstrap over n = {n} seeds)")
    if paper is not None:
        line += f"; the paper: {fmt(paper, 3)}"
    return [line, ""]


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


def diagnostics_table(df: pd.DataFrame, groups: list[tuple[str, dict[str, Any], pd.DataFrame]],
                      stage: str = "fit") -> list[str]:
    """One row per method (and grid point) with ``<stage>.*`` columns: each diagnostic over
    the seeds (text: the values with counts; numbers: median (min–max))."""
    prefix = f"{stage}."
    names = [c[len(prefix):] for c in df.columns if c.startswith(prefix)]
    if not names:
        return []
    notes = sorted({str(v) for v in df[prefix + "warning"].dropna()}) \
        if prefix + "warning" in df else []
    names = [n for n in DIAGNOSTIC_ORDER if n in names] + sorted(
        n for n in names if n not in DIAGNOSTIC_ORDER and n != "warning")
    head = "| method | n | " + " | ".join(DIAGNOSTIC_TITLES.get(n, n) for n in names) + " |"
    lines = [head, "|---|---|" + "---|" * len(names)]
    for label, _, group in groups:
        cols = [c for c in (prefix + n for n in names) if c in group]
        if not cols or group[cols].isna().all().all():
            continue
        cells = [_cell_text(group[prefix + n]) if prefix + n in group else "–" for n in names]
        lines.append(f"| {label} | {len(group)} | " + " | ".join(cells) + " |")
    if len(lines) == 2:
        return []
    return ["### Inverse-fit diagnostics", "",
            "Per cell of each learned method, over its seeds (median (min–max)). eps0 is the "
            "largest per-demo duality gap; Proposition 3.9 bounds the distance of the fitted "
            "FOP's decision to each demo by sqrt(eps0 / l). The proven gap is the exact "
            "solver's (SCIP) optimality gap, '–' for the heuristics. A term active on every "
            "demo acts there as a plain linear correction theta'u of the cost, not as a kink.",
            "", *lines, "", *[f"- **Warning** from the fit: {w}" for w in notes],
            *([""] if notes else [])]
