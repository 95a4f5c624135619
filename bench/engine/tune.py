"""Optuna studies over a method's parameters, on tuning seeds apart from the report's.

``bench tune FILE --method M --param NAME=LOW:HIGH[:log] --param NAME=a,b,c`` tunes one
method of an experiment file. Each trial sets the searched parameters, runs that method's
cells on the tuning seeds through the ordinary planner, executor and store (stages that do
not depend on the searched parameters, such as the expert demos, run once for the whole
study), and scores the trial by the mean of the metric over the cells. A trial with a
failed cell is recorded as failed and the study goes on. The study lives in the store
(``<results>/<name>-tune-<method>-<profile>/study.log``), so rerunning the command resumes
it; ``tune/<method>.csv`` holds every trial and ``tune/<method>-best.yaml`` the best one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from bench import spec
from bench.core import registry
from bench.core.params import did_you_mean
from bench.engine import plan as planner
from bench.storage.store import Store

DEFAULT_SEEDS = (1000, 1001)
"""Tuning cell seeds; a cell's evaluation episodes come from its own seed's stream, so these
never see the evaluation episodes of the report's seeds (0, 1, 2, ...)."""


@dataclass(frozen=True)
class Space:
    """One searched parameter: a float or int range (optionally log-scaled) or choices."""

    name: str
    kind: str
    low: float | None = None
    high: float | None = None
    log: bool = False
    choices: tuple[Any, ...] = ()

    def suggest(self, trial: Any) -> Any:
        if self.kind == "choice":
            return trial.suggest_categorical(self.name, list(self.choices))
        if self.kind == "int":
            return trial.suggest_int(self.name, int(self.low), int(self.high), log=self.log)
        return trial.suggest_float(self.name, float(self.low), float(self.high), log=self.log)


def parse_space(item: str, method: str, where: str = "--param") -> Space:
    """``NAME=LOW:HIGH[:log]`` (a number range, int when the parameter is an int) or
    ``NAME=a,b,c`` (choices, read as YAML); checked against the method's parameters."""
    cls = registry.get_method(method)
    name, sep, body = item.partition("=")
    name = name.strip()
    if not sep or not name or not body:
        raise spec.SpecError(where, item, "expected NAME=LOW:HIGH[:log] or NAME=a,b,c")
    if name not in cls.parameters:
        raise spec.SpecError(where, name, f"not a parameter of method {method!r}"
                                          f"{did_you_mean(name, cls.parameters)}; valid "
                                          f"parameters: {', '.join(sorted(cls.parameters))}")
    param = cls.parameters[name]
    if ":" in body:
        parts = body.split(":")
        log = len(parts) == 3 and parts[2] == "log"
        if len(parts) not in (2, 3) or (len(parts) == 3 and not log):
            raise spec.SpecError(where, name, f"range {body!r}: expected LOW:HIGH or "
                                              "LOW:HIGH:log")
        if param.type_name not in ("int", "float"):
            raise spec.SpecError(where, name, f"a range needs a number parameter, but "
                                              f"{name!r} is a {param.type_name}")
        try:
            low, high = float(parts[0]), float(parts[1])
        except ValueError:
            raise spec.SpecError(where, name, f"range {body!r}: LOW and HIGH must be "
                                              "numbers") from None
        if not low < high or (log and low <= 0):
            raise spec.SpecError(where, name, f"range {body!r}: need LOW < HIGH"
                                              + (" and LOW > 0 on a log scale" if log else ""))
        for value in (low, high):
            _check_value(param, name, int(value) if param.type_name == "int" else value, where)
        return Space(name, param.type_name, low, high, log)
    choices = tuple(yaml.safe_load(c.strip()) for c in body.split(","))
    if len(choices) < 2:
        raise spec.SpecError(where, name, "give at least two choices, or a range LOW:HIGH")
    for value in choices:
        _check_value(param, name, value, where)
    return Space(name, "choice", choices=choices)


def _check_value(param: Any, name: str, value: Any, where: str) -> None:
    try:
        param.coerce(value)
    except ValueError as err:
        raise spec.SpecError(where, name, str(err)) from None


class StudyFailed(RuntimeError):
    """Every trial of the study failed (each one's cells say why: ``bench show``)."""


@dataclass
class TuneResult:
    """The study's outcome: the best trial's parameters and score, and every trial."""

    best_params: dict[str, Any]
    best_value: float
    direction: str
    trials: Any
    """``optuna.Study.trials_dataframe()``."""
    failed: int
    folder: Path


