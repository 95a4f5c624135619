"""The public run API: ``bench.run(experiment, results, executor=...)`` runs (or resumes) an
experiment into a results folder and returns what it did (:class:`bench.engine.execute.Summary`).

One path for every caller (``bench run``, ``bench paper``, ``bench tune``'s trials, the
plug-in checks): plan the experiment, lock its store, refuse a different experiment saved
under the same name and profile (``force`` replaces it, keeping the stored stages whose
keys match), save it, copy the finished stages that a sibling experiment of the same folder
has under the same keys (``reuse``), and run what is left on the executor, the driver
writing the store.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from bench import spec
from bench.core.errors import LockedError
from bench.engine.execute import (
    Executor,
    SerialExecutor,
    Summary,
    done_stages,
    make_executor,
    run_plan,
)
from bench.engine.plan import Plan, build
from bench.engine.progress import Progress
from bench.storage.store import Store

SHAPES_RESULTS = False
"""Driving a run decides which stages run, never what a stage computes."""

COMPARED_FIELDS = ("tasks", "methods", "grid", "settings", "plugins", "profile")
"""The fields of a saved experiment that must match for a run to add rows to its folder."""

__all__ = ["COMPARED_FIELDS", "ExperimentChanged", "LockedError", "Runnable", "changed_fields",
           "run"]


class ExperimentChanged(ValueError):
    """Results folders hold different experiments of the same names and profiles:
    ``changes`` maps each such folder to what differs (``folder``, ``fields``: the first)."""

    def __init__(self, folder: Path | dict[Path, list[str]], fields: list[str] | None = None,
                 ) -> None:
        self.changes = dict(folder) if isinstance(folder, dict) else {folder: list(fields or [])}
        self.folder, self.fields = next(iter(self.changes.items()))
        super().__init__("; ".join(
            f"{where} holds a different experiment of the same name and profile "
            f"({'; '.join(what)})" for where, what in self.changes.items()))


def changed_fields(saved: Path, exp: spec.Experiment) -> list[str]:
    """What differs between the experiment saved at ``saved`` and ``exp`` (none where
    nothing is saved)."""
    if not saved.exists():
        return []
    try:
        old = spec.load(saved).as_dict()
    except spec.SpecError:
        return ["the saved experiment.yaml no longer validates"]
    new = exp.as_dict()
    return [f"{key}: {json.dumps(old.get(key), default=str)} -> "
            f"{json.dumps(new.get(key), default=str)}"
            for key in COMPARED_FIELDS if old.get(key) != new.get(key)]


Runnable = spec.Experiment | str | Path
"""An experiment, or what :func:`bench.spec.load` takes (a file, ``quick/av-main``)."""


def run(experiment: Runnable | Sequence[Runnable], results: str | Path = "results",
        executor: Executor | str | None = None, *, workers: int | None = None,
        address: str | None = None, reuse: bool = True, force: bool = False,
        progress: bool | Progress = False, plan: Plan | Sequence[Plan] | None = None,
        times: Any = None, lock: bool = True) -> Summary:
    """Run or resume ``experiment`` (an :class:`~bench.spec.Experiment` or what
    :func:`bench.spec.load` takes; or a list of them, run as one plan whose shared stages
    run once and land in every folder that holds them) into ``results``; the
    :class:`~bench.engine.execute.Summary` of what ran, with ``adopted`` the stages copied
    from sibling experiments.

    ``executor``: an :class:`~bench.engine.execute.Executor`, or ``"ray"`` (the default: a
    local Ray of ``workers`` CPUs, or the cluster at ``address``) or ``"serial"``; a run
    with nothing left to compute starts no Ray. An executor given as an object is left open
    for the caller; one made here is closed. ``progress``: True draws the progress line on
    stderr, or pass a :class:`~bench.engine.progress.Progress`. ``plan``: the plan(s)
    already built for ``experiment``. ``lock=False``: the caller holds the stores' locks
    (a study running trial after trial). Raises :class:`ExperimentChanged` (nothing
    written) and :class:`~bench.core.errors.LockedError` (another process writes one)."""
    many = isinstance(experiment, list | tuple)
    exps = [e if isinstance(e, spec.Experiment) else spec.load(e)
            for e in (experiment if many else [experiment])]
    plans = [build(e) for e in exps] if plan is None else \
        list(plan) if isinstance(plan, list | tuple) else [plan]
    if len(plans) != len(exps):
        raise ValueError(f"{len(plans)} plans for {len(exps)} experiments")
    stores = [Store(results, e.id) for e in exps]
    if len({s.dir for s in stores}) != len(stores):
        raise ValueError("two of the experiments share a results folder (the same name and "
                         "profile)")
    locked: list[Store] = []
    made = None
    try:
        for store in stores if lock else []:
            store.lock()
            locked.append(store)
        changes = {} if force else {
            s.dir: c for e, s in zip(exps, stores, strict=True)
            if (c := changed_fields(s.dir / "experiment.yaml", e))}
        if changes:
            raise ExperimentChanged(changes)
        adopted: dict[str, str] = {}
        for exp, store, own in zip(exps, stores, plans, strict=True):
            store.write_experiment(exp.as_dict())
            if reuse:
                adopted.update(store.adopt(own.stages.values()))
        if len(plans) == 1:
            whole, where = plans[0], stores[0]
        else:
            from bench.engine.paper import RoutedStore, merged_plan

            whole, where = merged_plan(plans), RoutedStore(stores, plans)
        done = done_stages(whole, where)
        if executor is None or isinstance(executor, str):
            kind = "serial" if len(done) == len(whole.stages) else (executor or "ray")
            executor = made = (SerialExecutor() if kind == "serial"
                               else make_executor(kind, workers=workers, address=address))
        if not isinstance(progress, Progress):
            progress = Progress(total=len(whole.stages) - len(done), cached=len(done),
                                stream=sys.stderr if progress else None)
        summary = run_plan(whole, where, executor, progress, times)
        summary.adopted = adopted
        return summary
    finally:
        if made is not None:
            made.close()
        for store in locked:
            store.unlock()
