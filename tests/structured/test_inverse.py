"""Inverse optimization: planted recovery per solver, Proposition 3.9, degeneracy, noise."""

import cvxpy as cp
import numpy as np
import pytest

from methods.structured import Demo, FOPData
from methods.structured.forward import FOP
from methods.structured.inverse import (
    InverseDataError,
    demo_terms,
    fit_relu_cost,
    gaps_given_theta,
    trivial_feasible_point,
)
from methods.structured.inverse.alternating import _bound_rows
from methods.structured.metrics import duality_gaps, forward_solutions
from methods.structured.planted import planted_instance

RHO = 1e-6


def _errors(planted, result):
    u_star = forward_solutions(planted.demos, result.theta, result.nu, planted.l)
    return np.linalg.norm(u_star - np.stack([d.u for d in planted.demos]), axis=1)


def _plain_errors(planted):
    return _errors(planted, type("R", (), {"theta": None, "nu": None})())


def test_planted_terms_have_zero_gap_and_random_terms_do_not():
    planted = planted_instance(6, 2, 8, seed=3)
    assert duality_gaps(planted.demos, planted.theta, planted.nu, planted.l).max() < 1e-4
    wrong = np.random.default_rng(0).normal(size=planted.theta.shape)
    assert duality_gaps(planted.demos, wrong, planted.nu, planted.l).max() > 1e-2


def test_trivial_feasible_point_of_proposition_3_6_has_zero_gaps():
    # an LP FOP (vertex demos) with one cost vector, the proposition's setting
    planted = planted_instance(5, 1, 6, seed=0, l=0.0, cost_noise=0.0)
    for K in (1, 3):
        theta, nu = trivial_feasible_point(planted.demos, K)
        gaps = duality_gaps(planted.demos, theta, nu, l=0.0)
        np.testing.assert_allclose(gaps, 0.0, atol=1e-6)


@pytest.mark.parametrize(("m", "K", "seed"), [(2, 1, 1), (4, 2, 1), (3, 3, 2)])
def test_exact_solver_recovers_planted_demos_and_proves_the_gap(m, K, seed):
    planted = planted_instance(m, K, 6, seed=seed)
    result = fit_relu_cost(planted.demos, K, rho=RHO, l=planted.l, solver="scip",
                           time_limit=60)
    # SCIP's own status: proven optimal, or stopped on its gap limit with the proof beside it
    assert result.status in ("optimal", "gap_limit"), result.message
    assert result.optimality_gap <= 1e-5
    assert result.lower_bound <= result.loss + 1e-9
    assert np.all(np.isfinite([result.lower_bound])) and abs(result.lower_bound) < 1e19
    assert _errors(planted, result).max() <= 0.02  # stated tolerance: 0.02 in each demo


def test_exact_solver_without_bound_tightening_proves_the_same_optimum():
    planted = planted_instance(4, 2, 6, seed=1)
    args = {"rho": RHO, "l": planted.l, "solver": "scip", "time_limit": 60}
    tight = fit_relu_cost(planted.demos, 2, **args)
    loose = fit_relu_cost(planted.demos, 2, scip_obbt=False, **args)
    assert loose.status in ("optimal", "gap_limit"), loose.message
    assert loose.optimality_gap <= 1e-5
    assert abs(loose.loss - tight.loss) <= 1e-5
    assert _errors(planted, loose).max() <= 0.02


@pytest.mark.parametrize(("m", "K", "T", "seed"),
                         [(2, 1, 6, 1), (10, 2, 8, 1), (30, 3, 8, 0), (50, 1, 10, 2)])
def test_alternating_recovers_planted_demos(m, K, T, seed):
    planted = planted_instance(m, K, T, seed=seed)
    result = fit_relu_cost(planted.demos, K, rho=RHO, l=planted.l, solver="alternating",
                           restarts=6, time_limit=120)
    assert result.status == "feasible" and result.ok
    errors = _errors(planted, result)
    # stated tolerance for the heuristic: within Proposition 3.9's bound in every demo and,
    # on average, at most a quarter of the distance of the FOP without learned terms
    assert errors.max() <= np.sqrt(result.eps0 / planted.l) + 1e-3
    assert errors.mean() <= 0.25 * _plain_errors(planted).mean()


