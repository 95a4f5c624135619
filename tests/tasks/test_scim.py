"""Supply chain: instances, env invariants and refusals, the expert, the FOP, S-type."""

import logging

import numpy as np
import pytest

from bench import Context, rollout
from bench.engine.check import check_task
from methods.bilevel import FOPDecoder, demos_from
from methods.s_type import OrderUpTo, SType
from methods.structured import FOP
from methods.structured.inverse import fit_relu_cost
from tasks.scim import SCIM
from tasks.scim.instance import PRESETS, mean_demand, preset, sample_demand


class NaiveFOP:
    """The one-step FOP with a fixed subgoal: every store at two steps of mean demand."""

    def __init__(self, task, fop=None):
        self.task, self.fop = task, fop or FOP()
        mean = task.inst.dmax / 2 + 1
        self.xhat = np.concatenate([2 * mean, np.full(task.W, mean.sum() / task.W)])

    def act(self, obs):
        res = self.fop.solve(self.task.fop(obs), self.xhat)
        return self.task.project(obs, res.u)


def mean_reward(task, policy, seeds=(0, 1, 2)):
    out = []
    for seed in seeds:
        if hasattr(policy, "reset"):
            policy.reset(seed)
        out.append(rollout(task.make_env(seed), policy, seed=seed).total_reward)
    return float(np.mean(out))


@pytest.mark.parametrize("name", PRESETS)
def test_task_contract_and_env_checker(name):
    check_task(SCIM, {"instance": name, "steps": 5, "mpc_horizon": 3})


def test_demand_follows_the_seasonal_formula():
    inst = preset("1f3s")  # the public preset: dmax [1, 5, 24], phases 2 (j + 1)
    d = sample_demand(np.random.default_rng(0), inst, 3000)
    t = np.arange(3000)[:, None]
    half = np.array([1.0, 5.0, 24.0]) / 2
    season = half + half * np.cos(4 * np.pi * (2 * (np.arange(3) + 1) + t) / 30)
    outcomes = np.stack([np.round(season + u) for u in (0, 1, 2)])
    assert np.all((d == outcomes).any(axis=0))  # one of the three values of U{0, 1, 2}
    np.testing.assert_allclose(d.mean(0), outcomes.mean(0).mean(0), atol=0.05)
    # the expected demand is the formula with U at its mean
    np.testing.assert_allclose(mean_demand(inst, np.arange(3000)), season + 1)


def test_inventory_balance_over_an_episode():
    """Units in the network change by exactly orders - units sold, every step."""
    task = SCIM()
    env = task.make_env(0)
    obs, _ = env.reset(seed=3)
    rng = np.random.default_rng(0)
    done = False
    while not done:
        before = env.units()
        shares = rng.dirichlet(np.ones(task.n))
        u = task.direct_action(obs, np.concatenate([shares, rng.normal(size=task.n)]))
        obs, _, _, truncated, info = env.step(u)
        assert env.units() == pytest.approx(before + u[task.E:].sum() - info["served_demand"])
        assert (env.stock >= -1e-9).all() and (env.transit >= -1e-9).all()
        assert (env.stock[task.W:] <= task.inst.capacity[task.W:] + 1e-6).all()
        assert (env.stock[: task.W] <= task.inst.capacity[: task.W] + 1e-6).all()
        done = truncated


@pytest.mark.parametrize("change, rule", [
    (lambda task, u, obs: u.__setitem__(0, obs["stock"][0] + 5), "holds"),
    (lambda task, u, obs: u.__setitem__(task.E, task.inst.max_production[0] + 1),
     "production limit"),
    (lambda task, u, obs: u.__setitem__(task.E + 1, -1.0), "negative w"),
])
def test_env_refuses_infeasible_actions_naming_the_rule(change, rule):
    task = SCIM()
    env = task.make_env(0)
    obs, _ = env.reset(seed=0)
    u = np.zeros(task.E + task.W)
    change(task, u, obs)
    with pytest.raises(ValueError, match=rule):
        env.step(u)
    assert env.t == 0  # nothing happened


def test_env_refuses_store_and_warehouse_capacity_overflow():
    task = SCIM()
    env = task.make_env(0)
    obs, _ = env.reset(seed=0)
    env.stock[:] = task.inst.capacity  # full everywhere, demand below stock
    env.demand[0] = 0.0
    u = np.zeros(task.E + task.W)
    u[0] = 1.0  # one more unit to an already full store
    with pytest.raises(ValueError, match="inventory position"):
        env.step(u)
    u[:] = 0.0
    u[task.E] = 1.0  # order into a full warehouse
    with pytest.raises(ValueError, match="above its capacity"):
        env.step(u)


