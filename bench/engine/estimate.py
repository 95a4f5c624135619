"""How long a stage will take, from the stages a results folder already holds.

Two uses: ``bench paper --dry-run`` sums the estimates into CPU and wall time per
experiment, and the scheduler submits first the ready stage with the longest estimated
path to the end of the plan (its own time plus the longest chain of stages waiting on it),
so that a long fit does not start last and run alone. The order changes no number: a
stage's result is a function of its key.
"""

from __future__ import annotations

import functools
import heapq
import json
from pathlib import Path
from typing import Any

import numpy as np

from bench.engine.plan import Stage

ESTIMATE_KINDS = ("seen", "scaled", "kindred", "unknown")
"""How :func:`stage_estimate` found a stage's time, the counts' keys in the estimate tables."""

Times = dict[tuple, list[tuple[float, dict[str, float], str]]]
"""(kind, task, method, profile) -> (wall seconds, budget counts, :func:`_params`)."""


def _signature(stage: Stage) -> tuple:
    return (stage.kind, stage.task, stage.method, stage.profile)


def _counts(stage: Stage) -> dict[str, float]:
    """The integer entries of a stage's budget and settings (episodes, nodes, steps)."""
    return {k: float(v) for k, v in {**stage.budget, **stage.settings}.items()
            if isinstance(v, int) and not isinstance(v, bool) and v > 0}


def _differs(counts: dict[str, float], other: dict[str, float]) -> bool:
    """Whether a budget count that both record differs."""
    return any(k in other and other[k] != v for k, v in counts.items())


def _params(stage: Stage) -> str:
    """What else sets a stage's size: its task's and method's parameters, budget, settings."""
    return json.dumps([stage.task_params, stage.method_params, stage.budget, stage.settings],
                      sort_keys=True, default=str)


@functools.cache
def _choices(params: str) -> tuple[tuple[str, Any], ...]:
    """The named choices among :func:`_params` (strings and flags: a solver, a form), which
    change a stage's time more than any count does (a SCIP fit against an alternating one).
    Cached: the paper index compares every stage with every earlier time of its kind."""
    try:
        parts = json.loads(params)
    except ValueError:
        return ()
    return tuple(sorted((f"{i}.{k}", v) for i, part in enumerate(parts)
                        if isinstance(part, dict)
                        for k, v in part.items() if isinstance(v, str | bool)))


def _read_json(path: Path) -> dict[str, Any]:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return {}


def stage_times(results: str | Path) -> Times:
    """(wall seconds, budget counts, :func:`_params`) of every finished stage in a
    results folder, by (kind, task, method, profile), read from the stages' own records
    (so stages of any commit count, whatever the keys of the code checked out)."""
    out: Times = {}
    root = Path(results)
    if not root.is_dir():
        return out
    for meta_file in sorted(root.glob("*/stages/*/meta.json")):
        meta = _read_json(meta_file)
        spec_ = meta.get("spec") or {}
        if meta.get("status") == "done" and meta.get("wall_s") is not None and spec_:
            stage = Stage(spec_["kind"], meta_file.parent.name, spec_.get("task"),
                          spec_.get("task_params") or {}, 0,
                          spec_.get("method"), spec_.get("method_params") or {},
                          profile=spec_.get("profile"), budget=spec_.get("budget") or {},
                          settings=spec_.get("settings") or {})
            out.setdefault(_signature(stage), []).append(
                (float(meta["wall_s"]), _counts(stage), _params(stage)))
    for meta_file in sorted(root.glob("*/runs/*/meta.json")):
        meta, cell = _read_json(meta_file), _read_json(meta_file.with_name("spec.json"))
        if meta.get("status") == "done" and meta.get("wall_s") is not None and cell:
            stage = Stage("evaluate", meta.get("key", ""), cell.get("task"), {}, 0,
                          cell.get("method"), profile=cell.get("profile"))
            out.setdefault(_signature(stage), []).append((float(meta["wall_s"]), {}, ""))
    return out


TIMES_COLUMNS = ("kind", "task", "method", "profile", "wall_s", "counts", "params")


def times_frame(times: Times):
    """The stage times as a table (a row a distinct stage time), to keep as data."""
    import pandas as pd

    rows = {(*sig, wall, json.dumps(counts, sort_keys=True), params)
            for sig, entries in times.items() for wall, counts, params in entries}
    return pd.DataFrame(sorted(rows, key=str), columns=list(TIMES_COLUMNS))


def times_from_frame(frame) -> Times:
    """:func:`times_frame`'s table back as stage times."""
    out: Times = {}
    for r in frame.to_dict("records"):
        sig = tuple(None if isinstance(v, float) and v != v else v
                    for v in (r["kind"], r["task"], r["method"], r["profile"]))
        params = "" if not isinstance(r["params"], str) else r["params"]
        out.setdefault(sig, []).append((float(r["wall_s"]), json.loads(r["counts"]), params))
    return out