def test_eliminating_the_bound_multipliers_keeps_every_minimal_gap():
    # the convex steps solve each bound's multiplier out with its stationarity row; the
    # minimal gaps must equal those of the textbook form that keeps every multiplier
    planted = planted_instance(6, 2, 5, seed=2)
    terms = demo_terms(planted.demos, planted.l)
    assert all(_bound_rows(d)[0].size == d.free.size for d in terms)  # both bounds on all
    theta = np.random.default_rng(1).normal(size=planted.theta.shape)
    nu = planted.nu + 0.1
    gaps = gaps_given_theta(terms, theta, nu)[0]
    for d, gap in zip(terms, gaps, strict=True):
        z, lam = cp.Variable(theta.shape[0]), cp.Variable(d.G.shape[0], nonneg=True)
        a = theta @ d.u - nu
        textbook = cp.Problem(cp.Minimize(np.maximum(a, 0).sum() - a @ z + d.s @ lam),
                              [d.g + theta[:, d.free].T @ z + d.G.T @ lam == 0, z >= 0, z <= 1])
        textbook.solve(solver="CLARABEL")
        assert gap == pytest.approx(textbook.value, abs=1e-6)
    assert gaps.max() > 1e-2  # wrong terms: the gaps the comparison covers are not all zero


@pytest.mark.parametrize(("m", "K", "seed"), [(2, 1, 2), (10, 2, 2)])
def test_bigm_restriction_is_labelled_and_improves_on_no_terms(m, K, seed):
    planted = planted_instance(m, K, 8, seed=seed)
    result = fit_relu_cost(planted.demos, K, rho=RHO, l=planted.l, solver="bigm",
                           time_limit=60)
    assert result.restriction and "restriction" in result.message
    assert result.ok
    assert set(np.unique(result.z)) <= {0.0, 1.0}
    assert _errors(planted, result).mean() <= 0.5 * _plain_errors(planted).mean()


@pytest.mark.parametrize("solver", ["scip", "alternating", "bigm"])
def test_proposition_3_9_bound_holds_on_learned_solutions(solver):
    planted = planted_instance(4, 2, 6, seed=5)
    result = fit_relu_cost(planted.demos, 2, rho=RHO, l=planted.l, solver=solver,
                           time_limit=60, restarts=2)
    assert result.ok
    # eps_t of the learned terms, minimized over the multipliers (what the bound needs)
    gaps = duality_gaps(planted.demos, result.theta, result.nu, planted.l)
    bound = np.sqrt(gaps.max() / planted.l)
    assert _errors(planted, result).max() <= bound + 1e-4


def test_degenerate_subgoal_is_flagged_not_returned_as_success():
    rng = np.random.default_rng(0)
    demos = []
    for _ in range(4):
        u = rng.uniform(0, 1, 3)
        data = FOPData(c=rng.uniform(1, 2, 3), B=np.eye(3), relation="eq", lb=0.0, ub=1.0)
        demos.append(Demo(data, data.subgoal_of(u), u))
    result = fit_relu_cost(demos, 2, l=0.05, solver="alternating")
    assert result.status == "degenerate" and not result.ok
    assert "pins u" in result.message
    np.testing.assert_array_equal(result.theta, 0.0)


def _project(v, data, xhat):
    x = cp.Variable(v.size)
    cp.Problem(cp.Minimize(cp.sum_squares(x - v)),
               [x >= data.lb, x <= data.ub, cp.sum(x) >= xhat[0]]).solve(solver="CLARABEL")
    return np.clip(x.value, data.lb, data.ub)


def test_learned_fop_denoises_noisy_demos():
    planted = planted_instance(10, 1, 30, seed=4)
    rng = np.random.default_rng(0)
    noisy = []
    for d in planted.demos:
        v = _project(d.u + rng.normal(scale=0.1, size=d.u.size), d.data, d.xhat)
        noisy.append(Demo(d.data, d.xhat, v))
    result = fit_relu_cost(noisy, 1, rho=1e-4, l=planted.l, solver="alternating", restarts=4)
    clean = np.stack([d.u for d in planted.demos])
    learned = forward_solutions(planted.demos, result.theta, result.nu, planted.l)
    noisy_u = np.stack([d.u for d in noisy])
    assert np.linalg.norm(learned - clean, axis=1).mean() < np.linalg.norm(
        noisy_u - clean, axis=1).mean()


def test_demo_that_violates_its_constraints_is_refused_by_index():
    planted = planted_instance(3, 1, 4, seed=0)
    bad = planted.demos[2]
    planted.demos[2] = Demo(bad.data, bad.xhat, bad.u + 2.0)  # above the upper bound 1
    with pytest.raises(InverseDataError, match=r"demos\[2\]: the action violates"):
        fit_relu_cost(planted.demos, 1, l=planted.l)


