"""What a learned lower level's fit stage records: the inverse fit's diagnostics.

A module of its own, imported by the methods that fit, so that the stage keys of the
methods that do not (bilevel-original, e2e-rl, imitation) do not hash the inverse solvers.
"""

from __future__ import annotations

from typing import Any

from bench.core.api import Context
from methods.structured.inverse import diagnostics
from tasks.fop import Demo


def record_fit(ctx: Context, result: Any, demos: list[Demo]) -> None:
    """Record the fit's diagnostics (``fit.<name>`` columns of the runs table) and a
    wall-clock cap that truncated it."""
    for name, value in diagnostics(result, demos, ctx["l"]).items():
        ctx.record(name, value)
    if result.time_capped:
        ctx.hit_time_limit(f"the inverse fit reached its wall-clock safety cap of "
                           f"{ctx.budget['fit_time_limit']:g} s: {result.message}")
