"""SCIM report figure: inventory over time at chosen stores, expert against bi-level."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bench.results import Results
from tasks.figures import first_seed_series, lines_per_method

SHAPES_RESULTS = False
"""Report figures only: out of every stage key (:func:`bench.registry.shapes_results`)."""


def inventory_over_time(runs, exp_dir: Path, out_dir: Path) -> Path | None:
    """Units on hand at the four stores whose expert inventory varies most, over one
    evaluation episode of the first seed, one line per method."""
    seed, series = first_seed_series(runs, exp_dir, "stock")
    if not series:
        return None
    rows = runs[runs["method"].isin(list(series))]
    W = Results(exp_dir).task(rows["run_id"].iloc[0]).W
    ref = next(iter(series.values()))[:, W:]  # the first method of the experiment
    stores = W + np.sort(np.argsort(ref.std(axis=0))[::-1][:4])
    return lines_per_method(series, stores, [f"store {s}" for s in stores], "units on hand",
                            f"Store inventory over an evaluation episode (seed {seed})",
                            Path(out_dir) / "scim_inventory.png")


def report_figures(runs, exp_dir, out_dir) -> list[tuple[str, Path]]:
    """The SCIM figures that the report includes (those the runs allow)."""
    out = []
    if (p := inventory_over_time(runs, Path(exp_dir), Path(out_dir))) is not None:
        out.append(("inventory of chosen stores over time", p))
    return out