def stage_estimate(stage: Stage, times: Times) -> tuple[float | None, str]:
    """(seconds, how): the median earlier time of the same kind, task, method and profile,
    of those with the same parameters, budget and settings where there are any, else of
    those with the same named choices (:func:`_choices`), else of all of them, where the
    budget's counts are the same ("seen"); else that of the same
    profile (a budget override) or another one times the largest ratio of the budget's
    counts (episodes, nodes, ...) between the two ("scaled", an upper estimate); else, for a
    method never timed, the median of the other methods' stages of its kind on its task at
    its profile ("kindred": a robot training of a new method as the robot trainings seen);
    else None ("unknown")."""
    counts = _counts(stage)
    same = times.get(_signature(stage))
    if same:
        params = _params(stage)
        alike = [t for t, _, p in same if p == params]
        if alike:
            return float(np.median(alike)), "seen"
        choices = _choices(params)
        chosen = [(t, other) for t, other, p in same if _choices(p) == choices]
        for pool in (chosen, [(t, other) for t, other, _ in same]):
            if pool and not any(_differs(counts, other) for _, other in pool):
                return float(np.median([t for t, _ in pool])), "seen"
    candidates = sorted(times.items(), key=lambda item: (item[0] != _signature(stage),
                                                         str(item[0])))
    for (kind, task, method, _), rows in candidates:
        if (kind, task, method) != (stage.kind, stage.task, stage.method):
            continue
        scaled = []
        for wall, other, _ in rows:
            ratios = [counts[k] / other[k] for k in counts if k in other and other[k] > 0]
            scaled.append(wall * max([1.0, *ratios]))
        return float(np.median(scaled)), "scaled"
    kindred = [wall for (kind, task, _, profile), rows in times.items()
               if (kind, task, profile) == (stage.kind, stage.task, stage.profile)
               for wall, _, _ in rows]
    if kindred:
        return float(np.median(kindred)), "kindred"
    return None, "unknown"


def own_estimates(stages: dict[str, Stage], times: Times) -> dict[str, float]:
    """Per stage, :func:`stage_estimate`'s seconds; a stage without one counts as the
    median of the known ones (1 s when none is known)."""
    own = {k: stage_estimate(s, times)[0] for k, s in stages.items()}
    known = [v for v in own.values() if v is not None]
    fill = float(np.median(known)) if known else 1.0
    return {k: fill if v is None else v for k, v in own.items()}


def _users(stages: dict[str, Stage], keys) -> dict[str, list[str]]:
    """Per key of ``keys``, the stages among them that take it as an input."""
    users: dict[str, list[str]] = {k: [] for k in keys}
    for key in users:
        for dep in stages[key].deps.values():
            if dep in users:
                users[dep].append(key)
    return users


def _levels(stages: dict[str, Stage], own: dict[str, float]) -> dict[str, float]:
    users = _users(stages, stages)
    level: dict[str, float] = {}

    def visit(key: str) -> float:
        if key not in level:
            level[key] = own[key] + max((visit(u) for u in users[key]), default=0.0)
        return level[key]

    for key in stages:
        visit(key)
    return level


def priorities(stages: dict[str, Stage], times: Times) -> dict[str, float]:
    """Per stage, the estimated seconds of the longest path from its start to the end of
    the plan: its own estimate (:func:`own_estimates`) plus the largest priority among the
    stages that need it; with no history every stage counts alike, so the longest chain
    of stages goes first."""
    return _levels(stages, own_estimates(stages, times))


def schedule(stages: dict[str, Stage], times: Times, workers: int,
             done: set[str] | frozenset[str] = frozenset()) -> float:
    """Estimated wall seconds of running the stages not in ``done`` on ``workers``, as the
    scheduler runs them: whenever a worker is free it takes the ready stage of highest
    :func:`priorities`, and each stage takes its :func:`own_estimates` seconds. Inputs in
    ``done`` or outside ``stages`` count as finished."""
    own = own_estimates(stages, times)
    level = _levels(stages, own)
    todo = [k for k in stages if k not in done]
    users = _users(stages, todo)
    waiting = {k: sum(1 for d in stages[k].deps.values() if d in users) for k in todo}
    order = {k: i for i, k in enumerate(todo)}
    ready = [(-level[k], order[k], k) for k in todo if waiting[k] == 0]
    heapq.heapify(ready)
    running: list[tuple[float, int, str]] = []
    now = 0.0
    while ready or running:
        while ready and len(running) < max(1, workers):
            _, i, key = heapq.heappop(ready)
            heapq.heappush(running, (now + own[key], i, key))
        now, _, key = heapq.heappop(running)
        for user in users[key]:
            waiting[user] -= 1
            if waiting[user] == 0:
                heapq.heappush(ready, (-level[user], order[user], user))
    return now
