"""``bench list | run | paper | status | prune | report | tune | show | export``.

Exit status: 0 success, 1 some cells failed, 2 bad input (nothing ran), 3 the experiment
is locked by another writer, 130 interrupted.
"""

from __future__ import annotations

import argparse
import errno
import json
import os
import sys
from pathlib import Path
from typing import Any

import numpy as np

from bench import spec
from bench.core import contracts, kernels, registry
from bench.core.api import Task
from bench.core.errors import ClusterUnreachableError, LockedError
from bench.engine import plan as planner
from bench.engine.provenance import machine_kind

EXIT_FAILED, EXIT_BAD_INPUT, EXIT_LOCKED, EXIT_DISK_FULL = 1, 2, 3, 4
CONFIRM_CELLS = 2000
"""A grid larger than this runs only with ``--yes`` (a typo in a grid can ask for days)."""


def _err(msg: str) -> None:
    print(f"bench: {msg}", file=sys.stderr)


def cmd_list(args: argparse.Namespace) -> int:
    """Print every task and method with its parameters and defaults."""
    for title, table in (("Tasks", registry.tasks()), ("Methods", registry.methods())):
        print(f"{title}:")
        for name, cls in table.items():
            extra = []
            if title == "Tasks":
                runs = [m for m, mcls in registry.methods().items()
                        if not any(contracts.pair(mcls, cls, Task))]
                extra.append(f"methods that apply: {', '.join(runs) or 'none'}")
                extra.append(f"metrics: {', '.join(cls.metrics)}")
            else:
                stages = (["demos"] if cls.needs_demos else []) + list(cls.stages())
                extra.append(f"stages: {' -> '.join([*stages, 'evaluate'])}")
                if cls.requires:
                    extra.append("requires: " + ", ".join(contracts.where(p)
                                                          for p in cls.requires))
                if cls.budgets:
                    extra.append(f"budget keys: {', '.join(next(iter(cls.budgets.values())))}")
            doc = (cls.__doc__ or "").strip().splitlines()[0] if cls.__doc__ else ""
            print(f"  {name}  [{cls.__module__}]  {doc}")
            print(f"      {'; '.join(extra)}")
            for pname, p in cls.parameters.items():
                meta = f"{p.type_name} = {p.default!r}"
                if p.choices:
                    meta += f", one of {list(p.choices)}"
                if p.stage != "fit":
                    meta += f", from stage {p.stage}"
                print(f"      {pname}: {meta}" + (f"  -- {p.doc}" if p.doc else ""))
        print()
    broken = registry.broken()
    if broken:
        print("Plug-in modules that failed to import:")
        for name, tb in broken.items():
            print(f"  {name}: {tb.strip().splitlines()[-1]}")
    return 0


def _load(file: str, profile: str | None, overrides: list[str] | None = None
          ) -> spec.Experiment:
    return spec.load(file, profile=profile, overrides=overrides)


def _print_skipped(exp: spec.Experiment) -> None:
    for item in exp.skipped:
        print(f"  skipped: {item['method']} on {item['task']}: {item['reason']}")


