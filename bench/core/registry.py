"""Discovery and registration of task and method plug-ins.

Built-in plug-ins register with the :func:`task` / :func:`method` decorators in modules
under the ``tasks`` and ``methods`` packages, which discovery imports. Outside packages
declare entry points in the groups ``bench.tasks`` and ``bench.methods`` pointing at their
classes (or at modules that use the decorators). Extra modules can be imported by name
through an experiment's ``plugins:`` list or the ``BENCH_PLUGINS`` environment variable
(comma-separated). A plug-in that fails to import is recorded with its error instead of
breaking discovery.
"""

from __future__ import annotations

import ast
import copy
import difflib
import functools
import hashlib
import importlib
import importlib.metadata
import importlib.util
import inspect
import os
import pkgutil
import sys
import traceback
from pathlib import Path
from typing import TypeVar

from bench.core.api import Method, Plugin, Task
from bench.core.params import STAGE_ORDER, did_you_mean

T = TypeVar("T", bound=type[Plugin])

_TASKS: dict[str, type[Task]] = {}
_METHODS: dict[str, type[Method]] = {}
_BROKEN: dict[str, str] = {}
_DISCOVERED = False
_IMPORTED_EXTRA: set[str] = set()

BUILTIN_PACKAGES = ("tasks", "methods")
ENTRY_POINT_GROUPS = {"bench.tasks": _TASKS, "bench.methods": _METHODS}
PLUGIN_GROUP = "hierbench.plugins"
"""The entry-point group of plug-in modules: each entry names a module (``my_pkg.plugins``)
that registers its tasks and methods with the decorators when imported, as an experiment's
``plugins:`` list or ``BENCH_PLUGINS`` would."""


class UnknownPluginError(KeyError):
    """A task or method name that is not registered (the message lists the valid ones)."""

    def __str__(self) -> str:
        return str(self.args[0])


def _register(table: dict, cls: T, base: type) -> T:
    if not (isinstance(cls, type) and issubclass(cls, base)):
        raise TypeError(f"{cls!r} is not a subclass of {base.__name__}")
    if not cls.name:
        raise ValueError(f"{cls.__qualname__} must set a non-empty class attribute 'name'")
    known = table.get(cls.name)
    if known is not None and known is not cls and _qualname(known) != _qualname(cls):
        raise ValueError(
            f"{base.__name__.lower()} name {cls.name!r} is registered twice: "
            f"{_qualname(known)} and {_qualname(cls)}"
        )
    table[cls.name] = cls
    return cls


def _qualname(cls: type) -> str:
    return f"{cls.__module__}.{cls.__qualname__}"


def task(cls: T) -> T:
    """Class decorator: register a :class:`~bench.core.api.Task` under ``cls.name``."""
    return _register(_TASKS, cls, Task)


def method(cls: T) -> T:
    """Class decorator: register a :class:`~bench.core.api.Method` under ``cls.name``; a method
    that does not override ``policy`` (the hook every method needs; a misspelt one such as
    ``polcy`` included) is refused here, before any stage of it runs."""
    if isinstance(cls, type) and issubclass(cls, Method) and cls.policy is Method.policy:
        near = [n for n in vars(cls) if n != "policy" and callable(getattr(cls, n, None))
                and not n.startswith("__")
                and difflib.SequenceMatcher(None, n, "policy").ratio() > 0.7]
        hint = f" ({', '.join(near)} looks like a misspelling)" if near else ""
        raise TypeError(f"method {getattr(cls, 'name', '') or cls.__qualname__!r} "
                        f"({_qualname(cls)}) does not define policy(self, task, ctx) -> "
                        f"Policy, which every method needs (bench.core.api.Method.policy){hint}")
    if isinstance(cls, type) and issubclass(cls, Method):
        _check_budget_stages(cls)
    return _register(_METHODS, cls, Method)


