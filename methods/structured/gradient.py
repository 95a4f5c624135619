"""The ReLU terms learned by gradient through the FOP (bi-level-cvxpy).

The FOP with its smooth part written as 1/2 ||L_t u||^2 + q_t'u (L_t'L_t = Q_t) is a
cvxpylayers ``CvxpyLayer`` whose parameters are the demo's data and (theta, nu):

    u*(theta) = argmin 1/2 ||L u||^2 + q'u + 1't [+ omega'phi(r)]
                s.t. t >= theta u - nu, t >= 0, G u <= h, E u = e [, r = B u - (xhat - a)],

with the soft tracking in brackets (phi = |.| or (.)^2, priced by the weights omega), and
theta, nu (and omega, where the FOP learns its weights) minimize mean_t ||u*_t - u_t||^2
with Adam. Parameter @ Variable keeps it DPP. Demos of equal shapes are solved as one
batch. Deterministic for a seed.
"""

from __future__ import annotations

import time

import cvxpy as cp
import numpy as np
import torch
from cvxpylayers.torch import CvxpyLayer

from methods.structured.inverse import (
    InverseDataError,
    InverseResult,
    demo_terms,
    gaps_given_theta,
    loss_of,
)
from methods.structured.solvers import CLARABEL_THREADS
from tasks.fop import Demo, is_zero


def _factor(Q: np.ndarray) -> np.ndarray:
    w, V = np.linalg.eigh((Q + Q.T) / 2)
    return (np.sqrt(np.maximum(w, 0.0))[:, None] * V.T)


class _Group:
    """Demos of one shape, solved as one batch by one layer."""

    def __init__(self, demos: list[Demo], l: float, K: int) -> None:
        m = demos[0].data.m
        first = demos[0].data
        soft = first.relation == "soft" and first.r > 0
        rows = []
        for d in demos:
            Q, q = d.data.quadratic(d.xhat, l, tracking=False)
            G, h = d.data.inequalities(d.xhat)
            E, e = d.data.equalities(d.xhat)
            Q = Q.toarray() if hasattr(Q, "toarray") else Q
            row = [_factor(Q), q, G.toarray(), h, E.toarray(), e]
            if soft:
                B = d.data.B.toarray() if hasattr(d.data.B, "toarray") else d.data.B
                row += [B, np.asarray(d.xhat, dtype=np.float64) - d.data.a]
            rows.append(row)
        p, r = rows[0][2].shape[0], rows[0][4].shape[0]
        L, q = cp.Parameter((m, m)), cp.Parameter(m)
        theta, nu = cp.Parameter((K, m)), cp.Parameter(K)
        u, t = cp.Variable(m), cp.Variable(K)
        cons = [t >= theta @ u - nu, t >= 0]
        params = [L, q, theta, nu]
        cost = 0.5 * cp.sum_squares(L @ u) + q @ u + cp.sum(t)
        self.soft = soft
        if soft:  # the tracking term, priced by omega (a parameter: fixed or learned)
            n_rows = first.r
            omega = cp.Parameter(n_rows, nonneg=True)
            Bp, target = cp.Parameter((n_rows, m)), cp.Parameter(n_rows)
            res = cp.Variable(n_rows)
            cons.append(res == Bp @ u - target)
            if first.tracking == "l1":
                s = cp.Variable(n_rows)
                cons += [s >= res, s >= -res]
                cost = cost + omega @ s
            else:
                cost = cost + omega @ cp.square(res)
            params += [omega, Bp, target]
        if p:
            G, h = cp.Parameter((p, m)), cp.Parameter(p)
            cons.append(G @ u <= h)
            params += [G, h]
        if r:
            E, e = cp.Parameter((r, m)), cp.Parameter(r)
            cons.append(E @ u == e)
            params += [E, e]
        problem = cp.Problem(cp.Minimize(cost), cons)
        assert problem.is_dpp()
        self.layer = CvxpyLayer(problem, parameters=params, variables=[u])
        stack = [np.stack([row[i] for row in rows]) for i in range(len(rows[0]))]
        self.data = [torch.tensor(stack[0]), torch.tensor(stack[1])]
        self.tracking = [torch.tensor(stack[6]), torch.tensor(stack[7])] if soft else []
        self.weight = (torch.tensor(np.stack([d.data.weights() for d in demos]))
                       if soft else None)
        if p:
            self.data += [torch.tensor(stack[2]), torch.tensor(stack[3])]
        if r:
            self.data += [torch.tensor(stack[4]), torch.tensor(stack[5])]
        self.target = torch.tensor(np.stack([d.u for d in demos]))
        self.n = len(demos)

    def solve(self, theta: torch.Tensor, nu: torch.Tensor,
              omega: torch.Tensor | None = None) -> torch.Tensor:
        """The batch's forward solutions; ``omega``: learned tracking weights (None: the
        data's)."""
        batch = [theta.expand(self.n, *theta.shape), nu.expand(self.n, *nu.shape)]
        if self.soft:
            weight = self.weight if omega is None else omega.expand(self.n, *omega.shape)
            batch += [weight, *self.tracking]
        args = self.data[:2] + batch + self.data[2:]
        (u,) = self.layer(*args, solver_args={"solve_method": "Clarabel",
                                              "max_threads": CLARABEL_THREADS})
        return u


