"""The paper index: one section per table or figure of the paper, assembled from the data of
each experiment's report (``runs.csv``, ``report.json``, ``tables/``), never its markdown.

Per part: the claim's verdict with its statistic, the main table (ours beside the paper's
printed numbers, and both as shares of the oracle), the commits and machine kinds its runs
came from, and whether it is current: ``stale`` where a cell's stage key differs from the
key the code checked out now gives it (that cell would rerun). A part with a report but no
data is listed as "no data"; the parts with neither close the index with their CPU
estimate (:mod:`bench.engine.estimate`, on the stage times of the committed data and of a results
folder).
"""

from __future__ import annotations

import datetime as dt
import json
import subprocess
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from bench.core import registry
from bench.engine.estimate import ESTIMATE_KINDS, Times, stage_estimate
from bench.reporting import collect, printed
from bench.reporting.compare import fmt

SHAPES_RESULTS = False
"""The index only: out of every stage key (:func:`bench.core.registry.shapes_results`)."""


@dataclass
class Part:
    """One experiment's report as the index reads it."""

    name: str
    dir: Path
    runs: pd.DataFrame | None = None
    meta: dict[str, Any] | None = None
    why_not: str | None = None  # no data: why

    @property
    def state(self) -> str:
        if self.runs is not None:
            return "data"
        return "no data" if (self.dir / "README.md").is_file() else "not run"


def read_part(name: str, report_dir: Path) -> Part:
    """The report folder of experiment ``name``, with its data where it has any."""
    part = Part(name, Path(report_dir))
    if not (part.dir / "runs.csv").is_file():
        part.why_not = "no runs.csv"
        return part
    try:
        part.runs, part.meta = collect.load(part.dir)
    except collect.ReportDataError as err:
        part.why_not = str(err)
    return part


def committed_times(parts: list[Part]) -> Times:
    """Stage times from the parts' data (``wall_s.<kind>`` of runs.csv), by (kind, task,
    method, profile), for :func:`bench.engine.estimate.stage_estimate` (demo stages belong to no
    method; a stage that several cells share counts once)."""
    out: Times = {}
    for part in parts:
        if part.runs is None:
            continue
        profile = part.meta["experiment"].get("profile")
        seen: set[str] = set()
        for row in part.runs.to_dict("records"):
            for column, wall in row.items():
                if not column.startswith("wall_s.") or pd.isna(wall):
                    continue
                kind = column[len("wall_s."):]
                key = row.get(f"key.{kind}")
                if key in seen:
                    continue
                seen.add(key)
                method = None if kind == "demos" else row["method"]
                counts = {} if method is None or kind == "evaluate" else \
                    _budget_counts(method, profile, part.meta["experiment"].get("budget"))
                out.setdefault((kind, row["task"], method, profile), []).append(
                    (float(wall), counts, ""))
    return out


def _budget_counts(method: str, profile: str, override: dict | None) -> dict[str, float]:
    """The integer entries of ``method``'s budget at ``profile`` with the experiment's
    budget override (what :func:`bench.engine.estimate.stage_estimate` scales by); {} for a method
    no longer registered."""
    try:
        cls = registry.get_method(method)
    except registry.UnknownPluginError:
        return {}
    budget = {**(cls.budgets.get(profile) or {}),
              **{k: v for k, v in (override or {}).items() if k in (cls.budgets.get(profile)
                                                                   or {})}}
    return {k: float(v) for k, v in budget.items()
            if isinstance(v, int) and not isinstance(v, bool) and v > 0}


TIMES_FILE = "stage-times.csv.gz"
"""Beside the index: the stage times its estimates used besides the reports' data."""


def stage_times_kept(out: Path, given: Times | None) -> Times:
    """The stage times of ``out/stage-times.csv.gz``; with ``given`` (a results folder's,
    :func:`bench.engine.estimate.stage_times`), those are added to the file's (each row
    once) and the file is rewritten, so the committed index re-renders with the same
    estimates and a later folder adds to what earlier ones measured."""
    from bench.engine.estimate import times_frame, times_from_frame

    path = Path(out) / TIMES_FILE
    kept: Times = {}
    if path.is_file():
        try:
            kept = times_from_frame(pd.read_csv(path))
        except (OSError, ValueError, KeyError) as err:
            raise collect.ReportDataError(f"{path}: unreadable stage times ({err})") from err
    if given:
        for key, rows in given.items():
            have = kept.setdefault(key, [])
            seen = {json.dumps(row, sort_keys=True, default=str) for row in have}
            for row in rows:
                if json.dumps(row, sort_keys=True, default=str) not in seen:
                    have.append(row)
        Path(out).mkdir(parents=True, exist_ok=True)
        times_frame(kept).to_csv(path, index=False, compression={"method": "gzip",
                                                                  "mtime": 0})
    return kept