def cmd_run(args: argparse.Namespace) -> int:
    """Validate, plan and run an experiment; resume whatever is already in the store."""
    from bench import runner
    from bench.engine.estimate import stage_times
    from bench.engine.execute import done_stages
    from bench.runner import changed_fields
    from bench.storage.store import Store

    exp = _load(args.file, args.profile, args.set)
    plan = planner.build(exp)
    store = Store(args.results, exp.id)
    done = done_stages(plan, store)
    print(f"experiment {exp.name} (profile {exp.profile}): {len(plan.cells)} cells, "
          f"{len(plan.stages)} stages, {len(done)} in {store.dir}, "
          f"{len(plan.stages) - len(done)} to run")
    _print_skipped(exp)
    if len(plan.cells) > CONFIRM_CELLS and not args.yes and not args.dry_run:
        _err(f"{len(plan.cells)} cells ({len(plan.stages)} stages) is more than "
             f"{CONFIRM_CELLS}: check the grid with --dry-run, then confirm with --yes")
        return EXIT_BAD_INPUT
    changed = [] if args.force else changed_fields(store.dir / "experiment.yaml", exp)
    if args.dry_run:
        if changed:
            print(f"  note: {store.dir} holds a different experiment ({'; '.join(changed)}); "
                  f"a run would be refused without --force")
        reusable = {} if args.no_reuse else store.adopt(plan.stages.values(), copy=False)
        if reusable:
            print(f"  {len(reusable)} stages would be copied from "
                  f"{', '.join(sorted(set(reusable.values())))} (same keys)")
        for kind in planner.STAGE_KINDS:
            keys = [k for k, s in plan.stages.items() if s.kind == kind]
            if keys:
                cached = sum(k in done for k in keys)
                print(f"  {kind:<9} {len(keys):>5} stages  {cached:>5} in store  "
                      f"{len(keys) - cached:>5} to run")
        print(_time_line(plan, done | set(reusable), stage_times(args.results),
                         args.workers or os.cpu_count() or 1))
        return 0
    try:
        summary = runner.run(exp, args.results, args.executor, workers=args.workers,
                             address=args.address, reuse=not args.no_reuse, force=args.force,
                             progress=not args.quiet, plan=plan,
                             times=stage_times(args.results))
    except runner.ExperimentChanged as err:
        _err(f"{err.folder} holds a different experiment of the same name and profile "
             f"({'; '.join(err.fields)}): its rows would mix with these. Use another name "
             f"(--set name=...), another --results folder, or --force to replace the "
             f"experiment (its stored stages are kept and reused where keys match)")
        return EXIT_BAD_INPUT
    if summary.adopted:
        sources = sorted(set(summary.adopted.values()))
        print(f"  {len(summary.adopted)} stages copied from {', '.join(sources)} (same keys)")
    print(f"done: {summary.cells_done}/{len(set(plan.cell_keys))} cells, "
          f"{summary.ran} stages run, {summary.cached} from the store, {summary.failed} failed, "
          f"{summary.wall_s:.1f} s; results in {store.dir}")
    for key, problems in summary.damaged.items():
        print(f"  damaged in the store, rerun: {key}: {problems[0]}")
    for label, error in summary.errors.items():
        print(f"  failed: {label}: {error}")
    if args.report:
        from bench.reporting.report import render

        print(f"report: {render(store.dir, args.out)}")
    return EXIT_FAILED if summary.failed else 0


def _time_line(plan, done: set[str], times, workers: int) -> str:
    """--dry-run's estimate of CPU and wall time, from the results folder's stage times."""
    from bench.engine import estimate

    todo = {k: s for k, s in plan.stages.items() if k not in done}
    if not todo:
        return "  nothing to run"
    how = [estimate.stage_estimate(s, times) for s in todo.values()]
    own = estimate.own_estimates(plan.stages, times)
    cpu = sum(own[k] for k in todo)
    wall = estimate.schedule(plan.stages, times, workers, done)
    unknown = sum(1 for seconds, _ in how if seconds is None)
    kindred = sum(1 for _, kind in how if kind == "kindred")
    return (f"  estimated: {cpu / 3600:.2f} CPU hours, about {wall / 60:.1f} min of wall time "
            f"on {workers} workers, from this results folder's earlier stage times"
            + (f" ({kindred} of {len(todo)} stages of a method never timed count as the "
               f"median of the other methods' stages of their kind and task)" if kindred else "")
            + (f" ({unknown} of {len(todo)} stages without one count as the median of the "
               f"others, 1 s when none is known)" if unknown else ""))


def cmd_paper(args: argparse.Namespace) -> int:
    """Every experiment of the paper as one plan on one executor, then the index report."""
    from bench import runner
    from bench.engine import estimate, paper
    from bench.engine.estimate import stage_times
    from bench.runner import changed_fields
    from bench.storage.store import Store

    if args.index:
        results = args.results if Path(args.results).is_dir() else None
        path = paper.reference_index(args.profile, args.reports, args.out, args.list, results)
        print(f"index: {path}")
        return 0
    exps = paper.experiments(args.profile, args.list)
    plans = [planner.build(e) for e in exps]
    stores = [Store(args.results, e.id) for e in exps]
    merged = paper.merged_plan(plans)
    print(f"the paper at profile {args.profile}: {len(exps)} experiments, "
          f"{len(merged.cells)} cells, {len(merged.stages)} distinct stages")
    changed = [] if args.force else [
        f"{s.dir}: {'; '.join(c)}" for e, s in zip(exps, stores, strict=True)
        if (c := changed_fields(s.dir / "experiment.yaml", e))]
    if args.dry_run:
        workers = args.workers or os.cpu_count() or 1
        times = stage_times(args.results)
        runs = paper.to_run(plans, stores)
        rows = paper.estimate(runs, times)
        todo = {s.key for _, stages in runs for s in stages}
        wall = estimate.schedule(merged.stages, times, workers, set(merged.stages) - todo)
        print("\n".join(paper.estimate_lines(rows, workers, wall)))
        for line in changed:
            print(f"  note: {line} holds a different experiment; a run needs --force")
        return 0
    if changed:
        _err("folders hold different experiments of the same names: " + "; ".join(changed)
             + " (use another --results folder, or --force to replace them)")
        return EXIT_BAD_INPUT
    try:
        summary = runner.run(exps, args.results, args.executor, workers=args.workers,
                             address=args.address, force=args.force, progress=not args.quiet,
                             plan=plans, times=stage_times(args.results))
    except runner.ExperimentChanged as err:  # saved by another process since the check
        _err(f"{err} (use another --results folder, or --force to replace them)")
        return EXIT_BAD_INPUT
    print(f"done: {summary.cells_done}/{len(set(merged.cell_keys))} distinct cells, "
          f"{summary.ran} stages run, {summary.cached} from the store, {summary.failed} "
          f"failed, {summary.wall_s:.1f} s")
    for label, error in summary.errors.items():
        print(f"  failed: {label}: {error}")
    out = args.out or f"reports/paper-{args.profile}"
    print(f"report: {paper.render_index(args.profile, args.results, out, args.list)}")
    return EXIT_FAILED if summary.failed else 0


