"""The tasks' own report figures in two steps: report_data reads the points drawn from the
store, report_figures draws them from those frames alone (as read back from CSV)."""

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from bench import cli
from bench.reporting import stats
from bench.storage.results import Results
from tasks.av import AV
from tasks.av.figures import gap_closed_data, weights_frame
from tasks.robot import Robot
from tasks.scim import SCIM

SETTINGS = {"eval_episodes": 1, "demo_episodes": 1}
EXPERIMENTS = {
    "av": {
        "name": "fd-av", "profile": "smoke",
        "tasks": {"av": {"steps": 4, "grid_rows": 2, "grid_cols": 3, "fleet": 60,
                         "trips_per_step": 20.0, "mpc_horizon": 3}},
        "methods": {"mpc-oracle": {}, "bilevel-learned": {"n_demos": 4, "restarts": 0},
                    "inverse-mpc": {"n_demos": 4}},
        "grid": {"seed": [0, 1]},
        "settings": SETTINGS,
        "report": {"gap_closed": {"oracle": "mpc-oracle", "original": "inverse-mpc",
                                  "learned": "bilevel-learned", "metric": "reward"}},
    },
    "scim": {
        "name": "fd-scim", "profile": "smoke",
        "tasks": {"scim": {"steps": 5, "mpc_horizon": 3}},
        "methods": {"mpc-oracle": {}, "s-type": {}},
        "grid": {"seed": [0]},
        "settings": SETTINGS,
    },
    "robot": {
        "name": "fd-robot", "profile": "smoke",
        "tasks": {"robot": {"max_steps": 20, "mpc_horizon": 5}},
        "methods": {"mpc-oracle": {}, "random-search": {}},
        "grid": {"seed": [0]},
        "settings": SETTINGS,
    },
}


@pytest.fixture(scope="module")
def stores(tmp_path_factory) -> dict[str, Path]:
    """One tiny finished experiment per task (a few seconds in all): task -> exp_dir."""
    root = tmp_path_factory.mktemp("figure-data")
    out = {}
    for task, data in EXPERIMENTS.items():
        path = root / f"{task}.yaml"
        path.write_text(yaml.safe_dump(data, sort_keys=False))
        code = cli.main(["run", str(path), "--results", str(root / "results"),
                         "--executor", "serial", "--quiet"])
        assert code == 0
        out[task] = root / "results" / f"{data['name']}-smoke"
    return out


def finished(exp_dir: Path) -> pd.DataFrame:
    runs = Results(exp_dir).runs()
    assert (runs["status"] == "done").all()
    return runs


def first_run(runs: pd.DataFrame, method: str, seed: int = 0) -> str:
    return runs[(runs["method"] == method) & (runs["seed"] == seed)]["run_id"].iloc[0]


def round_trip(task: str, data: dict[str, pd.DataFrame], folder: Path) -> dict[str, pd.DataFrame]:
    """The frames as the report keeps them (figures/<task>-<name>.csv) and reads them back."""
    folder.mkdir(parents=True, exist_ok=True)
    back = {}
    for name, frame in data.items():
        path = folder / f"{task}-{name}.csv"
        frame.to_csv(path, index=False)
        back[name] = pd.read_csv(path)
        pd.testing.assert_frame_equal(back[name], frame, check_dtype=False)
    return back


def drawn(figures: list[tuple[str, Path]]) -> list[str]:
    for _, path in figures:
        assert Path(path).is_file() and Path(path).stat().st_size > 1000, path
    return [Path(path).name for _, path in figures]


