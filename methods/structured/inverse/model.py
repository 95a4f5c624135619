"""The inverse problem's types and the helpers every solver shares: the boxes of the
exact model (:class:`Bounds`), the result (:class:`InverseResult`), the loss and the
diagnostics a report reads. No solver is imported here (:mod:`.registry` has them).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from methods.structured.terms import DemoTerms
from tasks.fop import Demo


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
