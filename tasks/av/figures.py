"""AV report figures: vehicles per region over time, and the learned ReLU weights and
fitted terminal costs on the city."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from bench.results import Results  # noqa: E402
from tasks.figures import first_seed_series, lines_per_method  # noqa: E402


def vehicles_over_time(runs, exp_dir: Path, out_dir: Path) -> Path | None:
    """Idle vehicles at each of the busiest regions over one evaluation episode of the first
    seed, one line per method."""
    seed, episodes = first_seed_series(runs, exp_dir, "idle")
    if not episodes:
        return None
    ref = next(iter(episodes.values()))  # the first method of the experiment
    regions = np.argsort(ref.std(axis=0))[::-1][:4]
    return lines_per_method(episodes, regions, [f"region {r}" for r in regions],
                            "idle vehicles",
                            f"Idle vehicles per region over an evaluation episode (seed {seed})",
                            out_dir / "av_vehicles_per_region.png")


def learned_weights(runs, exp_dir: Path, out_dir: Path) -> Path | None:
    """The learned ReLU weights of the rebalancing flows drawn on the city graph: edge
    (i, j) coloured by theta_k on f_ij, for the first run whose method declares learned
    ReLU terms among its outputs (``theta``), whichever method it is."""
    results = Results(exp_dir)
    for run_id in runs.sort_values("seed")["run_id"]:
        declared = results.outputs(run_id)
        if declared.get("theta") is not None:
            break
    else:
        return None
    task = results.task(run_id)
    n, coords = task.n, task.scenario.coords
    theta = np.atleast_2d(declared["theta"])[:, : n * n]
    K = theta.shape[0]
    fig, axes = plt.subplots(1, K, figsize=(5.0 * K + 1.0, 4.2), squeeze=False)
    axes = axes[0]
    scale = np.abs(theta).max() or 1.0
    cmap = plt.get_cmap("coolwarm")
    for k, ax in enumerate(axes):
        w = theta[k].reshape(n, n)
        order = np.argsort(np.abs(w), axis=None)[::-1][: 3 * n]
        for flat in order:
            i, j = divmod(int(flat), n)
            if i == j or w[i, j] == 0:
                continue
            ax.annotate("", xy=coords[j], xytext=coords[i],
                        arrowprops={"arrowstyle": "->", "color": cmap(0.5 + 0.5 * w[i, j] / scale),
                                    "lw": 0.5 + 2.5 * abs(w[i, j]) / scale, "alpha": 0.8,
                                    "connectionstyle": "arc3,rad=0.15"})
        ax.scatter(coords[:, 0], coords[:, 1], s=120, c="0.85", edgecolors="k", zorder=3)
        for i, (x, y) in enumerate(coords):
            ax.text(x, y, str(i), ha="center", va="center", fontsize=7, zorder=4)
        ax.set_title(f"term {k + 1}: theta on f_ij", fontsize=10)
        ax.set_aspect("equal")
        ax.axis("off")
    sm = plt.cm.ScalarMappable(cmap=cmap, norm=plt.Normalize(-scale, scale))
    fig.colorbar(sm, ax=list(axes), shrink=0.7, label="theta")
    fig.suptitle("Learned ReLU weights on the rebalancing flows (the strongest edges)",
                 fontsize=10)
    path = out_dir / "av_learned_weights.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def terminal_costs(runs, exp_dir: Path, out_dir: Path) -> Path | None:
    """The fitted quadratic terminal costs V(x) = x'Qx + q'x on the city graph: region i
    coloured by Q_ii (the price of idle vehicles piling up there) and labelled with q_i,
    for the first seed of each method that declares ``terminal_Q`` among its outputs."""
    results = Results(exp_dir)
    found: dict[str, tuple[str, dict]] = {}
    for _, row in runs.sort_values("seed").iterrows():
        if row["method"] in found:
            continue
        declared = results.outputs(row["run_id"])
        if declared.get("terminal_Q") is not None:
            found[row["method"]] = (row["run_id"], declared)
    if not found:
        return None
    task = results.task(next(iter(found.values()))[0])
    coords = task.scenario.coords
    fig, axes = plt.subplots(1, len(found), figsize=(4.6 * len(found) + 1.0, 4.2),
                             squeeze=False)
    for ax, (method, (_, declared)) in zip(axes[0], found.items(), strict=True):
        diag = np.diag(np.asarray(declared["terminal_Q"]))
        q = np.asarray(declared["terminal_q"]).ravel()
        points = ax.scatter(coords[:, 0], coords[:, 1], s=260, c=diag, cmap="viridis",
                            edgecolors="k", zorder=3)
        for i, (x, y) in enumerate(coords):
            ax.text(x, y - 0.32, f"{q[i]:.2g}", ha="center", va="top", fontsize=7)
            ax.text(x, y, str(i), ha="center", va="center", fontsize=7, color="w", zorder=4)
        fig.colorbar(points, ax=ax, shrink=0.7, label="Q_ii")
        ax.set_title(f"{method}: diag(Q), q below", fontsize=10)
        ax.set_aspect("equal")
        ax.axis("off")
    fig.suptitle("Fitted terminal costs on the idle distribution after dispatch", fontsize=10)
    path = out_dir / "av_terminal_costs.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def report_figures(runs, exp_dir, out_dir) -> list[tuple[str, Path]]:
    """The AV figures that the report includes (those the runs allow)."""
    exp_dir, out_dir = Path(exp_dir), Path(out_dir)
    out = []
    if (p := vehicles_over_time(runs, exp_dir, out_dir)) is not None:
        out.append(("idle vehicles per region over time", p))
    if (p := learned_weights(runs, exp_dir, out_dir)) is not None:
        out.append(("learned ReLU weights on the city graph", p))
    if (p := terminal_costs(runs, exp_dir, out_dir)) is not None:
        out.append(("fitted terminal costs on the city graph", p))
    return out
