"""Figure pieces shared by the tasks: recorded evaluation episodes, one line per method."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from bench.results import Results  # noqa: E402

SHAPES_RESULTS = False
"""Report figures only: out of every stage key (:func:`bench.registry.shapes_results`)."""


def methods_in(runs) -> list[str]:
    """The methods of ``runs`` in the order they appear (the experiment's order)."""
    return list(dict.fromkeys(runs["method"]))


def first_seed_series(runs, exp_dir: Path, key: str) -> tuple[int, dict[str, np.ndarray]]:
    """(seed, {method: recorded array ``key``}) for the first seed's first evaluation
    episode of every method that recorded ``key``."""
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


def lines_per_method(series: dict[str, np.ndarray], columns, names: list[str], ylabel: str,
                     title: str, path: Path) -> Path:
    """One panel per column of the (steps, nodes) arrays, one line per method."""
    fig, axes = plt.subplots(1, len(columns), figsize=(3.2 * len(columns), 3.0), sharey=True)
    axes = np.atleast_1d(axes)
    for ax, column, name in zip(axes, columns, names, strict=True):
        for method, values in series.items():
            ax.plot(values[:, column], label=method, marker=".")
        ax.set_title(name)
        ax.set_xlabel("step")
    axes[0].set_ylabel(ylabel)
    axes[-1].legend(fontsize="small")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
