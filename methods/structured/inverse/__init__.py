"""Inverse optimization of the ReLU cost terms from expert demos (duality-gap form).

- :mod:`.model`: the types and shared helpers (bounds, result, loss, diagnostics);
- :mod:`.registry`: the solvers by name, and the fit's options;
- :mod:`.alternating`, :mod:`.scip`, :mod:`.bigm`: one solver each;
- :mod:`.fit`: ``fit_relu_cost``, which checks the demos, builds their terms and boxes,
  dispatches to the named solver, and measures a held-out share.

The model itself is written out in :mod:`.fit`.
"""

from methods.structured.inverse.alternating import gaps_given_theta
from methods.structured.inverse.fit import fit_relu_cost, identifiability
from methods.structured.inverse.model import (
    Bounds,
    InverseResult,
    always_active,
    default_bounds,
    degenerate_reason,
    diagnostics,
    holdout_split,
    loss_of,
    trivial_feasible_point,
)
from methods.structured.inverse.registry import SOLVERS, FitOptions
from methods.structured.terms import DemoTerms, InverseDataError, demo_terms

__all__ = [
    "SOLVERS", "Bounds", "DemoTerms", "FitOptions", "InverseDataError", "InverseResult",
    "always_active", "default_bounds", "degenerate_reason", "demo_terms", "diagnostics",
    "fit_relu_cost", "gaps_given_theta", "holdout_split", "identifiability", "loss_of",
    "trivial_feasible_point",
]