@pytest.mark.parametrize(("kwargs", "needle"), [({"solver": "gurobi"}, "solver"),
                                                ({"K": 0}, "K: the number"),
                                                ({"rho": -1.0}, "rho"),
                                                ({"tol": -1e-3}, "tol: the descents'")])
def test_bad_arguments_name_the_field(kwargs, needle):
    planted = planted_instance(3, 1, 4, seed=0)
    args = {"K": 1, **kwargs}
    with pytest.raises(ValueError, match=needle):
        fit_relu_cost(planted.demos, l=planted.l, **args)


def test_a_looser_descent_tolerance_ends_every_descent_sooner():
    # tol = 1 stops a descent at its second step (no step lowers a loss >= 0 by more than
    # all of it); tol = 0 runs the steps until one no longer lowers the loss
    planted = planted_instance(10, 2, 8, seed=1)
    kwargs = {"rho": RHO, "l": planted.l, "restarts": 0, "seed": 3}
    loose = fit_relu_cost(planted.demos, 2, tol=1.0, **kwargs)
    tight = fit_relu_cost(planted.demos, 2, tol=0.0, **kwargs)
    assert loose.ok and tight.ok
    assert len(loose.history) <= 2
    assert len(tight.history) > 2
    assert tight.loss <= loose.loss


def test_same_seed_same_terms():
    planted = planted_instance(5, 2, 6, seed=1)
    a = fit_relu_cost(planted.demos, 2, rho=RHO, l=planted.l, restarts=3, seed=7)
    b = fit_relu_cost(planted.demos, 2, rho=RHO, l=planted.l, restarts=3, seed=7)
    np.testing.assert_array_equal(a.theta, b.theta)
    assert FOP(a.theta, a.nu, l=planted.l).solve(planted.demos[0].data,
                                                 planted.demos[0].xhat).ok


@pytest.mark.parametrize("solver", ["scip", "alternating"])
def test_equality_subgoal_with_freedom_is_learned(solver):
    # 1'u = xhat pins only the total: the ReLU terms decide how it is split
    planted = planted_instance(4, 1, 6, seed=0, relation="eq")
    result = fit_relu_cost(planted.demos, 1, rho=RHO, l=planted.l, solver=solver,
                           time_limit=30)
    assert result.ok
    assert _errors(planted, result).max() <= 0.02
    assert _plain_errors(planted).mean() > 0.5


def test_diagnostics_count_the_terms_active_on_every_demo_and_give_the_bound():
    from methods.structured.inverse import always_active, diagnostics

    planted = planted_instance(4, 2, 6, seed=5)
    result = fit_relu_cost(planted.demos, 2, rho=RHO, l=planted.l, restarts=1)
    d = diagnostics(result, planted.demos, planted.l)
    assert d["solver"] == "alternating" and d["demos"] == 6 and d["terms"] == 2
    assert d["distance_bound"] == pytest.approx(np.sqrt(result.eps0 / planted.l))
    assert np.isnan(d["optimality_gap"]) and d["time_capped"] is False
    U = np.stack([x.u for x in planted.demos])
    on_everywhere = np.vstack([np.ones(4), -np.ones(4)])  # +1'u - nu > 0 on every demo
    nu = np.array([(U @ on_everywhere[0]).min() - 1.0, (U @ on_everywhere[1]).max() + 1.0])
    assert always_active(on_everywhere, nu, planted.demos) == 1  # the second is never on


def test_scip_reports_recomputed_gaps_and_returns_its_warm_start_when_it_finds_nothing():
    from methods.structured import inverse
    from methods.structured.inverse import demo_terms

    planted = planted_instance(3, 1, 6, seed=2)
    result = fit_relu_cost(planted.demos, 1, rho=RHO, l=planted.l, solver="scip",
                           node_limit=50)
    recomputed = inverse.gaps_given_theta(demo_terms(planted.demos, planted.l), result.theta,
                                          result.nu)[0]
    np.testing.assert_allclose(result.gaps, recomputed, atol=1e-9)
    assert not np.isfinite(result.relative_gap) or abs(result.relative_gap) < 1e19
    # a node budget of one and no time to search: SCIP may find nothing better than its warm
    # start, which is then returned (never theta = 0 labelled failed)
    tiny = fit_relu_cost(planted.demos, 1, rho=RHO, l=planted.l, solver="scip", node_limit=1)
    warm = fit_relu_cost(planted.demos, 1, rho=RHO, l=planted.l, solver="alternating")
    assert tiny.ok and tiny.loss <= warm.loss + 1e-12