def test_expert_beats_the_myopic_lower_level_and_a_fixed_order_up_to_rule():
    task = SCIM(steps=20)
    mpc = mean_reward(task, task.expert())
    assert mpc > mean_reward(task, NaiveFOP(task))
    assert mpc > mean_reward(task, OrderUpTo(task, 2.0, 3.0))


def test_fop_action_is_feasible_and_tracks_a_feasible_subgoal():
    """With a strong tracking weight the FOP attains the subgoal of a feasible action."""
    task = SCIM(rho_store=1e3, rho_order=1e3)
    env = task.make_env(0)
    obs, _ = env.reset(seed=1)
    for _ in range(4):
        u_e = task.expert().act(obs)
        data = task.fop(obs)
        res = FOP().solve(data, task.subgoal_of(obs, u_e))
        assert res.ok
        np.testing.assert_allclose(task.subgoal_of(obs, res.u), task.subgoal_of(obs, u_e),
                                   atol=1e-2)
        assert np.all(data.H @ res.u <= data.b + 1e-6)
        env.check_action(res.u)  # the FOP's own constraints are the env's rules
        obs, *_ = env.step(res.u)


def test_learned_terms_bring_the_fop_closer_to_the_expert():
    # at the subgoals the expert attains, where its actions are realizable (the neutral
    # order labels are tested below)
    task = SCIM(demo_orders="attained")
    demos = [rollout(task.make_env(0), task.expert(), seed=s) for s in (0, 1)]
    train = demos_from(task, demos, 16, 0.0, np.random.default_rng(0))
    result = fit_relu_cost(train, 2, rho=1e-3, l=0.01, restarts=1, time_limit=60)
    assert result.ok

    def error(theta, nu, l):
        return float(np.mean([np.linalg.norm(FOP(theta, nu, l=l).solve(d.data, d.xhat).u - d.u)
                              for d in train]))

    assert error(result.theta, result.nu, 0.01) < 0.8 * error(None, None, 0.0)


def test_decoder_maps_any_upper_level_output_to_a_feasible_action():
    task = SCIM()
    decoder = FOPDecoder(task, FOP())
    env = task.make_env(0)
    obs, _ = env.reset(seed=2)
    rng = np.random.default_rng(1)
    for _ in range(10):
        action = np.concatenate([rng.dirichlet(np.ones(task.n)), 3 * rng.normal(size=task.n)])
        u = decoder(obs, action)
        env.check_action(u)
        obs, *_ = env.step(u)


def test_s_type_keeps_the_best_levels_of_its_search():
    task = SCIM(steps=10)
    method = SType(grid=3)
    ctx = Context(params=method.params, seed=0, profile="smoke", budget={"tune_episodes": 2},
                  rng=np.random.default_rng(0), log=logging.getLogger("test"))
    trained = method.train(task, ctx)
    best = max(row["reward"] for row in trained["search"])
    assert len(trained["search"]) == 9
    chosen = [r for r in trained["search"] if r["store_cover"] == trained["store_cover"]
              and r["warehouse_cover"] == trained["warehouse_cover"]]
    assert chosen[0]["reward"] == best
    assert best > min(row["reward"] for row in trained["search"])


def test_s_type_refuses_an_empty_range():
    method = SType(store_cover_min=3.0, store_cover_max=1.0)
    ctx = Context(params=method.params, seed=0, profile="smoke", budget={"tune_episodes": 1},
                  rng=np.random.default_rng(0), log=logging.getLogger("test"))
    with pytest.raises(ValueError, match="store_cover_min"):
        method.train(SCIM(steps=3), ctx)


def test_the_upper_levels_zero_asks_for_cover_steps_of_forecast_and_expected_orders():
    task = SCIM(cover=1.5)
    obs, _ = task.make_env(0).reset(seed=0)
    uniform = np.concatenate([np.full(task.n, 1.0 / task.n), np.zeros(task.n)])
    xhat = task.subgoal_from_action(obs, uniform)
    np.testing.assert_allclose(xhat[: task.S], 1.5 * task.forecast(obs))
    np.testing.assert_allclose(xhat[task.S:].sum(), mean_demand(task.inst, 1).sum())
    # all the mass on the warehouses asks the stores for nothing
    keep = np.concatenate([np.full(task.W, 1.0 / task.W), np.zeros(task.S), np.zeros(task.n)])
    assert np.all(task.subgoal_from_action(obs, keep)[: task.S] == 0)


