"""Inverse optimization of the ReLU cost terms from expert demos (duality-gap form).

For demos {(data_t, xhat_t, u_t)} and the FOP of :mod:`tasks.fop` with
stability weight l, let g_t = q_t + Q_t u_t be the gradient of the smooth cost at u_t,
G_t u <= h_t every inequality (H rows, inequality subgoal rows, finite bounds) with slack
s_t = h_t - G_t u_t >= 0, and E_t u = e_t the equality rows. With multipliers z_kt in
[0, 1] (ReLU pieces), lambda_t >= 0 and w_t free, stationarity at u_t is

    g_t + G_t' lambda_t + E_t' w_t + sum_k z_kt theta_k = 0,

and after substituting it the duality gap reduces to

    eps_t = sum_k [tau_kt - z_kt (theta_k'u_t - nu_k)] + lambda_t's_t >= 0,
    tau_kt >= theta_k'u_t - nu_k,  tau_kt >= 0.

``fit_relu_cost`` minimizes sum_t eps_t^2 + rho sum_k ||theta_k||^2. The only nonconvex
terms are z_kt theta_k and z_kt nu_k; solvers: ``scip`` (exact, spatial branch and bound),
``alternating`` (convex steps with restarts), ``bigm`` (binary z, a MILP restriction).

Soft subgoal tracking with weights omega >= 0 and residual r_t = a + B u_t - xhat_t enters
as follows. Squared (omega_i r_i^2): its gradient 2 B' diag(omega) r_t is part of g_t.
L1 (omega_i |r_i|, the paper's relaxed subgoal): lifting r = s+ - s- with slacks priced
omega, the slacks' stationarity leaves multipliers mu_t with |mu_t| <= omega in

    g_t + ... + B' mu_t = 0,   eps_t = ... + omega'|r_t| - mu_t'r_t.

Where the FOP learns its weights (``FOPData.learn_weight``), omega is a variable shared by
the demos, with omega >= 0, ridge rho ||omega - omega_0||^2 towards the task's weights
omega_0; both forms stay linear in omega (the squared one adds 2 B' diag(r_t)
(omega - omega_0) to the stationarity), so no solver gains a nonconvex term.
"""

from __future__ import annotations

import time

import numpy as np

from methods.structured.inverse.alternating import gaps_given_theta
from methods.structured.inverse.model import (
    InverseResult,
    default_bounds,
    degenerate_reason,
    holdout_split,
    trivial_feasible_point,
)
from methods.structured.inverse.registry import SOLVERS, FitOptions
from methods.structured.terms import DemoTerms, InverseDataError, demo_terms
from tasks.fop import Demo


def fit_relu_cost(demos: list[Demo], K: int, rho: float = 1e-3, l: float = 0.0,
                  solver: str = "alternating", time_limit: float | None = None, seed: int = 0,
                  theta_bound: float | None = None, restarts: int = 8,
                  max_iter: int = 50, warm_start: bool = True,
                  max_descents: int | None = None,
                  node_limit: int | None = 100_000, holdout: float = 0.0,
                  scip_obbt: bool = True, lp_iterations: int | None = None,
                  tol: float = 1e-4, screen: int = 0) -> InverseResult:
    """Learn theta (K x m) and nu (K) from demos; see the module docstring for the model.

    ``solver``: ``scip`` (exact; warm-started by ``alternating`` unless ``warm_start`` is
    False), ``alternating`` or ``bigm`` (a MILP restriction under an L1 loss).

    Every solver stops on a deterministic budget (``alternating``: its starts, ``restarts``
    hops and ``max_iter`` steps a descent, at most ``max_descents`` descents, a descent
    stopping once a step lowers the loss by at most ``tol`` relative; ``screen`` > 0
    continues only the start that leads after that many steps; ``scip`` and
    ``bigm``: ``node_limit`` branch-and-bound nodes, one thread), so equal inputs give equal
    results on any machine load. ``time_limit`` (seconds, None: none) is a safety cap only:
    a solve that reaches it is marked ``time_capped`` (status ``time_limit``).
    ``scip_obbt`` False leaves out SCIP's optimization-based bound tightening (two LPs a
    bilinear variable at the root; the proof stays exact, its bounds only looser).
    ``lp_iterations`` (scip only; None: none) adds a budget of simplex iterations in all,
    for fits whose node LPs stall.

    ``holdout`` > 0 fits on the other demos and measures the forward error on that share of
    them, with and without the terms (``holdout_error``, ``holdout_error_original``); the
    result warns when the terms do not improve it, or when the demos cannot identify the
    terms at all (:func:`identifiability`).
    """
    options = FitOptions(seed=seed, restarts=restarts, max_iter=max_iter,
                         max_descents=max_descents, tol=tol, screen=screen,
                         node_limit=node_limit, time_limit=time_limit, warm_start=warm_start,
                         scip_obbt=scip_obbt, lp_iterations=lp_iterations)
    if not 0.0 <= holdout < 1.0:
        raise ValueError(f"holdout: the held-out share must be in [0, 1), got {holdout}")
    if holdout > 0 and len(demos) >= 2:
        return fit_with_holdout(demos, K, rho, l, solver, theta_bound, options, holdout)
    return fit(demos, K, rho, l, solver, theta_bound, options)


