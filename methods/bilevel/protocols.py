"""What the bi-level methods need of a task, as typed contracts.

Every bi-level method needs :class:`StructuredTask`; the upper level is the task's declared
choice (:class:`UpperLevelChoice`), whose own protocol the task must implement too
(:data:`UPPER_LEVELS`). The demo hooks are optional refinements.
"""

from __future__ import annotations

from typing import Any, ClassVar, Protocol, runtime_checkable

import numpy as np

from bench import contracts
from methods.rl.protocols import FeatureTask, GraphTask


@runtime_checkable
class StructuredTask(Protocol):
    """A task whose decision is the solution of a one-step convex FOP: m decision
    variables u, r subgoal rows a + B u (relation) xhat."""

    def fop(self, obs: Any) -> dict[str, Any]:
        """The step's FOP: the keyword arguments of ``methods.structured.FOPData`` (c,
        B, a, relation, H, b, lb, ub, ...), without the learned terms."""

    def subgoal_from_action(self, obs: Any, action: np.ndarray) -> np.ndarray:
        """The upper level's output (its head's sample) -> the subgoal xhat (r,)."""

    def subgoal_of(self, obs: Any, u: np.ndarray) -> np.ndarray:
        """The subgoal (r,) an action u (m,) attains: a + B u in the FOP's rows."""

    def project(self, obs: Any, u: np.ndarray) -> np.ndarray:
        """A feasible env action near u (m,): the env refuses infeasible ones."""


@runtime_checkable
class LabelledDemos(Protocol):
    """Optional: how a demo step is labelled for the inverse problem."""

    def demo_subgoal(self, obs: Any, u: np.ndarray) -> np.ndarray:
        """The subgoal (r,) a demo step's action u is labelled with (else subgoal_of)."""


@runtime_checkable
class SymmetricDemos(Protocol):
    """Optional: symmetries of the task's problem (``demo_symmetries: true`` uses them)."""

    def demo_symmetries(self, obs: Any, u: np.ndarray) -> list[tuple[Any, np.ndarray]]:
        """Images (obs', u') of a demo step under symmetries of the problem."""


class UpperLevelChoice(Protocol):
    """The upper level a task declares: a key of :data:`UPPER_LEVELS`."""

    upper_level: ClassVar[str] = "a2c-gnn"


class SubgoalVector(Protocol):
    """What a vector upper level (SAC) needs beyond the features: the subgoal's size."""

    def subgoal_dim(self) -> int:
        """d: the SAC action in [-1, 1]^d that subgoal_from_action maps to xhat."""


UPPER_LEVELS: dict[str, tuple[type, ...]] = {
    "a2c-gnn": (GraphTask,),
    "sac": (FeatureTask, SubgoalVector),
}
"""Each upper level and the protocols it needs of the task."""


def upper_level_of(task: Any) -> str:
    """The task's declared upper level; refuses one that is not in :data:`UPPER_LEVELS`."""
    kind = contracts.value(task, UpperLevelChoice, "upper_level")
    if kind not in UPPER_LEVELS:
        name = getattr(task, "name", type(task).__name__)
        raise ValueError(f"task {name!r}: upper_level {kind!r} is not one of "
                         f"{sorted(UPPER_LEVELS)} ({contracts.where(UpperLevelChoice)})")
    return kind


def bilevel_requirements(task: type) -> tuple[type, ...]:
    """StructuredTask and the protocols of the task's upper level."""
    return (StructuredTask, *UPPER_LEVELS[upper_level_of(task)])
