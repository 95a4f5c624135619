"""How much freedom a FOP leaves at a subgoal: the dimension of its feasible set.

The hard feasible set U(xhat) = {u : E u = e, G u <= h} (the subgoal rows as the relation
says, H u <= b and the bounds; no slack) has dimension m - rank [E; G_I], where G_I are its
implicit equalities: the inequalities tight at every point of U. Cost terms of any kind
(ReLU terms, a terminal cost) can only choose among the points of U, so this number bounds
what they can change.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.optimize import linprog

from tasks.fop import FOPData


@dataclass(frozen=True)
class Freedom:
    """The dimension of U(xhat) and what removes the rest of the m variables."""

    m: int
    dimension: int
    fixed: int
    """Variables fixed by their bounds (lb = ub)."""
    implicit: int
    """Inequalities (bounds included) tight on the whole feasible set."""
    rank_removed: int
    """m - dimension: the rank of the explicit and implicit equalities."""


def _dense(x) -> np.ndarray:
    return x.toarray() if sp.issparse(x) else np.asarray(x, dtype=np.float64)


def feasible_dimension(data: FOPData, xhat: np.ndarray | None, tol: float = 1e-7) -> Freedom:
    """The :class:`Freedom` of the FOP at ``xhat``. Implicit equalities are found by LP
    (HiGHS): a point maximizing sum_i min(slack_i, 1) marks every inequality it leaves
    slack; each one still tight is then maximized alone (its maximum slack <= ``tol``
    times its scale: implicit). ValueError when U(xhat) is empty."""
    m = data.m
    E, e = data.equalities(xhat)
    G, h = data.inequalities(xhat)
    E, G = _dense(E), _dense(G)
    k = G.shape[0]
    scale = 1.0 + np.abs(h)
    if k == 0:
        rank = np.linalg.matrix_rank(E) if E.size else 0
        return Freedom(m, m - rank, 0, 0, rank)
    # max sum s  s.t.  G u + s <= h, 0 <= s <= 1, E u = e
    A_ub = np.hstack([G, np.eye(k)])
    A_eq = np.hstack([E, np.zeros((E.shape[0], k))]) if E.size else None
    bounds = [(None, None)] * m + [(0.0, 1.0)] * k
    res = linprog(np.concatenate([np.zeros(m), -np.ones(k)]), A_ub=A_ub, b_ub=h,
                  A_eq=A_eq, b_eq=e if E.size else None, bounds=bounds, method="highs")
    if res.status != 0:
        raise ValueError(f"feasible_dimension: the FOP has no feasible point at this subgoal "
                         f"({res.message})")
    slack = h - G @ res.x[:m]
    loose = slack > tol * scale
    for i in np.flatnonzero(~loose):
        if loose[i]:
            continue
        one = linprog(G[i], A_ub=G, b_ub=h, A_eq=E if E.size else None,
                      b_eq=e if E.size else None, bounds=[(None, None)] * m, method="highs")
        if one.status == 3:  # unbounded: the row can be made arbitrarily slack
            loose[i] = True
            continue
        if one.status != 0:
            raise ValueError(f"feasible_dimension: LP for inequality {i} failed "
                             f"({one.message})")
        loose |= h - G @ one.x > tol * scale
    tight = G[~loose]
    rows = np.vstack([E, tight]) if E.size else tight
    rank = int(np.linalg.matrix_rank(rows)) if rows.size else 0
    fixed = int(np.sum(np.isfinite(data.lb) & (data.lb == data.ub)))
    return Freedom(m, m - rank, fixed, int((~loose).sum()), rank)