def test_the_warm_start_enters_scip_whole_at_its_own_loss():
    """Every variable at the warm start, inside SCIP's boxes: the same loss, no completion."""
    from methods.structured.inverse import default_bounds, demo_terms
    from methods.structured.inverse.scip import _full_start

    planted = planted_instance(8, 2, 8, seed=1)
    terms = demo_terms(planted.demos, planted.l)
    warm = fit_relu_cost(planted.demos, 2, rho=RHO, l=planted.l, solver="alternating",
                         theta_bound=2.0)
    bounds = default_bounds(terms, 2.0)
    values = _full_start(terms, 2, RHO, bounds, warm, None)
    assert values is not None
    np.testing.assert_allclose(values["objective"], warm.loss, rtol=1e-5, atol=1e-8)
    np.testing.assert_allclose([values[f"theta_{k}_{j}"] for k in range(2)
                                for j in range(terms[0].m)], warm.theta.ravel())
    assert all(0.0 <= values[f"z_{t}_{k}"] <= 1.0 for t in range(len(terms)) for k in range(2))


def test_scip_stops_on_its_simplex_budget_at_the_same_point_every_time():
    from methods.structured.inverse import default_bounds, demo_terms
    from methods.structured.inverse.scip import solve_scip

    planted = planted_instance(30, 3, 8, seed=0)
    terms = demo_terms(planted.demos, planted.l)
    runs = [solve_scip(terms, 3, RHO, default_bounds(terms, 1.0), lp_iterations=100)
            for _ in range(2)]
    for result in runs:  # the budget, not the clock: never marked capped
        assert "lpiterlimit" in result.message and not result.time_capped, result.message
        assert result.status in ("node_limit", "failed")
    assert runs[0].message == runs[1].message
    np.testing.assert_array_equal(runs[0].theta, runs[1].theta)
    free = solve_scip(terms, 3, RHO, default_bounds(terms, 1.0), node_limit=5)
    assert "lpiterlimit" not in free.message


def test_scip_marks_a_wall_clock_cap_and_keeps_its_bound_when_it_found_no_solution():
    from methods.structured.inverse import default_bounds, demo_terms
    from methods.structured.inverse.scip import solve_scip

    planted = planted_instance(30, 3, 8, seed=0)
    terms = demo_terms(planted.demos, planted.l)
    result = solve_scip(terms, 3, RHO, default_bounds(terms, 1.0), time_limit=1e-3)
    assert not result.ok and result.time_capped, result.message
    assert not np.isfinite(result.lower_bound) or result.lower_bound >= 0.0


def test_demos_that_cannot_identify_the_terms_are_warned_about_and_a_holdout_shows_it():
    # LP FOP with the same cost in every demo, only the subgoal varies: Proposition 3.6's
    # trivial point rationalizes everything
    rng = np.random.default_rng(0)
    data = FOPData(c=[1.0, 2.0, 3.0], B=[[1.0, 1.0, 1.0]], relation="ge", lb=0.0, ub=1.0)
    demos = []
    for _ in range(8):
        u = rng.uniform(0, 1, size=3)
        demos.append(Demo(data, [float(u.sum())], u))
    result = fit_relu_cost(demos, 1, rho=RHO, l=0.0, holdout=0.25, seed=1)
    assert any("cannot identify" in w for w in result.warnings)
    assert np.isfinite(result.holdout_error) and np.isfinite(result.holdout_error_original)
    planted = planted_instance(4, 1, 10, seed=0)
    good = fit_relu_cost(planted.demos, 1, rho=RHO, l=planted.l, holdout=0.2, seed=1)
    assert not good.warnings and good.holdout_error < good.holdout_error_original


def test_a_demo_without_a_subgoal_needs_no_placeholder_and_the_fop_has_its_objective():
    data = FOPData(c=[1.0, -1.0], lb=0.0, ub=1.0)
    demo = Demo(data, u=[0.0, 1.0])
    assert demo.xhat.size == 0
    fop = FOP(theta=[[0.0, 2.0]], nu=[1.0], l=0.5)
    # c'u + l||u||^2 + max(2 u2 - 1, 0) at u = (0, 1): -1 + 0.5 + 1
    assert fop.objective(data, demo.u) == pytest.approx(0.5)
    with pytest.raises(ValueError, match="Demo.u"):
        Demo(data)


