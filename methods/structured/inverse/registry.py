"""The inverse solvers by name: what ``fit_relu_cost(solver=...)`` dispatches to and what a
method's ``solver`` parameter offers (``choices=tuple(SOLVERS)``).

Each entry takes the demos' terms, K, rho, the boxes and the fit's :class:`FitOptions` and
returns an :class:`~methods.structured.inverse.model.InverseResult`. The solver modules are
imported when an entry runs (cvxpy, HiGHS and SCIP load with them, not with the registry),
by import statements, so that each is part of the code of the stages that can call it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from methods.structured.inverse.model import Bounds, InverseResult
    from methods.structured.terms import DemoTerms


@dataclass(frozen=True)
class FitOptions:
    """The budgets and switches of one fit (see ``fit_relu_cost``): the alternating
    heuristic's starts, hops, steps and tolerance, the branch-and-bound nodes and simplex
    iterations of scip and bigm, SCIP's warm start and bound tightening, and the wall-clock
    safety cap."""

    seed: int = 0
    restarts: int = 8
    max_iter: int = 50
    max_descents: int | None = None
    tol: float = 1e-4
    screen: int = 0
    node_limit: int | None = 100_000
    time_limit: float | None = None
    warm_start: bool = True
    scip_obbt: bool = True
    lp_iterations: int | None = None


Solver = Callable[["list[DemoTerms]", int, float, "Bounds", FitOptions], "InverseResult"]


def _scip(terms, K, rho, bounds, options):
    """Exact: spatial branch and bound on SCIP, warm-started by the alternating heuristic."""
    from methods.structured.inverse.scip import solve

    return solve(terms, K, rho, bounds, options)


def _alternating(terms, K, rho, bounds, options):
    """Alternating convex steps with restarts and hops (a local solution)."""
    from methods.structured.inverse.alternating import solve

    return solve(terms, K, rho, bounds, options)


def _bigm(terms, K, rho, bounds, options):
    """Binary z with big-M on HiGHS: a MILP restriction under an L1 loss."""
    from methods.structured.inverse.bigm import solve

    return solve(terms, K, rho, bounds, options)


SOLVERS: dict[str, Solver] = {"alternating": _alternating, "scip": _scip, "bigm": _bigm}
"""Every inverse solver by the name experiments give it."""
