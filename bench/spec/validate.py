"""Validating an experiment mapping section by section: tasks, methods and their parameters,
the grid and the plug-in parameters each axis sets, settings, reference and report. Every
check names the file, the field and the reason (:class:`~bench.spec.experiment.SpecError`)."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import yaml

from bench.core import contracts, registry
from bench.core.api import Method, Task
from bench.core.params import Param, ParamError, did_you_mean
from bench.reporting import printed
from bench.spec import profiles
from bench.spec.experiment import HARNESS_METRICS, REPORT_KEYS, TOP_LEVEL, Experiment, SpecError
from bench.spec.specfile import with_profile


def _plugin_table(data: dict, key: str, path: Path) -> dict[str, dict[str, Any]]:
    raw = data.get(key)
    if raw is None:
        raise SpecError(path, key, f"missing: list at least one {key[:-1]}")
    if isinstance(raw, list):
        bad = [n for n in raw if not isinstance(n, str)]
        if bad:
            raise SpecError(path, key, f"expected {key[:-1]} names, got {bad[0]!r}")
        if len(set(raw)) != len(raw):
            raise SpecError(path, key, f"a {key[:-1]} is listed twice in {raw}")
        raw = {name: {} for name in raw}
    if not isinstance(raw, dict) or not raw:
        raise SpecError(path, key, f"expected a non-empty mapping of {key[:-1]} names to "
                                   f"parameters, got {raw!r}")
    out = {}
    for name, params in raw.items():
        if not isinstance(name, str):
            raise SpecError(path, key, f"expected {key[:-1]} names, got {name!r}")
        if params is None:
            params = {}
        if not isinstance(params, dict):
            raise SpecError(path, f"{key}.{name}",
                            f"expected a mapping of parameters, got {params!r}")
        out[str(name)] = params
    return out


def _plugin_class(get, section: str, name: str, params: dict, path: Path):
    """The registered class of ``section.name``, its parameters checked."""
    try:
        cls = get(name)
    except registry.UnknownPluginError as err:
        raise SpecError(path, f"{section}.{name}", str(err)) from None
    _check_params(cls, params, f"{section}.{name}", path)
    return cls


def _check_params(cls: type[Task] | type[Method], given: dict, where: str, path: Path) -> None:
    bad = [k for k in given if not isinstance(k, str)]
    if bad:
        raise SpecError(path, where, f"parameter names are text, got {bad[0]!r}")
    try:
        cls(**given)
    except ParamError as err:
        param, _, reason = str(err).partition(": ")
        raise SpecError(path, f"{where}.{param}", reason) from None
    except Exception as err:  # noqa: BLE001 - the plug-in refused these values itself
        raise SpecError(path, where, f"{cls.kind} {cls.name!r} refused its parameters "
                                     f"{given}: {type(err).__name__}: {err}") from None


MAX_NAME = 100
"""The longest experiment name: ``<name>-<profile>`` names the store folder, and a file
name is at most 255 bytes on the common file systems."""


def validate(data: dict[str, Any], path: str | Path = "<experiment>",
             profile: str | None = None) -> Experiment:
    """Check every field of a loaded experiment mapping (at ``profile``, else its own, else
    smoke; a ``profiles:`` overlay merged in first); SpecError on the first problem."""
    path = Path(path)
    if "profiles" in data:
        chosen = profile or data.get("profile") or "smoke"
        data = with_profile(data, chosen, path) if isinstance(chosen, str) else data
    for key in data:
        if key not in TOP_LEVEL:
            raise SpecError(path, str(key), f"unknown field{did_you_mean(str(key), TOP_LEVEL)}; "
                                            f"valid fields: {', '.join(TOP_LEVEL)}")
    name = data.get("name", path.stem)
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9_.-]*", name):
        raise SpecError(path, "name", f"expected a name of letters, digits, '_', '.' and '-' "
                                      f"(not starting with '.' or '-'), got {name!r}")
    if len(name) > MAX_NAME:
        raise SpecError(path, "name", f"{len(name)} characters, at most {MAX_NAME} (the store "
                                      f"folder <name>-<profile> must fit a file name)")

    plugins = data.get("plugins") or []
    if not isinstance(plugins, list) or not all(isinstance(p, str) for p in plugins):
        raise SpecError(path, "plugins", f"expected a list of module names, got {plugins!r}")
    try:
        registry.import_plugins(plugins)
    except Exception as err:  # noqa: BLE001
        raise SpecError(path, "plugins", f"cannot import: {err}") from err
    for module, error in registry.extra_plugin_errors().items():
        raise SpecError(path, "BENCH_PLUGINS", f"cannot import {module!r} (from the "
                                               f"environment variable): {error}")

    profile = profile or data.get("profile", "smoke")
    if not isinstance(profile, str):
        raise SpecError(path, "profile", f"expected a profile name, got {profile!r}")
    if profile not in profiles.PROFILES:
        raise SpecError(path, "profile", f"unknown profile {profile!r}"
                        f"{did_you_mean(str(profile), profiles.PROFILES)}; "
                        f"valid profiles: {', '.join(profiles.PROFILES)}")

    task_table = _plugin_table(data, "tasks", path)
    method_table = _plugin_table(data, "methods", path)
    task_classes = {t: _plugin_class(registry.get_task, "tasks", t, p, path)
                    for t, p in task_table.items()}
    method_classes = {}
    skipped: list[dict[str, str]] = []
    for mname, params in method_table.items():
        mcls = method_classes[mname] = _plugin_class(registry.get_method, "methods", mname,
                                                     params, path)
        for tname, tcls in task_classes.items():
            reason, problems = contracts.pair(mcls, tcls, Task)
            if problems:
                raise SpecError(path, f"methods.{mname}", f"cannot run on task {tname!r}: "
                                + "; ".join(problems))
            if reason:
                skipped.append({"task": tname, "method": mname, "reason": reason})
        if profile not in mcls.budgets and mcls.budgets:
            raise SpecError(path, f"methods.{mname}",
                            f"method {mname!r} has no budget for profile {profile!r}")

    if len(skipped) == len(task_classes) * len(method_classes):
        raise SpecError(path, "methods", "no method applies to any task: "
                        + "; ".join(x["reason"] for x in skipped))
    seeds, grid, targets = _validate_grid(data.get("grid"), path, task_classes, method_classes,
                                          task_table, method_table)
    settings = _validate_settings(data.get("settings"), path)
    budget = _validate_budget(data.get("budget"), path, profile, method_classes)
    ref_table, ref_file = _validate_reference(data.get("reference"), path)
    metrics = dict(HARNESS_METRICS)
    for tcls in task_classes.values():
        metrics.update(tcls.metrics)
    for mcls in method_classes.values():
        metrics.update(mcls.metrics)
    report = _validate_report(data.get("report"), path, metrics, method_table, grid)
    description = data.get("description", "")
    if not isinstance(description, str):
        raise SpecError(path, "description", f"expected text, got {description!r}")
    overrides = data.get("overrides") or []
    if not isinstance(overrides, list) or not all(isinstance(o, str) for o in overrides):
        raise SpecError(path, "overrides", f"expected a list of KEY=VALUE texts, got "
                                           f"{overrides!r}")

    exp = Experiment(
        name=name, profile=profile, source=str(path), tasks=task_table, methods=method_table,
        grid=grid, seeds=seeds, settings=settings, budget=budget, reference=ref_table,
        reference_file=ref_file, report=report, plugins=plugins, description=description,
        axis_targets=targets, overrides=list(overrides), skipped=skipped,
    )
    try:
        exp.cells()
    except ParamError as err:  # a grid value that a plug-in refuses
        raise SpecError(path, "grid", str(err)) from None
    except Exception as err:  # noqa: BLE001 - a plug-in refused a combination of values
        raise SpecError(path, "grid", f"a grid point is refused by its plug-in: "
                                      f"{type(err).__name__}: {err}") from None
    return exp


def _validate_grid(raw, path, task_classes, method_classes, task_table, method_table):
    if raw is None:
        raw = {"seed": [0]}
    if not isinstance(raw, dict) or not raw:
        raise SpecError(path, "grid", f"expected a non-empty mapping of axes to value lists, "
                                      f"got {raw!r}")
    seeds = raw.get("seed", [0])
    if not isinstance(seeds, list) or not seeds:
        raise SpecError(path, "grid.seed", f"expected a non-empty list of seeds, got {seeds!r}")
    for s in seeds:
        if isinstance(s, bool) or not isinstance(s, int) or not 0 <= s < 2**32:
            raise SpecError(path, "grid.seed",
                            f"seeds are integers in [0, 2**32), got {s!r}")
    if len(set(seeds)) != len(seeds):
        raise SpecError(path, "grid.seed", f"repeated seeds in {seeds}")

    grid: dict[str, list] = {}
    targets: dict[str, list[tuple[str, str, str]]] = {}
    for axis, values in raw.items():
        axis = str(axis)
        if axis == "seed":
            continue
        where = f"grid.{axis}"
        if not isinstance(values, list) or not values:
            raise SpecError(path, where, f"expected a non-empty list of values, got {values!r}")
        found: list[tuple[str, str, str, Param]] = []
        if "." in axis and axis.split(".", 1)[0] in {*task_classes, *method_classes}:
            owner, param = axis.split(".", 1)
            kind, cls = (("task", task_classes[owner]) if owner in task_classes
                         else ("method", method_classes[owner]))
            if param not in cls.parameters:
                raise SpecError(path, where, f"{kind} {owner!r} has no parameter {param!r}"
                                f"{did_you_mean(param, cls.parameters)}; valid parameters: "
                                f"{', '.join(cls.parameters) or 'none'}")
            found.append((kind, owner, param, cls.parameters[param]))
        else:
            for kind, classes in (("task", task_classes), ("method", method_classes)):
                for owner, cls in classes.items():
                    if axis in cls.parameters:
                        found.append((kind, owner, axis, cls.parameters[axis]))
        if not found:
            every = sorted({p for c in [*task_classes.values(), *method_classes.values()]
                            for p in c.parameters})
            raise SpecError(path, where, f"no listed task or method has a parameter "
                            f"{axis!r}{did_you_mean(axis, every)}; parameters: "
                            f"{', '.join(every) or 'none'}")
        kinds = {k for k, *_ in found}
        if len(kinds) > 1:
            owners = ", ".join(f"{o}.{axis}" for _, o, _, _ in found)
            raise SpecError(path, where, f"ambiguous: both a task and a method have {axis!r}; "
                            f"name one of: {owners}")
        coerced = []
        for value in values:
            for kind, owner, _, decl in found:
                try:
                    value = decl.coerce(value)
                except ParamError as err:
                    raise SpecError(path, where, f"value for {kind} {owner!r}: {err}") from None
            coerced.append(value)
        if len({repr(v) for v in coerced}) != len(coerced):
            raise SpecError(path, where, f"repeated values in {values}")
        taken = {(k, o, p): a for a, ts in targets.items() for k, o, p in ts}
        for kind, owner, param, _ in found:
            if (kind, owner, param) in taken:
                raise SpecError(path, where, f"{kind} {owner!r} parameter {param!r} is already "
                                f"the grid axis {taken[(kind, owner, param)]!r}; keep one")
            table = task_table if kind == "task" else method_table
            if param in table[owner]:
                raise SpecError(path, f"{kind}s.{owner}.{param}",
                                f"set both here and as the grid axis {axis!r}; keep one")
        grid[axis] = coerced
        targets[axis] = [(k, o, p) for k, o, p, _ in found]
    return list(seeds), grid, targets


def _validate_budget(raw, path, profile: str, method_classes: dict[str, type]
                     ) -> dict[str, Any]:
    """Budget overrides: each key one that a listed method's budget of this profile has, its
    value of that entry's type (a whole number where the profile's is one)."""
    if raw is None:
        return {}
    if not isinstance(raw, dict):
        raise SpecError(path, "budget", f"expected a mapping, got {raw!r}")
    known: dict[str, Any] = {}
    for mcls in method_classes.values():
        for key, value in (mcls.budgets.get(profile) or {}).items():
            known.setdefault(key, value)
    out = {}
    for key, value in raw.items():
        if key not in known:
            raise SpecError(path, f"budget.{key}",
                            f"no listed method has this budget key at profile {profile!r}"
                            f"{did_you_mean(str(key), known)}; valid keys: "
                            f"{', '.join(sorted(known)) or 'none'}")
        given = known[key]
        if isinstance(given, bool) or not isinstance(given, int | float):
            out[key] = value
            continue
        decl = Param(type(given)(0), low=0, high=1e12)
        try:
            out[key] = decl.coerce(value)
        except ParamError as err:
            raise SpecError(path, f"budget.{key}", str(err)) from None
    return out


def _validate_settings(raw, path) -> dict[str, Any]:
    if raw is None:
        return {}
    if not isinstance(raw, dict):
        raise SpecError(path, "settings", f"expected a mapping, got {raw!r}")
    out = {}
    for key, value in raw.items():
        if key not in profiles.SETTING_TYPES:
            raise SpecError(path, f"settings.{key}",
                            f"unknown setting{did_you_mean(str(key), profiles.SETTING_TYPES)}; "
                            f"valid settings: {', '.join(profiles.SETTING_TYPES)}")
        kind = profiles.SETTING_TYPES[key]
        low = {"eval_episodes": 1, "demo_episodes": 1, "stage_timeout_s": 1e-3}.get(key, 0)
        decl = Param(kind(0), low=low, high=1e7)
        try:
            out[key] = decl.coerce(value)
        except ParamError as err:
            raise SpecError(path, f"settings.{key}", str(err)) from None
    return out


def _validate_reference(raw, path) -> tuple[str | None, str | None]:
    if raw is None:
        return None, None
    file = None
    if isinstance(raw, dict):
        unknown = set(raw) - {"table", "file"}
        if unknown:
            raise SpecError(path, f"reference.{sorted(unknown)[0]}",
                            "unknown field; valid fields: table, file")
        table, file = raw.get("table"), raw.get("file")
        if file is not None:
            if not isinstance(file, str):
                raise SpecError(path, "reference.file", f"expected a file path, got {file!r}")
            file = str(((path.parent / file) if not Path(file).is_absolute()
                        else Path(file)).resolve())
            if not Path(file).is_file():
                raise SpecError(path, "reference.file", f"no such file: {file}")
    else:
        table = raw
    if not isinstance(table, str):
        raise SpecError(path, "reference", f"expected a table name, got {table!r}")
    try:
        tables = printed.load_reference(file)
    except (OSError, yaml.YAMLError, ValueError) as err:
        raise SpecError(path, "reference.file", f"unreadable reference file: {err}") from err
    if table not in tables:
        raise SpecError(path, "reference", f"unknown reference table {table!r}"
                        f"{did_you_mean(table, tables)}; tables: {', '.join(tables)}")
    return table, file


def _validate_report(raw, path, metrics, method_table, grid) -> dict[str, Any]:
    if raw is None:
        return {}
    if not isinstance(raw, dict):
        raise SpecError(path, "report", f"expected a mapping, got {raw!r}")
    for key in raw:
        if key not in REPORT_KEYS:
            hint = did_you_mean(str(key), REPORT_KEYS)
            raise SpecError(path, f"report.{key}",
                            f"unknown field{hint}; valid: {', '.join(REPORT_KEYS)}")

    def check_metric(name: Any, where: str) -> None:
        if not isinstance(name, str):
            raise SpecError(path, where, f"expected a metric name, got {name!r}")
        if name not in metrics:
            raise SpecError(path, where, f"unknown metric {name!r}"
                            f"{did_you_mean(str(name), metrics)}; metrics: {', '.join(metrics)}")

    table = raw.get("table")
    if table is not None:
        if not isinstance(table, list) or not table:
            raise SpecError(path, "report.table", f"expected a list of metrics, got {table!r}")
        for m in table:
            check_metric(m, "report.table")
    figures = raw.get("figures") or []
    if not isinstance(figures, list):
        raise SpecError(path, "report.figures", f"expected a list of {{x: axis, y: metric}}, "
                                                f"got {figures!r}")
    for i, fig in enumerate(figures):
        where = f"report.figures[{i}]"
        if not isinstance(fig, dict) or set(fig) - {"x", "y", "hue"} or "x" not in fig:
            raise SpecError(path, where, f"expected {{x: axis, y: metric, hue: axis}}, got "
                                         f"{fig!r}")
        if "hue" in fig and fig["hue"] not in grid:
            raise SpecError(path, f"{where}.hue", f"{fig['hue']!r} is not a grid axis; axes: "
                            f"{', '.join(grid) or 'none besides seed'}")
        if not isinstance(fig["x"], str) or fig["x"] not in grid:
            raise SpecError(path, f"{where}.x", f"{fig['x']!r} is not a grid axis; axes: "
                            f"{', '.join(grid) or 'none besides seed'}")
        if "y" in fig:
            check_metric(fig["y"], f"{where}.y")
    gap = raw.get("gap_closed")
    if gap is not None:
        need = {"oracle", "original", "learned"}
        if not isinstance(gap, dict) or not need <= set(gap) or set(gap) - need - {"metric"}:
            raise SpecError(path, "report.gap_closed",
                            "expected {oracle: method, original: method, learned: method, "
                            f"metric: name}}, got {gap!r}")
        for role in sorted(need):
            if not isinstance(gap[role], str) or gap[role] not in method_table:
                raise SpecError(path, f"report.gap_closed.{role}",
                                f"{gap[role]!r} is not a method of this experiment")
        check_metric(gap.get("metric", "reward"), "report.gap_closed.metric")
    title = raw.get("title")
    if title is not None and not isinstance(title, str):
        raise SpecError(path, "report.title", f"expected text, got {title!r}")
    oracle = raw.get("oracle")
    if oracle is not None and (not isinstance(oracle, str) or oracle not in method_table):
        raise SpecError(path, "report.oracle", f"{oracle!r} is not a method of this experiment")
    compare = raw.get("compare")
    if compare is not None:
        if not isinstance(compare, dict) or set(compare) - {"method", "metrics"}:
            raise SpecError(path, "report.compare", "expected {method: name, metrics: "
                                                    f"[metric, ...]}}, got {compare!r}")
        if "method" in compare and compare["method"] not in method_table:
            raise SpecError(path, "report.compare.method",
                            f"{compare['method']!r} is not a method of this experiment")
        metrics_list = compare.get("metrics", [])
        if not isinstance(metrics_list, list):
            raise SpecError(path, "report.compare.metrics",
                            f"expected a list of metrics, got {metrics_list!r}")
        for m in metrics_list:
            check_metric(m, "report.compare.metrics")
    piv = raw.get("pivot")
    if piv is not None:
        if (not isinstance(piv, dict) or set(piv) - {"rows", "metric", "describe", "gap_closed"}
                or "rows" not in piv):
            raise SpecError(path, "report.pivot", "expected {rows: parameter, metric: name, "
                            "describe: {column: task attribute}, gap_closed: true}, "
                            f"got {piv!r}")
        describe = piv.get("describe") or {}
        if not isinstance(describe, dict) or not all(
                isinstance(c, str) and isinstance(a, str) and a for c, a in describe.items()):
            raise SpecError(path, "report.pivot.describe",
                            "expected {column: dotted attribute of the task, e.g. scenario.n}, "
                            f"got {describe!r}")
        if "gap_closed" in piv:
            if not isinstance(piv["gap_closed"], bool):
                raise SpecError(path, "report.pivot.gap_closed",
                                f"expected true or false, got {piv['gap_closed']!r}")
            if piv["gap_closed"] and gap is None:
                raise SpecError(path, "report.pivot.gap_closed",
                                "needs report.gap_closed (its oracle, original and learned "
                                "methods)")
        setters = [a for a in grid if a == piv["rows"] or a.endswith(f".{piv['rows']}")]
        if not isinstance(piv["rows"], str) or not setters:
            raise SpecError(path, "report.pivot.rows",
                            f"{piv['rows']!r} is set by no grid axis (an axis, or "
                            f"<plugin>.{piv['rows']}); axes: {', '.join(grid) or 'none'}")
        check_metric(piv.get("metric", "reward"), "report.pivot.metric")
    return dict(raw)