def _check_budget_stages(cls: type[Method]) -> None:
    """``budget_stages`` names budget keys of the method and stages it can have."""
    keys = {k for budget in cls.budgets.values() for k in budget}
    for key, stage in cls.budget_stages.items():
        if key not in keys:
            raise ValueError(f"method {cls.name!r}: budget_stages names {key!r}, which no "
                             f"profile's budget has (budgets: {', '.join(sorted(keys))})")
        if stage not in STAGE_ORDER:
            raise ValueError(f"method {cls.name!r}: budget_stages[{key!r}] = {stage!r} is "
                             f"not a stage ({', '.join(STAGE_ORDER)})")


def _import_module(name: str) -> None:
    try:
        importlib.import_module(name)
    except Exception:  # noqa: BLE001 - a broken plug-in must not break discovery
        _BROKEN[name] = traceback.format_exc(limit=3)


def _import_package_tree(package: str) -> None:
    try:
        pkg = importlib.import_module(package)
    except ModuleNotFoundError:
        return
    for info in pkgutil.iter_modules(pkg.__path__, prefix=f"{package}."):
        _import_module(info.name)


def _load_entry_points() -> None:
    for ep in importlib.metadata.entry_points(group=PLUGIN_GROUP):
        try:
            ep.load()
        except Exception:  # noqa: BLE001
            _BROKEN[f"{PLUGIN_GROUP}:{ep.name}"] = traceback.format_exc(limit=3)
    for group, table in ENTRY_POINT_GROUPS.items():
        base = Task if table is _TASKS else Method
        for ep in importlib.metadata.entry_points(group=group):
            try:
                obj = ep.load()
            except Exception:  # noqa: BLE001
                _BROKEN[f"{group}:{ep.name}"] = traceback.format_exc(limit=3)
                continue
            if isinstance(obj, type) and issubclass(obj, base):
                try:
                    _register(table, obj, base)
                except (TypeError, ValueError) as err:
                    _BROKEN[f"{group}:{ep.name}"] = f"{type(err).__name__}: {err}"


def import_plugins(modules: list[str] | tuple[str, ...]) -> None:
    """Import extra plug-in modules by dotted name (idempotent); errors propagate."""
    for name in modules:
        if name and name not in _IMPORTED_EXTRA:
            importlib.import_module(name)
            _IMPORTED_EXTRA.add(name)


def discover(force: bool = False) -> None:
    """Import the built-in packages, entry points and ``BENCH_PLUGINS`` once.

    Discovery counts as done only when it finished: an interruption (a timeout, Ctrl-C)
    leaves it to be run again by the next caller, never a half-filled registry."""
    global _DISCOVERED
    if _DISCOVERED and not force:
        return
    for package in BUILTIN_PACKAGES:
        _import_package_tree(package)
    _load_entry_points()
    _import_extra()
    _DISCOVERED = True


def _extra() -> list[str]:
    return [m.strip() for m in os.environ.get("BENCH_PLUGINS", "").split(",") if m.strip()]


def _import_extra() -> None:
    """The ``BENCH_PLUGINS`` modules not imported yet (the variable may change between
    calls in one process)."""
    for name in _extra():
        if name not in _IMPORTED_EXTRA:
            _import_module(name)
            _IMPORTED_EXTRA.add(name)


def extra_plugin_errors() -> dict[str, str]:
    """The modules ``BENCH_PLUGINS`` names that did not import: module -> the error's last
    line (an experiment's ``plugins:`` are refused alike)."""
    discover()
    _import_extra()
    return {name: _BROKEN[name].strip().splitlines()[-1] for name in _extra() if name in _BROKEN}


def tasks() -> dict[str, type[Task]]:
    """All registered tasks by name."""
    discover()
    return dict(sorted(_TASKS.items()))


def methods() -> dict[str, type[Method]]:
    """All registered methods by name."""
    discover()
    return dict(sorted(_METHODS.items()))


def broken() -> dict[str, str]:
    """Plug-in modules that failed to import, with the error."""
    discover()
    return dict(_BROKEN)


def get_task(name: str) -> type[Task]:
    """The task class registered as ``name``; UnknownPluginError lists valid names."""
    table = tasks()
    if name not in table:
        raise UnknownPluginError(
            f"unknown task {name!r}{did_you_mean(name, table)}; "
            f"available tasks: {', '.join(table) or 'none'}{_broken_hint()}"
        )
    return table[name]