def _exp_dir(target: str, results: str, profile: str | None) -> Path:
    path = Path(target)
    if path.is_dir():
        return path
    exp = _load(target, profile)
    return Path(results) / exp.id


def _stored(args: argparse.Namespace, missing: str):
    """The experiment saved in ``args.target``'s folder, its plan and its store; None (said
    on stderr, with ``missing`` for what follows) if the folder holds none."""
    from bench.storage.store import Store

    exp_dir = _exp_dir(args.target, args.results, args.profile)
    saved = exp_dir / "experiment.yaml"
    if not saved.exists():
        _err(f"{exp_dir} holds no experiment (no experiment.yaml); {missing}")
        return None
    exp = spec.load(saved)
    return exp, planner.build(exp), Store(exp_dir.parent, exp_dir.name)


def cmd_status(args: argparse.Namespace) -> int:
    """A grid's state: its cells by status per task and method as the store holds them
    (read from the store alone, no plan), whether a writer runs, and where the experiment
    plans here, its progress at the code checked out now (stages in store, retried,
    damaged)."""
    from bench.storage.store import Store, run_id, stored_runs

    exp_dir = _exp_dir(args.target, args.results, args.profile)
    if not (exp_dir / "experiment.yaml").exists():
        _err(f"{exp_dir} holds no experiment (no experiment.yaml); run it first")
        return EXIT_BAD_INPUT
    store = Store(exp_dir.parent, exp_dir.name)
    table = stored_runs(exp_dir)
    writing = "a writer is running" if store.is_locked() else "no writer running"
    try:
        exp = spec.load(exp_dir / "experiment.yaml")
        plan = planner.build(exp)
    except spec.SpecError as err:
        print(f"{exp_dir}: {len(table)} cells in its run folders, read from them alone "
              f"(the experiment cannot be planned here: {err}); {writing}")
        _print_counts(table)
        _print_corrupt(table)
        return 0
    stages_done = sum(store.is_done(s) for s in plan.stages.values())
    print(f"{store.dir}: {len(table)} cells, stages {stages_done}/{len(plan.stages)} in "
          f"store; {writing}")
    _print_counts(table)
    current = {run_id(plan.stages[key]) for key in plan.cell_keys}
    stored = table[table["status"] == "done"] if "status" in table else table
    other = [rid for rid in stored.get("run_id", []) if rid not in current]
    if other:
        print(f"{len(other)} of its runs are of other code: at the code checked out now they "
              f"would run again (`bench verify {exp_dir}` names the modules that changed)")
    _print_skipped(exp)
    retried = [(stage, meta["retries"]) for stage in plan.stages.values()
               if (meta := store.read_meta(stage)) and meta.get("retries")]
    if retried:
        print(f"retried stages ({len(retried)}; a worker or node died, the stage ran again):")
        for stage, tries in retried:
            print(f"  {stage.label} [{stage.key}]: {_retry_text(tries)}")
    damaged = store.damaged(plan.stages.values())
    if damaged:
        print(f"damaged entries ({len(damaged)}; the next `bench run` reruns them):")
        for key, problems in damaged.items():
            print(f"  {plan.stages[key].label} [{key}]: {'; '.join(problems)}")
    return 0


