"""AV rebalancing: scenarios, env invariants and refusals, the expert, the FOP structure."""

import os
from pathlib import Path

import numpy as np
import pytest

from bench import rollout
from bench.engine.check import check_task
from methods.structured import FOP
from tasks.av import AV
from tasks.av.scenario import load_json

DATA = Path(os.environ.get("AMOD_DATA",
                           Path(__file__).resolve().parents[3] / "shared" / "data" / "amod"))
BROOKLYN = DATA / "scenario_nyc_brooklyn.json"
needs_data = pytest.mark.skipif(not BROOKLYN.exists(),
                                reason=f"the public AMoD scenarios are not at {DATA}")
SMALL = {"grid_rows": 2, "grid_cols": 3, "fleet": 60, "trips_per_step": 20.0, "steps": 8,
         "mpc_horizon": 5}


class Greedy:
    """Serve every request it can, never rebalance ('doing nothing')."""

    def __init__(self, task):
        self.task = task

    def act(self, obs):
        u = np.concatenate([np.zeros(self.task.E), np.asarray(obs["demand"]).ravel()])
        return self.task.project(obs, u)


class UniformFOP:
    """The one-step FOP with a uniform desired distribution (the myopic lower level)."""

    def __init__(self, task):
        self.task, self.fop = task, FOP()

    def act(self, obs):
        rho = np.full(self.task.n, 1.0 / self.task.n)
        res = self.fop.solve(self.task.fop(obs),
                             self.task.subgoal_from_action(obs, rho))
        return self.task.project(obs, res.u)


def test_task_contract_and_env_checker():
    check_task(AV)
    check_task(AV, SMALL)


@needs_data
def test_brooklyn_scenario_loads():
    sc = load_json(BROOKLYN, start_hour=19, step_minutes=4, demand_ratio=9, steps=20,
                   lookahead=5)
    assert sc.n == 14 and sc.fleet == 1500 and sc.rate.shape == (26, 14, 14)
    assert sc.rate[:20].sum() > 0 and (sc.trip_time >= 1).all() and (sc.reb_time >= 1).all()
    assert sc.price[sc.rate > 0].min() > 0
    assert sc.adjacency and all(a < b for a, b in sc.adjacency)


def test_bad_scenario_file_is_refused_with_its_field(tmp_path):
    with pytest.raises(ValueError, match="is no file and no city"):
        AV(scenario=str(tmp_path / "nope.json"))
    bad = tmp_path / "bad.json"
    bad.write_text('{"nlat": 1}')
    with pytest.raises(ValueError, match="lacks the field 'nlon'"):
        load_json(bad, 19, 4, 1, 5)


@needs_data
def test_a_named_city_takes_its_calibration_and_its_checked_file(monkeypatch):
    monkeypatch.setenv("AMOD_DATA", str(DATA))
    task = AV(scenario="shenzhen_downtown_west", steps=4, mpc_horizon=3)
    assert (task.params["demand_ratio"], task.params["start_hour"],
            task.params["step_minutes"], task.params["cost_per_minute"]) == (2.5, 8, 3.0, 0.5)
    assert task.scenario.n == 17 and task.scenario.name == "scenario_shenzhen_downtown_west"
    # a parameter the experiment sets wins over the calibration
    assert AV(scenario="porto", steps=4, mpc_horizon=3, demand_ratio=1.0).params[
        "demand_ratio"] == 1.0
    # the same file by path gets the uncalibrated defaults
    by_path = AV(scenario=str(DATA / "scenario_porto.json"), start_hour=8, steps=4,
                 mpc_horizon=3)
    assert by_path.params["demand_ratio"] == 1.0 and by_path.params["step_minutes"] == 4.0


def test_a_missing_or_altered_city_file_is_refused(tmp_path, monkeypatch):
    from tasks.av.cities import cities

    monkeypatch.setenv("AMOD_DATA", str(tmp_path))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    sha = cities()["rome"]["sha256"]
    with pytest.raises(ValueError, match=rf"scenario: the rome file scenario_rome.json is in "
                                         rf"none of .*sha256 {sha}"):
        AV(scenario="rome")
    (tmp_path / "scenario_rome.json").write_text('{"nlat": 1}')
    with pytest.raises(ValueError, match="is not the public rome file"):
        AV(scenario="rome")


