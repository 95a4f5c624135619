"""hierbench: a benchmark harness for hierarchical decision making.

The public plug-in API: subclass :class:`Task` or :class:`Method`, declare
:class:`Param` s, and register with :func:`task` / :func:`method`.

Importing it first pins the CPU kernels (:mod:`bench.kernels`), before numpy or torch loads.
"""

from bench.kernels import pin

pin()

from bench.api import Context, Method, Policy, Task, Trajectory, rollout  # noqa: E402
from bench.params import Param  # noqa: E402
from bench.registry import method, task  # noqa: E402

__all__ = ["Context", "Method", "Param", "Policy", "Task", "Trajectory", "method", "rollout",
           "task"]
__version__ = "0.1.0"