def _print_counts(table) -> None:
    if not table.empty and {"task", "method", "status"} <= set(table.columns):
        print(table.groupby(["task", "method", "status"]).size()
              .unstack(fill_value=0).to_string())


def _print_corrupt(table) -> None:
    """The damaged run folders of a table read from the folders alone."""
    if table.empty or "status" not in table:
        return
    bad = table[table["status"] == "corrupt"]
    if len(bad):
        print(f"damaged entries ({len(bad)}; the next `bench run` reruns them):")
        for row in bad.itertuples():
            print(f"  {row.run_id}: {row.error}")


def cmd_verify(args: argparse.Namespace) -> int:
    """Per stage of a store: current or stale at the code checked out now, and why."""
    from bench.storage.verify import verify

    exp_dir = _exp_dir(args.target, args.results, args.profile)
    if not (exp_dir / "stages").is_dir() and not (exp_dir / "runs").is_dir():
        _err(f"{exp_dir} holds no stages and no runs; nothing to verify")
        return EXIT_BAD_INPUT
    verdicts = verify(exp_dir)
    counts: dict[str, int] = {}
    for v in verdicts:
        counts[v.status] = counts.get(v.status, 0) + 1
    print(f"{exp_dir}: {len(verdicts)} stages, "
          + ", ".join(f"{n} {status}" for status, n in sorted(counts.items())))
    for v in verdicts:
        print(f"  {v.status:<10} {v.label} [{v.key}]" + (": " if v.reasons else "")
              + "; ".join(v.reasons))
    return 0 if set(counts) <= {"current"} else 1


def cmd_prune(args: argparse.Namespace) -> int:
    """Drop the artifacts of finished stages that no stage still to run needs."""
    from bench.storage.prune import DEFAULT_KINDS, prune

    found = _stored(args, "nothing to prune")
    if found is None:
        return EXIT_BAD_INPUT
    _, plan, store = found
    kinds = tuple(args.kind or DEFAULT_KINDS)
    if args.dry_run:
        result = prune(plan, store, kinds, dry_run=True)
    else:
        with store.locked():
            result = prune(plan, store, kinds)
    verb = "would prune" if args.dry_run else "pruned"
    print(f"{store.dir}: {verb} {result.stages} stages ({result.bytes / 1e6:.1f} MB); kept "
          f"{result.kept} that a stage still to run needs; every run's record and each "
          f"stage's meta, log and training record stay")
    return 0


def cmd_report(args: argparse.Namespace) -> int:
    """Render README.md, its tables' CSV and the figures: from an experiment folder (its
    data collected beside the report first), or with ``--from`` from a report's data alone."""
    import shutil

    from bench.reporting.collect import ReportDataError
    from bench.reporting.report import render, render_data

    if (args.exp_dir is None) == (args.from_dir is None):
        _err("bench report: give an experiment folder or --from REPORT_DIR, one of the two")
        return EXIT_BAD_INPUT
    if args.from_dir is not None and len(args.from_dir) > 1:
        from bench.reporting.merge import merge

        if not args.out:
            _err("bench report: --from given more than once renders the whole of those parts; "
                 "give its folder (--out)")
            return EXIT_BAD_INPUT
        try:
            print(render_data(merge(args.from_dir, args.out, name=args.name)))
        except ReportDataError as err:
            _err(f"bench report --from: {err}")
            return EXIT_BAD_INPUT
        return 0
    if args.name is not None:
        _err("bench report: --name names the whole of several --from parts")
        return EXIT_BAD_INPUT
    if args.from_dir is not None:
        source = Path(args.from_dir[0])
        target = Path(args.out) if args.out else source
        try:
            if target.resolve() != source.resolve():
                target.mkdir(parents=True, exist_ok=True)
                for name in ("runs.csv", "report.json"):
                    if (source / name).is_file():
                        shutil.copy2(source / name, target / name)
                if (source / "data").is_dir():
                    shutil.rmtree(target / "data", ignore_errors=True)
                    shutil.copytree(source / "data", target / "data")
            print(render_data(target))
        except ReportDataError as err:
            _err(f"bench report --from: {err}")
            return EXIT_BAD_INPUT
        return 0
    exp_dir = Path(args.exp_dir)
    if not (exp_dir / "experiment.yaml").exists():
        _err(f"{exp_dir}: no experiment.yaml; run the experiment first")
        return EXIT_BAD_INPUT
    print(render(exp_dir, args.out))
    return 0


def _find_run(run: str, results: str) -> Path | None:
    path = Path(run)
    if (path / "meta.json").exists():
        return path
    hits = sorted(p for p in Path(results).glob(f"*/runs/{run}*") if p.is_dir())
    return hits[0] if len(hits) == 1 else None