def get_method(name: str) -> type[Method]:
    """The method class registered as ``name``; UnknownPluginError lists valid names."""
    table = methods()
    if name not in table:
        raise UnknownPluginError(
            f"unknown method {name!r}{did_you_mean(name, table)}; "
            f"available methods: {', '.join(table) or 'none'}{_broken_hint()}"
        )
    return table[name]


def _broken_hint() -> str:
    return f" (modules that failed to import: {', '.join(_BROKEN)})" if _BROKEN else ""


def _module_file(name: str) -> Path | None:
    """The source file of module ``name`` (its ``__init__.py`` for a package), or None;
    found on disk, never by importing it or its parents (hashing the code of a plan must
    not load torch)."""
    module = sys.modules.get(name)
    if module is not None:
        origin = getattr(module, "__file__", None)
        return Path(origin) if origin and origin.endswith(".py") else None
    top, *parts = name.split(".")
    try:
        spec = importlib.util.find_spec(top)  # a top-level name: located, not run
    except (ImportError, ValueError):
        return None
    if spec is None:
        return None
    if not parts:
        origin = spec.origin
        return Path(origin) if origin and origin.endswith(".py") else None
    folders = [Path(p) for p in (spec.submodule_search_locations or [])]
    for i, part in enumerate(parts):
        last = i == len(parts) - 1
        found = None
        for folder in folders:
            if last and (folder / f"{part}.py").is_file():
                return folder / f"{part}.py"
            if (folder / part / "__init__.py").is_file():
                found = folder / part
                break
        if found is None:
            return None
        if last:
            return found / "__init__.py"
        folders = [found]
    return None


@functools.lru_cache(maxsize=1024)
def _parsed(source: bytes, filename: str) -> ast.Module | None:
    """The syntax tree of a module's source (cached by content: an edit parses anew)."""
    try:
        return ast.parse(source, filename=filename)
    except (SyntaxError, ValueError):
        return None


def _tree(path: Path) -> ast.Module | None:
    try:
        return _parsed(path.read_bytes(), str(path))
    except OSError:
        return None


def _imported_names(path: Path, module: str) -> set[str]:
    """Every module ``path`` imports anywhere in its body (function-level imports too),
    with each parent package (importing ``a.b.c`` runs ``a`` and ``a.b`` first)."""
    tree = _tree(path)
    if tree is None:
        return set()
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - node.level + 1] if node.level > 1 else base
                stem = ".".join([*base, *([node.module] if node.module else [])])
            else:
                stem = node.module or ""
            names.add(stem)
            names.update(f"{stem}.{alias.name}" for alias in node.names)  # submodules
    out = set()
    for name in names:
        parts = name.split(".")
        out.update(".".join(parts[:i]) for i in range(1, len(parts) + 1))
    return out


SHAPES_RESULTS = False
"""The marker: a module that sets ``SHAPES_RESULTS = False`` at its top level (as this one
does: plug-in lookup) declares that it cannot shape a stage's result (statistics, report
rendering and figures, provenance records). It is out of every stage key and its imports
are not followed, so that editing it never makes stored results stale."""
MARKER = "SHAPES_RESULTS"


def shapes_results(path: Path) -> bool:
    """Whether the module at ``path`` can shape a stage's result: it does unless its top
    level assigns ``SHAPES_RESULTS = False`` (:data:`SHAPES_RESULTS`)."""
    tree = _tree(path)
    for node in tree.body if tree is not None else []:
        if isinstance(node, ast.Assign | ast.AnnAssign) and isinstance(node.value, ast.Constant):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            if any(isinstance(t, ast.Name) and t.id == MARKER for t in targets):
                return node.value.value is not False
    return True


REPORT_HOOKS = ("report_data", "report_figures", "merged_report_data")
"""The plug-in API's report hooks (``Task.report_data``, ``Task.report_figures``,
``Task.merged_report_data``): called
by ``bench report`` alone, never by a stage, so a method of these names in a class body is
no part of its module's meaning (:func:`meaning`)."""