def test_av_frames_hold_the_recorded_idle_vehicles_weights_and_terminal_costs(stores):
    exp_dir = stores["av"]
    runs = finished(exp_dir)
    results = Results(exp_dir)
    data = AV.report_data(runs, exp_dir)
    # one city only: no gap-closed-by-city frame (an empty one is left out)
    assert list(data) == ["vehicles", "learned_weights", "regions", "terminal_costs"]

    vehicles = data["vehicles"]
    assert list(vehicles.columns) == ["seed", "method", "step", "region", "idle"]
    assert set(vehicles["seed"]) == {0}
    assert list(dict.fromkeys(vehicles["method"])) == ["mpc-oracle", "bilevel-learned",
                                                       "inverse-mpc"]
    oracle = results.episode(first_run(runs, "mpc-oracle"))["idle"]
    regions = list(dict.fromkeys(vehicles["region"]))
    assert regions == list(np.argsort(oracle.std(axis=0))[::-1][:4])
    assert len(vehicles) == 3 * oracle.shape[0] * 4
    for method in ("mpc-oracle", "inverse-mpc"):
        idle = results.episode(first_run(runs, method))["idle"]
        for region in regions:
            at = vehicles[(vehicles["method"] == method) & (vehicles["region"] == region)]
            assert list(at["step"]) == list(range(idle.shape[0]))
            np.testing.assert_array_equal(at["idle"].to_numpy(), idle[:, region])

    task = results.task(first_run(runs, "bilevel-learned"))
    theta = np.asarray(results.outputs(first_run(runs, "bilevel-learned"))["theta"])
    pd.testing.assert_frame_equal(data["learned_weights"], weights_frame(theta, task.n))
    assert list(data["learned_weights"].columns) == ["term", "i", "j", "theta", "terms", "scale"]
    assert data["learned_weights"]["scale"].iloc[0] == np.abs(theta[:, : task.n**2]).max()
    regions_frame = data["regions"]
    assert list(regions_frame.columns) == ["region", "x", "y"]
    np.testing.assert_array_equal(regions_frame[["x", "y"]].to_numpy(), task.scenario.coords)

    costs = data["terminal_costs"]
    assert list(costs.columns) == ["method", "region", "x", "y", "Q_ii", "q_i"]
    assert set(costs["method"]) == {"inverse-mpc"} and len(costs) == task.n
    declared = results.outputs(first_run(runs, "inverse-mpc"))
    np.testing.assert_array_equal(costs["Q_ii"].to_numpy(), np.diag(declared["terminal_Q"]))
    np.testing.assert_array_equal(costs["q_i"].to_numpy(), np.ravel(declared["terminal_q"]))


def test_av_figures_are_drawn_from_the_frames_read_back_without_the_store(
        stores, tmp_path, monkeypatch):
    exp_dir = stores["av"]
    runs = finished(exp_dir)
    # two seeds as two cities: the grid's scenario axis and the experiment's gap roles
    runs["av.scenario"] = np.where(runs["seed"] == 0, "city-a", "city-b")
    data = AV.report_data(runs, exp_dir)
    gaps = data["gap_closed_by_city"]
    assert list(gaps["city"]) == ["city-a", "city-b"]
    assert list(gaps[["regions", "fleet", "n"]].itertuples(index=False, name=None)) == [
        (6, 60, 1), (6, 60, 1)]
    reward = {(m, s): r for m, s, r in runs[["method", "seed", "reward"]].itertuples(
        index=False, name=None)}
    for seed, value in zip((0, 1), gaps["value"], strict=True):
        expected = stats.gap_closed(reward["bilevel-learned", seed], reward["inverse-mpc", seed],
                                    reward["mpc-oracle", seed])
        np.testing.assert_allclose(value, expected)
    assert set(gaps["learned"]) == {"bilevel-learned"} and set(gaps["metric"]) == {"reward"}

    back = round_trip("av", data, tmp_path / "figures")
    forbid_store(monkeypatch)
    out = tmp_path / "out"
    out.mkdir()
    figures = AV.report_figures(back, out)
    assert [t for t, _ in figures] == [
        "idle vehicles per region over time", "learned ReLU weights on the city graph",
        "fitted terminal costs on the city graph", "gap closed by city"]
    assert drawn(figures) == ["av_vehicles_per_region.png", "av_learned_weights.png",
                              "av_terminal_costs.png", "av_gap_closed_by_city.png"]
    # a figure whose frame is missing is left out, the others still drawn
    partial = {k: v for k, v in back.items() if k not in ("learned_weights", "terminal_costs")}
    assert [t for t, _ in AV.report_figures(partial, out)] == [
        "idle vehicles per region over time", "gap closed by city"]