def staleness(part: Part, profile: str, source: str) -> str:
    """``current``, ``stale (k of n cells)`` or ``not checked (why)``: the cells' evaluation
    keys in the data against those the experiment's plan gives at the code checked out."""
    from bench import spec
    from bench.engine.plan import build

    if part.runs is None or "key.evaluate" not in part.runs:
        return "not checked (no stage keys in the data)"
    try:
        plan = build(spec.load(source, profile=profile))
    except (spec.SpecError, OSError, ValueError) as err:
        return f"not checked (the experiment cannot be planned here: {_first_line(err)})"
    current = set(plan.cell_keys)
    keys = part.runs["key.evaluate"].dropna()
    stale = int((~keys.isin(current)).sum())
    return "current" if stale == 0 else f"**stale** ({stale} of {len(keys)} cells)"


def _first_line(err: Exception) -> str:
    """The error's first line, without this checkout's own path (an index is committed)."""
    text = str(err).splitlines()[0] if str(err) else type(err).__name__
    text = text.replace(f"{Path.cwd()}/", "")
    return text if len(text) < 160 else text[:157] + "..."


def _commits(runs: pd.DataFrame) -> str:
    commits = sorted({str(c)[:7] for c in runs.get("commit", pd.Series(dtype=object)).dropna()})
    if not commits:
        return "unrecorded"
    return ", ".join(commits) if len(commits) <= 3 else \
        f"{commits[0]} … {commits[-1]} ({len(commits)} commits)"


def _machines(runs: pd.DataFrame) -> str:
    kinds = set()
    for column in (c for c in runs.columns if c.startswith("machine.")):
        kinds |= set(runs[column].dropna().astype(str))
    return "; ".join(sorted(kinds)) or "unrecorded"


def _table_name(part: Part, metric: str | None, table: str | None) -> tuple[str, Path] | None:
    """(task, path) of the table to show: ``table`` (e.g. ``decision-time``), else the
    claim's metric, else the first metric table of the report."""
    tables = part.dir / "tables"
    tasks = list(dict.fromkeys(part.runs["task"]))
    wanted = [table] if table else ([metric] if metric else [])
    wanted += list((part.meta["experiment"].get("report") or {}).get("table") or [])
    for task in tasks:
        for name in wanted:
            if (tables / f"{task}-{name}.csv").is_file():
                return task, tables / f"{task}-{name}.csv"
    return None


def _paper_entry(part: Part, row: str, method: str, metric: str) -> printed.PrintedNumber | None:
    ref = part.meta["experiment"].get("reference")
    name = ref.get("table") if isinstance(ref, dict) else ref
    file = ref.get("file") if isinstance(ref, dict) else None
    if not name:
        return None
    table = printed.load_reference(file).get(name)
    if table is None or row != method:  # a grid point's row: its shares alone
        return None
    return table.entry(method, metric)


def _share(x: Any) -> str:
    return "–" if x is None or pd.isna(x) else f"{float(x):.1%}"


def metric_lines(part: Part, task: str, path: Path, metric: str) -> list[str]:
    """The metric table of ``tables/<task>-<metric>.csv``: ours and the paper's printed
    numbers, each as a share of the oracle where the report has one."""
    frame = pd.read_csv(path)
    shares = "share" in frame
    paper_shares = "paper_share" in frame
    head = "| method | ours: mean ± std (n) | the paper |" + (" ours / oracle |" if shares
                                                          else "") + \
        (" paper / oracle |" if paper_shares else "")
    lines = [f"`{task}`, {metric} ([table data]({_rel(path)})):", "", head,
             "|---|---|---|" + "---|" * (shares + paper_shares)]
    for r in frame.to_dict("records"):
        entry = _paper_entry(part, r["row"], r["method"], metric)
        paper = "–" if entry is None or entry.mean is None else fmt(entry.mean) + (
            f" ± {fmt(entry.std)}" if entry.std is not None else "")
        row = f"| {r['row']} | {fmt(r['mean'])} ± {fmt(r['std'])} ({int(r['n'])}) | {paper} |"
        if shares:
            row += f" {_share(r['share'])} |"
        if paper_shares:
            row += f" {_share(r['paper_share'])} |"
        lines.append(row)
    return [*lines, ""]


