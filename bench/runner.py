"""The public run API: ``bench.run(experiment, results, executor=...)`` runs (or resumes) an
experiment into a results folder and returns what it did (:class:`bench.engine.execute.Summary`).

One path for every caller (``bench run``, ``bench tune``'s trials, the plug-in checks):
plan the experiment, lock its store, refuse a different experiment saved under the same
name and profile (``force`` replaces it, keeping the stored stages whose keys match), save
it, copy the finished stages that a sibling experiment of the same folder has under the
same keys (``reuse``), and run what is left on the executor, the driver writing the store.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

from bench import spec
from bench.core.errors import LockedError
from bench.engine.execute import Executor, SerialExecutor, Summary, make_executor, run_plan
from bench.engine.plan import Plan, build
from bench.engine.progress import Progress
from bench.storage.store import Store

SHAPES_RESULTS = False
"""Driving a run decides which stages run, never what a stage computes."""

COMPARED_FIELDS = ("tasks", "methods", "grid", "settings", "plugins", "profile")
"""The fields of a saved experiment that must match for a run to add rows to its folder."""

__all__ = ["COMPARED_FIELDS", "ExperimentChanged", "LockedError", "changed_fields", "run"]


class ExperimentChanged(ValueError):
    """The results folder holds a different experiment of the same name and profile."""

    def __init__(self, folder: Path, fields: list[str]) -> None:
        self.folder, self.fields = folder, fields
        super().__init__(f"{folder} holds a different experiment of the same name and profile "
                         f"({'; '.join(fields)})")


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


def run(experiment: spec.Experiment | str | Path, results: str | Path = "results",
        executor: Executor | str | None = None, *, workers: int | None = None,
        address: str | None = None, reuse: bool = True, force: bool = False,
        progress: bool | Progress = False, plan: Plan | None = None,
        times: Any = None) -> Summary:
    """Run or resume ``experiment`` (an :class:`~bench.spec.Experiment`, or what
    :func:`bench.spec.load` takes) into ``results``; the :class:`~bench.engine.execute.Summary` of
    what ran, with ``adopted`` the stages copied from sibling experiments.

    ``executor``: an :class:`~bench.engine.execute.Executor`, or ``"ray"`` (the default: a local
    Ray of ``workers`` CPUs, or the cluster at ``address``) or ``"serial"``; a run with
    nothing left to compute starts no Ray. An executor given as an object is left open for
    the caller; one made here is closed. ``progress``: True draws the progress line on
    stderr, or pass a :class:`~bench.engine.progress.Progress`. Raises
    :class:`ExperimentChanged` (nothing written) and :class:`~bench.core.errors.LockedError`
    (another process writes the experiment)."""
    exp = experiment if isinstance(experiment, spec.Experiment) else spec.load(experiment)
    plan = plan if plan is not None else build(exp)
    store = Store(results, exp.id)
    store.lock()
    made = None
    try:
        changed = [] if force else changed_fields(store.dir / "experiment.yaml", exp)
        if changed:
            raise ExperimentChanged(store.dir, changed)
        store.write_experiment(exp.as_dict())
        adopted = store.adopt(plan.stages.values()) if reuse else {}
        done = {k for k, s in plan.stages.items() if store.is_done(s)}
        if executor is None or isinstance(executor, str):
            kind = "serial" if len(done) == len(plan.stages) else (executor or "ray")
            executor = made = (SerialExecutor() if kind == "serial"
                               else make_executor(kind, workers=workers, address=address))
        if not isinstance(progress, Progress):
            progress = Progress(total=len(plan.stages) - len(done), cached=len(done),
                                stream=sys.stderr if progress else None)
        summary = run_plan(plan, store, executor, progress, times)
        summary.adopted = adopted
        return summary
    finally:
        if made is not None:
            made.close()
        store.unlock()
