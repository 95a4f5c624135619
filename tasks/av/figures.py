"""AV report figures: vehicles per region over time, the learned ReLU weights and fitted
terminal costs on the city, and the gap closed by city. :func:`report_data` reads what they
draw from the store; :func:`report_figures` draws them from those frames alone."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from bench.storage.results import Results  # noqa: E402
from tasks.figures import first_in, first_seed_series, lines_per_method, series_frame  # noqa: E402

SHAPES_RESULTS = False
"""Report figures only: out of every stage key (:func:`bench.core.registry.shapes_results`)."""

TITLES = {
    "vehicles": "idle vehicles per region over time",
    "learned_weights": "learned ReLU weights on the city graph",
    "terminal_costs": "fitted terminal costs on the city graph",
    "gap_closed_by_city": "gap closed by city",
}
"""The report's title of each figure, by the frame it is drawn from (in the report's order)."""


# -- the data, read from the store ---------------------------------------------------------
def vehicles_data(runs: pd.DataFrame, exp_dir: Path) -> pd.DataFrame | None:
    """(seed, method, step, region, idle): idle vehicles at the four regions whose idle
    count varies most under the experiment's first method, over the first evaluation
    episode of the first seed; regions in the order of their panels (most varying first)."""
    seed, episodes = first_seed_series(runs, exp_dir, "idle")
    if not episodes:
        return None
    ref = next(iter(episodes.values()))  # the first method of the experiment
    regions = np.argsort(ref.std(axis=0))[::-1][:4]
    return series_frame(seed, episodes, regions, "region", "idle")


def coords_frame(coords: np.ndarray) -> pd.DataFrame:
    """(region, x, y): where the regions of a city are drawn."""
    coords = np.asarray(coords, float)
    return pd.DataFrame({"region": np.arange(len(coords)), "x": coords[:, 0],
                         "y": coords[:, 1]})


def weights_frame(theta: np.ndarray, n: int) -> pd.DataFrame:
    """(term, i, j, theta, terms, scale): the edges drawn of each ReLU term's weights on the
    rebalancing flows f_ij (the first n^2 columns of ``theta``): its 3n largest |w|, less
    the self-loops and zeros, strongest first; ``terms`` is the number of terms (panels) and
    ``scale`` the colour scale, max |theta| over all of them (1 where all are 0)."""
    theta = np.atleast_2d(np.asarray(theta, float))[:, : n * n]
    scale = float(np.abs(theta).max()) or 1.0
    rows = []
    for k in range(theta.shape[0]):
        w = theta[k].reshape(n, n)
        for flat in np.argsort(np.abs(w), axis=None)[::-1][: 3 * n]:
            i, j = divmod(int(flat), n)
            if i != j and w[i, j] != 0:
                rows.append((k, i, j, float(w[i, j])))
    frame = pd.DataFrame(rows, columns=["term", "i", "j", "theta"])
    return frame.assign(terms=theta.shape[0], scale=scale)


def learned_weights_data(runs: pd.DataFrame, exp_dir: Path
                         ) -> tuple[pd.DataFrame, pd.DataFrame] | None:
    """(:func:`weights_frame`, :func:`coords_frame`) of the first run (by seed) whose method
    declares learned ReLU terms among its outputs (``theta``), whichever method it is."""
    results = Results(exp_dir)
    for run_id in runs.sort_values("seed", kind="stable")["run_id"]:
        theta = results.outputs(run_id).get("theta")
        if theta is not None:
            break
    else:
        return None
    task = results.task(run_id)
    return weights_frame(theta, task.n), coords_frame(task.scenario.coords)


def terminal_costs_data(runs: pd.DataFrame, exp_dir: Path) -> pd.DataFrame | None:
    """(method, region, x, y, Q_ii, q_i): the fitted quadratic terminal cost
    V(x) = x'Qx + q'x at each region of the city, for the first seed of each method that
    declares ``terminal_Q`` among its outputs (methods in the experiment's order)."""
    results = Results(exp_dir)
    parts, seen = [], set()
    for _, row in runs.sort_values("seed", kind="stable").iterrows():
        if row["method"] in seen:
            continue
        declared = results.outputs(row["run_id"])
        if declared.get("terminal_Q") is None:
            continue
        seen.add(row["method"])
        coords = coords_frame(results.task(row["run_id"]).scenario.coords)
        parts.append(coords.assign(
            Q_ii=np.diag(np.asarray(declared["terminal_Q"], float)),
            q_i=np.asarray(declared["terminal_q"], float).ravel())
            .assign(method=row["method"]))
    if not parts:
        return None
    frame = pd.concat(parts, ignore_index=True)
    return frame[["method", "region", "x", "y", "Q_ii", "q_i"]]


def scenario_column(runs: pd.DataFrame) -> str | None:
    """The runs' city axis (``scenario`` or ``<task>.scenario``), None without one."""
    return next((c for c in runs.columns if c == "scenario" or c.endswith(".scenario")), None)


def gap_closed_frame(runs: pd.DataFrame, cfg: dict, city_of: Callable[[str], tuple[int, int]]
                     ) -> pd.DataFrame | None:
    """(city, regions, fleet, n, value, low, high, metric, learned, original, oracle): the
    gap closed by ``cfg``'s roles on each city of ``runs`` (the grid's ``scenario`` axis,
    two cities or more) with its 95% bootstrap interval [low, high] over the n seeds the
    roles share; ``city_of(run_id)`` gives the (regions, fleet) of a run's city."""
    from bench.reporting.compare import gap_closed_at

    column = scenario_column(runs)
    if not cfg or column is None or runs[column].nunique() < 2:
        return None
    rows = []
    for city in sorted(runs[column].dropna().unique()):
        at = runs[(runs[column] == city) | runs[column].isna()]
        value, low, high, n = gap_closed_at(at, cfg)
        if n:
            regions, fleet = city_of(at["run_id"].iloc[0])
            rows.append((str(city), int(regions), int(fleet), int(n), value, low, high))
    if not rows:
        return None
    frame = pd.DataFrame(rows, columns=["city", "regions", "fleet", "n", "value", "low", "high"])
    return frame.assign(metric=cfg.get("metric", "reward"), learned=cfg["learned"],
                        original=cfg["original"], oracle=cfg["oracle"])


def gap_closed_data(runs: pd.DataFrame, exp_dir: Path) -> pd.DataFrame | None:
    """:func:`gap_closed_frame` with the experiment's ``report: gap_closed`` roles and each
    city's regions and fleet from its runs' task."""
    results = Results(exp_dir)
    cfg = (results.experiment().get("report") or {}).get("gap_closed")

    def city_of(run_id: str) -> tuple[int, int]:
        sc = results.task(run_id).scenario
        return sc.n, sc.fleet

    return gap_closed_frame(runs, cfg, city_of)


def report_data(runs: pd.DataFrame, exp_dir: Path) -> dict[str, pd.DataFrame]:
    """The frames of the AV figures that the runs allow: ``vehicles``, ``learned_weights``
    with ``regions`` (its city), ``terminal_costs``, ``gap_closed_by_city``."""
    exp_dir = Path(exp_dir)
    data = {"vehicles": vehicles_data(runs, exp_dir)}
    if (weights := learned_weights_data(runs, exp_dir)) is not None:
        data["learned_weights"], data["regions"] = weights
    data["terminal_costs"] = terminal_costs_data(runs, exp_dir)
    data["gap_closed_by_city"] = gap_closed_data(runs, exp_dir)
    return {name: frame for name, frame in data.items() if frame is not None and len(frame)}


def merged_report_data(runs: pd.DataFrame, experiment: dict,
                       described: dict[object, dict[str, str]]) -> dict[str, pd.DataFrame]:
    """``gap_closed_by_city`` on the whole's runs, for a grid run in parts (one city a part
    has no such frame): each city's regions and fleet from the pivot's described columns
    (``report: pivot: describe: {regions: ..., fleet: ...}``)."""
    cfg = (experiment.get("report") or {}).get("gap_closed")
    column = scenario_column(runs)
    if not cfg or column is None:
        return {}
    by_run = runs.set_index("run_id")[column]

    def city_of(run_id: str) -> tuple[int, int]:
        texts = described.get(by_run[run_id]) or {}
        try:
            return (int(str(texts["regions"]).replace(",", "")),
                    int(str(texts["fleet"]).replace(",", "")))
        except (KeyError, ValueError) as err:
            raise ValueError(f"merged report data: city {by_run[run_id]!r} has no regions "
                             f"and fleet among the pivot's described columns ({texts})") from err

    frame = gap_closed_frame(runs, cfg, city_of)
    return {} if frame is None else {"gap_closed_by_city": frame}


# -- the figures, drawn from the frames ----------------------------------------------------
def vehicles_over_time(vehicles: pd.DataFrame, out_dir: Path) -> Path:
    """Idle vehicles at each region of :func:`vehicles_data`, one line per method."""
    seed = int(vehicles["seed"].iloc[0])
    return lines_per_method(vehicles, "region", "idle", "region", "idle vehicles",
                            f"Idle vehicles per region over an evaluation episode (seed {seed})",
                            out_dir / "av_vehicles_per_region.png")


def learned_weights(weights: pd.DataFrame, regions: pd.DataFrame, out_dir: Path) -> Path:
    """The learned ReLU weights of the rebalancing flows drawn on the city graph: edge
    (i, j) coloured by theta_k on f_ij (:func:`weights_frame`)."""
    coords = regions.sort_values("region")[["x", "y"]].to_numpy(float)
    K = int(weights["terms"].iloc[0])
    scale = float(weights["scale"].iloc[0])
    fig, axes = plt.subplots(1, K, figsize=(5.0 * K + 1.0, 4.2), squeeze=False)
    axes = axes[0]
    cmap = plt.get_cmap("coolwarm")
    for k, ax in enumerate(axes):
        for edge in weights[weights["term"] == k].itertuples(index=False):
            i, j, w = int(edge.i), int(edge.j), float(edge.theta)
            ax.annotate("", xy=coords[j], xytext=coords[i],
                        arrowprops={"arrowstyle": "->", "color": cmap(0.5 + 0.5 * w / scale),
                                    "lw": 0.5 + 2.5 * abs(w) / scale, "alpha": 0.8,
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


def terminal_costs(costs: pd.DataFrame, out_dir: Path) -> Path:
    """The fitted terminal costs on the city graph: region i coloured by Q_ii (the price of
    idle vehicles piling up there) and labelled with q_i, one panel per method."""
    methods = first_in(costs, "method")
    fig, axes = plt.subplots(1, len(methods), figsize=(4.6 * len(methods) + 1.0, 4.2),
                             squeeze=False)
    for ax, method in zip(axes[0], methods, strict=True):
        at = costs[costs["method"] == method].sort_values("region")
        x, y = at["x"].to_numpy(float), at["y"].to_numpy(float)
        points = ax.scatter(x, y, s=260, c=at["Q_ii"].to_numpy(float), cmap="viridis",
                            edgecolors="k", zorder=3)
        for i, (xi, yi, qi) in enumerate(zip(x, y, at["q_i"].to_numpy(float), strict=True)):
            ax.text(xi, yi - 0.32, f"{qi:.2g}", ha="center", va="top", fontsize=7)
            ax.text(xi, yi, str(i), ha="center", va="center", fontsize=7, color="w", zorder=4)
        fig.colorbar(points, ax=ax, shrink=0.7, label="Q_ii")
        ax.set_title(f"{method}: diag(Q), q below", fontsize=10)
        ax.set_aspect("equal")
        ax.axis("off")
    fig.suptitle("Fitted terminal costs on the idle distribution after dispatch", fontsize=10)
    path = out_dir / "av_terminal_costs.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def gap_closed_by_city(gaps: pd.DataFrame, out_dir: Path) -> Path:
    """The gap closed on each city with its 95% bootstrap interval, each city labelled with
    its regions and fleet (:func:`gap_closed_frame`)."""
    names = [f"{g.city}\n{int(g.regions)} regions, {int(g.fleet)} vehicles, n = {int(g.n)}"
             for g in gaps.itertuples(index=False)]
    values = gaps["value"].to_numpy(float)
    low, high = gaps["low"].to_numpy(float), gaps["high"].to_numpy(float)
    lows = np.where(np.isfinite(low), values - low, 0.0)
    highs = np.where(np.isfinite(high), high - values, 0.0)
    first = gaps.iloc[0]
    fig, ax = plt.subplots(figsize=(max(6.0, 1.1 * len(names)), 4.2))
    x = np.arange(len(names))
    ax.bar(x, values, yerr=[lows, highs], capsize=4, color="C0", alpha=0.8)
    ax.axhline(0.0, color="k", linewidth=0.8)
    ax.set_xticks(x, names, fontsize=7, rotation=30, ha="right")
    ax.set_ylabel(f"gap closed on {first['metric']}")
    ax.set_title(f"gap closed by {first['learned']} over {first['original']} (oracle "
                 f"{first['oracle']}), 95% bootstrap interval", fontsize=8)
    fig.tight_layout()
    path = out_dir / "av_gap_closed_by_city.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def report_figures(data: dict[str, pd.DataFrame], out_dir: Path) -> list[tuple[str, Path]]:
    """The AV figures whose frames ``data`` holds (:func:`report_data`'s, as read back from
    their CSV files), drawn into ``out_dir``: [(title, path)]."""
    out_dir = Path(out_dir)
    out = []
    if "vehicles" in data:
        out.append((TITLES["vehicles"], vehicles_over_time(data["vehicles"], out_dir)))
    if "learned_weights" in data and "regions" in data:
        out.append((TITLES["learned_weights"],
                    learned_weights(data["learned_weights"], data["regions"], out_dir)))
    if "terminal_costs" in data:
        out.append((TITLES["terminal_costs"], terminal_costs(data["terminal_costs"], out_dir)))
    if "gap_closed_by_city" in data:
        out.append((TITLES["gap_closed_by_city"],
                    gap_closed_by_city(data["gap_closed_by_city"], out_dir)))
    return out
