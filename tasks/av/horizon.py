"""The AV lower level over several steps: the expert MPC's model with the forecast it has
without a seed, condensed to the flows (the terminal-cost controllers' horizon N > 1).

Over steps tau = 0..N-1 with flows u_tau = [f_tau; g_tau], the idle vehicles are

    q_tau = idle + sum_{s < tau} arrivals_s + sum_{tau' < tau} (L_{tau' tau} - G) u_tau',

G the outflow incidence and L_{tau' tau} the inflow of the flows of step tau' that have
landed by step tau (travel time plus the dynamics' delay). The program is

    min  sum_tau c_tau'u_tau   s.t.  G u_tau <= q_tau,  f_tau >= 0 (no missing move),
                                     0 <= g_0 <= demand now,  0 <= g_tau <= rate_{t+tau},

and the state after it is the one-step FOP's at the last step, q_{N-1} - A(f + g)_{N-1}.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import scipy.sparse as sp

from tasks.av.mpc import edge_costs
from tasks.fop import FOPData


def horizon_fop(task: Any, obs: dict, horizon: int) -> tuple[FOPData, tuple]:
    """(The FOP over z = [u_0; ...; u_{N-1}] with the subgoal rows of step 0,
    (B_N, a_N): the state after step N-1 as a_N + B_N z); N = min(horizon, steps left)."""
    one = task.fop(obs)
    t = int(round(float(obs["t"][0])))
    N = max(1, min(int(horizon), task.params["steps"] - t))
    if N == 1:
        return one, (one.B, one.a)
    sc, n, E = task.scenario, task.n, task.E
    m = 2 * E
    idle = np.asarray(obs["idle"], dtype=np.float64)
    arrivals = np.asarray(obs["arrivals"], dtype=np.float64)
    G = task.G2
    cost, ub = np.zeros(N * m), np.zeros(N * m)
    for tau in range(N):
        reb, profit = edge_costs(sc, t + tau, task.params["cost_per_minute"])
        cost[tau * m:(tau + 1) * m] = np.concatenate([reb, -profit])
        demand = (np.asarray(obs["demand"]).ravel() if tau == 0
                  else sc.rate[min(t + tau, sc.horizon - 1)].ravel())
        block = np.concatenate([np.full(E, np.inf), demand])
        block[task.blocked] = 0.0
        ub[tau * m:(tau + 1) * m] = block
    dest = np.tile(np.arange(n), n)
    # q_tau = base_tau + D_tau z: D_tau's block tau' is L_{tau' tau} - G for tau' < tau
    D = np.zeros((N, n, N * m))
    base = np.zeros((N, n))
    for tau in range(N):
        base[tau] = idle + arrivals[:tau].sum(0)
        for prev in range(tau):
            times = np.concatenate([sc.reb_time.ravel(),
                                    sc.trip_time[min(t + prev, sc.horizon - 1)].ravel()])
            landed = prev + times + sc.delay <= tau
            L = np.zeros((n, m))
            L[np.concatenate([dest, dest])[landed], np.flatnonzero(landed)] = 1.0
            D[tau, :, prev * m:(prev + 1) * m] = L - G
    H = np.zeros((N * n, N * m))
    for tau in range(N):
        H[tau * n:(tau + 1) * n, tau * m:(tau + 1) * m] = G
        H[tau * n:(tau + 1) * n] -= D[tau]
    B0 = np.zeros((n, N * m))
    B0[:, :m] = one.B.toarray() if sp.issparse(one.B) else one.B
    BN = D[N - 1].copy()
    BN[:, (N - 1) * m:] += task.B2
    data = dataclasses.replace(one, c=cost, B=B0, H=H, b=base.ravel(), lb=0.0, ub=ub)
    return data, (BN, base[N - 1])
