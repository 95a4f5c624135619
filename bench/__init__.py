"""hierbench: a benchmark harness for hierarchical decision making.

The public plug-in API: subclass :class:`Task` or :class:`Method`, declare
:class:`Param` s, and register with :func:`task` / :func:`method`. The public run API:
``bench.run(experiment, results, executor=...)`` (:func:`bench.runner.run`), loaded on
first use, so that declaring a plug-in imports no scheduler.

Importing it first pins the CPU kernels (:mod:`bench.core.kernels`), before numpy or torch loads.
"""

import importlib

from bench.core.kernels import pin

pin()

from bench.core.api import Context, Method, Policy, Task, Trajectory, rollout  # noqa: E402
from bench.core.params import Param  # noqa: E402
from bench.core.registry import method, task  # noqa: E402

__all__ = ["Context", "Method", "Param", "Policy", "Task", "Trajectory", "method", "rollout",
           "run", "task"]
__version__ = "0.1.0"


def __getattr__(name: str):
    """``bench.run``, imported by name on first use (no import statement, so no stage key
    holds the runner's code: it decides which stages run, never what one computes)."""
    if name == "run":
        return importlib.import_module("bench.runner").run
    raise AttributeError(f"module 'bench' has no attribute {name!r}")