def tuning_experiment(exp: spec.Experiment, method: str, task: str | None,
                      seeds: list[int]) -> dict[str, Any]:
    """The experiment a study runs: ``method`` alone on one task, the tuning seeds, no
    other grid axes."""
    if method not in exp.methods:
        raise spec.SpecError(exp.source, "--method", f"{method!r} is not in the experiment's "
                                                     f"methods: {', '.join(exp.methods)}")
    tasks = list(exp.tasks)
    if task is None and len(tasks) > 1:
        raise spec.SpecError(exp.source, "--task", f"the experiment has several tasks "
                                                   f"({', '.join(tasks)}); name one")
    task = task or tasks[0]
    if task not in exp.tasks:
        raise spec.SpecError(exp.source, "--task", f"{task!r} is not in the experiment's "
                                                   f"tasks: {', '.join(tasks)}")
    if not seeds:
        raise spec.SpecError(exp.source, "--seeds", "give at least one tuning seed")
    data = exp.as_dict()
    data.pop("report", None)
    data.pop("reference", None)
    data.update(name=f"{exp.name}-tune-{method}", tasks={task: exp.tasks[task]},
                methods={method: dict(exp.methods[method])}, grid={"seed": list(seeds)})
    return data


def direction_of(task: str, metric: str, source: str) -> str:
    """``maximize`` or ``minimize``, from the task's metric table."""
    metrics = {**spec.HARNESS_METRICS, **registry.get_task(task).metrics}
    if metric not in metrics:
        raise spec.SpecError(source, "--metric", f"{metric!r} is not a metric of task "
                                                 f"{task!r}: {', '.join(sorted(metrics))}")
    return "maximize" if metrics[metric] == "higher" else "minimize"


def run_study(data: dict[str, Any], method: str, spaces: list[Space], trials: int,
              metric: str, results: str | Path, executor: Any, sampler_seed: int = 0,
              progress: Any = None, log: Any = print) -> TuneResult:
    """Run (or resume) the study until it holds ``trials`` finished or failed trials."""
    import optuna
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend

    from bench.runner import run

    if trials < 1:
        raise spec.SpecError(data["name"], "--trials", "must be at least 1")
    base = spec.validate(data, data["name"])
    task = next(iter(base.tasks))
    direction = direction_of(task, metric, base.source)
    store = Store(results, base.id)
    store.dir.mkdir(parents=True, exist_ok=True)
    storage = JournalStorage(JournalFileBackend(str(store.dir / "study.log")))
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(
        study_name=f"{method}:{metric}:{','.join(s.name for s in spaces)}", storage=storage,
        direction=direction, sampler=optuna.samplers.TPESampler(seed=sampler_seed),
        load_if_exists=True)
    done = sum(t.state.is_finished() for t in study.trials)
    failed = 0
    store.lock()
    try:
        for number in range(done, trials):
            trial = study.ask()
            values = {s.name: s.suggest(trial) for s in spaces}
            trial_data = dict(data, methods={method: {**data["methods"][method], **values}})
            exp = spec.validate(trial_data, data["name"])
            plan = planner.build(exp)
            # one lock for the whole study; each trial's experiment replaces the last one's
            summary = run(exp, results, executor, plan=plan, force=True, lock=False,
                          progress=progress or False)
            table = store.runs_table(plan)
            complete = not summary.failed and (table["status"] == "done").all()
            score = float(table[metric].mean()) if complete and metric in table else math.nan
            if math.isnan(score):
                failed += 1
                study.tell(trial, state=optuna.trial.TrialState.FAIL)
                log(f"trial {number}: {values} failed ({summary.failed} cells failed, or "
                    f"no {metric})")
                continue
            study.tell(trial, score)
            log(f"trial {number}: {values} -> {metric} {score:.6g}")
    finally:
        store.unlock()
    complete = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
    if not complete:
        raise StudyFailed(f"every trial of the study in {store.dir} failed; `bench show` "
                          f"on its runs (under {store.dir / 'runs'}) prints why")
    best = study.best_trial
    frame = study.trials_dataframe()
    out = store.dir / "tune"
    out.mkdir(exist_ok=True)
    frame.to_csv(out / f"{method}.csv", index=False)
    (out / f"{method}-best.yaml").write_text(yaml.safe_dump({
        "method": method, "metric": metric, "direction": direction,
        "value": float(best.value), "params": best.params,
        "trials": len(study.trials), "seeds": data["grid"]["seed"]}, sort_keys=False))
    return TuneResult(dict(best.params), float(best.value), direction, frame, failed,
                      store.dir)
