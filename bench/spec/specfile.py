"""Reading experiment files: YAML with unique keys and exponent floats, packaged names
(``<experiment>`` or ``<profile>/<experiment>``), the ``profiles:`` overlay and
``--set KEY=VALUE`` overrides."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import yaml

from bench.spec.experiment import PACKAGED_EXPERIMENTS, TOP_LEVEL, SpecError
from bench.spec.profiles import PROFILES


class _UniqueKeyLoader(yaml.SafeLoader):
    """A SafeLoader that refuses duplicate mapping keys."""


MERGE_TAG = "tag:yaml.org,2002:merge"

MAX_NODES = 100_000
"""The most values an experiment file may expand to, aliases counted at each use: a file of
a few hundred bytes can otherwise nest aliases into billions of values."""


def _construct_mapping(loader: yaml.SafeLoader, node: yaml.MappingNode, deep: bool = False):
    """A mapping whose own keys are unique; ``<<: *defaults`` merges are YAML's own (a key
    written beside a merge overrides the merged one)."""
    seen = set()
    for key_node, _ in node.value:
        if key_node.tag == MERGE_TAG:
            continue
        key = loader.construct_object(key_node, deep=deep)
        if not isinstance(key, str | int | float | bool) and key is not None:
            mark = key_node.start_mark
            raise yaml.constructor.ConstructorError(
                None, None, f"a key must be a name, got {key!r} (line {mark.line + 1})", mark)
        if key in seen:
            mark = key_node.start_mark
            raise yaml.constructor.ConstructorError(
                None, None, f"duplicate key {key!r} (line {mark.line + 1})", mark)
        seen.add(key)
    return yaml.SafeLoader.construct_mapping(loader, node, deep=deep)


_UniqueKeyLoader.add_constructor(
    yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)
# YAML 1.1 reads 1e-6 as a string; read it as the float everyone means.
_UniqueKeyLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
    list("-+0123456789"),
)


def expanded_size(data: Any, limit: int = MAX_NODES) -> int:
    """How many values ``data`` holds with every shared (aliased) part counted at each
    use, stopping past ``limit``; ValueError on a value that contains itself."""
    sizes: dict[int, int] = {}
    open_: set[int] = set()

    def size(obj: Any) -> int:
        if not isinstance(obj, dict | list):
            return 1
        key = id(obj)
        if key in sizes:
            return sizes[key]
        if key in open_:
            raise ValueError("a value that contains itself (a recursive alias)")
        open_.add(key)
        children = obj.values() if isinstance(obj, dict) else obj
        total = 1
        for child in children:
            total += size(child)
            if total > limit:
                break
        open_.discard(key)
        sizes[key] = total
        return total

    return size(data)


def _bounded(data: Any, path: Path, where: str) -> Any:
    """``data``, refused where its aliases expand past :data:`MAX_NODES` values."""
    try:
        n = expanded_size(data)
    except ValueError as err:
        raise SpecError(path, where, str(err)) from None
    if n > MAX_NODES:
        raise SpecError(path, where, f"expands to more than {MAX_NODES:,} values (nested "
                                     f"aliases); an experiment file needs far fewer")
    return data


def resolve(file: str | Path) -> tuple[Path, str | None]:
    """The file to read and the profile its name asks for: a path as given (no profile), or
    a packaged experiment named ``<experiment>`` or ``<profile>/<experiment>``."""
    path = Path(file)
    if path.exists():
        return path, None
    names = [(path, None)]
    if len(path.parts) == 2 and path.parts[0] in PROFILES:
        names.append((Path(path.parts[1]), path.parts[0]))
    for name, profile in names:
        for candidate in (PACKAGED_EXPERIMENTS / name, PACKAGED_EXPERIMENTS / f"{name}.yaml"):
            if candidate.is_file():
                return candidate, profile
    return path, None


def resolve_path(file: str | Path) -> Path:
    """The file that :func:`resolve` reads for ``file``."""
    return resolve(file)[0]


PER_FILE = ("name", "profile", "profiles", "overrides")
"""Fields a ``profiles:`` overlay may not set: they hold for the file, not for one profile."""


def merged(base: dict[str, Any], overlay: dict[str, Any]) -> dict[str, Any]:
    """``base`` with ``overlay`` merged in: mappings key by key (a key keeps its place,
    a new one comes last), any other value replaced."""
    out = dict(base)
    for key, value in overlay.items():
        old = out.get(key)
        out[key] = merged(old, value) if isinstance(old, dict) and isinstance(value, dict) \
            else value
    return out


def with_profile(data: dict[str, Any], profile: str, path: Path) -> dict[str, Any]:
    """The experiment of one profile: the file's fields with the overlay
    ``profiles.<profile>`` merged in (:func:`merged`) and ``profiles`` removed. A file
    without ``profiles:`` is returned as it is."""
    if "profiles" not in data:
        return data
    overlays = data["profiles"]
    if not isinstance(overlays, dict):
        raise SpecError(path, "profiles", f"expected a mapping of profile -> fields, got "
                                          f"{overlays!r}")
    for name, overlay in overlays.items():
        where = f"profiles.{name}"
        if name not in PROFILES:
            raise SpecError(path, where, f"unknown profile {name!r}; valid profiles: "
                                         f"{', '.join(PROFILES)}")
        if overlay is None:
            continue
        if not isinstance(overlay, dict):
            raise SpecError(path, where, f"expected a mapping of the fields this profile "
                                         f"changes, got {overlay!r}")
        for key in overlay:
            if key in PER_FILE:
                raise SpecError(path, f"{where}.{key}", "a field of the whole file, not of "
                                                        "one profile")
            if key not in TOP_LEVEL:
                raise SpecError(path, f"{where}.{key}", f"unknown field; valid fields: "
                                f"{', '.join(k for k in TOP_LEVEL if k not in PER_FILE)}")
    base = {k: v for k, v in data.items() if k != "profiles"}
    out = merged(base, overlays.get(profile) or {})
    out["profile"] = profile
    return out


def read_yaml(file: str | Path) -> dict[str, Any]:
    """The file's top-level mapping; SpecError on a missing or unreadable file."""
    path = Path(file)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as err:
        raise SpecError(path, "(file)", f"cannot read the file: {err.strerror or err}") from err
    except UnicodeDecodeError as err:
        raise SpecError(path, "(file)", f"not UTF-8 text: {err.reason} at byte {err.start}"
                        ) from err
    try:
        data = yaml.load(text, Loader=_UniqueKeyLoader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else "(yaml)"
        problem = getattr(err, "problem", None) or str(err)
        raise SpecError(path, where, f"unreadable YAML: {problem}") from err
    if not isinstance(data, dict):
        raise SpecError(path, "(top level)",
                        f"expected a mapping of experiment fields, got {type(data).__name__}")
    return _bounded(data, path, "(aliases)")



def apply_override(data: dict[str, Any], item: str, path: Path) -> None:
    """Set ``key.sub=value`` (the value read as YAML) in the experiment mapping."""
    key, sep, raw = item.partition("=")
    if not sep or not key:
        raise SpecError(path, "--set", f"expected KEY=VALUE, got {item!r}")
    if key == "overrides" or key.startswith("overrides."):
        raise SpecError(path, f"--set {key}", "the overrides are the --set items themselves; "
                                              "set the fields they change instead")
    try:
        value = yaml.load(raw, Loader=_UniqueKeyLoader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as err:
        raise SpecError(path, f"--set {key}", f"unreadable value {raw!r}: {err}") from None
    _bounded(value, path, f"--set {key}")
    node = data
    parts = key.split(".")
    for part in parts[:-1]:
        child = node.get(part)
        if child is None:
            child = node[part] = {}
        if not isinstance(child, dict):
            raise SpecError(path, f"--set {key}", f"{part!r} is not a mapping")
        node = child
    node[parts[-1]] = value



def repeated_overrides(items: list[str]) -> tuple[str, str] | None:
    """The first two ``--set`` items that set the same field, or one field and a field
    inside it (``tasks.<task>.steps`` after ``tasks.<task>``); None if every field is set once."""
    seen: dict[tuple[str, ...], str] = {}
    for item in items:
        parts = tuple(item.partition("=")[0].split("."))
        for other, given in seen.items():
            short = min(len(other), len(parts))
            if other[:short] == parts[:short]:
                return given, item
        seen[parts] = item
    return None