def _the_run(args: argparse.Namespace) -> Path | None:
    """The run folder ``args.run`` names under ``args.results``; None (said why) if no
    single run matches."""
    path = _find_run(args.run, args.results)
    if path is None:
        _err(f"no single run matches {args.run!r} under {args.results}/*/runs/ "
             "(give a run folder or a unique run id prefix)")
    return path


def _print_training(run_dir: Path) -> None:
    """The run's training curve: its length, best and last rewards (if it trained one)."""
    from bench.reporting import curves
    from bench.storage.results import Results

    try:
        results = Results(run_dir.parent.parent)
        trained = curves.training_curves(results, [run_dir.name])
        episodes = results.training_episodes(run_dir.name)
    except Exception as err:  # noqa: BLE001 - a damaged artifact: say so, show the rest
        print(f"  training: unreadable ({type(err).__name__}: {err})")
        return
    for curve in trained:
        last = ", ".join(f"{v:.4g}" for v in curve[-5:])
        print(f"  training: {curve.size} episodes, best reward {curve.max():.4g}, "
              f"mean of the last 10 {curve[-10:].mean():.4g}; last: {last}")
    if episodes is not None and len(episodes):
        final = episodes.iloc[-1]
        print("  last episode: " + ", ".join(f"{k} {v:.4g}" for k, v in final.items()
                                             if np.isfinite(v)))


def cmd_show(args: argparse.Namespace) -> int:
    """One run: its cell, status, metrics, provenance and log (and traceback if failed)."""
    from bench.storage.store import read_metrics

    path = _the_run(args)
    if path is None:
        return EXIT_BAD_INPUT
    damaged = []
    meta, problem = _run_record(path, "meta.json")
    if problem:
        damaged.append(problem)
    cell, problem = _run_record(path, "spec.json")
    if problem:
        damaged.append(problem)
    print(f"run {path}")
    print(f"  status: {meta.get('status', 'corrupt') if meta else 'corrupt'}")
    if cell:
        print(f"  cell: task {cell.get('task')} {cell.get('task_params')}")
        print(f"        method {cell.get('method')} {cell.get('method_params')} seed "
              f"{cell.get('seed')}")
    if (path / "metrics.json").exists():
        try:
            metrics = read_metrics(path / "metrics.json")
        except (OSError, UnicodeDecodeError, ValueError, AttributeError) as err:
            damaged.append(f"{path / 'metrics.json'}: unreadable ({err})")
        else:
            print("  metrics:")
            for k, v in metrics.items():
                print(f"    {k}: {v}")
    if meta is None:
        meta = {}
    git = meta.get("git") or {}
    print(f"  provenance: commit {git.get('commit')} dirty={git.get('dirty')}, host "
          f"{meta.get('host')}, executor {meta.get('executor')}, python {meta.get('python')}, "
          f"wall {meta.get('wall_s')}")
    print(f"  machine: {machine_kind(meta.get('machine'))}")
    for kind, up in (meta.get("upstream") or {}).items():
        print(f"    {kind}: {up.get('key')} wall {up.get('wall_s')} host {up.get('host')}, "
              f"machine {machine_kind(up.get('machine'))}")
        if up.get("retries"):
            print(f"      retried: {_retry_text(up['retries'])}")
    if meta.get("retries"):
        print(f"  retried: {_retry_text(meta['retries'])}")
    _print_training(path)
    if meta.get("error"):
        print("  error:\n" + "\n".join("    " + ln for ln in meta["error"].splitlines()))
    log = (path / "log.txt").read_text(errors="replace") if (path / "log.txt").exists() else ""
    if log.strip():
        print("  log (last 20 lines):")
        print("\n".join("    " + ln for ln in log.splitlines()[-20:]))
    for problem in damaged:
        _err(f"damaged: {problem}; `bench run` computes this cell again")
    return EXIT_BAD_INPUT if damaged else 0


def _retry_text(tries: list[dict[str, Any]]) -> str:
    """A stage's recorded worker deaths: how many, and the last one's error."""
    last = str((tries[-1] or {}).get("error", "")).strip().splitlines()[-1:] or ["?"]
    return f"{len(tries)} time{'s' if len(tries) != 1 else ''} (last: {last[0][:200]})"


