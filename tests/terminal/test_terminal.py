"""Quadratic terminal costs: the value fit, the controller they make and the inverse KKT."""

import numpy as np
import pytest
from scipy.linalg import solve_discrete_are

from methods.structured import FOP, FOPData
from methods.terminal import TerminalCost, with_terminal_cost
from methods.terminal.inverse_kkt import fit_terminal_cost_kkt, kkt_demo
from methods.terminal.value import fit_quadratic_value, value_samples
from tasks.lqr import random_system


def _lqr(seed=3, r=0.5):
    A, B = random_system(3, 1, seed, 1.2)
    P = solve_discrete_are(A, B, np.eye(3), r * np.eye(1))
    K = np.linalg.solve(r * np.eye(1) + B.T @ P @ B, B.T @ P @ A)
    return A, B, P, K, r


def test_value_fit_recovers_the_riccati_p_from_closed_loop_costs():
    """The LQR's cost-to-go under its optimal gain is x'Px (P of the Riccati equation):
    fitted to the summed stage costs of long closed-loop runs, Q is P within 0.1%."""
    A, B, P, K, r = _lqr()
    rng = np.random.default_rng(0)
    xs = rng.normal(size=(60, 3))
    ys = []
    for x0 in xs:
        x, total = x0.copy(), 0.0
        for _ in range(300):
            u = -K @ x
            total += x @ x + r * u @ u
            x = A @ x + B @ u
        ys.append(total)
    V = fit_quadratic_value(xs, np.asarray(ys), ridge=1e-9)
    assert np.linalg.norm(V.Q - P) / np.linalg.norm(P) < 1e-3
    assert np.abs(V.q).max() < 1e-3 * np.abs(P).max() and abs(V.c0) < 1e-2
    assert np.all(np.linalg.eigvalsh(V.Q) >= -1e-9)
    # the diagonal form keeps Q diagonal and PSD, and fits a diagonal truth exactly
    D = np.diag([1.0, 0.0, 4.0])
    Vd = fit_quadratic_value(xs, np.einsum("ni,ij,nj->n", xs, D, xs) + 2.0, form="diagonal",
                             ridge=1e-9)
    np.testing.assert_allclose(Vd.Q, D, atol=1e-3)  # interior point: 0 within 1e-3
    assert Vd.c0 == pytest.approx(2.0, abs=1e-3)


def test_an_intercept_per_group_leaves_q_to_the_variation_within_groups():
    """Targets x'Qx + q'x plus a large offset per group (a time step's share of the
    cost-to-go) that drifts with the states' mean: one intercept bends Q and q to follow
    the offsets, one per group recovers them."""
    rng = np.random.default_rng(4)
    groups = np.repeat(np.arange(6), 30)
    x = rng.normal(size=(180, 2)) + groups[:, None] * 0.5
    Q, q = np.array([[2.0, 0.3], [0.3, 1.0]]), np.array([0.5, -1.0])
    y = np.einsum("ni,ij,nj->n", x, Q, x) + x @ q - 40.0 * groups
    V = fit_quadratic_value(x, y, ridge=1e-9, groups=groups)
    np.testing.assert_allclose(V.Q, Q, atol=1e-3)
    np.testing.assert_allclose(V.q, q, atol=1e-2)
    one = fit_quadratic_value(x, y, ridge=1e-9)
    assert np.abs(one.q - q).max() > 1.0
    with pytest.raises(ValueError, match="180 states but 3 groups"):
        fit_quadratic_value(x, y, groups=[0, 1, 2])


def test_a_convex_fit_cannot_bend_down():
    """A concave target: the PSD constraint holds Q at 0 rather than follow it."""
    xs = np.linspace(-1, 1, 21)[:, None]
    V = fit_quadratic_value(xs, -(xs[:, 0] ** 2), ridge=0.0)
    assert V.Q[0, 0] == pytest.approx(0.0, abs=1e-6)


