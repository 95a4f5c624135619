"""``bench paper``: every experiment that reproduces a table or figure of the paper, as one
plan on one executor, and an index report of the paper's claims.

``paper.yaml`` lists the paper's tables and figures in its order, each with its experiment
and the claim its section checks. The experiments' plans are merged (a stage that two
experiments share has one key, so it runs once) and run through :class:`RoutedStore`, which
writes each finished stage into every experiment folder whose plan holds it; each folder
stays a complete, resumable experiment of its own (``bench report``, ``bench status``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from bench import spec
from bench.engine.estimate import ESTIMATE_KINDS, Times, stage_estimate
from bench.engine.plan import Plan, Stage
from bench.reporting import stats
from bench.reporting.compare import fmt
from bench.storage.store import Store

LIST_FILE = Path(__file__).with_name("paper.yaml")


@dataclass(frozen=True)
class PaperItem:
    """A table or figure of the paper: its title, experiment and claim, and optionally the
    table of the experiment's report the index shows (default: the claim's metric)."""

    title: str
    experiment: str
    claim: dict[str, Any]
    table: str | None = None


def entries(file: str | Path = LIST_FILE) -> list[PaperItem]:
    """The paper's tables and figures in its order."""
    with open(file) as fh:
        raw = yaml.safe_load(fh)
    out = []
    for i, item in enumerate(raw):
        if not isinstance(item, dict) or not {"title", "experiment", "claim"} <= set(item):
            raise ValueError(f"{file}: entry {i}: expected {{title, experiment, claim}}, got "
                             f"{item!r}")
        claim = item["claim"]
        if not isinstance(claim, dict) or len(claim) != 1 or \
                next(iter(claim)) not in ("better", "flat", "none"):
            raise ValueError(f"{file}: entry {i} ({item['title']}): claim must be one of "
                             f"better, flat or none, got {claim!r}")
        kind, body = next(iter(claim.items()))
        if kind == "better" and not isinstance(body.get("by", ""), str):
            raise ValueError(f"{file}: entry {i} ({item['title']}): claim's by must be the "
                             f"name of a grid axis, got {body['by']!r}")
        table = item.get("table")
        if table is not None and not isinstance(table, str):
            raise ValueError(f"{file}: entry {i} ({item['title']}): table must be a name "
                             f"(a metric, or decision-time), got {table!r}")
        out.append(PaperItem(item["title"], item["experiment"], claim, table))
    return out


def _source(name: str, profile: str) -> str:
    """A shipped experiment's ``<profile>/<name>``, or a YAML file's own path."""
    return name if name.endswith((".yaml", ".yml")) else f"{profile}/{name}"


def experiments(profile: str, file: str | Path = LIST_FILE) -> list[spec.Experiment]:
    """Each experiment of the list once, loaded at ``profile`` (an entry may name a YAML
    file instead of a shipped experiment)."""
    names = list(dict.fromkeys(e.experiment for e in entries(file)))
    return [spec.load(_source(name, profile), profile=profile) for name in names]


def merged_plan(plans: list[Plan]) -> Plan:
    """One plan holding every stage of ``plans`` once (the first plan's copy of a shared
    key, its cell indices shifted into the concatenated cells)."""
    cells, stages, keys, offset = [], {}, [], 0
    for plan in plans:
        for key, stage in plan.stages.items():
            if key not in stages:
                stages[key] = dataclasses.replace(stage, cells=[c + offset for c in stage.cells])
        cells += plan.cells
        keys += plan.cell_keys
        offset += len(plan.cells)
    ordered = {k: stages[k] for k in _dependency_order(stages)}
    return Plan(plans[0].experiment, cells, ordered, keys)


def _dependency_order(stages: dict[str, Stage]) -> list[str]:
    out: list[str] = []
    seen: set[str] = set()

    def visit(key: str) -> None:
        if key in seen:
            return
        seen.add(key)
        for dep in stages[key].deps.values():
            visit(dep)
        out.append(key)

    for key in stages:
        visit(key)
    return out


