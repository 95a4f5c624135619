"""A labelled ablation: binary z with big-M, a MILP under an L1 loss on HiGHS.

**This is a restriction of the exact model**, not a solution method for it: with z in
{0, 1} a ReLU piece is either off or fully on at every demo, so an expert action that sits
on a kink (theta_k'u_t = nu_k, which needs a fractional subgradient z_kt) cannot be
rationalized with a zero gap. Products are linearized exactly for binary z:
p_kt = z_kt theta_k and q_kt = z_kt a_kt with a_kt = theta_k'u_t - nu_k, via
|p| <= M z, |p - theta| <= M (1 - z). The loss is sum_t eps_t + rho sum |theta| (+ rho
sum |omega - omega_0| where the tracking weights are learned).
"""

from __future__ import annotations

import time

import cvxpy as cp
import numpy as np

from methods.structured.forward import new_highs
from methods.structured.inverse.model import Bounds, InverseResult, loss_of
from methods.structured.inverse.registry import FitOptions
from methods.structured.terms import DemoTerms, learns_weight, tracking_cvxpy


def solve_bigm(terms: list[DemoTerms], K: int, rho: float, bounds: Bounds,
               time_limit: float | None = None,
               node_limit: int | None = 100_000) -> InverseResult:
    """Solve the big-M MILP restriction; ``restriction=True`` in the result says so.

    HiGHS runs with a fixed seed and ``node_limit`` branch-and-bound nodes (deterministic);
    ``time_limit`` is a safety cap whose hit is reported (``time_capped``).
    """
    t0 = time.perf_counter()
    T, m = len(terms), terms[0].m
    M = bounds.theta
    theta = cp.Variable((K, m))
    nu = cp.Variable(K)
    z = cp.Variable((T, K), boolean=True)
    cons = [cp.abs(theta) <= M, cp.abs(nu) <= bounds.nu]
    omega, ridge = None, cp.sum(cp.abs(theta))
    if learns_weight(terms):
        omega = cp.Variable(terms[0].weight.size, nonneg=True)
        cons.append(omega <= bounds.omega)
        ridge = ridge + cp.sum(cp.abs(omega - terms[0].weight))
    eps = []
    for t, d in enumerate(terms):
        amax = bounds.theta * float(np.abs(d.u).sum()) + bounds.nu
        a = theta @ d.u - nu
        tau = cp.Variable(K, nonneg=True)
        p = cp.Variable((K, m))  # z_kt theta_k
        q = cp.Variable(K)  # z_kt a_kt
        zt = z[t]
        cons += [tau >= a,
                 p <= M * cp.reshape(zt, (K, 1), order="C") @ np.ones((1, m)),
                 p >= -M * cp.reshape(zt, (K, 1), order="C") @ np.ones((1, m)),
                 p - theta <= M * cp.reshape(1 - zt, (K, 1), order="C") @ np.ones((1, m)),
                 p - theta >= -M * cp.reshape(1 - zt, (K, 1), order="C") @ np.ones((1, m)),
                 cp.abs(q) <= amax * zt, cp.abs(q - a) <= amax * (1 - zt)]
        stat = d.g + cp.sum(p, axis=0)[d.free]
        gap = cp.sum(tau) - cp.sum(q)
        if d.G.shape[0]:
            lam = cp.Variable(d.G.shape[0], nonneg=True)
            cons.append(lam <= bounds.lam)
            stat = stat + d.G.T @ lam
            gap = gap + d.s @ lam
        if d.E.shape[0]:
            w = cp.Variable(d.E.shape[0])
            cons.append(cp.abs(w) <= bounds.w)
            stat = stat + d.E.T @ w
        add_stat, add_gap, more = tracking_cvxpy(d, d.weight if omega is None else omega)
        stat, gap = stat + add_stat, gap + add_gap
        cons += more
        cons.append(stat == 0)
        eps.append(gap)
    eps_vec = cp.hstack(eps)
    cons.append(eps_vec >= 0)
    problem = cp.Problem(cp.Minimize(cp.sum(eps_vec) + rho * ridge), cons)
    try:
        # HiGHS's MIP search is deterministic for a fixed random seed (its threads option
        # cannot be changed once the process's scheduler runs, so it is left alone)
        options: dict = {"random_seed": 0}
        if node_limit is not None:
            options["mip_max_nodes"] = int(node_limit)
        if time_limit is not None:
            options["time_limit"] = float(time_limit)
        new_highs()  # the process's first HiGHS instance prints a banner: make it muted
        problem.solve(solver="HIGHS", **options)
    except cp.SolverError as err:
        return InverseResult(theta=np.zeros((K, m)), nu=np.zeros(K), gaps=np.full(T, np.nan),
                             loss=float("nan"), solver="bigm", status="failed",
                             solve_time_s=time.perf_counter() - t0, restriction=True,
                             message=f"HiGHS failed: {err}")
    if theta.value is None:
        return InverseResult(theta=np.zeros((K, m)), nu=np.zeros(K), gaps=np.full(T, np.nan),
                             loss=float("nan"), solver="bigm", status="failed",
                             solve_time_s=time.perf_counter() - t0, restriction=True,
                             message=f"HiGHS status {problem.status}")
    th, nv = np.asarray(theta.value), np.asarray(nu.value)
    gaps = np.maximum(np.asarray(eps_vec.value), 0.0)
    om = None if omega is None else np.maximum(np.asarray(omega.value), 0.0)
    elapsed = time.perf_counter() - t0
    capped = problem.status != "optimal" and time_limit is not None and elapsed >= time_limit
    status = "optimal" if problem.status == "optimal" else (
        "time_limit" if capped else "node_limit")
    shift = None if om is None else om - terms[0].weight
    return InverseResult(theta=th, nu=nv, gaps=gaps, loss=loss_of(gaps, th, rho, shift),
                         weight=om,
                         solver="bigm", status=status, solve_time_s=time.perf_counter() - t0,
                         restriction=True, time_capped=capped, z=np.round(np.asarray(z.value)),
                         message="binary-z big-M MILP under an L1 loss: a restriction of the "
                                 f"exact model (HiGHS status {problem.status})")


def solve(terms: list[DemoTerms], K: int, rho: float, bounds: Bounds,
          options: FitOptions) -> InverseResult:
    """The registry's entry: :func:`solve_bigm` with the fit's node budget and cap."""
    return solve_bigm(terms, K, rho, bounds, time_limit=options.time_limit,
                      node_limit=options.node_limit)