def test_demos_are_labelled_with_the_attained_stores_and_the_own_or_neutral_orders():
    task = SCIM(demo_orders="neutral")
    demo = rollout(task.make_env(0), task.expert(), seed=0)
    obs, u = demo.observations[3], np.asarray(demo.actions[3], float)
    label = task.demo_subgoal(obs, u)
    np.testing.assert_allclose(label[: task.S], task.subgoal_of(obs, u)[: task.S])
    np.testing.assert_allclose(label[task.S:], task.expected_orders(obs))
    # the default is the paper's: the subgoal the expert's action attains
    np.testing.assert_allclose(SCIM().demo_subgoal(obs, u), task.subgoal_of(obs, u))
    # demos_from labels every demo so (its action kept within the FOP's constraints)
    for t, d in enumerate(demos_from(task, [demo], 4, 0.0, np.random.default_rng(0))):
        np.testing.assert_allclose(d.xhat, task.demo_subgoal(demo.observations[t], d.u))


@pytest.mark.parametrize("labels", ["neutral", "attained"])
def test_neutral_order_labels_teach_the_fop_the_experts_production(labels):
    """At the upper level's neutral subgoal, the FOP fitted to neutral order labels orders
    much closer to the expert than the original FOP; fitted to the expert's own orders
    (which the subgoal pins) its terms only cancel the production cost and it does not.
    With the squared tracking at fixed weights: under the paper's L1 with learned weights
    the weights can make the expert's orders one of many optima instead (see
    test_learned_l1_weights_rationalize_the_demos_by_indifference)."""
    task = SCIM(demo_orders=labels, tracking="squared", tracking_weights="fixed")
    demos = [rollout(task.make_env(0), task.expert(), seed=s) for s in (0, 1)]
    train = demos_from(task, demos, 20, 0.0, np.random.default_rng(0))
    result = fit_relu_cost(train, 2, rho=1e-3, l=0.01, restarts=1, time_limit=60, seed=0)
    assert result.ok
    neutral = np.concatenate([np.full(task.n, 1.0 / task.n), np.zeros(task.n)])

    def order_error(fop):
        errors = []
        for demo in demos:
            for obs, u in zip(demo.observations, demo.actions, strict=False):
                xhat = task.subgoal_from_action(obs, neutral)
                w = fop.solve(task.fop(obs), xhat).u[task.E:]
                errors.append(np.abs(w - np.asarray(u, float)[task.E:]).sum())
        return float(np.mean(errors))

    learned = FOP(result.theta, result.nu, l=0.01, weight=result.weight)
    ratio = order_error(learned) / order_error(FOP())
    if labels == "neutral":
        assert ratio < 0.6
    else:
        assert ratio > 0.8


def test_the_store_shelf_cost_is_a_parameter_with_a_public_range_default():
    default = SCIM()
    assert np.all(default.inst.storage_cost[default.inst.W:] == 0.5)
    assert 1 / 15 <= 0.5 / default.inst.price <= 2 / 15  # the public presets' ratio
    costly = SCIM(store_storage_cost=1.0)
    assert np.all(costly.inst.storage_cost[costly.inst.W:] == 1.0)
    assert np.all(costly.inst.storage_cost[:costly.inst.W] == default.inst.storage_cost[:2])


def test_the_one_factory_presets_are_the_public_instances():
    inst = preset("1f2s")
    assert inst.backlog and (inst.W, inst.S) == (1, 2)
    assert (inst.price, inst.production_cost[0], inst.shortage_penalty) == (15, 5, 22.5)
    np.testing.assert_array_equal(inst.dmax, [2, 16])
    np.testing.assert_array_equal(inst.capacity, [20, 9, 12])
    np.testing.assert_array_equal(inst.storage_cost, [3, 2, 1])
    np.testing.assert_array_equal(inst.transport_cost, [0.3, 0.6])
    np.testing.assert_array_equal(inst.lead, [1, 1])
    assert not inst.initial_stock.any()
    ten = preset("1f10s")
    np.testing.assert_array_equal(ten.dmax, [2] * 4 + [10] * 3 + [18] * 3)
    assert ten.capacity[0] == 100 and (ten.capacity[1:] == 15).all()
    assert not preset("2w6s").backlog


