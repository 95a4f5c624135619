"""SCIM's one-factory presets against the public supply-chain simulator: the public
episode's end, the accounting of one step, the demand, the start state, the public S-type
rule, and the committed comparison (reports/reference/scim-public)."""

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from bench import rollout
from bench.engine.check import check_task
from tasks.scim import SCIM
from tasks.scim.instance import PUBLIC_ORDER_UP_TO, episode_demand, preset, sample_demand
from tasks.scim.stype import PublicOrderUpTo

ROOT = Path(__file__).resolve().parents[2]
COMPARE = ROOT / "reports" / "reference" / "scim-public" / "compare.py"


def load_compare():
    spec = importlib.util.spec_from_file_location("scim_public_compare", COMPARE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def obs_of(stock, t=2, S=2):
    """A 1f2s (S = 2) or 1f3s observation with nothing in transit."""
    return {"t": np.array([float(t)]), "stock": np.asarray(stock, float),
            "transit": np.zeros((1, S + 1)), "demand": np.zeros(S)}


class Idle:
    """Ships and orders nothing."""

    def act(self, obs):
        return np.zeros(obs["stock"].size)  # one edge a store, one factory: E + W = n


# -- the episode's end -----------------------------------------------------------------------
def test_the_public_episode_has_one_more_step_without_demand():
    """The public env's loop runs t = 0..tf (done once t >= tf) and its demand table has tf
    rows: the public dynamics add one step with no demand and no revenue that still
    charges storage; the steps before it have the paper dynamics' demand."""
    paper = SCIM(instance="1f2s", steps=5)
    public = SCIM(instance="1f2s", steps=5, dynamics="public")
    short = rollout(paper.make_env(0), Idle(), seed=3)
    long = rollout(public.make_env(0), Idle(), seed=3)
    assert len(short) == 5 and len(long) == 6
    assert [i["demand"] for i in long.infos[:5]] == [i["demand"] for i in short.infos]
    last = long.infos[-1]
    assert last["demand"] == 0 and last["revenue"] == 0
    assert last["shortage_cost"] > 0  # the backlog of the steps before still costs
    assert long.total_reward < short.total_reward
    assert SCIM(instance="1f2s").params["dynamics"] == "paper"  # the paper's 30 steps
    assert len(rollout(SCIM(instance="1f2s").make_env(0), Idle(), seed=0)) == 30


def test_the_expert_reads_the_env_demand_table_under_both_dynamics():
    for dynamics in ("paper", "public"):
        task = SCIM(instance="1f3s", steps=6, mpc_horizon=4, dynamics=dynamics)
        env, expert = task.make_env(0), task.expert()
        env.reset(seed=11)
        expert.reset(11)
        np.testing.assert_array_equal(env.demand, expert.demand)
        assert (env.demand[6:] == 0).all() == (dynamics == "public")
        assert env.demand.shape[0] >= len(rollout(env, Idle(), seed=11)) + 4


def test_the_public_dynamics_pass_the_task_contract():
    check_task(SCIM, {"instance": "1f2s", "steps": 5, "mpc_horizon": 3, "dynamics": "public"})
    with pytest.raises(ValueError, match="dynamics"):
        episode_demand(np.random.default_rng(0), preset("1f2s"), 5, 0, "other")


# -- one step's accounting, the demand, the start state ------------------------------------
def test_one_step_reward_under_the_public_accounting():
    """1f2s (storage 3, 2, 1; capacities 20, 9, 12; transport 0.3, 0.6; price 15, cost 5,
    penalty 22.5), computed by hand: demand is taken from the stock on hand, the
    shipments and the order land after the step's costs."""
    env = SCIM(instance="1f2s").make_env(0)
    env.reset(seed=0)
    env.stock[:] = [12.0, 3.0, -4.0]
    env.demand[0] = [2.0, 10.0]
    _, reward, _, _, info = env.step(np.array([4.0, 8.0, 15.0]))
    # stores 3 - 2 = 1 and -4 - 10 = -14; the factory 12 - 12 = 0
    # revenue 15 * 12; production 5 * 15; transport 0.3 * 4 + 0.6 * 8; storage 2 * 1;
    # backlog 22.5 * 14
    assert info["revenue"] == pytest.approx(180.0)
    assert info["transport_cost"] == pytest.approx(6.0)
    assert info["storage_cost"] == pytest.approx(2.0)
    assert info["shortage_cost"] == pytest.approx(315.0)
    assert reward == pytest.approx(180.0 - 75.0 - 6.0 - 2.0 - 315.0)
    np.testing.assert_allclose(env.stock, [15.0, 5.0, -6.0])
    # above capacity: storage on every unit on hand, the penalty on the excess, discarded
    env.stock[:] = [20.0, 12.0, 3.0]
    env.demand[1] = [1.0, 0.0]
    _, reward, _, _, info = env.step(np.zeros(3))
    assert info["storage_cost"] == pytest.approx(20 * 3 + 11 * 2 + 3 * 1)
    assert info["overflow_cost"] == pytest.approx(2 * 22.5)
    assert reward == pytest.approx(15.0 - 85.0 - 45.0)
    np.testing.assert_allclose(env.stock, [20.0, 9.0, 3.0])


def test_the_demand_has_the_public_mean_and_variance():
    """round(dmax/2 + dmax/2 cos(4 pi (2 (j + 1) + t) / 30) + U{0, 1, 2}) at every step:
    the mean and variance over many episodes are those of the three equally likely
    values (the public get_demand_curve, numpy's round half to even)."""
    inst = preset("1f10s")
    rng = np.random.default_rng(0)
    draws = np.stack([sample_demand(rng, inst, 30) for _ in range(3000)])
    t = np.arange(30)[:, None]
    half = inst.dmax / 2
    base = half + half * np.cos(4 * np.pi * (2 * (np.arange(10) + 1) + t) / 30)
    values = np.stack([np.round(base + u) for u in (0, 1, 2)])
    mean, var = values.mean(0), values.var(0)
    se = np.sqrt(var / draws.shape[0]) + 1e-9
    assert np.abs(draws.mean(0) - mean).max() < 0.15
    assert np.all(np.abs(draws.mean(0) - mean) < 5 * se)
    np.testing.assert_allclose(draws.var(0), var, atol=0.1)
    np.testing.assert_allclose(var.mean(), 2 / 3, atol=0.05)  # U{0, 1, 2}, mostly


@pytest.mark.parametrize("dynamics", ["paper", "public"])
def test_the_public_start_state(dynamics):
    env = SCIM(instance="1f3s", dynamics=dynamics).make_env(0)
    obs, _ = env.reset(seed=5)
    assert obs["t"][0] == 0 and not obs["stock"].any() and not obs["transit"].any()
    inst = preset("1f3s")
    base = inst.dmax / 2 + inst.dmax / 2 * np.cos(4 * np.pi * (2 * np.arange(1, 4)) / 30)
    assert np.all(np.isin(obs["demand"] - np.round(base), [0, 1, 2, 3]))


# -- the public S-type rule ------------------------------------------------------------------
def test_a_short_factory_shares_its_stock_in_proportion_to_the_desires():
    """Desires 16 - 4 = 12 and 16 + 2 = 18 against 10 units: 4 and 6 (the public rule's
    ratios; the cheapest edge first would ship 10 and 0), then order up to 19."""
    task = SCIM(instance="1f2s")
    u = task.order_up_to_levels(obs_of([10.0, 4.0, -2.0]), 16, 19)
    np.testing.assert_allclose(u, [4.0, 6.0, 19.0])


def test_the_rule_cuts_nothing_to_the_room():
    """Desires 13 and 5 from 20 units: shipped whole although store 1 (capacity 9) then
    holds 10; the order 30 - 2 is cut to the factory's capacity 20, not to its room 18."""
    task = SCIM(instance="1f2s")
    u = task.order_up_to_levels(obs_of([20.0, -3.0, 5.0]), 10, 30)
    np.testing.assert_allclose(u, [13.0, 5.0, 20.0])
    # a store above the level gets nothing (the public rule would take units back)
    u = task.order_up_to_levels(obs_of([20.0, 12.0, 0.0]), 10, 19)
    np.testing.assert_allclose(u, [0.0, 10.0, 9.0])
    with pytest.raises(ValueError, match="one factory"):
        SCIM().order_up_to_levels({"stock": np.zeros(8)}, 10, 10)


def test_the_public_availability_test_reads_the_order_of_two_steps_ago():
    """The public rule ships the desires in full when the factory's stock before the order
    that just landed plus the order of the step before covers them: here 20 - 15 + 5 = 10
    against desires 9 + 9, so it shares all 20 units (10 each) and orders 19; the exact
    test ships 9 each and orders 19 - 2."""
    task = SCIM(instance="1f2s")
    obs = obs_of([20.0, 1.0, 1.0])
    public, exact = PublicOrderUpTo(task, 10, 19), PublicOrderUpTo(task, 10, 19, "exact")
    for policy in (public, exact):
        policy.orders = (15.0, 5.0)
    assert public.covered(obs) == 10.0 and exact.covered(obs) is None
    np.testing.assert_allclose(public.act(obs), [10.0, 10.0, 19.0])
    np.testing.assert_allclose(exact.act(obs), [9.0, 9.0, 17.0])
    assert public.orders == (19.0, 15.0)
    public.act(obs_of([0.0, 0.0, 0.0], t=0))  # a new episode forgets the orders
    assert public.orders == (19.0, 0.0)
    with pytest.raises(ValueError, match="check"):
        PublicOrderUpTo(task, 10, 19, "other")


def test_the_public_rule_runs_the_public_episode():
    task = SCIM(instance="1f2s", dynamics="public")
    traj = rollout(task.make_env(0), PublicOrderUpTo(task, *PUBLIC_ORDER_UP_TO["1f2s"]),
                   seed=0)
    assert len(traj) == 31
    assert traj.actions[0][:2].sum() == 0 and traj.actions[0][2] == 19  # nothing in stock


# -- the committed comparison -----------------------------------------------------------------
def test_the_public_rule_here_matches_the_committed_public_figures():
    """The target of the comparison: on each preset the mean reward within 2 standard
    errors (of the difference) of the public simulator's, the spread within 25 %, over the
    script's episodes (public figures: public.csv, from the public commit)."""
    compare = load_compare()
    pub, commit = compare.read_public_csv()
    assert commit.startswith("1d8b94d") and len(commit) == 40
    assert compare.EPISODES >= 20
    for name in compare.PRESETS:
        public = pub[(name, "as-is")]
        assert public.size == compare.EPISODES
        c = compare.compare(compare.ours(name), public)
        assert compare.holds(c), (name, c)