class RoutedStore:
    """The store side of a merged plan: reads a stage from whichever experiment folder holds
    it, writes it into every folder whose plan holds it (a run with that folder's own cell
    information), and rebuilds each folder's runs table from its own plan."""

    def __init__(self, stores: list[Store], plans: list[Plan]) -> None:
        self.stores, self.plans = stores, plans

    def _holders(self, stage: Stage) -> list[tuple[Store, Plan]]:
        return [(s, p) for s, p in zip(self.stores, self.plans, strict=True)
                if stage.key in p.stages]

    def _local(self, stage: Stage, plan: Plan) -> Stage:
        return plan.stages[stage.key]

    def damaged(self, stages) -> dict[str, list[str]]:
        out: dict[str, list[str]] = {}
        for stage in stages:
            for store, plan in self._holders(stage):
                out.update(store.damaged([self._local(stage, plan)]))
        return out

    def read_meta(self, stage: Stage) -> dict[str, Any] | None:
        metas = [s.read_meta(self._local(stage, p)) for s, p in self._holders(stage)]
        done = [m for m in metas if m and m.get("status") == "done"]
        if done and len(done) < len(metas):  # complete the folders that lack it
            self._fill(stage)
        return done[0] if done else next((m for m in metas if m), None)

    def _fill(self, stage: Stage) -> None:
        holders = self._holders(stage)
        for store, plan in holders:
            local = self._local(stage, plan)
            if not store.is_done(local):
                store.adopt([local])

    def load_artifact(self, stage: Stage) -> Any:
        for store, plan in self._holders(stage):
            local = self._local(stage, plan)
            if store.is_done(local):
                return store.load_artifact(local)
        raise FileNotFoundError(f"stage {stage.key} ({stage.label}) is in no folder")

    def write_stage(self, stage: Stage, meta: dict[str, Any], artifact: Any) -> None:
        for store, plan in self._holders(stage):
            store.write_stage(self._local(stage, plan), meta, artifact)

    def write_run(self, stage: Stage, meta: dict[str, Any], result: Any,
                  cell: dict[str, Any], upstream: dict[str, Any]) -> None:
        from bench.engine.execute import _cell_info

        for store, plan in self._holders(stage):
            store.write_run(self._local(stage, plan), meta, result,
                            _cell_info(plan, stage.key), upstream)

    def discard(self, stage: Stage) -> None:
        for store, plan in self._holders(stage):
            store.discard(self._local(stage, plan))

    def write_runs_table(self, plan: Plan) -> None:
        for store, own in zip(self.stores, self.plans, strict=True):
            store.write_runs_table(own)


# -- the estimate of --dry-run -----------------------------------------------------------

def to_run(plans: list[Plan], stores: list[Store]) -> list[tuple[Plan, list[Stage]]]:
    """Per experiment, the stages it will run: not done, not copied from another folder of
    the results, and not already counted with an earlier experiment holding it."""
    seen: set[str] = set()
    out = []
    for plan, store in zip(plans, stores, strict=True):
        todo = [s for k, s in plan.stages.items() if k not in seen and not store.is_done(s)]
        have = store.adopt(todo, copy=False)
        out.append((plan, [s for s in todo if s.key not in have]))
        seen |= set(plan.stages)
    return out


def estimate(runs: list[tuple[Plan, list[Stage]]], times: Times) -> list[dict[str, Any]]:
    """Per experiment of ``runs`` (:func:`to_run`): stages to run and their CPU seconds
    (:func:`stage_estimate`), with how many were seen, scaled, kindred or unknown."""
    rows = []
    for plan, todo in runs:
        row = {"experiment": plan.experiment.name, "stages": len(plan.stages),
               "to_run": len(todo), "cpu_s": 0.0, **dict.fromkeys(ESTIMATE_KINDS, 0)}
        for stage in todo:
            seconds, how = stage_estimate(stage, times)
            row[how] += 1
            row["cpu_s"] += seconds or 0.0
        rows.append(row)
    return rows


# -- the index report ----------------------------------------------------------------------

def _by_seed(df, method: str, metric: str) -> dict[int, float]:
    rows = df[(df["method"] == method) & df[metric].notna()] if metric in df else df.iloc[:0]
    return {int(s): float(v) for s, v in rows.groupby("seed")[metric].mean().items()}


