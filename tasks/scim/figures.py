"""SCIM report figure: inventory over time at chosen stores, expert against bi-level.
:func:`report_data` reads what it draws from the store; :func:`report_figures` draws it
from that frame alone."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from bench.storage.results import Results
from tasks.figures import first_seed_series, lines_per_method, series_frame

SHAPES_RESULTS = False
"""Report figures only: out of every stage key (:func:`bench.core.registry.shapes_results`)."""

TITLE = "inventory of chosen stores over time"
"""The report's title of the inventory figure."""


def inventory_data(runs: pd.DataFrame, exp_dir: Path) -> pd.DataFrame | None:
    """(seed, method, step, store, stock): units on hand at the four stores whose inventory
    varies most under the experiment's first method, over the first evaluation episode of
    the first seed; ``store`` is the node index (warehouses first), ascending."""
    seed, series = first_seed_series(runs, exp_dir, "stock")
    if not series:
        return None
    rows = runs[runs["method"].isin(list(series))]
    W = Results(exp_dir).task(rows["run_id"].iloc[0]).W
    ref = next(iter(series.values()))[:, W:]  # the first method of the experiment
    stores = W + np.sort(np.argsort(ref.std(axis=0))[::-1][:4])
    return series_frame(seed, series, stores, "store", "stock")


def report_data(runs: pd.DataFrame, exp_dir: Path) -> dict[str, pd.DataFrame]:
    """The frame of the SCIM figure, ``inventory``, where the runs recorded one."""
    frame = inventory_data(runs, Path(exp_dir))
    return {"inventory": frame} if frame is not None and len(frame) else {}


def inventory_over_time(inventory: pd.DataFrame, out_dir: Path) -> Path:
    """Units on hand at each store of :func:`inventory_data`, one line per method."""
    seed = int(inventory["seed"].iloc[0])
    return lines_per_method(inventory, "store", "stock", "store", "units on hand",
                            f"Store inventory over an evaluation episode (seed {seed})",
                            Path(out_dir) / "scim_inventory.png")


def report_figures(data: dict[str, pd.DataFrame], out_dir: Path) -> list[tuple[str, Path]]:
    """The SCIM figure where ``data`` (:func:`report_data`'s frames, as read back from their
    CSV files) holds its frame, drawn into ``out_dir``: [(title, path)]."""
    if "inventory" not in data:
        return []
    return [(TITLE, inventory_over_time(data["inventory"], Path(out_dir)))]