def fit_relu_cost_gradient(demos: list[Demo], K: int, l: float, epochs: int = 100,
                           lr: float = 0.05, seed: int = 0, init_scale: float = 0.1,
                           rho: float = 0.0, time_limit: float | None = None) -> InverseResult:
    """Adam on mean_t ||u*_t(theta, nu) - u_t||^2 + rho ||theta||^2 through the FOP layer.

    theta starts at N(0, init_scale^2) with nu = theta u_mean, so that each piece's kink
    passes through the mean demo (a piece that is off everywhere has no gradient).

    The budget is ``epochs`` (deterministic); ``time_limit`` is a safety cap whose hit is
    reported (status ``time_limit``, ``time_capped``).

    Needs a strongly convex FOP (l > 0 or a positive definite P): an LP's solution map is
    piecewise constant and gives no gradient.
    """
    if not demos:
        raise InverseDataError("demos: at least one demo is needed")
    if l <= 0 and all(is_zero(d.data.P) for d in demos):
        raise ValueError("l: gradient learning needs a strongly convex FOP (l > 0)")
    t0 = time.perf_counter()
    torch.manual_seed(seed)
    m = demos[0].data.m
    groups: dict[tuple, list[Demo]] = {}
    for d in demos:
        G, _ = d.data.inequalities(d.xhat)
        E, _ = d.data.equalities(d.xhat)
        groups.setdefault((d.data.m, G.shape[0], E.shape[0]), []).append(d)
    layers = [_Group(ds, l, K) for ds in groups.values()]
    theta0 = init_scale * torch.randn(K, m, dtype=torch.float64)
    u_mean = torch.tensor(np.mean([d.u for d in demos], axis=0))
    theta = torch.nn.Parameter(theta0)
    nu = torch.nn.Parameter(theta0 @ u_mean)  # every kink through the mean demo
    learned = bool(demos[0].data.learn_weight)
    prior = torch.tensor(demos[0].data.weights()) if learned else None
    # omega = softplus(v) >= 0, starting at the prior
    raw = (torch.nn.Parameter(torch.log(torch.expm1(prior.clamp(min=1e-6))))
           if learned else None)
    optimizer = torch.optim.Adam([theta, nu] + ([raw] if learned else []), lr=lr)
    history = []
    capped = False
    for _ in range(epochs):
        optimizer.zero_grad()
        omega = torch.nn.functional.softplus(raw) if learned else None
        loss = sum(((g.solve(theta, nu, omega) - g.target) ** 2).sum()
                   for g in layers) / len(demos)
        loss = loss + rho * (theta**2).sum()
        if learned:
            loss = loss + rho * ((omega - prior) ** 2).sum()
        loss.backward()
        optimizer.step()
        history.append(float(loss.detach()))
        if time_limit is not None and time.perf_counter() - t0 > time_limit:
            capped = len(history) < epochs
            break
    th, nv = theta.detach().numpy().copy(), nu.detach().numpy().copy()
    om = (torch.nn.functional.softplus(raw).detach().numpy().copy() if learned else None)
    gaps, z = gaps_given_theta(demo_terms(demos, l), th, nv, weight=om)
    shift = None if om is None else om - prior.numpy()
    return InverseResult(theta=th, nu=nv, gaps=gaps, loss=loss_of(gaps, th, rho, shift),
                         solver="cvxpylayers", status="time_limit" if capped else "feasible",
                         time_capped=capped, weight=om,
                         solve_time_s=time.perf_counter() - t0, z=z, history=history,
                         message=f"{len(history)} Adam steps; final imitation loss "
                                 f"{history[-1]:.3g}")