def _report_hook(statement: ast.stmt) -> bool:
    return isinstance(statement, ast.FunctionDef | ast.AsyncFunctionDef) \
        and statement.name in REPORT_HOOKS


def _no_op_string(statement: ast.stmt) -> bool:
    """A docstring, or any other string standing alone as a statement (it does nothing)."""
    return isinstance(statement, ast.Expr) and isinstance(statement.value, ast.Constant) \
        and isinstance(statement.value.value, str)


def meaning(path: Path) -> str:
    """What the code of ``path`` means: its syntax tree without docstrings and other
    stand-alone strings (comments and layout never reach the tree) and without the classes'
    report hooks (:data:`REPORT_HOOKS`), dumped; the raw text where it does not parse."""
    try:
        return _meaning(path.read_bytes(), str(path))
    except OSError:
        return ""


@functools.lru_cache(maxsize=1024)
def _meaning(source: bytes, filename: str) -> str:
    tree = _meaning_tree(source, filename)
    return source.decode(errors="replace") if tree is None \
        else ast.dump(tree, include_attributes=False)


def _meaning_tree(source: bytes, filename: str) -> ast.Module | None:
    """A fresh copy of the module's syntax tree without its no-op strings and its classes'
    report hooks (:func:`meaning`); None where it does not parse."""
    tree = _parsed(source, filename)
    if tree is None:
        return None
    tree = copy.deepcopy(tree)
    for node in ast.walk(tree):
        if isinstance(node, ast.ClassDef):
            node.body = [s for s in node.body if not _report_hook(s)] or [ast.Pass()]
        for field in ("body", "orelse", "finalbody"):
            block = getattr(node, field, None)
            if isinstance(block, list) and block and isinstance(block[0], ast.stmt):
                kept = [s for s in block if not _no_op_string(s)]
                setattr(node, field, kept or ([ast.Pass()] if field == "body" else []))
    return tree


def source_closure(roots: list[str], packages: set[str]) -> dict[str, Path]:
    """Module name -> source file of ``roots`` and every module of ``packages`` (top-level
    names) they import, transitively: the code that can shape what they compute (modules
    marked as not shaping results, :func:`shapes_results`, are left out and not followed)."""
    seen: dict[str, Path] = {}
    todo = list(roots)
    while todo:
        name = todo.pop()
        if name in seen or name.split(".")[0] not in packages:
            continue
        path = _module_file(name)
        if path is None or not shapes_results(path):
            continue
        seen[name] = path
        todo.extend(_imported_names(path, name))
    return seen


def _folder_modules(module_name: str) -> list[str]:
    """A package's every module (a task's folder is one unit of code), else the module."""
    path = _module_file(module_name)
    if path is None or path.name != "__init__.py":
        return [module_name]
    out = [module_name]
    for sub in sorted(path.parent.rglob("*.py")):
        rel = sub.relative_to(path.parent).with_suffix("").parts
        if rel[-1] == "__init__":
            rel = rel[:-1]
        if rel:
            out.append(".".join([module_name, *rel]))
    return out


HARNESS_ROOTS = ("bench.engine.stages",)
"""The harness code that runs every stage (rollout, evaluation, seeding, the stage runner):
its source closure is part of every stage key."""


@functools.lru_cache(maxsize=1)
def harness_version() -> str:
    """Hash of what the stage runner's source closure within ``bench`` means."""
    return _hash_modules("harness", source_closure(list(HARNESS_ROOTS), {"bench"}))


def code_version(cls: type[Plugin]) -> str:
    """Hash of the plug-in's declared ``version`` and what its code means (:func:`meaning`:
    a comment, a docstring or a reformat moves nothing).

    The code is the plug-in's top-level folder under ``tasks``/``methods`` (or its own
    module elsewhere) and every module of the repository (``bench``, ``tasks``,
    ``methods``, the plug-in's own package) that these import, found by reading their
    import statements, transitively.
    """
    return _code_version(cls, cls.version)


def code_modules(cls: type[Plugin]) -> dict[str, Path]:
    """Module name -> source file of the modules that :func:`code_version` hashes."""
    parts = cls.__module__.split(".")
    builtin = parts[0] in BUILTIN_PACKAGES and len(parts) > 1
    root = ".".join(parts[:2]) if builtin else cls.__module__
    return source_closure(_folder_modules(root), {"bench", *BUILTIN_PACKAGES, parts[0]})


