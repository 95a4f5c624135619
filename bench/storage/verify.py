"""Whether a store's stages would run again at the current code, and why.

Each stage records, when it is planned, what its code meant (``code`` in its ``meta.json``:
for the stage runner, its task and its method, module -> hash of the module's syntax tree
without docstrings, :func:`bench.core.registry.code_record`). :func:`verify` compares that with
the code checked out now, from the store alone: no task is built and no input file read.
A stage is *current* when every module it recorded means the same and its key's closure
has no module more; *stale* otherwise, naming each module that changed, appeared or went;
*unrecorded* when the store predates the record.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from bench.core import registry
from bench.storage.store import meta_problem

SHAPES_RESULTS = False
"""Reads stores only: out of every stage key (:func:`bench.core.registry.shapes_results`)."""


@dataclass
class Verdict:
    """One stage of a store: its key, label, ``current`` / ``stale`` / ``unrecorded`` and
    the reasons."""

    key: str
    label: str
    status: str
    reasons: list[str] = field(default_factory=list)


def _current(group: str, name: str | None) -> dict[str, str] | None:
    if group == "harness":
        return registry.code_record(None)
    lookup = registry.get_task if group == "task" else registry.get_method
    try:
        return registry.code_record(lookup(name))
    except registry.UnknownPluginError:
        return None


def compare(recorded: dict[str, dict[str, str]], spec: dict[str, Any]) -> list[str]:
    """Why code recorded as ``recorded`` (group -> module -> hash) differs from the code
    checked out now; empty when it means the same."""
    reasons = []
    for group, modules in recorded.items():
        name = spec.get(group) if group != "harness" else None
        now = _current(group, name)
        who = "the stage runner" if group == "harness" else f"{group} {name!r}"
        if now is None:
            reasons.append(f"{who} is no longer registered")
            continue
        if modules.get("<version>") != now.get("<version>"):
            reasons.append(f"{who}: its version is {now.get('<version>')!r}, was "
                           f"{modules.get('<version>')!r}")
        for module in sorted((set(modules) | set(now)) - {"<version>"}):
            if module not in now:
                reasons.append(f"{who}: {module} is no longer imported")
            elif module not in modules:
                reasons.append(f"{who}: {module} is newly imported")
            elif modules[module] != now[module]:
                reasons.append(f"{who}: {module} changed")
    return reasons


def _verdict(meta: dict[str, Any]) -> Verdict:
    spec = meta.get("spec") or (meta.get("stage") or {})
    key = str(meta.get("key") or spec.get("key") or "?")
    label = str(meta.get("label") or meta.get("run_id") or key)
    recorded = meta.get("code")
    if not recorded:
        return Verdict(key, label, "unrecorded",
                       ["the store predates the code record (made before stages recorded "
                        "their code): rerun to know"])
    reasons = compare(recorded, spec)
    return Verdict(key, label, "stale" if reasons else "current", reasons)


def verify(exp_dir: Path) -> list[Verdict]:
    """Every stage of the store in ``exp_dir`` (its ``stages/`` and its runs' evaluations),
    current, stale or unrecorded; an unreadable ``meta.json`` is reported, never raised."""
    registry.discover()
    out = []
    plugins = {p for path in [exp_dir / "experiment.yaml"] if path.exists()
               for p in (yaml.safe_load(path.read_text()) or {}).get("plugins") or []}
    for name in sorted(plugins):  # the experiment's own plug-ins; one gone reads as stale
        try:
            registry.import_plugins([name])
        except Exception as err:  # noqa: BLE001 - say it, verify the rest
            out.append(Verdict(name, f"plug-in module {name}", "stale",
                               [f"cannot be imported: {type(err).__name__}: {err}"]))
    metas = sorted((exp_dir / "stages").glob("*/meta.json"))
    runs = sorted((exp_dir / "runs").glob("*/meta.json"))
    for path in [*metas, *runs]:
        try:
            meta = json.loads(path.read_text())
            if not isinstance(meta, dict):
                raise ValueError("not a mapping")
        except (OSError, ValueError) as err:
            out.append(Verdict(path.parent.name, path.parent.name, "unreadable",
                               [f"{path}: {err}"]))
            continue
        if (problem := meta_problem(meta, path)) is not None:
            out.append(Verdict(path.parent.name, path.parent.name, "unreadable", [problem]))
            continue
        if path in runs:
            try:
                stage = json.loads((path.parent / "spec.json").read_text()).get("stage", {}) \
                    if (path.parent / "spec.json").exists() else {}
            except (OSError, ValueError, AttributeError) as err:
                out.append(Verdict(path.parent.name, path.parent.name, "unreadable",
                                   [f"{path.parent / 'spec.json'}: {err}"]))
                continue
            meta = {**meta, "spec": stage, "label": f"evaluate {meta.get('run_id', '')}"}
        out.append(_verdict(meta))
    return out
