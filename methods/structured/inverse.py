"""Inverse optimization of the ReLU cost terms from expert demos (duality-gap form).

For demos {(data_t, xhat_t, u_t)} and the FOP of :mod:`methods.structured.data` with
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
from dataclasses import dataclass, field

import numpy as np

from methods.structured.data import Demo
from methods.structured.terms import (
    DemoTerms,
    InverseDataError,
    demo_terms,
)

SOLVERS = ("scip", "alternating", "bigm")
@dataclass
class Bounds:
    """Finite boxes on theta, nu and the multipliers (spatial B&B needs them)."""

    theta: float
    nu: float
    lam: float
    w: float
    omega: float = float("inf")
    """Learned tracking weights lie in [0, omega]."""


def default_bounds(terms: list[DemoTerms], theta_bound: float | None) -> Bounds:
    """theta in [-B, B] with B = 10 max(1, |g|_inf) unless given; the others follow;
    learned tracking weights in [0, 10 max(1, |g|_inf, omega_0)]."""
    gmax = max(1.0, max(np.abs(t.g).max(initial=0.0) for t in terms))
    theta = float(theta_bound) if theta_bound is not None else 10.0 * gmax
    umax = max(1.0, max(np.abs(t.u).sum() for t in terms))
    lam = 10.0 * (gmax + theta) * max(1, len(terms[0].u))
    prior = terms[0].weight
    omega = 10.0 * max(gmax, 0.0 if prior is None else float(prior.max(initial=0.0)))
    return Bounds(theta=theta, nu=theta * umax, lam=lam, w=lam, omega=omega)


@dataclass
class InverseResult:
    """Learned ReLU terms and how good and how certain they are.

    ``status``: ``optimal`` (proven, SCIP's own status), ``gap_limit`` (SCIP stopped on its
    absolute or relative gap limit: see both gaps), ``node_limit`` (the deterministic
    branch-and-bound budget, nodes or SCIP's simplex iterations, ran out: best found, gap
    below), ``time_limit`` (the
    wall-clock safety cap was reached: a truncated result, ``time_capped``),
    ``feasible`` (a heuristic's best point within its deterministic budget),
    ``degenerate`` (the data cannot identify theta: see
    ``message``), ``failed``. ``gaps`` are the per-demo duality gaps eps_t at the solution;
    ``loss`` = sum eps_t^2 + rho sum ||theta_k||^2. ``optimality_gap`` is the absolute gap
    between the best solution and the proven lower bound (exact solver only).
    """

    theta: np.ndarray
    nu: np.ndarray
    gaps: np.ndarray
    loss: float
    solver: str
    status: str
    solve_time_s: float
    lower_bound: float = float("nan")
    optimality_gap: float = float("nan")
    relative_gap: float = float("nan")
    restriction: bool = False
    time_capped: bool = False
    message: str = ""
    z: np.ndarray | None = None
    weight: np.ndarray | None = None
    """The learned tracking weights omega (one per subgoal row), where the FOP learns them."""
    history: list[float] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    """Why a small loss may not mean recovered terms (see :func:`identifiability`)."""
    holdout_error: float = float("nan")
    """Mean ||u*_t - u_t|| on the held-out demos (``holdout`` > 0), with the terms..."""
    holdout_error_original: float = float("nan")
    """... and without them (the original FOP)."""

    @property
    def ok(self) -> bool:
        return self.status in ("optimal", "gap_limit", "node_limit", "time_limit", "feasible")

    @property
    def eps0(self) -> float:
        """max_t eps_t: Proposition 3.9 bounds ||u* - u_t|| by sqrt(eps0 / l)."""
        return float(self.gaps.max(initial=0.0))


def always_active(theta: np.ndarray, nu: np.ndarray, demos: list[Demo],
                  tol: float = 1e-9) -> int:
    """How many ReLU pieces are strictly active (theta_k'u_t > nu_k) on every demo: on the
    demos' region such a piece is a plain linear correction theta_k'u of the cost."""
    if not demos or theta.size == 0:
        return 0
    U = np.stack([d.u for d in demos])
    a = U @ np.atleast_2d(theta).T - nu
    return int(np.sum(np.all(a > tol, axis=0)))


def diagnostics(result: InverseResult, demos: list[Demo], l: float) -> dict[str, float | str]:
    """What a report needs to judge a fit: solver, status, loss, eps0 = max_t eps_t, the
    proven optimality gap (exact solvers), Proposition 3.9's bound sqrt(eps0 / l) on
    ||u*_t - u_t||, the pieces active on every demo and the demos used."""
    eps0 = result.eps0 if np.all(np.isfinite(result.gaps)) else float("nan")
    bound = float(np.sqrt(eps0 / l)) if l > 0 and np.isfinite(eps0) else float("nan")
    return {"solver": result.solver, "status": result.status, "loss": float(result.loss),
            "eps0": eps0, "optimality_gap": float(result.optimality_gap),
            "distance_bound": bound, "terms": int(np.atleast_2d(result.theta).shape[0]),
            "always_active": always_active(result.theta, result.nu, demos),
            "demos": len(demos), "solve_time_s": float(result.solve_time_s),
            "time_capped": bool(result.time_capped),
            "warning": "; ".join(result.warnings) if result.warnings else None}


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


def holdout_split(n: int, fraction: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """(fit, held-out) demo indices: ``fraction`` of n (at least one, at most n - 1) held out
    at random from ``seed``."""
    k = min(n - 1, max(1, round(fraction * n)))
    held = np.sort(np.random.default_rng(seed).choice(n, size=k, replace=False))
    return np.setdiff1d(np.arange(n), held), held


def loss_of(gaps: np.ndarray, theta: np.ndarray, rho: float,
            weight_shift: np.ndarray | None = None) -> float:
    """sum_t eps_t^2 + rho sum_k ||theta_k||^2 (+ rho ||omega - omega_0||^2 where the
    tracking weights are learned)."""
    ridge = np.sum(theta**2) + (0.0 if weight_shift is None else np.sum(weight_shift**2))
    return float(np.sum(gaps**2) + rho * ridge)


def trivial_feasible_point(demos: list[Demo], K: int) -> tuple[np.ndarray, np.ndarray]:
    """Proposition 3.6: with z = 1, lambda = 0, w = 0, theta_k = -c/K, nu_k = min_t theta_k'u_t
    every demo of an LP FOP (l = 0, constant c) has zero duality gap."""
    c = np.mean([d.data.c for d in demos], axis=0)
    theta = np.tile(-c / K, (K, 1))
    nu = np.array([min(float(theta[k] @ d.u) for d in demos) for k in range(K)])
    return theta, nu


def degenerate_reason(demos: list[Demo]) -> str | None:
    """Why the demos cannot identify theta, or None. The subgoal equality pins u in every demo
    (B of full column rank): any theta rationalizes the data and theta = 0 wins."""
    if demos and all(d.data.pins_u() for d in demos):
        return ("the subgoal equality a + B u = xhat pins u in every demo (B has full column "
                "rank), so theta = 0 already has zero loss and nothing can be learned; expose "
                "a subgoal that leaves freedom (an inequality, or soft tracking)")
    return None


def gaps_given_theta(terms: list[DemoTerms], theta: np.ndarray, nu: np.ndarray,
                     bounds: Bounds | None = None,
                     weight: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Per-demo minimal duality gap for fixed (theta, nu) and tracking weights (``weight``;
    None: the task's): min eps_t over z, lambda, w.

    Returns (gaps, z). Each demo is a small QP (min eps_t^2, which has the same minimizer).
    """
    from methods.structured.alternating import z_step

    return z_step(terms, theta, nu, bounds, weight)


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
    if not 0.0 <= holdout < 1.0:
        raise ValueError(f"holdout: the held-out share must be in [0, 1), got {holdout}")
    if holdout > 0 and len(demos) >= 2:
        fit_idx, held_idx = holdout_split(len(demos), holdout, seed)
        result = fit_relu_cost([demos[i] for i in fit_idx], K, rho=rho, l=l, solver=solver,
                               time_limit=time_limit, seed=seed, theta_bound=theta_bound,
                               restarts=restarts, max_iter=max_iter, warm_start=warm_start,
                               max_descents=max_descents, node_limit=node_limit,
                               scip_obbt=scip_obbt, lp_iterations=lp_iterations, tol=tol,
                               screen=screen)
        if result.ok:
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
    if solver not in SOLVERS:
        raise ValueError(f"solver: {solver!r} is not one of {SOLVERS}")
    if K < 1:
        raise ValueError(f"K: the number of ReLU terms must be at least 1, got {K}")
    if rho < 0:
        raise ValueError(f"rho: must be >= 0, got {rho}")
    if not tol >= 0:
        raise ValueError(f"tol: the descents' relative stopping decrease must be >= 0, "
                         f"got {tol}")
    if not demos:
        raise InverseDataError("demos: at least one demo is needed")
    m = demos[0].data.m
    for i, d in enumerate(demos):
        if d.data.m != m:
            raise InverseDataError(f"demos[{i}]: has {d.data.m} variables, demos[0] has {m}")
    t0 = time.perf_counter()
    reason = degenerate_reason(demos)
    if reason is not None:
        return InverseResult(theta=np.zeros((K, m)), nu=np.zeros(K),
                             gaps=np.zeros(len(demos)), loss=0.0, solver=solver,
                             status="degenerate", solve_time_s=time.perf_counter() - t0,
                             message=reason)
    terms = demo_terms(demos, l)
    bounds = default_bounds(terms, theta_bound)
    warnings = identifiability(demos, terms, K)
    heuristic = {"seed": seed, "restarts": restarts, "max_iter": max_iter,
                 "max_descents": max_descents, "tol": tol, "screen": screen}
    if solver == "alternating":
        from methods.structured.alternating import solve_alternating

        result = solve_alternating(terms, K, rho, bounds, time_limit=time_limit, **heuristic)
    elif solver == "bigm":
        from methods.structured.bigm import solve_bigm

        result = solve_bigm(terms, K, rho, bounds, time_limit=time_limit, node_limit=node_limit)
    else:
        from methods.structured.scip import solve_scip

        start = None
        if warm_start:
            from methods.structured.alternating import solve_alternating

            start = solve_alternating(terms, K, rho, bounds, time_limit=time_limit, **heuristic)
        remaining = None
        if time_limit is not None:
            remaining = max(1.0, time_limit - (time.perf_counter() - t0))
        result = solve_scip(terms, K, rho, bounds, time_limit=remaining, start=start,
                            node_limit=node_limit, obbt=scip_obbt,
                            lp_iterations=lp_iterations)
        result.time_capped = result.time_capped or bool(start is not None and start.time_capped)
        if start is not None and start.ok and (not result.ok or result.loss > start.loss):
            # SCIP found nothing (or nothing as good) within its budget: the warm start is
            # the best point known; keep SCIP's lower bound, which still holds
            why = "found no solution" if not result.ok else (
                f"returned loss {result.loss:.6g}, worse than its warm start's")
            start.message = (f"SCIP {why} ({result.message}); the alternating warm start is "
                             f"returned ({start.message})")
            start.lower_bound = result.lower_bound
            start.optimality_gap = (max(start.loss - result.lower_bound, 0.0)
                                    if np.isfinite(result.lower_bound) else float("nan"))
            start.time_capped = result.time_capped
            if result.ok:  # a point at least as good as SCIP's: SCIP's proof covers it
                start.status = result.status
                start.relative_gap = result.relative_gap
            start.solver = "scip"
            result = start
    result.solve_time_s = time.perf_counter() - t0
    result.warnings = warnings + result.warnings
    return result