def decision_time_lines(part: Part, task: str, path: Path) -> list[str]:
    """The decision-time table of a report: median and p95 per step, the paper's beside."""
    frame = pd.read_csv(path)
    paper = printed.load_tables().get("decision_time")
    paper_rows = paper.rows.get(task, {}) if paper is not None else {}
    lines = [f"`{task}`, decision time per step ([table data]({_rel(path)})):", "",
             "| method | median (s) | p95 (s) | the paper (s) |", "|---|---|---|---|"]
    for r in frame.to_dict("records"):
        e = paper_rows.get(r["method"])
        lines.append(f"| {r['row']} | {fmt(_num(r['median_s']), 3)} | "
                     f"{fmt(_num(r['p95_s']), 3)} | "
                     f"{fmt(e.mean, 3) if e is not None and e.mean is not None else '–'} |")
    return [*lines, ""]


def _num(x: Any) -> float | None:
    return None if x is None or pd.isna(x) else float(x)


_ROOT: list[Path] = []


def _rel(path: Path) -> str:
    """``path`` relative to the index's folder (set by :func:`write`)."""
    import os

    return os.path.relpath(Path(path).resolve(), _ROOT[-1].resolve()) if _ROOT \
        else str(path)


def _head_commit() -> str:
    try:
        out = subprocess.run(["git", "rev-parse", "--short=7", "HEAD"], capture_output=True,
                             text=True, timeout=10, check=False)
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return out.stdout.strip() or "unknown"


def write(profile: str, entries: list, parts: dict[str, Part], sources: dict[str, str],
          out: Path, times: Times, title_note: str) -> Path:
    """``out/README.md`` for the paper's ``entries`` (:func:`bench.engine.paper.entries`) from the
    ``parts`` by experiment; ``sources``: experiment -> what :func:`bench.spec.load` takes;
    ``times``: the stage times that estimate the parts with no data."""
    from bench.engine.paper import claim_line

    out.mkdir(parents=True, exist_ok=True)
    _ROOT.append(out)
    try:
        stale = {name: staleness(p, profile, sources[name]) for name, p in parts.items()
                 if p.state == "data"}
        lines = [f"# The paper at profile {profile}", "", title_note, "",
                 f"- assembled at commit {_head_commit()}, "
                 f"{dt.datetime.now(dt.UTC).strftime('%Y-%m-%d %H:%M UTC')}; a part marked "
                 "**stale** has cells whose stage keys differ at this commit (they would "
                 "rerun: `bench verify` on its store says which module changed)",
                 "- each part's numbers are its own report's (its commit and machine kinds "
                 "below); the paper's printed numbers stand beside ours, and both as shares "
                 "of the oracle where the setups differ in scale", "",
                 "| paper table or figure | experiment | data | commits | current? |",
                 "|---|---|---|---|---|"]
        for entry in entries:
            part = parts[entry.experiment]
            link = f"[`{part.name}`]({_rel(part.dir / 'README.md')})" \
                if (part.dir / "README.md").is_file() else f"`{part.name}`"
            commits = _commits(part.runs) if part.runs is not None else "–"
            lines.append(f"| {entry.title} | {link} | {part.state} | {commits} | "
                         f"{stale.get(entry.experiment, '–')} |")
        lines.append("")
        for entry in entries:
            lines += _section(entry, parts[entry.experiment],
                              stale.get(entry.experiment, "not checked"), claim_line)
        lines += _missing(entries, parts, sources, profile, times)
        path = out / "README.md"
        path.write_text("\n".join(lines) + "\n")
        return path
    finally:
        _ROOT.pop()