def test_the_riccati_terminal_cost_turns_the_one_step_fop_into_the_lqr_gain():
    A, B, P, K, r = _lqr()
    x = np.array([0.3, -1.0, 0.7])
    data = FOPData(c=np.zeros(1), P=2 * r * np.eye(1), B=B, a=A @ x)
    alone = with_terminal_cost(data, TerminalCost(P, np.zeros(3)), np.eye(3), np.zeros(3),
                               keep_subgoal=False)
    assert alone.r == 0  # acting alone: no subgoal rows left
    result = FOP().solve(alone)
    assert result.ok
    np.testing.assert_allclose(result.u, -K @ x, rtol=1e-6, atol=1e-8)
    kept = with_terminal_cost(data, TerminalCost(P, np.zeros(3)), np.eye(3), np.zeros(3),
                              keep_subgoal=True)
    assert kept.r == 3 and np.allclose(kept.B, B)


def test_inverse_kkt_recovers_the_planted_terminal_cost_of_a_box_qp():
    """Closed-loop demos of the controller min c'u + l||u||^2 + V*(a + Bu) over 0 <= u <= 1
    on the system a_{t+1} = A (a_t + B u_t) + w_t (its own decisions drive the states,
    some with active bounds): the inverse-KKT fit recovers Q* and q*, and leaves a residual
    far below the plain FOP's."""
    rng = np.random.default_rng(1)
    A = np.array([[0.9, 0.3], [-0.2, 0.8]])
    B = rng.normal(size=(2, 3))
    L = rng.normal(size=(2, 2))
    V_true = TerminalCost(L @ L.T + 0.5 * np.eye(2), np.array([0.4, -0.3]))
    c = np.array([0.2, -0.1, 0.05])
    fop, l = FOP(l=0.01), 0.01
    demos, active = [], 0
    for _ in range(5):  # episodes
        a = rng.normal(size=2) * 2
        for _ in range(6):
            data = FOPData(c=c, B=B, a=a, lb=0.0, ub=1.0)
            u = fop.solve(with_terminal_cost(data, V_true, np.eye(2), np.zeros(2), False)).u
            active += int(np.any((u < 1e-7) | (u > 1 - 1e-7)))
            demos.append(kkt_demo(data, u, np.eye(2), np.zeros(2)))
            a = A @ data.subgoal_of(u) + rng.normal(scale=0.5, size=2)
    assert active >= 5  # the bounds bind on part of the demos
    fit = fit_terminal_cost_kkt(demos, l, ridge=1e-10)
    np.testing.assert_allclose(fit.V.Q, V_true.Q, rtol=1e-3, atol=1e-4)
    np.testing.assert_allclose(fit.V.q, V_true.q, atol=1e-3)
    assert fit.residual < 1e-6 < fit.baseline


def test_bad_input_names_the_field():
    with pytest.raises(ValueError, match="2 states but 3 targets"):
        fit_quadratic_value(np.zeros((2, 1)), np.zeros(3))
    with pytest.raises(ValueError, match="terminal_form"):
        fit_quadratic_value(np.zeros((3, 1)), np.zeros(3), form="cubic")
    with pytest.raises(ValueError, match="no subgoal rows"):
        with_terminal_cost(FOPData(c=np.zeros(2)), TerminalCost(np.eye(1), np.zeros(1)),
                           np.eye(1), np.zeros(1), False)
    with pytest.raises(ValueError, match="TerminalCost.Q"):
        TerminalCost(np.eye(2), np.zeros(3))

    class Traj:
        actions, observations, rewards = [np.zeros(1)] * 2, [np.zeros(1)] * 3, [1.0, 2.0]

    with pytest.raises(ValueError, match="n_demos: 5 requested"):
        value_samples([Traj()], 5, 1, lambda o, u: o)
    x, y = value_samples([Traj()], 2, 1, lambda o, u: o)
    np.testing.assert_array_equal(y, [-2.0, 0.0])  # the next step's reward, then none left


def test_the_robot_terminal_state_is_the_pose_relative_to_the_goal():
    from methods.terminal import terminal_state_of
    from tasks.robot import Robot

    task = Robot()
    obs, _ = task.make_env(0).reset(seed=0)
    data = task.fop(obs)
    (x, y, th), goal = obs[:3], obs[3:5]
    at_goal = terminal_state_of(task, obs, data, np.zeros(2))
    bearing = np.arctan2(goal[1] - y, goal[0] - x)
    # standing still: the goal lies straight ahead at its distance
    np.testing.assert_allclose(at_goal[:2], [-np.hypot(*(goal - [x, y])), 0.0], atol=1e-12)
    assert at_goal[2] == pytest.approx(th - bearing)


