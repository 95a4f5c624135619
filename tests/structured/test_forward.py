"""The forward FOP against known optima, a cvxpy reference, and its failure paths."""

import cvxpy as cp
import numpy as np
import pytest

from methods.structured import FOP, FOPData


def box_lp(**kw):
    return FOPData(c=[1.0, 2.0, 3.0], B=np.ones((1, 3)), relation="ge", lb=0.0, ub=1.0, **kw)


@pytest.mark.parametrize(
    ("xhat", "u", "objective"),
    [(1.0, [1, 0, 0], 1.0), (2.0, [1, 1, 0], 3.0), (2.5, [1, 1, 0.5], 4.5)],
)
def test_lp_known_optima(xhat, u, objective):
    res = FOP().solve(box_lp(), [xhat])
    assert res.status == "optimal"
    np.testing.assert_allclose(res.u, u, atol=1e-9)
    assert res.objective == pytest.approx(objective)


def test_relu_term_moves_the_lp_optimum():
    # max(2 u1 - 1, 0): u1 beyond 0.5 costs 1 + 2 = 3 > 2, so u2 fills first
    res = FOP(theta=[[2.0, 0.0, 0.0]], nu=[1.0]).solve(box_lp(), [2.0])
    np.testing.assert_allclose(res.u, [0.5, 1.0, 0.5], atol=1e-9)
    assert res.objective == pytest.approx(0.5 + 2.0 + 1.5)


def test_equality_subgoal():
    data = FOPData(c=[1.0, 2.0, 3.0], B=[[1.0, 1.0, 0.0]], relation="eq", lb=0.0, ub=1.0)
    np.testing.assert_allclose(FOP().solve(data, [1.5]).u, [1.0, 0.5, 0.0], atol=1e-9)


def test_qp_closed_form_with_stability_weight():
    data = FOPData(c=[-1.0, 1.0, 4.0], lb=-10.0, ub=[10.0, 10.0, 1.0])
    res = FOP(l=0.5).solve(data)  # u = clip(-c / (2 l))
    np.testing.assert_allclose(res.u, [1.0, -1.0, -4.0], atol=1e-7)


def test_soft_tracking_closed_form():
    rng = np.random.default_rng(0)
    B = rng.normal(size=(2, 4))
    xhat = rng.normal(size=2)
    data = FOPData(c=np.zeros(4), B=B, relation="soft", weight=3.0)
    res = FOP(l=0.1).solve(data, xhat)  # (2 w B'B + 2 l I) u = 2 w B'xhat
    expected = np.linalg.solve(6.0 * B.T @ B + 0.2 * np.eye(4), 6.0 * B.T @ xhat)
    np.testing.assert_allclose(res.u, expected, atol=1e-7)


def _reference(data, xhat, theta, nu, l):
    u = cp.Variable(data.m)
    Q, q = data.quadratic(xhat, l)
    Q = Q.toarray() if hasattr(Q, "toarray") else Q
    obj = 0.5 * cp.quad_form(u, Q, assume_PSD=True) + q @ u
    if theta is not None:
        obj += cp.sum(cp.pos(theta @ u - nu))
    G, h = data.inequalities(xhat)
    E, e = data.equalities(xhat)
    cons = ([G.toarray() @ u <= h] if G.shape[0] else []) + (
        [E.toarray() @ u == e] if E.shape[0] else [])
    prob = cp.Problem(cp.Minimize(obj), cons)
    prob.solve(solver="CLARABEL")
    return prob.value


@pytest.mark.parametrize("l", [0.0, 0.05])
@pytest.mark.parametrize("relation", ["ge", "eq", "le"])
def test_matches_a_cvxpy_reference_on_random_instances(l, relation):
    rng = np.random.default_rng(1)
    for _ in range(6):
        m, K = 8, 2
        theta, nu = rng.normal(size=(K, m)), rng.normal(size=K)
        data = FOPData(c=rng.uniform(-1, 1, m), B=rng.uniform(0, 1, (2, m)), relation=relation,
                       H=rng.normal(size=(3, m)), b=rng.uniform(1, 2, 3), lb=0.0, ub=1.0)
        xhat = data.subgoal_of(rng.uniform(0, 1, m))  # a reachable subgoal
        res = FOP(theta, nu, l=l).solve(data, xhat)
        assert res.status == "optimal", res
        ours = (data.c @ res.u + l * res.u @ res.u
                + np.maximum(theta @ res.u - nu, 0).sum())
        assert ours == pytest.approx(_reference(data, xhat, theta, nu, l), abs=1e-5)


