"""Reading experiment files: YAML with unique keys and exponent floats, packaged names
(``smoke/<experiment>``) and ``--set KEY=VALUE`` overrides."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import yaml

from bench.experiment import PACKAGED_EXPERIMENTS, SpecError


class _UniqueKeyLoader(yaml.SafeLoader):
    """A SafeLoader that refuses duplicate mapping keys."""


def _construct_mapping(loader: yaml.SafeLoader, node: yaml.MappingNode, deep: bool = False):
    seen = set()
    for key_node, _ in node.value:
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


def resolve_path(file: str | Path) -> Path:
    """A path as given, or a packaged experiment such as ``smoke/<experiment>``."""
    path = Path(file)
    if path.exists():
        return path
    for candidate in (PACKAGED_EXPERIMENTS / path, PACKAGED_EXPERIMENTS / f"{path}.yaml"):
        if candidate.is_file():
            return candidate
    return path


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
    return data



def apply_override(data: dict[str, Any], item: str, path: Path) -> None:
    """Set ``key.sub=value`` (the value read as YAML) in the experiment mapping."""
    key, sep, raw = item.partition("=")
    if not sep or not key:
        raise SpecError(path, "--set", f"expected KEY=VALUE, got {item!r}")
    try:
        value = yaml.load(raw, Loader=_UniqueKeyLoader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as err:
        raise SpecError(path, f"--set {key}", f"unreadable value {raw!r}: {err}") from None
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

