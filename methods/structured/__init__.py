"""The structured lower level, shared by every bi-level method on every task.

- :mod:`~tasks.fop`: the per-step FOP data a task supplies, and demos;
- :mod:`~methods.structured.forward`: the FOP solver (HiGHS for LPs, Clarabel for QPs);
- :mod:`~methods.structured.inverse`: ``fit_relu_cost`` (duality-gap inverse optimization)
  with the ``scip``, ``alternating`` and ``bigm`` solvers, one module each and a registry;
- :mod:`~methods.structured.gradient`: the same terms learned through a cvxpylayers layer;
- :mod:`~methods.structured.metrics`: gaps, forward instability, cosine and Manhattan.

The package exports the FOP alone: every bi-level method imports it, and a stage key hashes
the code its method imports, so the inverse solvers (imported from
:mod:`~methods.structured.inverse` by the methods that fit) reach only the keys of those.
"""

from methods.structured.forward import FOP, FOPResult
from tasks.fop import Demo, FOPData

__all__ = ["FOP", "Demo", "FOPData", "FOPResult"]