def test_gap_closed_needs_two_cities_and_the_roles(stores):
    runs = finished(stores["av"])
    assert gap_closed_data(runs, stores["av"]) is None  # one city
    runs["av.scenario"] = "only"
    assert gap_closed_data(runs, stores["av"]) is None


def test_gap_closed_by_city_is_computed_again_on_the_whole_of_a_grid_run_city_by_city(
        stores, monkeypatch):
    """A grid run one city a part: no part has the frame (one city each), and the merge
    computes it on the whole's runs from the pivot's described regions and fleet alone."""
    exp_dir = stores["av"]
    runs = finished(exp_dir)
    runs["av.scenario"] = np.where(runs["seed"] == 0, "city-a", "city-b")
    expected = AV.report_data(runs, exp_dir)["gap_closed_by_city"]
    experiment = Results(exp_dir).experiment()
    forbid_store(monkeypatch)
    described = {"city-a": {"regions": "6", "fleet": "60"},
                 "city-b": {"regions": "6", "fleet": "60"}}
    merged = AV.merged_report_data(runs, experiment, described)
    assert list(merged) == ["gap_closed_by_city"]
    pd.testing.assert_frame_equal(merged["gap_closed_by_city"], expected)
    # a city the described columns do not give: a clear error naming it
    with pytest.raises(ValueError, match="city 'city-b' has no regions and fleet"):
        AV.merged_report_data(runs, experiment, {"city-a": described["city-a"]})
    # no gap roles, or one city: no frame
    assert AV.merged_report_data(runs, {**experiment, "report": {}}, described) == {}
    runs["av.scenario"] = "only"
    assert AV.merged_report_data(runs, experiment, described) == {}


def test_scim_inventory_frame_holds_the_recorded_stock_of_four_stores(stores, tmp_path,
                                                                      monkeypatch):
    exp_dir = stores["scim"]
    runs = finished(exp_dir)
    results = Results(exp_dir)
    data = SCIM.report_data(runs, exp_dir)
    assert list(data) == ["inventory"]
    inv = data["inventory"]
    assert list(inv.columns) == ["seed", "method", "step", "store", "stock"]
    assert list(dict.fromkeys(inv["method"])) == ["mpc-oracle", "s-type"]
    W = results.task(first_run(runs, "mpc-oracle")).W
    stock = {m: results.episode(first_run(runs, m))["stock"] for m in ("mpc-oracle", "s-type")}
    shown = list(dict.fromkeys(inv["store"]))
    ref = stock["mpc-oracle"][:, W:]
    assert shown == list(W + np.sort(np.argsort(ref.std(axis=0))[::-1][:4]))
    assert len(shown) == 4 and min(shown) >= W
    assert len(inv) == 2 * stock["mpc-oracle"].shape[0] * 4
    for method, values in stock.items():
        for store in shown:
            at = inv[(inv["method"] == method) & (inv["store"] == store)]
            assert list(at["step"]) == list(range(values.shape[0]))
            np.testing.assert_array_equal(at["stock"].to_numpy(), values[:, store])

    back = round_trip("scim", data, tmp_path / "figures")
    forbid_store(monkeypatch)
    figures = SCIM.report_figures(back, tmp_path)
    assert [t for t, _ in figures] == ["inventory of chosen stores over time"]
    assert drawn(figures) == ["scim_inventory.png"]


