"""hierbench: a benchmark harness for hierarchical decision making.

The public plug-in API: subclass :class:`Task` or :class:`Method`, declare
:class:`Param` s, and register with :func:`task` / :func:`method`.
"""

from bench.api import Context, Method, Policy, Task, Trajectory, rollout
from bench.params import Param
from bench.registry import method, task

__all__ = ["Context", "Method", "Param", "Policy", "Task", "Trajectory", "method", "rollout",
           "task"]
__version__ = "0.1.0"