@needs_data
def test_a_start_hour_without_demand_is_refused_naming_the_hours():
    morning = DATA / "scenario_porto.json"  # demand from 8:00 to 11:00
    with pytest.raises(ValueError, match=r"start_hour: .* from 19:00 leave the hours "
                                         r"scenario_porto.json has demand for \(8:00, 9:00, "
                                         r"10:00"):
        load_json(morning, start_hour=19, step_minutes=3, demand_ratio=4, steps=20)
    with pytest.raises(ValueError, match="start_hour"):  # runs past the last hour
        load_json(morning, start_hour=10, step_minutes=3, demand_ratio=4, steps=30)
    assert load_json(morning, start_hour=8, step_minutes=3, demand_ratio=4,
                     steps=20).rate.sum() > 0


def test_synthetic_city_commutes_west_to_east():
    task = AV()
    sc = task.scenario
    west = sc.coords[:, 0] < sc.coords[:, 0].mean()
    west_to_east = sc.rate[:, west][:, :, ~west].sum()
    east_to_west = sc.rate[:, ~west][:, :, west].sum()
    assert west_to_east > 3 * east_to_west


def test_vehicles_are_conserved_over_an_episode():
    task = AV(**SMALL)
    env = task.make_env(0)
    obs, _ = env.reset(seed=3)
    total = env.vehicles()
    assert total == task.scenario.fleet
    env.action_space.seed(0)
    for _ in range(SMALL["steps"]):
        u = env.action_space.sample() if _ % 2 else task.expert().act(obs)
        obs, reward, _, truncated, info = env.step(u)
        assert env.vehicles() == pytest.approx(total)
        assert reward == pytest.approx(info["revenue"] - info["operating_cost"]
                                       - info["rebalancing_cost"])
    assert truncated


@pytest.mark.parametrize(("mutate", "needle"), [
    (lambda u, env: np.where(np.arange(u.size) == 0, -1.0, u), "negative flow"),
    (lambda u, env: u + np.eye(1, u.size, env.E + 1).ravel() * 1e3, "above the demand"),
    (lambda u, env: u + np.eye(1, u.size, 1).ravel() * (env.idle[0] + 5), "idle"),
    (lambda u, env: u + np.eye(1, u.size, 0).ravel(), "within a region"),
    (lambda u, env: u[:-1], "expected"),
])
def test_env_refuses_infeasible_actions(mutate, needle):
    env = AV(**SMALL).make_env(0)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=needle):
        env.step(mutate(np.zeros(2 * env.E), env))


def test_expert_reproduces_the_episode_demand():
    task = AV(**SMALL)
    env = task.make_env(0)
    obs, _ = env.reset(seed=11)
    expert = task.expert()
    expert.reset(11)
    for t in range(3):
        np.testing.assert_array_equal(expert.demand[t], obs["demand"])
        obs, *_ = env.step(expert.act(obs))


def test_mpc_clearly_beats_doing_nothing_and_the_myopic_fop():
    task = AV()
    scores = {name: [] for name in ("mpc", "greedy", "fop")}
    for seed in (0, 1, 2):
        for name, policy in (("mpc", task.expert()), ("greedy", Greedy(task)),
                             ("fop", UniformFOP(task))):
            scores[name].append(rollout(task.make_env(seed), policy, seed=seed).total_reward)
    mpc, greedy, fop = (np.mean(scores[k]) for k in ("mpc", "greedy", "fop"))
    assert mpc > 1.5 * greedy
    assert mpc > 1.1 * fop


def test_fop_structure_holds_the_expert_action():
    task = AV(**SMALL)
    env = task.make_env(0)
    obs, _ = env.reset(seed=2)
    expert = task.expert()
    expert.reset(2)
    for _ in range(3):
        u = expert.act(obs)
        data = task.fop(obs)
        xhat = task.subgoal_of(obs, u)
        G, h = data.inequalities(xhat)
        assert (G @ u <= h + 1e-6).all()  # the expert's action is feasible for its subgoal
        res = FOP().solve(data, xhat)
        assert res.status == "optimal"
        after = obs["idle"] + task.B2 @ res.u  # q - A(f + g) >= xhat: the lower bound holds
        assert (after >= xhat - 1e-6).all()
        env.check_action(task.project(obs, res.u))
        obs, *_ = env.step(u)


def test_infeasible_subgoal_is_absorbed_by_the_slack():
    task = AV(**SMALL)
    obs, _ = task.make_env(0).reset(seed=0)
    xhat = np.zeros(task.n)
    xhat[0] = 10 * obs["idle"].sum()  # more vehicles than the fleet at one region
    res = FOP().solve(task.fop(obs), xhat)
    assert res.status == "slack" and res.slack > 0


def test_direct_action_is_feasible_for_any_shares():
    task = AV(**SMALL)
    env = task.make_env(0)
    obs, _ = env.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(5):
        shares = rng.dirichlet(np.ones(task.direct_options()), size=task.n)
        obs, *_ = env.step(task.direct_action(obs, shares))