def test_robot_frames_hold_the_recorded_paths_and_the_layout(stores, tmp_path, monkeypatch):
    exp_dir = stores["robot"]
    runs = finished(exp_dir)
    results = Results(exp_dir)
    data = Robot.report_data(runs, exp_dir)
    assert list(data) == ["trajectories", "obstacles", "endpoints"]
    paths = data["trajectories"]
    assert list(paths.columns) == ["seed", "method", "step", "x", "y"]
    assert list(dict.fromkeys(paths["method"])) == ["mpc-oracle", "random-search"]
    for method in ("mpc-oracle", "random-search"):
        states = results.episode(first_run(runs, method))["states"]
        at = paths[paths["method"] == method]
        assert list(at["step"]) == list(range(len(states)))
        np.testing.assert_array_equal(at[["x", "y"]].to_numpy(), states[:, :2])
    robot = results.task(first_run(runs, "mpc-oracle"))
    layout = robot.layout_for(0)
    obstacles = data["obstacles"]
    assert list(obstacles.columns) == ["cx", "cy", "r", "margin"]
    np.testing.assert_array_equal(obstacles[["cx", "cy"]].to_numpy(), layout.centres)
    np.testing.assert_array_equal(obstacles["r"].to_numpy(), layout.radii)
    assert set(obstacles["margin"]) == {robot.params["margin"]}
    assert data["endpoints"].to_dict("records") == [
        {"start_x": layout.start[0], "start_y": layout.start[1], "goal_x": layout.goal[0],
         "goal_y": layout.goal[1]}]

    back = round_trip("robot", data, tmp_path / "figures")
    forbid_store(monkeypatch)
    figures = Robot.report_figures(back, tmp_path)
    assert [t for t, _ in figures] == ["robot trajectories"]
    assert drawn(figures) == ["robot_trajectories.png"]


def test_a_task_whose_runs_recorded_nothing_it_draws_has_no_frames(stores):
    runs = finished(stores["av"])
    assert SCIM.report_data(runs, stores["av"]) == {}  # no stock recorded
    assert Robot.report_data(runs, stores["av"]) == {}  # no states recorded


@pytest.mark.parametrize("task", [AV, SCIM, Robot])
def test_no_data_draws_nothing_and_reads_no_store(task, tmp_path, monkeypatch):
    forbid_store(monkeypatch)
    assert task.report_figures({}, tmp_path) == []
    assert list(tmp_path.iterdir()) == []


def test_learned_weights_keep_the_strongest_edges_of_the_flows_and_the_whole_scale():
    n = 4
    theta = np.zeros((2, 2 * n * n))
    w = np.arange(1.0, n * n + 1).reshape(n, n) * np.where(np.eye(n) == 1, 1.0, -1.0)
    theta[0, : n * n] = w.ravel()  # the diagonal (self-loops) the strongest there
    theta[1, 1] = 0.5  # one edge: (0, 1)
    theta[1, n * n + 3] = 99.0  # beyond the flows f: neither drawn nor in the scale
    frame = weights_frame(theta, n)
    assert list(frame.columns) == ["term", "i", "j", "theta", "terms", "scale"]
    assert set(frame["terms"]) == {2} and set(frame["scale"]) == {16.0}
    first = frame[frame["term"] == 0]
    # the 3n = 12 largest |w| are 5..16; less the diagonal's 6, 11 and 16
    assert sorted(abs(first["theta"])) == sorted(set(range(5, 17)) - {6, 11, 16})
    assert list(abs(first["theta"])) == sorted(abs(first["theta"]), reverse=True)
    assert all(first["i"] != first["j"])
    for e in first.itertuples(index=False):
        assert e.theta == w[e.i, e.j]
    assert frame[frame["term"] == 1][["i", "j", "theta"]].values.tolist() == [[0, 1, 0.5]]
    assert weights_frame(np.zeros((1, n * n)), n).empty
    assert set(weights_frame(np.zeros((1, n * n)), n).columns) >= {"terms", "scale"}


def forbid_store(monkeypatch):
    """Any reading of a results store from here on fails the test."""

    def refuse(self, exp_dir):
        raise AssertionError(f"the store {exp_dir} was read while drawing")

    monkeypatch.setattr(Results, "__init__", refuse)