def test_perturbed_value_samples_replay_the_expert_episode():
    """Without noise a perturbed sample is the expert's own (the episode replayed from its
    seed gives back its state and its cost-to-go); with noise it leaves the expert's path,
    the same way for the same seed."""
    from bench.core.api import rollout
    from bench.core.registry import get_task
    from methods.terminal import terminal_state_of
    from methods.value_approx import perturbed_samples

    cls = get_task("av")
    task = cls(**cls.test_params)
    demos = [rollout(task.training_env(s), task.expert(), seed=s) for s in (11, 12)]
    n = len(demos[0].actions) + 2  # into the second episode

    def state_of(obs, u):
        return terminal_state_of(task, obs, task.fop(obs), u)

    x, y = value_samples(demos, n, 3, state_of)
    x0, y0 = perturbed_samples(task, demos, n, 3, 0.0, state_of, np.random.default_rng(0))
    np.testing.assert_allclose(x0, x, atol=1e-9)
    np.testing.assert_allclose(y0, y, rtol=1e-6, atol=1e-6)
    xp, yp = perturbed_samples(task, demos, n, 3, 0.3, state_of, np.random.default_rng(0))
    assert np.abs(xp - x).max() > 1e-3 and np.all(np.isfinite(yp))
    xq, yq = perturbed_samples(task, demos, n, 3, 0.3, state_of, np.random.default_rng(0))
    np.testing.assert_array_equal(xq, xp)
    np.testing.assert_array_equal(yq, yp)
    demos[0].seed = None
    with pytest.raises(ValueError, match="perturbed_states: an expert rollout has no seed"):
        perturbed_samples(task, demos, 2, 3, 0.3, state_of, np.random.default_rng(0))


def test_the_decrease_condition_holds_on_every_sampled_pair():
    """Noisy cost-to-go samples of the LQR along closed-loop paths: the plain fit lets V
    rise on some successive pairs by more than the stage cost allows; with ``decrease``
    V(x_{t+1}) - V(x_t) <= -l_t holds on every pair, and Q stays near the Riccati P."""
    A, B, P, K, r = _lqr()
    rng = np.random.default_rng(2)
    xs, ys, pairs, costs = [], [], [], []
    for _ in range(8):
        x = rng.normal(size=3)
        for t in range(6):
            u = -K @ x
            xs.append(x.copy())
            ys.append(x @ P @ x + rng.normal(scale=2.0))
            if t < 5:  # from x_t to x_{t+1}: the stage cost l(x_t, u_t)
                pairs.append((len(xs) - 1, len(xs)))
                costs.append(x @ x + r * u @ u)
            x = A @ x + B @ u
    xs, ys = np.asarray(xs), np.asarray(ys)
    pairs, costs = np.asarray(pairs), np.asarray(costs)

    def rise(V):
        return V(xs[pairs[:, 1]]) - V(xs[pairs[:, 0]]) + costs

    plain = fit_quadratic_value(xs, ys, ridge=1e-9)
    assert rise(plain).max() > 1e-3
    held = fit_quadratic_value(xs, ys, ridge=1e-9, decrease=(pairs, costs))
    assert rise(held).max() <= 1e-6 * np.abs(costs).max()
    assert np.linalg.norm(held.Q - P) / np.linalg.norm(P) < 0.1
    with pytest.raises(ValueError, match="decrease: 2 pairs but 1 costs"):
        fit_quadratic_value(xs, ys, decrease=(pairs[:2], costs[:1]))
    with pytest.raises(RuntimeError, match="decrease condition is infeasible"):
        # V must fall by 1 from x_0 to x_1 and from x_1 back to x_0
        fit_quadratic_value(xs, ys, decrease=([(0, 1), (1, 0)], [1.0, 1.0]))


def test_the_state_map_can_be_the_subgoal_rows_themselves():
    from methods.terminal import terminal_state_of
    from tasks.robot import Robot

    task = Robot()
    obs, _ = task.make_env(0).reset(seed=0)
    data = task.fop(obs)
    u = np.array([0.5, 0.3])
    np.testing.assert_allclose(terminal_state_of(task, obs, data, u, "subgoal"),
                               task.subgoal_of(obs, u))
    with pytest.raises(ValueError, match="state_map: 'world' is not one of"):
        terminal_state_of(task, obs, data, u, "world")