@pytest.mark.parametrize("m", [8, 240])  # numpy assembly, then the sparse one
@pytest.mark.parametrize("relation", ["ge", "soft"])
def test_a_factored_low_rank_cost_solves_as_the_dense_one(m, relation):
    """1/2 ||F u||^2 kept factored (the solver lifts w = F u) gives the optimum of the same
    FOP with F'F folded into P, with ReLU terms, slack rows and repeated solves."""
    rng = np.random.default_rng(2)
    F = rng.normal(size=(3, m))
    theta, nu = rng.normal(size=(2, m)), rng.normal(size=2)
    lifted, dense = FOP(theta, nu, l=0.01), FOP(theta, nu, l=0.01)
    for _ in range(3):
        kw = dict(c=rng.uniform(-1, 1, m), B=rng.uniform(0, 1, (2, m)), relation=relation,
                  H=rng.normal(size=(3, m)), b=rng.uniform(1, 2, 3), lb=0.0, ub=1.0)
        with_f, with_p = FOPData(F=F, **kw), FOPData(P=F.T @ F, **kw)
        xhat = with_f.subgoal_of(rng.uniform(0, 1, m))
        a, b = lifted.solve(with_f, xhat), dense.solve(with_p, xhat)
        assert a.ok and b.ok and a.u.shape == (m,)
        assert lifted.objective(with_f, a.u, xhat) == pytest.approx(
            dense.objective(with_p, b.u, xhat), rel=1e-6, abs=1e-6)
        np.testing.assert_allclose(a.u, b.u, atol=1e-3)  # l = 0.01: |du|^2 <= dJ / l
    with pytest.raises(ValueError, match="FOPData.F: has 2 columns"):
        FOPData(c=np.zeros(3), F=np.ones((1, 2)))


def test_repeated_solves_reuse_the_model_and_stay_correct():
    fop = FOP()
    first = [fop.solve(box_lp(), [x]).u for x in (1.0, 2.0, 2.5, 1.0)]
    fresh = [FOP().solve(box_lp(), [x]).u for x in (1.0, 2.0, 2.5, 1.0)]
    np.testing.assert_allclose(first, fresh, atol=1e-9)
    other = FOPData(c=[3.0, 2.0, 1.0], B=np.ones((1, 3)), relation="ge", lb=0.0, ub=1.0)
    np.testing.assert_allclose(fop.solve(other, [1.0]).u, [0, 0, 1], atol=1e-9)
    batch = fop.solve_batch([box_lp(), other], [[2.0], [2.0]])
    np.testing.assert_allclose(batch[1].u, [0, 1, 1], atol=1e-9)


@pytest.mark.parametrize("l", [0.0, 0.1])
@pytest.mark.parametrize("relation", ["ge", "eq"])
def test_infeasible_subgoal_takes_the_slack_and_says_so(l, relation):
    data = FOPData(c=[1.0, 2.0, 3.0], B=np.ones((1, 3)), relation=relation, lb=0.0, ub=1.0)
    fop = FOP(l=l)
    res = fop.solve(data, [5.0])  # at most 3 is reachable
    assert res.status == "slack" and res.ok
    assert res.slack == pytest.approx(2.0, abs=1e-5)
    np.testing.assert_allclose(res.u, [1, 1, 1], atol=1e-5)
    assert fop.counters == {"fop_solves": 1, "fop_slack": 1, "fop_failures": 0}


@pytest.mark.parametrize("l", [0.0, 0.1])
def test_infeasible_hard_constraints_are_reported_and_counted(l):
    data = FOPData(c=[1.0, 1.0], H=[[1.0, 0.0]], b=[-1.0], lb=0.0, ub=1.0)  # u1 <= -1
    fop = FOP(l=l)
    res = fop.solve(data)
    assert res.status == "infeasible" and not res.ok and res.u is None
    assert fop.counters["fop_failures"] == 1
    assert fop.solve(FOPData(c=[1.0, 1.0], lb=0.0, ub=1.0)).status == "optimal"