def _run_record(path: Path, name: str) -> tuple[dict[str, Any] | None, str | None]:
    """(a run folder's ``name`` JSON, None) or (None, why it cannot be read); a
    ``meta.json`` is checked against its own checksum."""
    from bench.storage.store import meta_problem

    file = path / name
    try:
        data = json.loads(file.read_text())
    except FileNotFoundError:
        return None, f"{file}: missing"
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        return None, f"{file}: unreadable ({err})"
    if not isinstance(data, dict):
        return None, f"{file}: not a mapping"
    if name == "meta.json" and (problem := meta_problem(data, file)):
        return None, problem
    return data, None


def cmd_export(args: argparse.Namespace) -> int:
    """A run's trained policy as one archive (``bench.engine.policies.load_policy`` reads it)."""
    from bench.storage.results import Results
    from bench.storage.store import ArtifactError

    path = _the_run(args)
    if path is None:
        return EXIT_BAD_INPUT
    meta, problem = _run_record(path, "meta.json")
    if problem:
        _err(f"damaged: {problem}; `bench run` computes this cell again")
        return EXIT_BAD_INPUT
    if meta.get("status") != "done":
        _err(f"run {path.name} is {meta.get('status')}: only a finished run has a policy")
        return EXIT_BAD_INPUT
    try:
        out = Results(path.parent.parent).save_policy(path.name, args.out)
    except ArtifactError as err:  # pruned, damaged or no longer loading: say which and why
        _err(str(err))
        return EXIT_BAD_INPUT
    print(f"policy of {path.name} -> {out} (bench.engine.policies.load_policy reads it)")
    return 0


def cmd_tune(args: argparse.Namespace) -> int:
    """An Optuna study over one method's parameters on tuning seeds (see bench.engine.tune)."""
    from bench.engine import tune
    from bench.engine.execute import make_executor

    exp = _load(args.file, args.profile, args.set)
    try:
        seeds = [int(s) for s in args.seeds.split(",") if s.strip()] if args.seeds else list(
            tune.DEFAULT_SEEDS)
    except ValueError:
        raise spec.SpecError(exp.source, "--seeds", f"expected comma-separated integers, got "
                                                    f"{args.seeds!r}") from None
    data = tune.tuning_experiment(exp, args.method, args.task, seeds)
    spaces = [tune.parse_space(item, args.method) for item in args.param or []]
    if not spaces:
        raise spec.SpecError(exp.source, "--param", "give at least one parameter to search")
    if len({s.name for s in spaces}) < len(spaces):
        raise spec.SpecError(exp.source, "--param", "a parameter is given twice")
    tune.direction_of(next(iter(data["tasks"])), args.metric, exp.source)
    executor = make_executor(args.executor, workers=args.workers, address=args.address)
    try:
        result = tune.run_study(data, args.method, spaces, args.trials, args.metric,
                                args.results, executor, sampler_seed=args.sampler_seed)
    except tune.StudyFailed as err:
        _err(str(err))
        return EXIT_FAILED
    finally:
        executor.close()
    print(f"best {args.metric} ({result.direction}): {result.best_value:.6g} with "
          f"{result.best_params}; {len(result.trials)} trials, {result.failed} failed in this "
          f"call; study in {result.folder}")
    print("as experiment-file parameters:")
    print(f"  {args.method}: {json.dumps(result.best_params)}")
    return 0