def test_graph_features_have_the_declared_shapes():
    task = AV(**SMALL)
    obs, _ = task.make_env(0).reset(seed=0)
    graph = task.graph(obs)
    assert graph["x"].shape[0] == task.n and graph["pair"].shape[:2] == (task.n, task.n)
    assert graph["edge_index"].shape[0] == 2 and graph["edge_index"].max() < task.n
    assert np.isfinite(graph["x"]).all()


class KeepDistribution:
    """The naive subgoal: keep the current idle distribution, through the given FOP."""

    def __init__(self, task, fop):
        from methods.bilevel import FOPDecoder

        self.decode = FOPDecoder(task, fop)

    def act(self, obs):
        return self.decode(obs, np.asarray(obs["idle"]) / max(1e-9, obs["idle"].sum()))


def _held_out_reward(params, policy_of):
    task = AV(**params)
    policy = policy_of(task)
    return np.mean([rollout(task.make_env(s), policy, seed=s).total_reward
                    for s in range(10, 16)])


def _learned_held_out_reward(params, train, seed):
    """Fit the ReLU terms with fit seed ``seed``; the held-out reward of the FOP with them
    (a process of its own: the five fits of a case run on every core)."""
    from methods.structured.inverse import fit_relu_cost

    result = fit_relu_cost(train, 2, rho=1e-3, l=0.01, restarts=2, seed=seed)
    if not result.ok:
        return None
    return _held_out_reward(params, lambda task: KeepDistribution(
        task, FOP(result.theta, result.nu, l=0.01)))