def test_backlog_keeps_every_unit_and_charges_the_public_costs():
    """On a backlog instance demand drives store stock below zero, the revenue is on
    demand, backlog and units above capacity cost 1.5 x price each, and the units in the
    network change by orders - demand - discarded units, every step. Shipments above a
    store's capacity are accepted (the capacity is a cost, not a rule)."""
    task = SCIM(instance="1f2s")
    env = task.make_env(0)
    obs, _ = env.reset(seed=1)
    rng = np.random.default_rng(0)
    backlogged = False
    for _ in range(task.params["steps"]):
        before = env.units()
        stock = obs["stock"]
        f = rng.uniform(0, 1, size=task.E) * stock[0] / task.E
        w = rng.uniform(0, task.inst.max_production)
        obs, reward, _, truncated, info = env.step(np.concatenate([f, w]))
        assert env.units() == pytest.approx(before + w.sum() - info["demand"]
                                            - info["discarded"])
        assert info["revenue"] == pytest.approx(15 * info["demand"])
        backlogged |= info["shortage_cost"] > 0
        assert info["overflow_cost"] == pytest.approx(22.5 * info["discarded"])
        assert (env.stock[: task.W] >= 0).all()
        if truncated:
            break
    assert backlogged
    # a store flooded far above its capacity: accepted, the excess discarded at a cost
    env.reset(seed=2)
    env.stock[0] = 50.0
    _, _, _, _, info = env.step(np.array([40.0, 0.0, 0.0]))
    _, _, _, _, info = env.step(np.zeros(3))
    assert info["discarded"] > 0 and info["overflow_cost"] == pytest.approx(
        22.5 * info["discarded"])


@pytest.mark.parametrize("name, best", [("1f2s", 14), ("1f3s", 18), ("1f10s", 18)])
def test_the_public_rule_finds_the_public_simulators_best_shared_store_level(name, best):
    """At the public factory level, the public rule (its own availability test, the public
    env's 31-step episode) finds here the best shared store level of a grid that the public
    simulator finds (reports/reference/scim-public, 50 episodes a level there): 18 on 1f3s
    and 1f10s, as the public main scripts print, and 14 on 1f2s, where they print 16 (16
    is second on the public simulator too)."""
    from tasks.scim.instance import PUBLIC_ORDER_UP_TO
    from tasks.scim.stype import PublicOrderUpTo

    task = SCIM(instance=name, dynamics="public")
    factory = PUBLIC_ORDER_UP_TO[name][1]
    reward = {level: mean_reward(task, PublicOrderUpTo(task, level, factory), range(20))
              for level in range(8, 26, 2)}
    assert max(reward, key=reward.get) == best


def test_the_backlog_expert_beats_the_public_heuristic_and_discards_nothing():
    from tasks.scim.instance import PUBLIC_ORDER_UP_TO

    task = SCIM(instance="1f2s")
    store, factory = PUBLIC_ORDER_UP_TO["1f2s"]

    class Public:
        def act(self, obs):
            return task.order_up_to_levels(obs, store, factory)

    expert = task.expert()
    discarded = []
    for seed in (0, 1):
        expert.reset(seed)
        traj = rollout(task.make_env(seed), expert, seed=seed)
        discarded.append(sum(i["discarded"] for i in traj.infos))
    assert expert.counters["mpc_failures"] == 0 and max(discarded) == 0
    assert mean_reward(task, expert, (0, 1)) > mean_reward(task, Public(), (0, 1)) + 1000


def test_learned_l1_weights_rationalize_the_demos_by_indifference():
    """The paper's FOP (L1 tracking, weights estimated) on neutral order labels: for every
    fit seed the weights close nearly all of the duality gap that fixed weights leave, and
    the order weights fall to under half of their prior, where missing a neutral label is
    cheap and the expert's orders become one of many optima of the FOP (a small gap, not a
    closer forward decision). How far they fall (to the production cost or above it)
    depends on the heuristic's local optimum."""
    fits = {}
    for weights in ("learned", "fixed"):
        task = SCIM(tracking_weights=weights, demo_orders="neutral")
        demos = [rollout(task.make_env(0), task.expert(), seed=s) for s in (0, 1)]
        train = demos_from(task, demos, 20, 0.0, np.random.default_rng(0))
        seeds = (0, 1, 2) if weights == "learned" else (0,)
        fits[weights] = [fit_relu_cost(train, 2, rho=1e-3, l=0.01, restarts=1, seed=s)
                         for s in seeds]
    (fixed,) = fits["fixed"]
    assert fixed.ok and fixed.weight is None
    prior = task.tracking_prior()[1]
    for learned in fits["learned"]:
        assert learned.ok
        assert learned.loss < 0.01 * fixed.loss
        assert np.all(learned.weight[task.S:] < 0.5 * prior)


def test_attained_order_labels_keep_the_order_weights_above_the_production_cost():
    """With the paper's labels (the expert's own orders) the order subgoal is met at a
    zero tracking miss, so the fit has no reason to lower the order weights: they stay
    above every production cost, and missing an ordered unit still costs more than
    producing it."""
    task = SCIM()
    demos = [rollout(task.make_env(0), task.expert(), seed=s) for s in (0, 1)]
    train = demos_from(task, demos, 20, 0.0, np.random.default_rng(0))
    result = fit_relu_cost(train, 2, rho=1e-3, l=0.01, restarts=1, seed=0)
    assert result.ok and result.weight is not None
    assert np.all(result.weight[task.S:] > task.inst.production_cost.max())