def _section(entry, part: Part, stale: str, claim_line) -> list[str]:
    lines = [f"## {entry.title}", ""]
    if part.state == "not run":
        return [*lines, f"Experiment `{part.name}`: not run at this profile (no report).", ""]
    if part.state == "no data":
        return [*lines, f"Experiment `{part.name}`: **no data**; its report "
                f"([README]({_rel(part.dir / 'README.md')})) predates the data files "
                f"({part.why_not}), so its numbers are not assembled here.", ""]
    runs, meta = part.runs, part.meta
    lines += [f"Experiment `{part.name}` ([full report]({_rel(part.dir / 'README.md')})): "
              f"{len(runs)} cells, {int((runs['status'] == 'done').sum())} done; commits "
              f"{_commits(runs)}; machine kinds: {_machines(runs)}; "
              f"{stale}.", ""]
    done = runs[runs["status"] == "done"]
    lines += [claim_line(done, entry.claim, meta.get("directions") or {}), ""]
    body = next(iter(entry.claim.values()))
    metric = body.get("metric") if isinstance(body, dict) else None
    found = _table_name(part, metric, entry.table)
    if found is None:
        return [*lines, "No table of this metric in the report's data.", ""]
    task, path = found
    if entry.table == "decision-time":
        return [*lines, *decision_time_lines(part, task, path)]
    if "mean" not in pd.read_csv(path, nrows=0).columns:  # a table of texts (a pivot)
        return [*lines, *text_lines(task, path, entry.table or "")]
    return [*lines, *metric_lines(part, task, path, path.stem[len(task) + 1:])]


def text_lines(task: str, path: Path, name: str) -> list[str]:
    """A table whose cells are texts (``tables/<task>-pivot.csv``), as it is."""
    frame = pd.read_csv(path, dtype=str, keep_default_na=False)
    lines = [f"`{task}`, {name} ([table data]({_rel(path)})):", "",
             "| " + " | ".join(frame.columns) + " |", "|" + "---|" * len(frame.columns)]
    lines += ["| " + " | ".join(row) + " |" for row in frame.itertuples(index=False)]
    return [*lines, ""]


def _missing(entries, parts: dict[str, Part], sources: dict[str, str], profile: str,
             times: Times) -> list[str]:
    """The parts with no data, each with its stages and CPU estimate."""
    from bench import spec
    from bench.engine.plan import build

    names = list(dict.fromkeys(e.experiment for e in entries
                               if parts[e.experiment].state != "data"))
    if not names:
        return []
    lines = ["## Parts with no data yet", "",
             "Each with the stages its plan holds and their CPU time, estimated "
             "(`bench.engine.estimate`) from the stage times of the committed reports' data "
             f"and those kept beside this index (`{TIMES_FILE}`, from the `--results` folder "
             "it was last given): the median time of the same stage kind, task and method "
             "at this profile ('seen'), else at another profile times the largest ratio of "
             "the budget counts ('scaled', an upper estimate), else, for a method never "
             "timed, the median of the other methods' stages of that kind and task at this "
             "profile ('kindred', a guess); a stage of a kind never timed counts as unknown "
             "and the estimate is then a lower bound.", "",
             "| experiment | state | stages | seen | scaled | kindred | unknown "
             "| CPU estimate (h) |",
             "|---|---|---|---|---|---|---|---|"]
    total = 0.0
    for name in names:
        try:
            plan = build(spec.load(sources[name], profile=profile))
        except (spec.SpecError, OSError, ValueError) as err:
            lines.append(f"| `{parts[name].name}` | {parts[name].state} | not planned here: "
                         f"{_first_line(err)} | – | – | – | – | – |")
            continue
        seconds, how_many = 0.0, dict.fromkeys(ESTIMATE_KINDS, 0)
        for stage in plan.stages.values():
            value, how = stage_estimate(stage, times)
            how_many[how] += 1
            seconds += value or 0.0
        total += seconds
        estimate = f"{seconds / 3600:.2f}" + (" (a lower bound)" if how_many["unknown"] else "")
        lines.append(f"| `{parts[name].name}` | {parts[name].state} | {len(plan.stages)} | "
                     f"{how_many['seen']} | {how_many['scaled']} | {how_many['kindred']} | "
                     f"{how_many['unknown']} | "
                     f"{estimate} |")
    lines += ["", f"In all {total / 3600:.1f} CPU hours for the stages with a time.", ""]
    return lines