@pytest.mark.parametrize(("kappa", "least_gap"), [(1.0, 0.05), (0.5, 0.25)])
def test_learned_lower_level_acts_more_like_the_expert_on_held_out_episodes(kappa, least_gap):
    """With a naive subgoal (keep the current distribution), the FOP with terms learned from
    three expert episodes earns more on new episodes than the FOP without them, for every
    one of five fit seeds (the heuristic's local optimum depends on its seed): with the
    paper's subgoal of the whole fleet (kappa = 1: trips and routes are left to choose) and,
    by more, when the lower level also places half the fleet (the median gap closed)."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    from methods.bilevel import demos_from

    params = dict(SMALL, steps=12, fleet=80, subgoal_share=kappa)
    task = AV(**params)
    rollouts = [rollout(task.make_env(0), task.expert(), seed=s) for s in range(3)]
    train = demos_from(task, rollouts, 24, 0.0, np.random.default_rng(0))
    with ProcessPoolExecutor(os.cpu_count() or 1,
                             mp_context=multiprocessing.get_context("spawn")) as pool:
        fits = [pool.submit(_learned_held_out_reward, params, train, seed)
                for seed in range(5)]
        original = _held_out_reward(params, lambda task: KeepDistribution(task, FOP()))
        expert = _held_out_reward(params, lambda task: task.expert())
        learned_rewards = [f.result() for f in fits]
    closed = []
    for seed, learned in enumerate(learned_rewards):
        assert learned is not None, f"fit seed {seed} failed"
        assert original < learned < expert, seed
        closed.append((learned - original) / (expert - original))
    assert np.median(closed) > least_gap, closed


def test_serve_only_never_rebalances_and_beats_every_other_serve_only_action():
    """The matching LP by origin: f = 0, within the idle vehicles, and no other feasible
    serve-only action (the greedy one, random ones) earns more this step."""
    from tasks.av.mpc import edge_costs

    task = AV(**SMALL)
    env = task.make_env(0)
    obs, _ = env.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(4):
        u = task.serve_only(obs)
        env.check_action(u)
        assert np.all(u[: task.E] == 0)
        t = int(round(float(obs["t"][0])))
        _, profit = edge_costs(task.scenario, t, task.params["cost_per_minute"])
        best = profit @ u[task.E:]
        others = [Greedy(task).act(obs)] + [
            task.project(obs, np.concatenate([np.zeros(task.E), rng.uniform(size=task.E)
                                              * np.asarray(obs["demand"]).ravel()]))
            for _ in range(20)]
        assert all(profit @ o[task.E:] <= best + 1e-9 for o in others)
        obs, *_ = env.step(u)


@needs_data
def test_dvr_dynamics_reproduce_the_public_dvr_env_on_shenzhen(monkeypatch):
    """Shenzhen downtown-west, 3-minute steps from 8:00, demand ratio 2.5, 20 steps, MPC
    horizon 20: the public DVR env's MPC gives 41.7k reward and 3523 served trips, serving
    without rebalancing 37.6k and 3006 (with its vehicle bookkeeping kept whole); here
    within 2% of each."""
    from methods.no_rebalancing import ServeOnlyPolicy

    monkeypatch.setenv("AMOD_DATA", str(DATA))
    task = AV(scenario="shenzhen_downtown_west", dynamics="dvr", steps=20, mpc_horizon=20)

    def mean(make, episodes):
        out = []
        for seed in range(episodes):
            policy = make()
            policy.reset(seed) if hasattr(policy, "reset") else None
            metrics = task.episode_metrics(rollout(task.make_env(seed), policy, seed=seed,
                                                   reset_policy=False))
            out.append((metrics["reward"], metrics["served_demand"]))
        return np.mean(out, axis=0)

    reward, served = mean(lambda: ServeOnlyPolicy(task), 30)
    assert reward == pytest.approx(37.6e3, rel=0.02) and served == pytest.approx(3006, rel=0.02)
    reward, served = mean(task.expert, 10)
    assert reward == pytest.approx(41.7e3, rel=0.02) and served == pytest.approx(3523, rel=0.02)


@needs_data
def test_dvr_moves_between_neighbours_and_frees_vehicles_a_step_later(monkeypatch):
    monkeypatch.setenv("AMOD_DATA", str(DATA))
    task = AV(scenario="shenzhen_downtown_west", dynamics="dvr", steps=4, mpc_horizon=3)
    sc = task.scenario
    assert np.all(sc.initial_idle() == sc.fleet // sc.n)  # the remainder is not placed
    env = task.make_env(0)
    obs, _ = env.reset(seed=0)
    i, j = sc.adjacency[0]
    far = next(k for k in range(sc.n) if k != i and not sc.moves[i, k])
    u = np.zeros(2 * task.E)
    u[i * sc.n + far] = 1.0
    with pytest.raises(ValueError, match="no neighbours of the city graph"):
        env.step(u)
    u = np.zeros(2 * task.E)
    u[i * sc.n + j] = 5.0
    obs, *_ = env.step(u)
    # arrivals[k] are idle in k + 1 steps: one step later than their rebalancing time
    # tau (under amod they would be at arrivals[tau - 2] now, one step after sending)
    tau = sc.reb_time[i, j]
    assert obs["arrivals"][tau - 1, j] >= 5.0 - 1e-9
    amod = AV(scenario="shenzhen_downtown_west", steps=4, mpc_horizon=3).scenario
    assert amod.moves.sum() == amod.n * (amod.n - 1) > sc.moves.sum()


@needs_data
def test_the_av_cities_summary_reads_regions_and_fleet_from_each_citys_task(monkeypatch):
    import pandas as pd

    from bench.reporting import pivot
    from bench.spec.specfile import read_yaml, resolve_path

    monkeypatch.setenv("AMOD_DATA", str(DATA))
    cfg = read_yaml(resolve_path("quick/av-cities"))["report"]["pivot"]
    runs = pd.DataFrame([{"method": "mpc-oracle", "seed": 0, "av.scenario": city,
                          "run_id": city} for city in ("porto", "shenzhen_downtown_west")])
    described = pivot.describe_rows(runs, cfg, ["av.scenario"],
                                    lambda city: AV(scenario=city, steps=2, mpc_horizon=2))
    assert set(described) == {"porto", "shenzhen_downtown_west"}
    assert described["shenzhen_downtown_west"]["regions"] == "17"
    porto = AV(scenario="porto", steps=2, mpc_horizon=2).scenario
    assert described["porto"] == {"regions": str(porto.n), "fleet": str(porto.fleet)}
    assert porto.fleet > 0


def test_the_expected_demand_expert_never_reads_the_realized_future():
    """demo_expert expected: the plan at a state is the same whatever the episode's seed (it
    sees the requests of the step now and the rates after); the realized expert's plan
    depends on the seed, and the oracle keeps the realized demand."""
    task = AV(**{**SMALL, "demo_expert": "expected"})
    obs, _ = task.make_env(0).reset(seed=0)
    plans = []
    for seed in (1, 2):
        expert = task.expert()
        expert.reset(seed)
        assert expert.demand is None
        plans.append(expert.plan(obs))
    np.testing.assert_array_equal(plans[0], plans[1])
    realized = []
    for seed in (1, 2):
        oracle = task.oracle()
        oracle.reset(seed)
        assert oracle.demand is not None
        realized.append(oracle.plan(obs))
    assert not np.allclose(realized[0], realized[1])
    from methods.mpc_oracle import MPCOracle

    assert MPCOracle().policy(task, None).forecast == "realized"
    with pytest.raises(ValueError, match="forecast: 'psychic' is not one of"):
        type(task.expert())(task.scenario, 3, 0.5, "psychic")