def code_files(cls: type[Plugin]) -> list[Path]:
    """The source files that :func:`code_version` hashes for ``cls``."""
    return sorted(set(code_modules(cls).values()))


@functools.lru_cache(maxsize=256)
def code_record(cls: type[Plugin] | None = None) -> dict[str, str]:
    """Module name -> a hash of what it means, for every module in the key of ``cls`` (the
    stage runner's when None), and ``<version>`` -> the plug-in's declared version: what a
    stage records so that ``bench verify`` can say which module changed since (cached in
    the process, as the key is: a caller that edits code clears it)."""
    modules = source_closure(list(HARNESS_ROOTS), {"bench"}) if cls is None \
        else code_modules(cls)
    record = {name: hashlib.sha256(meaning(path).encode()).hexdigest()[:12]
              for name, path in sorted(modules.items())}
    if cls is not None:
        record["<version>"] = str(cls.version)
    return record


def _hash_modules(label: str, modules: dict[str, Path]) -> str:
    """A hash of what ``modules`` mean together, whatever their layout: the sorted top-level
    statements of all of them (:func:`statements`): moving, splitting or merging modules
    moves no key, nor does swapping two top-level statements (only a name bound twice at
    the top level could notice), while any changed statement does."""
    packages = frozenset(name.split(".")[0] for name in modules)
    digest = hashlib.sha256(label.encode())
    for statement in sorted(s for path in modules.values() for s in statements(path, packages)):
        digest.update(b"\0")
        digest.update(statement.encode())
    return digest.hexdigest()[:16]


def statements(path: Path, packages: frozenset[str]) -> list[str]:
    """The top-level statements of the module at ``path`` as :func:`meaning` reads them,
    each dumped, with every import of ``packages`` (top-level names) split into one import
    per name and stripped of the module it names: ``from bench.core.api import Task, Method``
    reads as ``from bench.core.api import Task`` plus ``from bench.core import Method``. An
    import from any other package keeps its module."""
    try:
        return list(_statements(path.read_bytes(), str(path), packages))
    except OSError:
        return []


@functools.lru_cache(maxsize=1024)
def _statements(source: bytes, filename: str, packages: frozenset[str]) -> tuple[str, ...]:
    tree = _meaning_tree(source, filename)
    if tree is None:
        return (source.decode(errors="replace"),)
    for node in ast.walk(tree):
        for field in ("body", "orelse", "finalbody"):
            block = getattr(node, field, None)
            if isinstance(block, list) and block and isinstance(block[0], ast.stmt):
                setattr(node, field, [out for s in block for out in _unplaced(s, packages)])
    return tuple(ast.dump(statement, include_attributes=False) for statement in tree.body)


def _unplaced(statement: ast.stmt, packages: frozenset[str]) -> list[ast.stmt]:
    """An import of ``packages`` as one import per name it binds, without the module it
    names (:func:`statements`); any other statement as it is."""
    if isinstance(statement, ast.ImportFrom) and (
            statement.level or (statement.module or "").split(".")[0] in packages):
        return [ast.ImportFrom(module=None, names=[alias], level=0)
                for alias in statement.names]
    if isinstance(statement, ast.Import) and any(
            alias.name.split(".")[0] in packages for alias in statement.names):
        return [ast.Import(names=[ast.alias(name=alias.asname or alias.name.split(".")[0])
                                  if alias.name.split(".")[0] in packages else alias])
                for alias in statement.names]
    return [statement]


@functools.lru_cache(maxsize=256)
def _code_version(cls: type[Plugin], version: str) -> str:
    modules = code_modules(cls)
    if modules:
        return _hash_modules(f"{cls.name}:{version}", modules)
    digest = hashlib.sha256(f"{cls.name}:{version}".encode())
    try:  # defined interactively or in a frozen module
        digest.update(inspect.getsource(cls).encode())
    except (OSError, TypeError):
        pass
    return digest.hexdigest()[:16]
