"""Alternating convex steps for the inverse problem: a fast warm start and fallback at scale.

Fixing z makes the problem a convex QP in (theta, nu, lambda, w, tau, eps) (the theta
step); fixing (theta, nu) makes it a QP in (z, lambda, w, eps) with tau_kt = max(a_kt, 0),
a_kt = theta_k'u_t - nu_k (the z step). Both minimize the same objective over a block, so
the loss never increases; restarts from different z escape poor local minima. Both
steps are cvxpy problems with parameters (DPP), compiled once and re-solved with Clarabel.
The multipliers lambda and w are left unbounded here (the boxes only serve the exact
solver's branch and bound), which keeps the steps small.
"""

from __future__ import annotations

import time

import cvxpy as cp
import numpy as np

from methods.structured.inverse.model import Bounds, InverseResult, loss_of
from methods.structured.inverse.registry import FitOptions
from methods.structured.solvers import CLARABEL
from methods.structured.terms import DemoTerms, learns_weight, tracking_cvxpy


def _bound_rows(d: DemoTerms) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The rows of G with a single entry (bounds), one per variable: (variables, rows,
    entries)."""
    G = d.G.tocsr()
    single = np.flatnonzero(np.diff(G.indptr) == 1)
    variables, first = np.unique(G.indices[G.indptr[single]], return_index=True)
    rows = single[first]
    return variables, rows, G.data[G.indptr[rows]]


def _dual_feasibility(d: DemoTerms, stat, gap, cons: list, omega=None):
    """Add a demo's stationarity to ``cons`` and return its gap with the multipliers.

    G'lambda and E'w join the stationarity residual, lambda's s'lambda the gap (lambda >= 0,
    w free), and the tracking terms with weights ``omega`` (None: the task's). A row r of G
    with a single entry c on variable j (a bound) has its multiplier in row j alone, so
    lambda_r = -(the rest of row j) / c: row j is eliminated with lambda_r, and lambda_r >= 0
    becomes an inequality on the rest. The optimum is the same, and the KKT system of the
    steps about half as large where most variables have bounds (AV's theta step at 100
    demos: 32193 rows against 65595).
    """
    bounded, rows, entries = _bound_rows(d)
    others = np.setdiff1d(np.arange(d.G.shape[0]), rows)
    if others.size:
        lam = cp.Variable(others.size, nonneg=True)
        stat = stat + d.G[others].T @ lam
        gap = gap + d.s[others] @ lam
    if d.E.shape[0]:
        stat = stat + d.E.T @ cp.Variable(d.E.shape[0])
    add_stat, add_gap, more = tracking_cvxpy(d, d.weight if omega is None else omega)
    cons += more
    stat, gap = stat + add_stat, gap + add_gap
    if bounded.size:
        lam_bound = cp.multiply(-1.0 / entries, stat[bounded])
        cons.append(lam_bound >= 0)
        gap = gap + d.s[rows] @ lam_bound
    rest = np.setdiff1d(np.arange(d.free.size), bounded)
    if rest.size:
        cons.append(stat[rest] == 0)
    return gap


class _ZStep:
    """min sum_t eps_t over z in [0,1], lambda >= 0, w for fixed theta (parameters)."""

    def __init__(self, terms: list[DemoTerms], K: int) -> None:
        T, m = len(terms), terms[0].m
        self.theta = cp.Parameter((K, m))
        self.a = cp.Parameter((T, K))
        self.tau = cp.Parameter((T, K), nonneg=True)
        self.z = cp.Variable((T, K))
        self.omega = (cp.Parameter(terms[0].weight.size, nonneg=True)
                      if learns_weight(terms) else None)
        eps, cons = [], [self.z >= 0, self.z <= 1]
        for t, d in enumerate(terms):
            stat = d.g + self.theta[:, d.free].T @ self.z[t]
            gap = cp.sum(self.tau[t]) - self.a[t] @ self.z[t]
            eps.append(_dual_feasibility(d, stat, gap, cons, self.omega))
        self.eps = cp.hstack(eps)
        # eps_t >= 0 at every feasible point and the demos decouple for fixed theta, so
        # min sum eps_t has the minimizer of min sum eps_t^2: an LP, solved more accurately
        self.problem = cp.Problem(cp.Minimize(cp.sum(self.eps)), cons)
        self.u = np.stack([d.u for d in terms])

    def solve(self, theta: np.ndarray, nu: np.ndarray,
              omega: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray] | None:
        a = self.u @ theta.T - nu
        self.theta.value, self.a.value, self.tau.value = theta, a, np.maximum(a, 0.0)
        if self.omega is not None:
            self.omega.value = np.maximum(omega, 0.0)
        try:
            self.problem.solve(**CLARABEL)
        except cp.SolverError:
            return None
        if self.problem.status not in ("optimal", "optimal_inaccurate"):
            return None
        return np.maximum(np.asarray(self.eps.value), 0.0), np.clip(self.z.value, 0, 1)


class _ThetaStep:
    """min sum_t eps_t^2 + rho ||theta||^2 over (theta, nu, tau, lambda, w) for fixed z."""

    def __init__(self, terms: list[DemoTerms], K: int, rho: float, bounds: Bounds) -> None:
        T, m = len(terms), terms[0].m
        self.zp = cp.Parameter((T, K), nonneg=True)
        self.theta = cp.Variable((K, m))
        self.nu = cp.Variable(K)
        tau = cp.Variable((T, K), nonneg=True)
        cons = [cp.abs(self.theta) <= bounds.theta, cp.abs(self.nu) <= bounds.nu]
        self.omega = None
        ridge = cp.sum_squares(self.theta)
        if learns_weight(terms):
            self.omega = cp.Variable(terms[0].weight.size, nonneg=True)
            cons.append(self.omega <= bounds.omega)
            ridge = ridge + cp.sum_squares(self.omega - terms[0].weight)
        eps = []
        for t, d in enumerate(terms):
            a_t = self.theta @ d.u - self.nu
            cons.append(tau[t] >= a_t)
            stat = d.g + self.theta[:, d.free].T @ self.zp[t]
            gap = cp.sum(tau[t]) - self.zp[t] @ a_t
            eps.append(_dual_feasibility(d, stat, gap, cons, self.omega))
        self.eps = cp.hstack(eps)
        objective = cp.sum_squares(self.eps) + rho * ridge
        self.problem = cp.Problem(cp.Minimize(objective), cons)

    def solve(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray | None] | None:
        self.zp.value = z
        try:
            self.problem.solve(**CLARABEL)
        except cp.SolverError:
            return None
        if self.problem.status not in ("optimal", "optimal_inaccurate"):
            return None
        omega = None if self.omega is None else np.maximum(np.asarray(self.omega.value), 0.0)
        return np.asarray(self.theta.value), np.asarray(self.nu.value), omega


_Z_SOLVER: list = []
"""The last compiled z-step problem with its (terms, K): the fit's identifiability check and
its descents solve the same problem (its bounds are no part of it), compiled once."""


def z_solver_for(terms: list[DemoTerms], K: int) -> _ZStep:
    """The z-step problem of these demo terms (the same list) and K, compiled once."""
    if _Z_SOLVER and _Z_SOLVER[0] is terms and _Z_SOLVER[1] == K:
        return _Z_SOLVER[2]
    solver = _ZStep(terms, K)
    _Z_SOLVER[:] = [terms, K, solver]
    return solver


def z_step(terms: list[DemoTerms], theta: np.ndarray, nu: np.ndarray,
           bounds: Bounds | None = None,
           weight: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Per-demo minimal duality gaps and the multipliers z for fixed (theta, nu) and
    tracking weights (``weight``; None: the task's)."""
    theta = np.atleast_2d(theta)
    if weight is None and learns_weight(terms):
        weight = terms[0].weight
    out = z_solver_for(terms, theta.shape[0]).solve(theta, nu, weight)
    if out is None:
        return np.full(len(terms), np.inf), np.zeros((len(terms), theta.shape[0]))
    return out


def residual_init(terms: list[DemoTerms], K: int, rank: int | None = None,
                  active_tol: float = 1e-6) -> np.ndarray | None:
    """z0 from the gradient each demo leaves unexplained by its active constraints.

    Per demo, r_t = -(g_t + G_t'lambda_t + E_t'w_t) with lambda_t >= 0 on the rows active
    at u_t (complementary slackness) and the smallest ||r_t||^2 is the subgradient the ReLU
    terms must supply: r_t = sum_k z_kt theta_k. A rank-``rank`` (<= K) factorization
    R ~ Z Theta with 0 <= Z <= 1, the other columns zero, gives the starting z.
    """
    rows, cons = [], []
    m = terms[0].m
    for d in terms:
        stat = d.g
        active = np.flatnonzero(d.s <= active_tol * (1.0 + np.abs(d.s).max(initial=0.0)))
        if active.size:
            stat = stat + d.G[active].T @ cp.Variable(active.size, nonneg=True)
        if d.E.shape[0]:
            stat = stat + d.E.T @ cp.Variable(d.E.shape[0])
        if d.M is not None:  # L1 tracking: multipliers within the task's weights
            mu = cp.Variable(d.M.shape[0])
            stat = stat + d.M.T @ mu
            cons += [mu <= d.weight, -mu <= d.weight]
        rows.append(-stat if isinstance(stat, cp.Expression) else cp.Constant(-stat))
    frees = [d.free for d in terms]
    problem = cp.Problem(cp.Minimize(cp.sum([cp.sum_squares(r) for r in rows])), cons)
    try:
        problem.solve(**CLARABEL)
    except cp.SolverError:
        return None
    if any(r.value is None for r in rows):
        return None
    R = np.zeros((len(terms), m))  # in the whole space; fixed variables carry no residual
    for t, (free, row) in enumerate(zip(frees, rows, strict=True)):
        R[t, free] = np.asarray(row.value)
    if not np.any(np.abs(R) > 1e-9):
        return np.zeros((len(terms), K))
    U, S, Vt = np.linalg.svd(R, full_matrices=False)
    k_eff = min(K if rank is None else rank, S.size)
    Z = np.zeros((len(terms), K))
    for k in range(k_eff):
        col = U[:, k] * S[k]
        Z[:, k] = col if col.sum() >= 0 else -col
    Z = np.maximum(Z, 0.0)
    for _ in range(20):  # alternating non-negative least squares, Z >= 0
        theta = np.linalg.lstsq(Z[:, :k_eff], R, rcond=None)[0]
        Z[:, :k_eff] = np.maximum(np.linalg.lstsq(theta.T, R.T, rcond=None)[0].T, 0.0)
    scale = Z.max(axis=0)
    scale[scale == 0] = 1.0
    return np.clip(Z / scale, 0.0, 1.0)


class _Descent:
    """One alternating descent from z0, advanced a step (a theta step, then a z step) at a
    time. It ends when a step fails, after ``max_iter`` steps, or once a step lowers the loss
    by at most ``tol`` of it; each step is a function of z alone, so descents interleave."""

    def __init__(self, z0: np.ndarray, theta_step: _ThetaStep, z_solver: _ZStep,
                 terms: list[DemoTerms], rho: float, max_iter: int, tol: float) -> None:
        self.z, self.theta_step, self.z_solver = z0, theta_step, z_solver
        self.terms, self.rho, self.max_iter, self.tol = terms, rho, max_iter, tol
        self.history: list[float] = []
        self.theta = self.nu = self.gaps = self.omega = None
        self.done = max_iter < 1

    def step(self) -> bool:
        """Take one step; False when the descent had already ended or this step failed."""
        if self.done:
            return False
        step = self.theta_step.solve(self.z)
        zs = None if step is None else self.z_solver.solve(*step)
        if zs is None:
            self.done = True
            return False
        self.theta, self.nu, self.omega = step
        self.gaps, self.z = zs
        h = self.history
        h.append(loss_of(self.gaps, self.theta, self.rho, None if self.omega is None
                         else self.omega - self.terms[0].weight))
        self.done = (len(h) >= self.max_iter
                     or (len(h) > 1 and h[-2] - h[-1] <= self.tol * max(1.0, h[-2])))
        return True

    def result(self) -> InverseResult | None:
        """The descent's current point (None before its first step)."""
        if not self.history:
            return None
        return InverseResult(theta=self.theta, nu=self.nu, gaps=self.gaps,
                             loss=self.history[-1], solver="alternating", status="feasible",
                             solve_time_s=0.0, z=self.z, weight=self.omega,
                             history=list(self.history))


def initial_starts(terms: list[DemoTerms], K: int) -> list[np.ndarray]:
    """The descents' starting z: :func:`residual_init` at rank 1 (the other pieces closed,
    then half open) and at rank K, then z = 1/2."""
    starts = []
    for rank in sorted({1, K}):
        z = residual_init(terms, K, rank=rank)
        if z is not None:
            starts.append(z)
            if rank < K:  # the unused pieces half open, so that they can still move
                spare = z.copy()
                spare[:, rank:] = 0.5
                starts.append(spare)
    starts.append(np.full((len(terms), K), 0.5))
    return starts


def solve_alternating(terms: list[DemoTerms], K: int, rho: float, bounds: Bounds,
                      seed: int = 0, restarts: int = 8, max_iter: int = 50,
                      time_limit: float | None = None, tol: float = 1e-4,
                      hop_scale: float = 0.3, max_descents: int | None = None,
                      screen: int = 0) -> InverseResult:
    """Alternating descent from several starts, then basin hopping.

    Starts: z0 of :func:`residual_init` (rank 1 with the other pieces closed and half open,
    and rank K) and z0 = 1/2. ``screen`` > 0 descends every start that many steps and
    continues only the one with the lowest loss then (successive halving to one; the same
    result as 0 whenever the start that leads after ``screen`` steps is the one that ends
    lowest); 0 descends every start to its end. Then ``restarts`` hops: the best z so far
    plus Gaussian noise of std ``hop_scale``, clipped to [0, 1], descended again; the best
    point is kept. ``max_descents`` caps starts plus hops (the first starts are kept).

    The budget is deterministic (starts, screen, hops, ``max_iter`` steps a descent), so the
    result is a function of the data and the seed alone. ``time_limit`` is only a safety cap:
    reaching it stops early and the result says so (``status = "time_limit"``,
    ``time_capped``), never silently.
    """
    if screen < 0:
        raise ValueError(f"screen: the steps each start descends before the screen must be "
                         f">= 0, got {screen}")
    t0 = time.perf_counter()
    cap = float("inf") if time_limit is None else float(time_limit)
    capped = False
    rng = np.random.default_rng(seed)
    T = len(terms)
    theta_step = _ThetaStep(terms, K, rho, bounds)
    z_solver = z_solver_for(terms, K)

    def descent(z0: np.ndarray) -> _Descent:
        return _Descent(z0, theta_step, z_solver, terms, rho, max_iter, tol)

    def advance(d: _Descent, steps: float = float("inf")) -> None:
        """Up to ``steps`` more steps of ``d``, stopping at the safety cap."""
        nonlocal capped
        taken = 0
        while taken < steps and d.step():
            taken += 1
            if not d.done and time.perf_counter() - t0 > cap:  # more was to come
                capped = True
                return

    starts = initial_starts(terms, K)
    hops = max(0, restarts)
    if max_descents is not None:
        starts = starts[:max(1, max_descents)]
        hops = min(hops, max(0, max_descents - len(starts)))
    total = len(starts) + hops
    screened = screen > 0 and len(starts) > 1
    runs: list[_Descent] = []

    def out_of_time(r: int) -> bool:
        """The safety cap, checked between descents while more are to come."""
        nonlocal capped
        if capped or (r + 1 < total and time.perf_counter() - t0 > cap):
            capped = True
        return capped

    def best_so_far() -> InverseResult | None:
        results = [res for d in runs if (res := d.result()) is not None]
        return min(results, key=lambda res: res.loss) if results else None

    for r, z0 in enumerate(starts):
        runs.append(descent(z0))
        advance(runs[-1], screen if screened else float("inf"))
        if out_of_time(r):
            break
    if screened and not capped:
        moving = [d for d in runs if d.history]
        if moving:
            advance(min(moving, key=lambda d: d.history[-1]))
            out_of_time(len(starts) - 1)
    for r in range(len(starts), total):
        if capped:
            break
        best = best_so_far()
        if best is not None:
            z0 = np.clip(best.z + rng.normal(scale=hop_scale, size=best.z.shape), 0.0, 1.0)
        else:
            z0 = rng.uniform(size=(T, K))
        runs.append(descent(z0))
        advance(runs[-1])
        if out_of_time(r):
            break
    best = best_so_far()
    if best is None:
        m = terms[0].m
        return InverseResult(theta=np.zeros((K, m)), nu=np.zeros(K), gaps=np.full(T, np.nan),
                             loss=float("nan"), solver="alternating", status="failed",
                             solve_time_s=time.perf_counter() - t0,
                             message="every convex step failed (see the solver log)")
    how = (f"{len(starts)} starts screened at {screen} steps, the lowest continued"
           if screened else f"{len(starts)} starts")
    best.message = f"best of {len(runs)} of {total} descents ({how}, {hops} hops)"
    if capped:
        best.status, best.time_capped = "time_limit", True
        best.message += f"; stopped at the wall-clock safety cap of {cap:g} s"
    return best


def gaps_given_theta(terms: list[DemoTerms], theta: np.ndarray, nu: np.ndarray,
                     bounds: Bounds | None = None,
                     weight: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Per-demo minimal duality gap for fixed (theta, nu) and tracking weights (``weight``;
    None: the task's): min eps_t over z, lambda, w.

    Returns (gaps, z). Each demo is a small QP (min eps_t^2, which has the same minimizer).
    """
    return z_step(terms, theta, nu, bounds, weight)


def solve(terms: list[DemoTerms], K: int, rho: float, bounds: Bounds,
          options: FitOptions) -> InverseResult:
    """The registry's entry: :func:`solve_alternating` with the fit's options."""
    return solve_alternating(terms, K, rho, bounds, time_limit=options.time_limit,
                             seed=options.seed, restarts=options.restarts,
                             max_iter=options.max_iter, max_descents=options.max_descents,
                             tol=options.tol, screen=options.screen)
