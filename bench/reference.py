"""The paper's printed numbers (``reference.yaml``, shipped with the package).

A *table* is a node whose rows map a row name (a method, or a task for the decision-time
table) to metric entries: ``[mean, std]``, a bare number, or ``null``. Tables are named by
their dotted path, e.g. ``main_av`` or ``cvxpy_layers.av`` or ``robot_reward_shaping.c_u_0.01``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

import yaml

DEFAULT_FILE = Path(__file__).with_name("reference.yaml")


@dataclass(frozen=True)
class Entry:
    """One printed number: mean and, where the paper prints one, its std."""

    mean: float | None
    std: float | None = None


@dataclass(frozen=True)
class Table:
    """A reference table: rows -> metric -> Entry, and which direction is better."""

    path: str
    rows: dict[str, dict[str, Entry]]
    directions: dict[str, str]
    notes: dict[str, str]

    def entry(self, row: str, metric: str) -> Entry | None:
        return self.rows.get(row, {}).get(metric)


def _entry(value: Any) -> Entry | None:
    if value is None:
        return None
    if isinstance(value, bool):
        return None
    if isinstance(value, int | float):
        return Entry(float(value))
    if isinstance(value, list | tuple) and len(value) == 2:
        mean, std = value
        if all(v is None or (isinstance(v, int | float) and not isinstance(v, bool))
               for v in value):
            return Entry(None if mean is None else float(mean),
                         None if std is None else float(std))
    raise ValueError(f"not a reference number: {value!r}")


def _is_row(value: Any) -> bool:
    if not isinstance(value, dict) or not value:
        return False
    for key, v in value.items():
        if key == "note":
            continue
        try:
            _entry(v)
        except ValueError:
            return False
    return True


def _as_table(path: str, node: Any, inherited: dict[str, str]) -> Table | None:
    if not isinstance(node, dict):
        return None
    directions = dict(inherited)
    if isinstance(node.get("metrics"), dict):
        directions.update(node["metrics"])
    body = node["rows"] if isinstance(node.get("rows"), dict) else {
        k: v for k, v in node.items() if k != "metrics"
    }
    if not body or not all(_is_row(v) for v in body.values()):
        return None
    rows = {
        name: {m: e for m, v in row.items() if m != "note" and (e := _entry(v)) is not None}
        for name, row in body.items()
    }
    notes = {name: row["note"] for name, row in body.items() if "note" in row}
    return Table(path, rows, directions, notes)


def _walk(node: Any, prefix: str, inherited: dict[str, str], out: dict[str, Table]) -> None:
    if not isinstance(node, dict):
        return
    table = _as_table(prefix, node, inherited) if prefix else None
    if table is not None:
        out[prefix] = table
        return
    if isinstance(node.get("metrics"), dict):
        inherited = {**inherited, **node["metrics"]}
    for key, child in node.items():
        if key != "metrics":
            _walk(child, f"{prefix}.{key}" if prefix else str(key), inherited, out)


@lru_cache(maxsize=8)
def load_tables(file: str | None = None) -> dict[str, Table]:
    """Every table of a reference file by dotted path (default: the shipped file)."""
    path = Path(file) if file else DEFAULT_FILE
    with open(path) as fh:
        data = yaml.safe_load(fh)
    out: dict[str, Table] = {}
    _walk(data, "", {}, out)
    return out
