"""Value approximation: a convex quadratic fitted to the expert's cost-to-go.

After Abdufattokhov, Zanon and Bemporad (CDC 2021): V(x) = x'Qx + q'x + c0 with Q PSD, by
least squares on sampled states,

    min_{Q >= 0, q, c0}  mean_i (V(x_i) - y_i)^2 + ridge (||Q||_F^2 + ||q||^2),

on standardized states and targets (cvxpy, Clarabel), mapped back to the raw units. The
targets y_i are the long-horizon expert's cost-to-go from the state its decision leads to:
minus the reward it collects over the next ``horizon`` steps of its rollout (the
closed-loop cost-to-go of the long-horizon MPC, one sample per state).
"""

from __future__ import annotations

import numpy as np

from methods.structured.solvers import CLARABEL
from methods.terminal import TerminalCost

FORMS = ("full", "diagonal")


def fit_quadratic_value(x: np.ndarray, y: np.ndarray, ridge: float = 1e-4,
                        form: str = "full", groups: np.ndarray | None = None,
                        decrease: tuple[np.ndarray, np.ndarray] | None = None
                        ) -> TerminalCost:
    """The least-squares convex quadratic through (x_i, y_i); ``form`` full (Q PSD) or
    diagonal (Q = diag(d), d >= 0). With ``groups`` (one label per sample, e.g. its time
    step) each group has an intercept of its own, so that Q and q explain the variation
    within a group only (a constant per group changes no decision); c0 is their mean over
    the samples. ``decrease`` = (pairs (k, 2), costs (k,)) imposes the decrease condition
    V(x_j) - V(x_i) <= -l_ij on each pair (i, j) of successive states (the intercepts of
    their groups included), as the method's source does on a regulation task."""
    x = np.atleast_2d(np.asarray(x, dtype=np.float64))
    y = np.asarray(y, dtype=np.float64).ravel()
    if x.shape[0] != y.size:
        raise ValueError(f"fit_quadratic_value: {x.shape[0]} states but {y.size} targets")
    import cvxpy as cp  # here, not at the top: `bench list` imports this module

    if y.size < 2:
        raise ValueError(f"fit_quadratic_value: needs at least 2 states, got {y.size}")
    if form not in FORMS:
        raise ValueError(f"terminal_form: {form!r} is not one of {FORMS}")
    n, d = x.shape
    mu, sd = x.mean(0), x.std(0)
    sd[sd < 1e-12] = 1.0
    my, sy = float(y.mean()), float(y.std()) or 1.0
    z, t = (x - mu) / sd, (y - my) / sy
    if form == "full":
        Qz = cp.Variable((d, d), PSD=True)
        lift, Qvec = np.einsum("ni,nj->nij", z, z).reshape(n, d * d), cp.vec(Qz, order="C")
    else:
        Qd = cp.Variable(d, nonneg=True)
        Qz = cp.diag(Qd)
        lift, Qvec = z**2, Qd
    quad = lift @ Qvec
    qz = cp.Variable(d)
    if groups is None:
        onehot = np.ones((n, 1))
    else:
        groups = np.asarray(groups).ravel()
        if groups.size != n:
            raise ValueError(f"fit_quadratic_value: {n} states but {groups.size} groups")
        onehot = (groups[:, None] == np.unique(groups)[None, :]).astype(np.float64)
    cz = cp.Variable(onehot.shape[1])
    resid = quad + z @ qz + onehot @ cz - t
    objective = cp.sum_squares(resid) / n + ridge * (cp.sum_squares(Qz) + cp.sum_squares(qz))
    constraints = []
    if decrease is not None:
        pairs = np.asarray(decrease[0], dtype=int).reshape(-1, 2)
        costs = np.asarray(decrease[1], dtype=np.float64).ravel()
        if pairs.shape[0] != costs.size:
            raise ValueError(f"decrease: {pairs.shape[0]} pairs but {costs.size} costs")
        if pairs.size and (pairs.min() < 0 or pairs.max() >= n):
            raise ValueError(f"decrease: a pair names a state outside 0..{n - 1}")
        if pairs.size:
            i, j = pairs[:, 0], pairs[:, 1]
            step = (lift[j] - lift[i]) @ Qvec + (z[j] - z[i]) @ qz + (onehot[j] - onehot[i]) @ cz
            constraints.append(step <= -costs / sy)
    problem = cp.Problem(cp.Minimize(objective), constraints)
    problem.solve(**CLARABEL)
    if problem.status in ("infeasible", "infeasible_inaccurate") and constraints:
        raise RuntimeError("the value fit with the decrease condition is infeasible: no "
                           "convex quadratic decreases by the stage cost along every sampled "
                           "pair (decrease: false fits without it)")
    if problem.status not in ("optimal", "optimal_inaccurate"):
        raise RuntimeError(f"the value fit failed: {problem.status}")
    Qv = np.asarray(Qz.value, dtype=np.float64)
    Qv = (Qv + Qv.T) / 2.0
    D = np.diag(1.0 / sd)
    Q = sy * D @ Qv @ D
    q = sy * (D @ np.asarray(qz.value) - 2.0 * Q @ mu / sy)
    intercept = float(np.mean(onehot @ np.asarray(cz.value)))
    c0 = sy * (mu @ D @ Qv @ D @ mu - np.asarray(qz.value) @ (D @ mu) + intercept) + my
    return TerminalCost(Q, q, float(c0))


def sample_steps(trajectories: list) -> list[tuple]:
    """(trajectory, t) for every expert step, in the order the samples take them."""
    return [(traj, t) for traj in trajectories for t in range(len(traj.actions))]


def value_samples(trajectories: list, n: int, horizon: int,
                  state_of) -> tuple[np.ndarray, np.ndarray]:
    """(x_t, y_t) for the first ``n`` expert steps of the rollouts: x_t = ``state_of(obs_t,
    u_t)``, the state its decision leads to, and y_t = -(r_{t+1} + ... + r_{t+horizon}),
    the cost it then collects (to the end of the episode where that comes first)."""
    xs, ys = [], []
    for traj in trajectories:
        rewards = np.asarray(traj.rewards, dtype=np.float64)
        for t in range(len(traj.actions)):
            if len(xs) == n:
                break
            xs.append(state_of(traj.observations[t], np.asarray(traj.actions[t], float)))
            ys.append(-float(rewards[t + 1:t + 1 + horizon].sum()))
    if len(xs) < n:
        raise ValueError(f"n_demos: {n} requested but the expert rollouts hold {len(xs)} "
                         f"steps")
    return np.stack(xs), np.asarray(ys)
