"""Robot report figure: trajectories of the expert and the bi-level methods on the layout."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from bench.results import Results  # noqa: E402
from tasks.figures import methods_in  # noqa: E402

SHAPES_RESULTS = False
"""Report figures only: out of every stage key (:func:`bench.registry.shapes_results`)."""


def trajectories(runs, exp_dir: Path, out_dir: Path) -> Path | None:
    """One evaluation episode of the first seed per method, over the obstacles (solid) and
    their safety margins (dashed)."""
    results = Results(exp_dir)
    seed = runs["seed"].min()
    fig, ax = plt.subplots(figsize=(6.5, 3.6))
    drawn = False
    layout_drawn = False
    for method in methods_in(runs):
        rows = runs[(runs["method"] == method) & (runs["seed"] == seed)]
        if rows.empty:
            continue
        episode = results.episode(rows["run_id"].iloc[0])
        if episode is None or "states" not in episode:
            continue
        states = episode["states"]
        if not layout_drawn:
            robot = results.task(rows["run_id"].iloc[0])
            layout = robot.layout_for(0)
            margin = robot.params["margin"]
            for c, r in zip(layout.centres, layout.radii, strict=True):
                ax.add_patch(plt.Circle(c, r, color="0.6"))
                ax.add_patch(plt.Circle(c, r + margin, fill=False, ls="--", color="0.4"))
            ax.plot(*layout.start[:2], "ks")
            ax.plot(*layout.goal, "k*", markersize=12)
            layout_drawn = True
        ax.plot(states[:, 0], states[:, 1], label=method, lw=1.8)
        drawn = True
    if not drawn:
        plt.close(fig)
        return None
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(fontsize="small", loc="upper left")
    ax.set_title(f"Trajectories on the layout (seed {seed}, first evaluation episode)",
                 fontsize=10)
    fig.tight_layout()
    out = out_dir / "robot_trajectories.png"
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out


def report_figures(runs, exp_dir, out_dir) -> list[tuple[str, Path]]:
    """The robot figures that the report includes."""
    path = trajectories(runs, Path(exp_dir), Path(out_dir))
    return [("robot trajectories", path)] if path is not None else []