def _av_state(steps=2):
    """The AV test city after a few expert steps (vehicles on the way)."""
    from bench.core.registry import get_task

    cls = get_task("av")
    task = cls(**{**cls.test_params, "steps": 8, "mpc_horizon": 3})
    env, expert = task.training_env(5), task.expert()
    obs, _ = env.reset(seed=5)
    expert.reset(5)
    for _ in range(steps):
        obs, *_ = env.step(expert.act(obs))
    return task, obs


def test_the_av_program_over_n_steps_is_the_expert_mpcs_model(monkeypatch):
    """Without a seed the expert MPC plans over the expected demand; the condensed program
    over the same N steps has the same optimal value (the same dynamics, landing times and
    costs), and at N = 1 it is the one-step FOP."""
    import scipy.optimize

    task, obs = _av_state()
    assert np.asarray(obs["arrivals"]).sum() > 0  # the landing of earlier flows matters
    seen = {}
    real = scipy.optimize.linprog

    def spy(*args, **kwargs):
        res = real(*args, **kwargs)
        seen["value"] = res.fun
        return res

    monkeypatch.setattr(scipy.optimize, "linprog", spy)  # tasks.av.mpc imports it per call
    expert = task.expert()
    expert.reset(None)
    expert.plan(obs)
    data, (BN, aN) = task.horizon_fop(obs, 3)
    alone = FOPData(c=data.c, H=data.H, b=data.b, lb=data.lb, ub=data.ub)
    result = FOP().solve(alone)
    assert result.ok and data.m == 3 * 2 * task.E
    assert float(data.c @ result.u) == pytest.approx(seen["value"], rel=1e-7, abs=1e-6)
    # the state after the last step: every vehicle of the plan where its last step leaves it
    assert BN.shape == (task.n, data.m) and np.all(aN + BN @ result.u >= -1e-7)
    one, (B1, a1) = task.horizon_fop(obs, 1)
    assert np.array_equal(one.c, task.fop(obs).c) and np.array_equal(B1, one.B)
    last, _ = task.horizon_fop(_av_state(steps=7)[1], 3)  # one step left in the episode
    assert last.m == 2 * task.E


def test_the_controllers_plan_over_their_horizon():
    """value-approx, inverse-mpc and impc-bilevel (the upper level over the two-step
    program, which applies its first step) with horizon 2 run every stage on AV; on the
    robot, with no multi-step FOP, the FOP's controllers refuse horizon 2 by name, and its
    own IPOPT controller plans over 3 steps."""
    from bench.core.registry import get_method, get_task
    from bench.engine.check import check_method

    for name in ("value-approx", "inverse-mpc", "impc-bilevel"):
        method = get_method(name)
        assert check_method(method, get_task("av"), {**method.test_params, "horizon": 2})
    method = get_method("inverse-mpc")  # the fitted stage cost tiles over the two steps
    assert check_method(method, get_task("av"), {**method.test_params, "horizon": 2,
                                                 "stage_cost": "diagonal"})
    from bench.engine.check import ContractError

    with pytest.raises(ContractError, match="horizon: 2 needs a multi-step model"):
        check_method(get_method("inverse-mpc"), get_task("robot"),  # its fit uses the FOP
                     {**get_method("inverse-mpc").test_params, "horizon": 2})
    with pytest.raises(ContractError, match="horizon: 2 needs a multi-step model"):
        check_method(get_method("value-approx"), get_task("robot"),
                     {**get_method("value-approx").test_params, "horizon": 2,
                      "controller": "fop"})
    method = get_method("value-approx")  # the robot's own controller plans over N steps
    assert check_method(method, get_task("robot"), {**method.test_params, "horizon": 3})