def cmd_check(args: argparse.Namespace) -> int:
    """The plug-in checks of one task or method: each pair ok, skipped (why) or failed."""
    from bench.engine.check import check_plugin

    registry.import_plugins(args.plugins or [])
    failed = 0
    try:
        for task_name, method_name, outcome, detail in check_plugin(args.plugin):
            failed += outcome == "failed"
            who = f"{method_name} on {task_name}" if method_name else f"task {task_name}"
            print(f"{outcome:>8}  {who}: {detail}", flush=True)
    except registry.UnknownPluginError as err:
        _err(str(err).strip('"'))
        return EXIT_BAD_INPUT
    return EXIT_FAILED if failed else 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every subcommand."""
    parser = argparse.ArgumentParser(prog="bench", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)

    sub.add_parser("list", help="tasks and methods with their parameters").set_defaults(
        func=cmd_list)

    run = sub.add_parser("run", help="run (or resume) an experiment file")
    run.add_argument("file", help="experiment YAML, or a shipped one such as smoke/<experiment>")
    run.add_argument("--results", default="results", help="results folder (default: results)")
    run.add_argument("--profile", choices=["smoke", "quick", "paper"],
                     help="override the file's profile")
    run.add_argument("--executor", choices=["ray", "serial"], default="ray")
    run.add_argument("--workers", type=int, default=None,
                     help="local Ray workers (default: the number of cores)")
    run.add_argument("--address", default=None,
                     help="a Ray cluster address (default: $RAY_ADDRESS, else a local Ray)")
    run.add_argument("--set", action="append", metavar="KEY=VALUE",
                     help="override a field, e.g. --set tasks.<task>.steps=10 --set name=my-run")
    run.add_argument("--dry-run", action="store_true", help="print the plan and stop")
    run.add_argument("--quiet", action="store_true", help="no progress line")
    run.add_argument("--report", action="store_true", help="render the report at the end")
    run.add_argument("--no-reuse", action="store_true",
                     help="compute every stage here, not copying the ones another experiment "
                          "of the same results folder finished with the same key")
    run.add_argument("--yes", action="store_true",
                     help=f"run a grid of more than {CONFIRM_CELLS} cells")
    run.add_argument("--force", action="store_true",
                     help="replace a different experiment saved under the same name and profile")
    run.add_argument("--out", default=None, help="report folder (with --report)")
    run.set_defaults(func=cmd_run)

    pap = sub.add_parser("paper", help="every experiment of the paper as one plan, and an "
                                       "index report of its claims")
    pap.add_argument("--profile", choices=["smoke", "quick", "paper"], default="quick")
    pap.add_argument("--results", default="results", help="results folder (default: results)")
    pap.add_argument("--executor", choices=["ray", "serial"], default="ray")
    pap.add_argument("--workers", type=int, default=None,
                     help="local Ray workers (default: the number of cores)")
    pap.add_argument("--address", default=None,
                     help="a Ray cluster address (default: $RAY_ADDRESS, else a local Ray)")
    pap.add_argument("--dry-run", action="store_true",
                     help="print the plan with its estimated CPU and wall time, and stop")
    pap.add_argument("--quiet", action="store_true", help="no progress line")
    pap.add_argument("--force", action="store_true",
                     help="replace different experiments saved under the same names")
    pap.add_argument("--index", action="store_true",
                     help="run nothing: assemble the index of the committed reports from their "
                          "data (--reports), in --out (default: <reports>/paper-<profile>)")
    pap.add_argument("--reports", default="reports/reference",
                     help="with --index: the folder of the reports, one <experiment>-<profile>/ "
                          "each (default: reports/reference)")
    pap.add_argument("--out", default=None,
                     help="index report folder (default: reports/paper-<profile>)")
    pap.add_argument("--list", default=str(Path(__file__).parent / "engine" / "paper.yaml"),
                     help="the list of tables and figures (default: the shipped paper.yaml)")
    pap.set_defaults(func=cmd_paper)

    status = sub.add_parser("status", help="a grid's progress")
    status.add_argument("target", help="an experiment folder, or an experiment file")
    status.add_argument("--results", default="results")
    status.add_argument("--profile", choices=["smoke", "quick", "paper"])
    status.set_defaults(func=cmd_status)

    verify = sub.add_parser("verify", help="per stage: current or stale at the code "
                                           "checked out now, and which module changed")
    verify.add_argument("target", help="an experiment folder, or an experiment file")
    verify.add_argument("--results", default="results")
    verify.add_argument("--profile", choices=["smoke", "quick", "paper"])
    verify.set_defaults(func=cmd_verify)

    prune = sub.add_parser("prune", help="drop the stage artifacts a finished grid no "
                                         "longer needs (the report still renders)")
    prune.add_argument("target", help="an experiment folder, or an experiment file")
    prune.add_argument("--results", default="results")
    prune.add_argument("--profile", choices=["smoke", "quick", "paper"])
    prune.add_argument("--kind", action="append", choices=["demos", "fit", "train"],
                       help="a stage kind to prune (repeatable; default: demos and train, "
                            "keeping the fits, whose learned terms the figures draw)")
    prune.add_argument("--dry-run", action="store_true", help="count, prune nothing")
    prune.set_defaults(func=cmd_prune)

    report = sub.add_parser("report", help="render README.md and figures")
    report.add_argument("exp_dir", nargs="?", default=None,
                        help="an experiment folder, e.g. results/<experiment>-smoke")
    report.add_argument("--from", dest="from_dir", default=None, metavar="REPORT_DIR",
                        action="append",
                        help="re-render a report from its data alone (runs.csv, report.json, "
                             "data/), without the results store; given more than once, the "
                             "whole of a grid run in parts, from the parts' data (with --out)")
    report.add_argument("--out", default=None,
                        help="output folder (default: reports/<experiment>/, or with --from "
                             "the report folder itself)")
    report.add_argument("--name", default=None,
                        help="the whole's experiment name, where its parts are named apart")
    report.set_defaults(func=cmd_report)

    tune = sub.add_parser("tune", help="an Optuna study over a method's parameters")
    tune.add_argument("file", help="experiment YAML, or a shipped one such as quick/<experiment>")
    tune.add_argument("--method", required=True, help="the method to tune")
    tune.add_argument("--param", action="append", metavar="NAME=LOW:HIGH[:log]|NAME=a,b",
                      help="a searched parameter: a range (log-scaled with :log) or choices")
    tune.add_argument("--trials", type=int, default=20, help="trials in the study (default 20; "
                                                             "a rerun resumes and adds up to it)")
    tune.add_argument("--metric", default="reward", help="the score (default: reward)")
    tune.add_argument("--task", default=None, help="the task, when the file has several")
    tune.add_argument("--seeds", default=None,
                      help="comma-separated tuning seeds (default: 1000,1001)")
    tune.add_argument("--sampler-seed", type=int, default=0, help="seed of the TPE sampler")
    tune.add_argument("--results", default="results")
    tune.add_argument("--profile", choices=["smoke", "quick", "paper"])
    tune.add_argument("--set", action="append", metavar="KEY=VALUE")
    tune.add_argument("--executor", choices=["ray", "serial"], default="ray")
    tune.add_argument("--workers", type=int, default=None)
    tune.add_argument("--address", default=None)
    tune.set_defaults(func=cmd_tune)

    check = sub.add_parser("check", help="the plug-in checks of a task or a method: every "
                                         "method on every task it applies to, run twice")
    check.add_argument("plugin", help="a registered task or method name")
    check.add_argument("--plugins", action="append", metavar="MODULE",
                       help="import this plug-in module first (repeatable)")
    check.set_defaults(func=cmd_check)

    show = sub.add_parser("show", help="one run")
    show.add_argument("run", help="a run folder or run id (prefix)")
    show.add_argument("--results", default="results")
    show.set_defaults(func=cmd_show)

    export = sub.add_parser("export", help="a run's trained policy as one file")
    export.add_argument("run", help="a run folder or run id (prefix)")
    export.add_argument("--results", default="results")
    export.add_argument("--out", required=True, help="the archive to write (.zip)")
    export.set_defaults(func=cmd_export)
    return parser


def _disk_full(err: OSError, args: argparse.Namespace) -> str:
    """One line for a full disk: the folder being written and its free space."""
    import shutil

    folder = Path(getattr(args, "results", None) or err.filename or ".")
    probe = folder
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    try:
        free = f"{shutil.disk_usage(probe).free / 1e6:.1f} MB free"
    except OSError:
        free = "free space unknown"
    return (f"{folder}: no space left on its device ({free}; writing "
            f"{err.filename or 'a file'}); the finished stages are kept and whole: free some "
            f"space, or give another --results, and rerun the same command to resume")


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``bench`` command."""
    if os.getcwd() not in sys.path:  # experiment ``plugins:`` import from the working dir
        sys.path.insert(0, os.getcwd())
    args = build_parser().parse_args(argv)
    if kernels.check_mode():
        _err(kernels.check_mode())
        return EXIT_BAD_INPUT
    if args.command in ("run", "tune") and args.workers is not None and args.workers < 1:
        _err("--workers: must be at least 1")
        return EXIT_BAD_INPUT
    try:
        return args.func(args)
    except spec.SpecError as err:
        _err(str(err))
        return EXIT_BAD_INPUT
    except ClusterUnreachableError as err:
        _err(str(err))
        return EXIT_BAD_INPUT
    except LockedError as err:
        _err(str(err))
        return EXIT_LOCKED
    except FileNotFoundError as err:
        _err(str(err))
        return EXIT_BAD_INPUT
    except (NotADirectoryError, IsADirectoryError, FileExistsError, PermissionError) as err:
        _err(f"{err.filename}: {err.strerror} (check the --results / --out paths)")
        return EXIT_BAD_INPUT
    except OSError as err:
        if err.errno not in (errno.ENOSPC, errno.EDQUOT):
            raise
        _err(_disk_full(err, args))
        return EXIT_DISK_FULL
    except BrokenPipeError:  # `bench status | head`: the reader left; say nothing more
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0
    except KeyboardInterrupt:
        _err("interrupted; finished stages are kept, rerun the same command to resume")
        return 130


if __name__ == "__main__":
    sys.exit(main())
