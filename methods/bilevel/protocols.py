"""What the bi-level methods need of a task, as typed contracts.

Every bi-level method needs :class:`StructuredTask`; the upper level is the task's declared
choice (:class:`UpperLevelChoice`), whose own protocol the task must implement too
(:data:`UPPER_LEVELS`). The demo hooks are optional refinements.
"""

from __future__ import annotations

from typing import Any

from bench.core import contracts
from tasks.protocols import FeatureTask, GraphTask, StructuredTask, SubgoalVector, UpperLevelChoice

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