def test_the_robots_ipopt_controller_is_the_fops_qp_away_from_obstacles():
    """One step of the unicycle is linear in (v, w) at the current heading, so with no
    obstacle near (neither the discs nor the FOP's half-planes bind) IPOPT's controller and
    the QP decide alike; near an obstacle IPOPT keeps the exact disc, not the half-plane."""
    from methods.terminal import TerminalCostPolicy
    from tasks.robot import Robot
    from tasks.robot.env import split

    task = Robot()
    V = TerminalCost(np.diag([2.0, 1.0, 0.5]), np.array([0.3, 0.0, 0.0]))
    ipopt = task.terminal_controller(V, 1, 0.01, "task")
    qp = TerminalCostPolicy(task, V, 0.01)
    obs, _ = task.make_env(0).reset(seed=0)
    layout = split(obs)[1]
    assert layout.clearance(obs[:2]).min() > task.params["sensing"] * 0.5
    np.testing.assert_allclose(ipopt.act(obs), qp.act(obs), atol=1e-5)
    near = np.asarray(obs, dtype=float).copy()
    near[:3] = [layout.centres[0, 0] - layout.radii[0] - 0.15, layout.centres[0, 1], 0.0]
    u = ipopt.act(near)
    p1 = near[:2] + task.params["ts"] * u[0] * np.array([1.0, 0.0])
    gap = np.linalg.norm(p1 - layout.centres[0]) - layout.radii[0] - task.params["margin"]
    assert gap >= -1e-6 and ipopt.counters["fop_failures"] == 0


def test_value_approx_decreases_on_a_regulation_task_only():
    from bench.core.registry import get_method, get_task
    from bench.engine.check import ContractError, check_method

    method = get_method("value-approx")
    with pytest.raises(ContractError, match="decrease: task 'av' is no regulation task"):
        check_method(method, get_task("av"), {**method.test_params, "decrease": True})
    assert check_method(method, get_task("robot"),
                        {**method.test_params, "perturbed_states": 0, "decrease": True,
                         "terminal_form": "diagonal"})


def test_inverse_kkt_recovers_a_planted_stage_cost_with_the_terminal_cost():
    """Demos of min c'u + l||u||^2 + u'diag(R*)u + V*(a + Bu) over 0 <= u <= 1: with
    ``stage: diagonal`` the fit recovers R* beside Q* and q*; without it the residual stays
    well above 0; the controller with the fitted R reproduces the demos."""
    from methods.terminal import with_stage_cost

    rng = np.random.default_rng(5)
    B = rng.normal(size=(2, 3))
    V_true = TerminalCost(np.array([[1.5, 0.2], [0.2, 0.8]]), np.array([0.3, -0.2]))
    R_true = np.array([0.5, 0.0, 2.0])
    c = np.array([0.2, -0.1, 0.05])
    fop, l = FOP(l=0.01), 0.01
    demos, datas = [], []
    for _ in range(40):
        data = FOPData(c=c, B=B, a=rng.normal(size=2) * 2, lb=0.0, ub=1.0)
        planted = with_stage_cost(with_terminal_cost(data, V_true, np.eye(2), np.zeros(2),
                                                     False), R_true)
        u = fop.solve(planted).u
        demos.append(kkt_demo(data, u, np.eye(2), np.zeros(2)))
        datas.append((data, u))
    fit = fit_terminal_cost_kkt(demos, l, ridge=1e-10, stage="diagonal")
    np.testing.assert_allclose(fit.R, R_true, atol=1e-3)
    np.testing.assert_allclose(fit.V.Q, V_true.Q, rtol=1e-3, atol=1e-3)
    np.testing.assert_allclose(fit.V.q, V_true.q, atol=1e-3)
    assert fit.residual < 1e-6
    assert fit_terminal_cost_kkt(demos, l, ridge=1e-10).residual > 1e-3
    data, u = datas[0]
    again = fop.solve(with_stage_cost(with_terminal_cost(data, fit.V, np.eye(2), np.zeros(2),
                                                         False), fit.R)).u
    np.testing.assert_allclose(again, u, atol=1e-4)
    with pytest.raises(ValueError, match="stage_cost: 'full' is not one of"):
        fit_terminal_cost_kkt(demos, l, stage="full")


def test_the_terminal_cost_methods_take_bilevel_learneds_demo_parameters():
    """The same N and noise parameters as bilevel-learned, so that they are grid axes of
    every method; value-approx fitted on noisy demos runs every stage, reproducibly."""
    from bench.core.registry import get_method, get_task
    from bench.engine.check import check_method

    learned = get_method("bilevel-learned").parameters
    for name in ("value-approx", "inverse-mpc", "impc-bilevel"):
        params = get_method(name).parameters
        assert {"n_demos", "demo_noise"} <= set(params)
        assert params["demo_noise"] == learned["demo_noise"]
    method = get_method("value-approx")
    assert check_method(method, get_task("av"), {**method.test_params, "demo_noise": 0.2})