def _better(df, a: str, b: str, metric: str, higher: bool) -> str | None:
    """``a`` against ``b`` on ``metric`` in ``df``: verdict, wins on shared seeds, relative
    difference of the means with its bootstrap interval; None without runs of both."""
    xa, xb = _by_seed(df, a, metric), _by_seed(df, b, metric)
    if not xa or not xb:
        return None
    k, n = stats.wins(xa, xb, higher=higher)
    va, vb = np.array(list(xa.values())), np.array(list(xb.values()))
    rel = stats.relative_difference(va, vb)
    low, high = stats.relative_difference_ci(va, vb)
    interval = (f"[{100 * low:+.1f}%, {100 * high:+.1f}%]"
                if np.isfinite(low) and np.isfinite(high) else "[–, –]")
    sign = 1.0 if higher else -1.0
    lo = min(sign * low, sign * high)
    if not np.isfinite(rel):
        verdict = "not measured"
    elif sign * rel > 0 and np.isfinite(lo) and lo > 0:
        verdict = "**holds**"
    elif sign * rel > 0:
        verdict = "**not shown** (ahead on the means, the interval includes no difference)"
    else:
        verdict = "**does not hold**"
    return (f"{verdict}; {a} ahead on {k}/{n} shared seeds, relative difference of the "
            f"means {100 * rel:+.1f}% {interval}")


def _axis_value(value: Any) -> str:
    return f"{value:g}" if isinstance(value, (float, np.floating)) else str(value)


def claim_line(df, claim: dict[str, Any], directions: dict[str, str]) -> str:
    """Whether the claim holds in the runs table ``df`` (done runs), with its statistic.
    A ``better`` claim with ``by: <grid axis>`` is also tested at each value of the axis
    (pooled, a seed's value is its mean over the axis)."""
    kind, body = next(iter(claim.items()))
    if kind == "none":
        return f"No claim to test: {body}."
    if kind == "better":
        a, b, metric = body["a"], body["b"], body["metric"]
        higher = directions.get(metric, "higher") != "lower"
        pooled = _better(df, a, b, metric, higher)
        if pooled is None:
            return f"Claim: {a} ahead of {b} on {metric}: not measured (no finished runs)."
        by = body.get("by")
        head = (f"Claim: {a} ahead of {b} on {metric} ({'higher' if higher else 'lower'} is "
                f"better)")
        if by is None:
            return f"{head}: {pooled} (bootstrap over seeds)."
        if by not in df:
            return f"{head}: {pooled} (bootstrap over seeds); no column {by} to split it by."
        parts = [f"at {by} = {_axis_value(value)}: "
                 f"{_better(group, a, b, metric, higher) or 'not measured'}"
                 for value, group in df.groupby(by, sort=True)]
        return (f"{head}, pooled over {by}: {pooled}; " + "; ".join(parts)
                + " (bootstrap over seeds).")
    metric, over, method = body["metric"], body["over"], body["method"]
    within = float(body.get("within", 0.05))
    rows = df[(df["method"] == method) & df[metric].notna()] if metric in df and \
        over in df else df.iloc[:0]
    means = rows.groupby(over)[metric].mean()
    if means.size < 2:
        return f"Claim: {metric} of {method} flat over {over}: not measured."
    spread = float(means.max() - means.min())
    scale = float(np.abs(means).max()) or 1.0
    verdict = "**holds**" if spread <= within * scale else "**does not hold**"
    return (f"Claim: {metric} of {method} varies little over {over} (within "
            f"{100 * within:.0f}% of its largest mean): {verdict}; means from "
            f"{fmt(float(means.min()))} to {fmt(float(means.max()))} over "
            f"{means.size} values.")


def render_index(profile: str, results: str | Path, out: str | Path,
                 file: str | Path = LIST_FILE) -> Path:
    """After ``bench paper``: each experiment's full report rendered with its data under
    ``out/<experiment-id>/``, then ``out/README.md`` assembled from that data
    (:func:`bench.reporting.index.write`)."""
    from bench.engine.estimate import stage_times
    from bench.reporting import index, report

    out = Path(out)
    parts, sources = {}, {}
    for entry_name, exp_id in _named(profile, file):
        exp_dir = Path(results) / exp_id
        if (exp_dir / "experiment.yaml").exists():
            report.render(exp_dir, out / exp_id)
        parts[entry_name] = index.read_part(exp_id, out / exp_id)
        sources[entry_name] = _source(entry_name, profile)
    return index.write(profile, entries(file), parts, sources, out, stage_times(results),
                       f"One section per table or figure of the paper, in its order, from the "
                       f"runs of `{results}` (`bench paper --profile {profile}`): whether its "
                       f"claim holds here, with the statistic, the main table beside the "
                       f"paper's numbers, and the experiment's full report.")


