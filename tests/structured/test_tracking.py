"""Soft subgoal tracking: the L1 penalty (the paper's relaxed subgoal) and tracking weights
that the inverse problem estimates."""

from __future__ import annotations

import cvxpy as cp
import numpy as np
import pytest

from methods.structured import FOP, Demo, FOPData
from methods.structured.inverse import demo_terms, fit_relu_cost, gaps_given_theta

B = np.array([[1.0, 1.0, 1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0, 1.0, 1.0]])
L = 0.05


def _data(c: np.ndarray, weight, tracking: str = "l1", learn: bool = False) -> FOPData:
    return FOPData(c=c, B=B, a=np.zeros(2), relation="soft", weight=weight, tracking=tracking,
                   learn_weight=learn, lb=0.0, ub=2.0)


def _direct(c, weight, xhat, tracking, l, theta=None, nu=None) -> tuple[np.ndarray, float]:
    """The same FOP written out in cvxpy: the reference optimum."""
    u = cp.Variable(6)
    r = B @ u - xhat
    track = (weight @ cp.abs(r) if tracking == "l1" else weight @ cp.square(r))
    cost = c @ u + l * cp.sum_squares(u) + track
    if theta is not None:
        cost = cost + cp.sum(cp.pos(theta @ u - nu))
    problem = cp.Problem(cp.Minimize(cost), [u >= 0, u <= 2])
    problem.solve(solver="CLARABEL")
    return np.asarray(u.value), float(problem.value)


@pytest.mark.parametrize("l", [0.0, L])  # an LP (HiGHS) and a QP (Clarabel)
@pytest.mark.parametrize("tracking", ["l1", "squared"])
def test_soft_tracking_fop_matches_the_problem_written_out(tracking, l):
    rng = np.random.default_rng(3)
    theta, nu = rng.normal(size=(1, 6)), np.array([0.3])
    fop = FOP(theta, nu, l=l)
    for _ in range(5):
        c = rng.uniform(0.5, 1.5, size=6)
        weight, xhat = np.array([0.8, 1.6]), rng.uniform(1.0, 5.0, size=2)
        res = fop.solve(_data(c, weight, tracking), xhat)
        assert res.status == "optimal"  # a tracked miss is a cost, not a failed subgoal
        _, best = _direct(c, weight, xhat, tracking, l, theta, nu)
        assert fop.objective(_data(c, weight, tracking), res.u, xhat) == pytest.approx(
            best - (0.0 if tracking == "l1" else float(weight @ xhat**2)), abs=1e-5)


def test_l1_tracking_is_exact_above_the_marginal_cost_and_trades_below_it():
    c, xhat = np.full(6, 1.0), np.array([3.0, 3.0])
    high = FOP().solve(_data(c, np.array([5.0, 5.0])), xhat).u
    low = FOP().solve(_data(c, np.array([0.5, 0.5])), xhat).u
    np.testing.assert_allclose(B @ high, xhat, atol=1e-7)  # exact penalty: the subgoal is met
    np.testing.assert_allclose(low, 0.0, atol=1e-7)  # every unit costs more than its miss


def test_learned_weights_replace_the_datas_in_the_forward_problem():
    c, xhat = np.full(6, 1.0), np.array([3.0, 3.0])
    data = _data(c, np.array([0.5, 0.5]), learn=True)
    u = FOP(weight=np.array([5.0, 0.5])).solve(data, xhat).u
    np.testing.assert_allclose(B @ u, [3.0, 0.0], atol=1e-7)
    with pytest.raises(ValueError, match="weight: has 3 entries"):
        FOP(weight=np.ones(3)).solve(data, xhat)


def _demos(weight_true, tracking: str, prior, learn: bool, T: int = 10,
           seed: int = 0) -> list[Demo]:
    """Expert decisions of the FOP with the true tracking weights, labelled with the data
    the learner sees (the prior weights)."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(T):
        c = rng.uniform(0.5, 1.5, size=6)
        xhat = rng.uniform(1.0, 5.0, size=2)
        u, _ = _direct(c, np.asarray(weight_true), xhat, tracking, L)
        u = np.clip(u, 0.0, 2.0)
        out.append(Demo(_data(c, prior, tracking, learn), xhat, u))
    return out


@pytest.mark.parametrize("tracking", ["l1", "squared"])
def test_true_tracking_weights_rationalize_the_demos_and_the_prior_does_not(tracking):
    true, prior = np.array([0.8, 1.1]), np.array([1.4, 1.4])
    demos = _demos(true, tracking, prior, learn=False)
    zero = (np.zeros((1, 6)), np.zeros(1))
    right = gaps_given_theta(demo_terms(_demos(true, tracking, true, False), L), *zero)[0]
    wrong = gaps_given_theta(demo_terms(demos, L), *zero)[0]
    assert right.max() < 1e-6
    assert wrong.max() > 1e-2


@pytest.mark.parametrize("solver", ["alternating", "scip", "bigm"])
@pytest.mark.parametrize("tracking", ["l1", "squared"])
def test_inverse_problem_recovers_planted_tracking_weights(tracking, solver):
    """ReLU terms held at ~0 (theta_bound), the weights alone must explain the demos."""
    true, prior = np.array([0.8, 1.1]), np.array([1.4, 1.4])
    demos = _demos(true, tracking, prior, learn=True)
    result = fit_relu_cost(demos, K=1, l=L, solver=solver, theta_bound=1e-6, restarts=0,
                           node_limit=2000, rho=1e-6)
    assert result.ok
    assert result.weight is not None
    np.testing.assert_allclose(result.weight, true, atol=0.05 if solver != "bigm" else 0.1)
    fixed = fit_relu_cost(_demos(true, tracking, prior, learn=False), K=1, l=L,
                          solver=solver, theta_bound=1e-6, restarts=0, node_limit=2000,
                          rho=1e-6)
    assert fixed.weight is None
    assert result.loss < 0.1 * fixed.loss


def test_learned_weights_reproduce_the_demos_forward():
    true, prior = np.array([0.8, 1.1]), np.array([1.4, 1.4])
    demos = _demos(true, "l1", prior, learn=True)
    result = fit_relu_cost(demos, K=1, l=L, theta_bound=1e-6, restarts=0, rho=1e-6)
    learned = FOP(result.theta, result.nu, l=L, weight=result.weight)
    prior_fop = FOP(l=L)
    err = lambda fop: np.mean([np.linalg.norm(fop.solve(d.data, d.xhat).u - d.u)  # noqa: E731
                               for d in demos])
    assert err(learned) < 0.05
    assert err(prior_fop) > 5 * err(learned)


def test_learning_weights_needs_a_soft_subgoal():
    with pytest.raises(ValueError, match="learn_weight"):
        FOPData(c=np.ones(2), B=np.ones((1, 2)), relation="eq", learn_weight=True)
    with pytest.raises(ValueError, match="tracking"):
        FOPData(c=np.ones(2), B=np.ones((1, 2)), relation="soft", tracking="huber")


@pytest.mark.parametrize("tracking", ["l1", "squared"])
def test_gradient_learning_moves_the_weights_towards_the_planted_ones(tracking):
    from methods.structured.gradient import fit_relu_cost_gradient

    true, prior = np.array([0.8, 1.1]), np.array([1.4, 1.4])
    demos = _demos(true, tracking, prior, learn=True, T=6)
    result = fit_relu_cost_gradient(demos, K=1, l=L, epochs=60, lr=0.05, init_scale=1e-4)
    assert result.weight is not None
    assert np.all(np.abs(result.weight - true) < 0.5 * np.abs(prior - true))