def _counted_theta_steps(monkeypatch) -> list[int]:
    from methods.structured.inverse import alternating

    calls = [0]
    solve = alternating._ThetaStep.solve

    def counted(self, z):
        calls[0] += 1
        return solve(self, z)

    monkeypatch.setattr(alternating._ThetaStep, "solve", counted)
    return calls


@pytest.mark.parametrize("screen", [1, 3])
def test_a_screen_continues_only_the_start_that_leads_after_its_steps(monkeypatch, screen):
    from methods.structured.inverse import alternating, default_bounds

    # three planted terms fitted with two: the four starts end apart, after 5 to 30 steps
    planted = planted_instance(8, 3, 12, seed=0)
    terms = demo_terms(planted.demos, planted.l)
    bounds = default_bounds(terms, None)
    args = {"restarts": 0, "tol": 1e-6, "max_iter": 30}
    calls = _counted_theta_steps(monkeypatch)
    full = alternating.solve_alternating(terms, 2, RHO, bounds, **args)
    unscreened, calls[0] = calls[0], 0
    result = alternating.solve_alternating(terms, 2, RHO, bounds, screen=screen, **args)
    screened = calls[0]
    # every start on its own, to its end: the screen continues the leader after `screen`
    # steps, the others stop there and still count as candidates
    ts, zs = alternating._ThetaStep(terms, 2, RHO, bounds), alternating._ZStep(terms, 2)
    histories = []
    for z0 in alternating.initial_starts(terms, 2):
        d = alternating._Descent(z0, ts, zs, terms, RHO, args["max_iter"], args["tol"])
        while d.step():
            pass
        histories.append(d.history)
    assert len(histories) == 4 and min(len(h) for h in histories) > screen
    at_screen = [h[screen - 1] for h in histories]
    lead = int(np.argmin(at_screen))
    assert result.loss == pytest.approx(
        min(histories[lead][-1], *(at_screen[i] for i in range(4) if i != lead)), rel=1e-9)
    assert screened == 3 * screen + len(histories[lead])
    assert unscreened == sum(len(h) for h in histories) > screened
    assert full.loss == pytest.approx(min(h[-1] for h in histories), rel=1e-9)
    assert "screened at" in result.message and "screened" not in full.message


def test_the_starts_are_the_rank_1_init_its_half_open_copy_the_rank_K_init_and_one_half():
    from methods.structured.inverse.alternating import initial_starts, residual_init

    planted = planted_instance(8, 3, 12, seed=0)
    terms = demo_terms(planted.demos, planted.l)
    one, spare, full, half = initial_starts(terms, 2)
    np.testing.assert_array_equal(one, residual_init(terms, 2, rank=1))
    np.testing.assert_array_equal(spare[:, :1], one[:, :1])
    assert np.all(spare[:, 1:] == 0.5)
    np.testing.assert_array_equal(full, residual_init(terms, 2, rank=2))
    assert half.shape == (len(terms), 2) and np.all(half == 0.5)


def test_a_negative_screen_is_refused_naming_it():
    planted = planted_instance(3, 1, 4, seed=0)
    with pytest.raises(ValueError, match="screen"):
        fit_relu_cost(planted.demos, 1, l=planted.l, screen=-1)


def test_the_identifiability_check_and_the_descents_share_one_compiled_z_step(monkeypatch):
    """The z-step problem depends on the demos and K alone: the fit compiles it once for
    its identifiability check and every descent, and its gaps are those of a fresh one."""
    from methods.structured.inverse import alternating

    planted = planted_instance(8, 2, 10, seed=1)
    built = []
    original = alternating._ZStep.__init__

    def counting(self, *args, **kwargs):
        built.append(1)
        original(self, *args, **kwargs)

    monkeypatch.setattr(alternating._ZStep, "__init__", counting)
    result = fit_relu_cost(planted.demos, K=2, l=planted.l, solver="alternating",
                           restarts=1, max_iter=5)
    assert len(built) == 1
    terms = demo_terms(planted.demos, planted.l)
    shared = alternating.z_step(terms, result.theta, result.nu)
    fresh = alternating._ZStep(terms, 2).solve(result.theta, result.nu)
    np.testing.assert_array_equal(shared[0], fresh[0])
