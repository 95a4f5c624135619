"""Learning curves for the report: the reward of each training episode, per method and grid
point, the mean over seeds with a Student-t 95% band.

A training stage's curve is the ``reward`` its trainer logged for each episode through the
harness's channel (``Context.log_episode``, kept as the stage's ``training.parquet``); a
store written before the channel existed gives the ``curve`` list of the artifact instead.
Runs that share a training stage count it once.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import scipy.stats as sps  # noqa: E402

from bench.reporting.stats import CONFIDENCE  # noqa: E402
from bench.storage.results import Results  # noqa: E402


def training_curves(results: Results, run_ids) -> list[np.ndarray]:
    """The distinct training curves of the given runs (none: no run trained one)."""
    seen, out = set(), []
    for rid in run_ids:
        key = results.upstream_key(rid, "train")
        if not key or key in seen:
            continue
        seen.add(key)
        episodes = results.training_episodes(rid)
        if episodes is not None and "reward" in episodes:
            curve = episodes["reward"].to_numpy()
        else:  # a store from before the channel: the trainer's own list
            artifact = results.upstream_artifact(rid, "train")
            curve = artifact.get("curve") if isinstance(artifact, dict) else None
        if curve is not None and len(curve):
            out.append(np.asarray(curve, dtype=float))
    return out


def band(curves: list[np.ndarray], window: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean and 95% t-band over the curves (cut to the shortest), each first smoothed by a
    trailing moving average of ``window`` episodes; the band is NaN for a single curve."""
    length = min(c.size for c in curves)
    kernel = np.ones(window) / window
    smooth = np.stack([np.convolve(c[:length], kernel, mode="valid") for c in curves])
    mean = smooth.mean(axis=0)
    n = smooth.shape[0]
    if n < 2:
        return mean, np.full_like(mean, np.nan), np.full_like(mean, np.nan)
    half = sps.t.ppf(0.5 + CONFIDENCE / 2, n - 1) * smooth.std(axis=0, ddof=1) / np.sqrt(n)
    return mean, mean - half, mean + half


def learning_curves_figure(frame, task: str, out: Path) -> Path | None:
    """One line per row of ``frame`` (``row``, ``curves``, ``episode``, ``mean``, ``low``,
    ``high``: :func:`band` of each row's curves) with its band; None if no row trained."""
    if frame is None or frame.empty:
        return None
    fig, ax = plt.subplots(figsize=(6.5, 3.8))
    for label, part in frame.groupby("row", sort=False):
        ax.plot(part["episode"], part["mean"], label=f"{label} (n = {part['curves'].iloc[0]})",
                lw=1.4)
        ax.fill_between(part["episode"], part["low"], part["high"], alpha=0.2)
    ax.set_xlabel("training episode")
    ax.set_ylabel("training reward")
    ax.set_title(f"{task}: training reward per episode (mean over seeds, 95% t-band)",
                 fontsize=10)
    ax.legend(fontsize="x-small")
    fig.tight_layout()
    path = out / f"{task}_learning_curves.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
