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

SHAPES_RESULTS = False
"""Report figures only: out of every stage key (:func:`bench.registry.shapes_results`)."""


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


def gap_closed_by_city(runs, exp_dir: Path, out_dir: Path) -> Path | None:
    """The gap closed (the report's ``gap_closed`` roles) on each city of an experiment
    whose grid varies the scenario, with its 95% bootstrap interval over seeds; each city
    labelled with its regions and fleet."""
    from bench.compare import gap_closed_at

    results = Results(exp_dir)
    cfg = (results.experiment().get("report") or {}).get("gap_closed")
    column = next((c for c in runs.columns if c == "scenario" or c.endswith(".scenario")),
                  None)
    if not cfg or column is None or runs[column].nunique() < 2:
        return None
    names, values, lows, highs = [], [], [], []
    for city in sorted(runs[column].dropna().unique()):
        rows = runs[(runs[column] == city) | runs[column].isna()]
        value, low, high, n = gap_closed_at(rows, cfg)
        if not n:
            continue
        sc = results.task(rows["run_id"].iloc[0]).scenario
        names.append(f"{city}\n{sc.n} regions, {sc.fleet} vehicles, n = {n}")
        values.append(value)
        lows.append(value - low if np.isfinite(low) else 0.0)
        highs.append(high - value if np.isfinite(high) else 0.0)
    if not names:
        return None
    fig, ax = plt.subplots(figsize=(max(6.0, 1.1 * len(names)), 4.2))
    x = np.arange(len(names))
    ax.bar(x, values, yerr=[lows, highs], capsize=4, color="C0", alpha=0.8)
    ax.axhline(0.0, color="k", linewidth=0.8)
    ax.set_xticks(x, names, fontsize=7, rotation=30, ha="right")
    ax.set_ylabel(f"gap closed on {cfg.get('metric', 'reward')}")
    ax.set_title(f"gap closed by {cfg['learned']} over {cfg['original']} (oracle "
                 f"{cfg['oracle']}), 95% bootstrap interval", fontsize=8)
    fig.tight_layout()
    path = out_dir / "av_gap_closed_by_city.png"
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
    if (p := gap_closed_by_city(runs, exp_dir, out_dir)) is not None:
        out.append(("gap closed by city", p))
    return out