def reference_index(profile: str, reports: str | Path = "reports/reference",
                    out: str | Path | None = None, file: str | Path = LIST_FILE,
                    results: str | Path | None = None) -> Path:
    """``bench paper --index``: the index of the committed reference reports
    (``reports/<experiment-id>/``, their data alone: no store, no rerun) in
    ``reports/paper-<profile>/`` by default; the parts with no data estimated on the
    committed stage times and those of ``results``."""
    from bench.engine.estimate import stage_times
    from bench.reporting import index

    reports = Path(reports)
    out = Path(out) if out else reports / f"paper-{profile}"
    parts, sources = {}, {}
    for entry_name, exp_id in _named(profile, file):
        parts[entry_name] = index.read_part(exp_id, reports / exp_id)
        sources[entry_name] = _source(entry_name, profile)
    times = index.committed_times(list(parts.values()))
    for key, rows in index.stage_times_kept(out, stage_times(results) if results else None
                                            ).items():
        times.setdefault(key, []).extend(rows)
    return index.write(profile, entries(file), parts, sources, out, times,
                       f"One section per table or figure of the paper, in its order, "
                       f"assembled from the data of the committed reports in `{reports}` "
                       f"(`bench paper --profile {profile} --index`: each report's runs.csv, "
                       f"report.json and tables/, no results store and no rerun): whether its "
                       f"claim holds here, with the statistic, the main table beside the "
                       f"paper's numbers, and the experiment's full report.")


def _named(profile: str, file: str | Path) -> list[tuple[str, str]]:
    """(the list's name of each experiment, its store folder ``<name>-<profile>``), once
    each; read from the file's ``name`` without validating it (an experiment whose input
    files are elsewhere still has its folder)."""
    from bench.spec.specfile import resolve_path

    out = []
    for name in dict.fromkeys(e.experiment for e in entries(file)):
        source = _source(name, profile)
        try:
            raw = yaml.safe_load(resolve_path(source).read_text()) or {}
        except (OSError, ValueError, yaml.YAMLError):
            raw = {}
        title = raw.get("name") if isinstance(raw, dict) else None
        out.append((name, f"{title or Path(name).stem}-{profile}"))
    return out


def estimate_lines(rows: list[dict[str, Any]], workers: int, wall_s: float) -> list[str]:
    """The --dry-run table: per experiment and in all, CPU time, and ``wall_s``, the wall
    time on ``workers`` of :func:`bench.engine.estimate.schedule`."""
    total = sum(r["cpu_s"] for r in rows)
    out = [f"{'experiment':<26}{'stages':>8}{'to run':>8}{'CPU (h)':>9}"
           f"{'seen':>6}{'scaled':>8}{'kindred':>9}{'unknown':>9}"]
    for r in rows:
        out.append(f"{r['experiment']:<26}{r['stages']:>8}{r['to_run']:>8}"
                   f"{r['cpu_s'] / 3600:>9.2f}{r['seen']:>6}{r['scaled']:>8}"
                   f"{r['kindred']:>9}{r['unknown']:>9}")
    unknown = sum(r["unknown"] for r in rows)
    out.append(f"in all: {total / 3600:.2f} CPU hours, about {wall_s / 3600:.2f} h of wall "
               f"time on {workers} workers (the scheduler's order replayed on the estimates; "
               f"CPU time / workers is {total / 3600 / max(workers, 1):.2f} h). seen: the "
               f"median time of the same stage kind, task, method and profile in this "
               f"results folder; scaled: another profile's time times the largest ratio of "
               f"the budget counts; kindred: for a method never timed, the median of the "
               f"other methods' stages of that kind, task and profile; {unknown} stages "
               f"without any (run the quick profile first to time them; the wall time counts "
               f"them as the median of the others)")
    return out