def check_inputs(demos: list[Demo], K: int, rho: float, solver: str,
                 options: FitOptions) -> None:
    """Refuse an unknown solver, K < 1, rho < 0, a negative tolerance, no demos or demos of
    different sizes, naming the argument."""
    if solver not in SOLVERS:
        raise ValueError(f"solver: {solver!r} is not one of {tuple(SOLVERS)}")
    if K < 1:
        raise ValueError(f"K: the number of ReLU terms must be at least 1, got {K}")
    if rho < 0:
        raise ValueError(f"rho: must be >= 0, got {rho}")
    if not options.tol >= 0:
        raise ValueError(f"tol: the descents' relative stopping decrease must be >= 0, "
                         f"got {options.tol}")
    if not demos:
        raise InverseDataError("demos: at least one demo is needed")
    m = demos[0].data.m
    for i, d in enumerate(demos):
        if d.data.m != m:
            raise InverseDataError(f"demos[{i}]: has {d.data.m} variables, demos[0] has {m}")


def fit(demos: list[Demo], K: int, rho: float, l: float, solver: str,
        theta_bound: float | None, options: FitOptions) -> InverseResult:
    """The fit on all of ``demos``: checked inputs, the degenerate case, the demos' terms
    and boxes, the named solver (:data:`~methods.structured.inverse.registry.SOLVERS`), and
    the identifiability warnings in front of the solver's own."""
    check_inputs(demos, K, rho, solver, options)
    t0 = time.perf_counter()
    reason = degenerate_reason(demos)
    if reason is not None:
        return InverseResult(theta=np.zeros((K, demos[0].data.m)), nu=np.zeros(K),
                             gaps=np.zeros(len(demos)), loss=0.0, solver=solver,
                             status="degenerate", solve_time_s=time.perf_counter() - t0,
                             message=reason)
    terms = demo_terms(demos, l)
    bounds = default_bounds(terms, theta_bound)
    warnings = identifiability(demos, terms, K)
    result = SOLVERS[solver](terms, K, rho, bounds, options)
    result.solve_time_s = time.perf_counter() - t0
    result.warnings = warnings + result.warnings
    return result


def fit_with_holdout(demos: list[Demo], K: int, rho: float, l: float, solver: str,
                     theta_bound: float | None, options: FitOptions,
                     holdout: float) -> InverseResult:
    """:func:`fit` on the demos outside a held-out share, then the forward error on the
    held-out ones with and without the terms, and a warning where the terms do not help."""
    fit_idx, held_idx = holdout_split(len(demos), holdout, options.seed)
    result = fit([demos[i] for i in fit_idx], K, rho, l, solver, theta_bound, options)
    if not result.ok:
        return result
    from methods.structured.metrics import forward_solutions

    held = [demos[i] for i in held_idx]
    target = np.stack([d.u for d in held])

    def error(theta, nu, weight) -> float:
        return float(np.nanmean(np.linalg.norm(
            forward_solutions(held, theta, nu, l, weight) - target, axis=1)))

    result.holdout_error = error(result.theta, result.nu, result.weight)
    result.holdout_error_original = error(None, None, None)
    if not result.holdout_error < result.holdout_error_original:
        result.warnings.append(
            f"on {len(held)} held-out demos the learned terms do not improve on the "
            f"original FOP (error {result.holdout_error:.3g} against "
            f"{result.holdout_error_original:.3g})")
    return result


def identifiability(demos: list[Demo], terms: list[DemoTerms], K: int) -> list[str]:
    """Warnings when the demos cannot identify the terms: if Proposition 3.6's trivial point
    (theta_k = -c/K, every piece on) already rationalizes every demo, a zero duality gap
    says nothing about whether the expert's cost was recovered."""
    if len(demos) < 2:
        return ["a single demo cannot identify the terms"]
    theta, nu = trivial_feasible_point(demos, K)
    gaps, _ = gaps_given_theta(terms, theta, nu)
    scale = 1.0 + max(float(np.abs(t.g).max(initial=0.0)) for t in terms)
    if np.all(np.isfinite(gaps)) and gaps.max() <= 1e-7 * scale:
        return ["the demos cannot identify the terms: Proposition 3.6's trivial point "
                f"(theta_k = -c/K) rationalizes every demo (max gap {gaps.max():.2g}), so a "
                "small loss does not show that the expert's cost was recovered; demos whose "
                "costs vary, or a held-out split (holdout > 0), tell"]
    return []
