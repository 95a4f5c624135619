"""Figure pieces shared by the tasks: recorded evaluation episodes as long frames (read from
the store), and one line per method drawn from such a frame (no store)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # pandas and the store are imported where a report needs them, so that
    import pandas as pd  # plug-in discovery (`bench list`) stays free of them

SHAPES_RESULTS = False
"""Report figures only: out of every stage key (:func:`bench.core.registry.shapes_results`)."""


def methods_in(runs: pd.DataFrame) -> list[str]:
    """The methods of ``runs`` in the order they appear (the experiment's order)."""
    return list(dict.fromkeys(runs["method"]))


def first_in(frame: pd.DataFrame, column: str) -> list:
    """The values of ``column`` in the order they first appear in ``frame``."""
    return list(dict.fromkeys(frame[column].tolist()))


def first_seed_series(runs: pd.DataFrame, exp_dir: Path, key: str
                      ) -> tuple[int, dict[str, np.ndarray]]:
    """(seed, {method: recorded array ``key``}) for the first seed's first evaluation
    episode of every method that recorded ``key``."""
    from bench.storage.results import Results

    results = Results(exp_dir)
    seed = int(runs["seed"].min())
    series = {}
    for method in methods_in(runs):
        rows = runs[(runs["method"] == method) & (runs["seed"] == seed)]
        if len(rows):
            ep = results.episode(rows["run_id"].iloc[0])
            if ep is not None and key in ep:
                series[method] = ep[key]
    return seed, series


def series_frame(seed: int, series: dict[str, np.ndarray], columns, column: str,
                 value: str) -> pd.DataFrame:
    """The ``columns`` of every (steps, nodes) array of ``series`` as one long frame
    (seed, method, step, ``column``, ``value``): methods, then steps, then the columns in
    the order given (the order of the panels)."""
    columns = [int(c) for c in columns]
    rows = [(seed, method, step, c, float(values[step, c]))
            for method, values in series.items()
            for step in range(values.shape[0]) for c in columns]
    import pandas as pd

    return pd.DataFrame(rows, columns=["seed", "method", "step", column, value])


def lines_per_method(frame: pd.DataFrame, column: str, value: str, label: str, ylabel: str,
                     title: str, path: Path) -> Path:
    """One panel per value of ``column`` (in the order of first appearance, titled
    ``f"{label} {value}"``), one line per method (likewise) of ``value`` against step, from a
    :func:`series_frame`."""
    panels = first_in(frame, column)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(panels), figsize=(3.2 * len(panels), 3.0), sharey=True)
    axes = np.atleast_1d(axes)
    for ax, panel in zip(axes, panels, strict=True):
        at = frame[frame[column] == panel]
        for method in first_in(at, "method"):
            line = at[at["method"] == method].sort_values("step", kind="stable")
            ax.plot(line["step"].to_numpy(), line[value].to_numpy(), label=method, marker=".")
        ax.set_title(f"{label} {panel}")
        ax.set_xlabel("step")
    axes[0].set_ylabel(ylabel)
    axes[-1].legend(fontsize="small")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