@pytest.mark.parametrize(
    ("build", "needle"),
    [
        (lambda: FOPData(c=[1, 2], B=np.ones((1, 3))), "FOPData.B: has 3 columns"),
        (lambda: FOPData(c=[1, 2], lb=[1, 0], ub=[0, 1]), "FOPData.lb/ub: lb[0] = 1.0 > ub[0]"),
        (lambda: FOPData(c=[1, 2], relation="gt"), "FOPData.relation"),
        (lambda: FOPData(c=[1, 2], H=[[1, 0]]), "FOPData.b: needs 1 entries"),
        (lambda: FOP(theta=[[1, 2]], nu=[0, 1]), "nu: has 2 entries"),
        (lambda: FOP(l=-1.0), "l: the stability weight"),
        (lambda: FOP(theta=[[1, 2, 3]]).solve(FOPData(c=[1, 2])), "theta: has 3 columns"),
        (lambda: FOP().solve(box_lp(), [1.0, 2.0]), "xhat: has 2 entries"),
    ],
)
def test_bad_input_names_the_field(build, needle):
    with pytest.raises(ValueError, match=needle.replace("[", r"\[").replace("]", r"\]")):
        build()


def test_stalled_interior_point_falls_back_to_the_highs_qp(monkeypatch):
    import methods.structured.forward as forward

    class Stalled:
        def __init__(self, *args, **kwargs):
            pass

        def solve(self):
            return type("Sol", (), {"status": "InsufficientProgress", "x": [np.nan] * 5,
                                    "obj_val": np.nan})()

    monkeypatch.setattr(forward.clarabel, "DefaultSolver", Stalled)
    data = FOPData(c=[-1.0, 1.0, 4.0], lb=-10.0, ub=[10.0, 10.0, 1.0])
    res = FOP(theta=[[1.0, 0.0, 0.0]], nu=[5.0], l=0.5).solve(data)
    assert res.status == "optimal" and "HiGHS QP" in res.message
    np.testing.assert_allclose(res.u, [1.0, -1.0, -4.0], atol=1e-6)


def test_soft_tracking_with_a_weight_per_row():
    B = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    w = np.array([1.0, 4.0, 0.5])
    xhat = np.array([1.0, -1.0, 2.0])
    res = FOP(l=0.05).solve(FOPData(c=np.zeros(2), B=B, relation="soft", weight=w), xhat)
    W = np.diag(w)
    expected = np.linalg.solve(2 * B.T @ W @ B + 0.1 * np.eye(2), 2 * B.T @ W @ xhat)
    np.testing.assert_allclose(res.u, expected, atol=1e-7)
    with pytest.raises(ValueError, match="FOPData.weight: one number or 3"):
        FOPData(c=np.zeros(2), B=B, relation="soft", weight=[1.0, 2.0])


@pytest.mark.parametrize("task_name", ["av", "scim", "robot"])
def test_the_qp_without_its_fixed_variables_has_the_full_qp_s_solution(task_name):
    """Variables fixed by their bounds (lb = ub) are substituted before Clarabel: on each
    task's FOP, with ReLU terms and with a subgoal out of reach (slack), the solution and
    the objective are the full QP's to solver tolerance."""
    from bench.core import registry
    from methods.structured.forward import _ClarabelQP

    task = registry.get_task(task_name)()
    rng = np.random.default_rng(3)
    env = task.make_env(0)
    obs, _ = env.reset(seed=0)
    seen_fixed = False
    for _ in range(3):
        data = task.fop(obs)
        seen_fixed |= bool(np.any(np.asarray(data.lb) == np.asarray(data.ub)))
        theta = rng.normal(size=(2, data.m))
        nu = theta @ rng.uniform(0, 1, data.m)
        feasible = task.expert().act(obs) if hasattr(task, "expert") else None
        reach = data.subgoal_of(np.asarray(feasible, float).ravel()[:data.m]) \
            if feasible is not None and data.r else np.zeros(data.r)
        for xhat in (reach, reach * 3.0 + 1.0):  # reachable, then out of reach
            for with_terms in (False, True):
                results = []
                for eliminate in (True, False):
                    fop = FOP(theta if with_terms else None, nu if with_terms else None,
                              l=0.01, backend="clarabel")
                    fop._clarabel = _ClarabelQP(eliminate=eliminate)
                    results.append(fop.solve(data, xhat))
                short, full = results
                assert short.status == full.status, (short, full)
                if full.ok:
                    gap = abs(short.objective - full.objective)
                    assert gap <= 1e-6 * max(1.0, abs(full.objective)), (gap, full.objective)
                    # strong convexity (l = 0.01): l |du|^2 <= the objectives' gap, and
                    # each solve is within its own tolerance of the optimum
                    bound = np.sqrt(2 * (gap + 2e-8 * max(1.0, abs(full.objective))) / 0.01)
                    assert np.linalg.norm(short.u - full.u) <= bound
        obs, *_ = env.step(feasible if feasible is not None else env.action_space.sample())
    if task_name == "av":
        assert seen_fixed  # the AV FOP fixes some flows by their bounds
