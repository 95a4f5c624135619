"""The structured lower level, shared by every bi-level method on every task.

- :mod:`~methods.structured.data`: the per-step FOP data a task supplies, and demos;
- :mod:`~methods.structured.forward`: the FOP solver (HiGHS for LPs, Clarabel for QPs);
- :mod:`~methods.structured.inverse`: ``fit_relu_cost`` (duality-gap inverse optimization)
  with the ``scip``, ``alternating`` and ``bigm`` solvers;
- :mod:`~methods.structured.gradient`: the same terms learned through a cvxpylayers layer;
- :mod:`~methods.structured.metrics`: gaps, forward instability, cosine and Manhattan.
"""

from methods.structured.data import Demo, FOPData
from methods.structured.forward import FOP, FOPResult
from methods.structured.inverse import InverseResult, fit_relu_cost, trivial_feasible_point

__all__ = ["FOP", "Demo", "FOPData", "FOPResult", "InverseResult", "fit_relu_cost",
           "trivial_feasible_point"]
