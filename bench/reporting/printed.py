"""The paper's printed numbers (``printed.yaml``, shipped with the package).

A *table* is a node whose rows map a row name (a method, or a task for the decision-time
table) to metric entries: ``[mean, std]``, a bare number, or ``null``. Tables are named by
their dotted path, e.g. ``<table>`` or ``<table>.<task>`` or ``<table>.<setting>``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

import yaml

DEFAULT_FILE = Path(__file__).with_name("printed.yaml")


@dataclass(frozen=True)
class PrintedNumber:
    """One printed number: mean and, where the paper prints one, its std."""

    mean: float | None
    std: float | None = None


@dataclass(frozen=True)
class Table:
    """A reference table: rows -> metric -> PrintedNumber, and which direction is better."""

    path: str
    rows: dict[str, dict[str, PrintedNumber]]
    directions: dict[str, str]
    notes: dict[str, str]

    def entry(self, row: str, metric: str,
              point: dict[str, Any] | None = None) -> PrintedNumber | None:
        """The paper's number for a row and metric (``point``: the row's grid values)."""
        return self.rows.get(row, {}).get(metric)


@dataclass(frozen=True)
class GroupTable:
    """Tables of one experiment at several values of a grid axis, named ``<axis>_<value>``
    (e.g. ``c_u_0.01``): a row takes the child that matches its own axis values."""

    path: str
    children: dict[str, Table]

    @property
    def directions(self) -> dict[str, str]:
        out: dict[str, str] = {}
        for child in self.children.values():
            out.update(child.directions)
        return out

    def child(self, point: dict[str, Any] | None) -> Table | None:
        for axis, value in (point or {}).items():
            name = f"{str(axis).split('.')[-1]}_{value}"
            if name in self.children:
                return self.children[name]
        return None

    def entry(self, row: str, metric: str,
              point: dict[str, Any] | None = None) -> PrintedNumber | None:
        child = self.child(point)
        return child.entry(row, metric) if child is not None else None


def _entry(value: Any) -> PrintedNumber | None:
    if value is None:
        return None
    if isinstance(value, bool):
        return None
    if isinstance(value, int | float):
        return PrintedNumber(float(value))
    if isinstance(value, list | tuple) and len(value) == 2:
        mean, std = value
        if all(v is None or (isinstance(v, int | float) and not isinstance(v, bool))
               for v in value):
            return PrintedNumber(None if mean is None else float(mean),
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
def load_reference(file: str | None = None) -> dict[str, Table | GroupTable]:
    """Every table, and every group of tables (a node whose children are all tables), of a
    reference file by dotted path."""
    tables = load_tables(file)
    out: dict[str, Table | GroupTable] = dict(tables)
    path = Path(file) if file else DEFAULT_FILE
    with open(path) as fh:
        data = yaml.safe_load(fh)

    def walk(node: Any, prefix: str) -> None:
        if not isinstance(node, dict) or prefix in tables:
            return
        children = {str(k): f"{prefix}.{k}" if prefix else str(k) for k in node if k != "metrics"}
        if prefix and len(children) > 1 and all(p in tables for p in children.values()):
            out[prefix] = GroupTable(prefix, {k: tables[p] for k, p in children.items()})
            return
        for key, child_path in children.items():
            walk(node[key] if key in node else node.get(_key(node, key)), child_path)

    walk(data, "")
    return out


def _key(node: dict, name: str) -> Any:
    return next((k for k in node if str(k) == name), name)


@lru_cache(maxsize=8)
def load_tables(file: str | None = None) -> dict[str, Table]:
    """Every table of a reference file by dotted path (default: the shipped file)."""
    path = Path(file) if file else DEFAULT_FILE
    with open(path) as fh:
        data = yaml.safe_load(fh)
    out: dict[str, Table] = {}
    _walk(data, "", {}, out)
    return out
