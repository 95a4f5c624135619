"""The numbers of each demo that the inverse problem needs (stationarity and gap data).

Its own module, without the solvers: the inverse KKT fit of the terminal-cost methods uses
these terms too, and its stage keys need not hash the inverse solvers.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from tasks.fop import Demo

FEAS_TOL = 1e-6


class InverseDataError(ValueError):
    """Demos the inverse problem cannot use (the message names the demo and why)."""


@dataclass
class DemoTerms:
    """The numbers of one demo the inverse problem needs, on its free variables.

    A variable fixed by its bounds (lb = ub) has both bound rows active: its multipliers
    absorb any gradient at no gap, so its stationarity row and bound rows are dropped
    (exactly). ``free`` indexes the remaining variables; ``g``, ``G`` and ``E`` are
    restricted to them, ``u`` is the whole action.
    """

    u: np.ndarray
    g: np.ndarray
    G: sp.csr_matrix
    s: np.ndarray
    E: sp.csr_matrix
    free: np.ndarray
    weight: np.ndarray | None = None
    """omega_0, the task's tracking weights, where the FOP tracks a soft subgoal with L1 or
    learns its weights; None otherwise."""
    M: sp.csr_matrix | None = None
    """L1 tracking: B on the free variables (the rows of the multipliers mu_t)."""
    r: np.ndarray | None = None
    """L1 tracking: the residual r_t = a + B u_t - xhat_t."""
    D: np.ndarray | None = None
    """Squared tracking with learned weights: d g_t / d omega = 2 B' diag(r_t) on the free
    variables."""

    learned: bool = False
    """Whether omega is a variable of the inverse problem."""

    @property
    def m(self) -> int:
        return self.u.size


def demo_terms(demos: list[Demo], l: float) -> list[DemoTerms]:
    """Stationarity and gap data of each demo; refuses demos that violate their constraints."""
    out = []
    for i, demo in enumerate(demos):
        data = demo.data
        Q, q = data.quadratic(demo.xhat, l)
        fixed = np.isfinite(data.lb) & np.isfinite(data.ub) & (data.ub - data.lb <= FEAS_TOL)
        free = np.flatnonzero(~fixed)
        G, h = data.inequalities(demo.xhat, columns=free)
        E, e = data.equalities(demo.xhat)
        s = h - G @ demo.u
        scale = 1.0 + np.abs(h).max(initial=0.0)
        if s.size and s.min() < -FEAS_TOL * scale:
            row = int(np.argmin(s))
            raise InverseDataError(f"demos[{i}]: the action violates inequality row {row} "
                                   f"by {-s[row]:.3g}; project demos to feasibility first")
        if E.shape[0]:
            resid = np.abs(E @ demo.u - e).max()
            if resid > FEAS_TOL * (1.0 + np.abs(e).max()):
                raise InverseDataError(f"demos[{i}]: the action misses the subgoal equality "
                                       f"by {resid:.3g}")
        grad = q + Q @ demo.u
        extra: dict = {}
        if data.relation == "soft" and data.r and (data.l1 or data.learn_weight):
            B = sp.csr_matrix(data.B)[:, free]
            r = data.residual(demo.u, demo.xhat)
            extra = {"weight": data.weights(), "learned": bool(data.learn_weight)}
            if data.l1:
                extra.update(M=sp.csr_matrix(B), r=r)
            else:
                extra["D"] = 2.0 * np.asarray((B.T @ sp.diags(r)).todense())
        out.append(DemoTerms(u=demo.u, g=grad[free], G=sp.csr_matrix(G[:, free]),
                             s=np.maximum(s, 0.0), E=sp.csr_matrix(E[:, free]), free=free,
                             **extra))
    if len({t.learned for t in out}) > 1:
        raise InverseDataError("demos: some FOPs learn their tracking weights and some do not")
    return out


def learns_weight(terms: list[DemoTerms]) -> bool:
    """Whether the tracking weights omega are variables of this inverse problem."""
    return bool(terms) and terms[0].learned


def tracking_cvxpy(d: DemoTerms, omega):
    """The tracking terms of one demo for a cvxpy model, with omega a variable, a
    parameter or the fixed weights: (stationarity addend, gap addend, constraints)."""
    import cvxpy as cp

    if d.M is not None:
        mu = cp.Variable(d.M.shape[0])
        return d.M.T @ mu, np.abs(d.r) @ omega - d.r @ mu, [mu <= omega, -mu <= omega]
    if d.D is not None and d.learned:
        return d.D @ (omega - d.weight), 0.0, []
    return 0.0, 0.0, []
