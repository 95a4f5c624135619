"""Robot report figure: trajectories of the expert and the bi-level methods on the layout.
:func:`report_data` reads what it draws from the store; :func:`report_figures` draws it
from those frames alone."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402

from bench.storage.results import Results  # noqa: E402
from tasks.figures import first_in, methods_in  # noqa: E402

SHAPES_RESULTS = False
"""Report figures only: out of every stage key (:func:`bench.core.registry.shapes_results`)."""

TITLE = "robot trajectories"
"""The report's title of the trajectories figure."""


def report_data(runs: pd.DataFrame, exp_dir: Path) -> dict[str, pd.DataFrame]:
    """The frames of the robot figure: ``trajectories`` (seed, method, step, x, y), the
    first evaluation episode of the first seed per method; and the layout of the first
    method's run, ``obstacles`` (cx, cy, r, margin: the safety margin) and ``endpoints``
    (start_x, start_y, goal_x, goal_y). Empty where no run recorded its states."""
    results = Results(exp_dir)
    seed = int(runs["seed"].min())
    paths, layout = [], None
    for method in methods_in(runs):
        rows = runs[(runs["method"] == method) & (runs["seed"] == seed)]
        if rows.empty:
            continue
        episode = results.episode(rows["run_id"].iloc[0])
        if episode is None or "states" not in episode:
            continue
        states = episode["states"]
        paths.append(pd.DataFrame({"seed": seed, "method": method,
                                   "step": range(len(states)), "x": states[:, 0],
                                   "y": states[:, 1]}))
        if layout is None:
            robot = results.task(rows["run_id"].iloc[0])
            layout, margin = robot.layout_for(0), float(robot.params["margin"])
    if not paths:
        return {}
    obstacles = pd.DataFrame({"cx": layout.centres[:, 0], "cy": layout.centres[:, 1],
                              "r": layout.radii, "margin": margin})
    endpoints = pd.DataFrame([{"start_x": layout.start[0], "start_y": layout.start[1],
                               "goal_x": layout.goal[0], "goal_y": layout.goal[1]}])
    data = {"trajectories": pd.concat(paths, ignore_index=True), "obstacles": obstacles,
            "endpoints": endpoints}
    return {name: frame for name, frame in data.items() if len(frame)}


def trajectories(data: dict[str, pd.DataFrame], out_dir: Path) -> Path:
    """One line per method (``trajectories``), over the obstacles (solid) and their safety
    margins (dashed), the start (square) and the goal (star), where ``data`` has them."""
    paths = data["trajectories"]
    seed = int(paths["seed"].iloc[0])
    fig, ax = plt.subplots(figsize=(6.5, 3.6))
    for ob in data.get("obstacles", pd.DataFrame()).itertuples(index=False):
        ax.add_patch(plt.Circle((ob.cx, ob.cy), ob.r, color="0.6"))
        ax.add_patch(plt.Circle((ob.cx, ob.cy), ob.r + ob.margin, fill=False, ls="--",
                                color="0.4"))
    for end in data.get("endpoints", pd.DataFrame()).itertuples(index=False):
        ax.plot(end.start_x, end.start_y, "ks")
        ax.plot(end.goal_x, end.goal_y, "k*", markersize=12)
    for method in first_in(paths, "method"):
        path = paths[paths["method"] == method].sort_values("step", kind="stable")
        ax.plot(path["x"].to_numpy(float), path["y"].to_numpy(float), label=method, lw=1.8)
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


def report_figures(data: dict[str, pd.DataFrame], out_dir: Path) -> list[tuple[str, Path]]:
    """The robot figure where ``data`` (:func:`report_data`'s frames, as read back from their
    CSV files) holds its trajectories, drawn into ``out_dir``: [(title, path)]."""
    if "trajectories" not in data:
        return []
    return [(TITLE, trajectories(data, Path(out_dir)))]
