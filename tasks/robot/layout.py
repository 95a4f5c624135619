"""Obstacle layouts: the fixed one of the tables, and randomized ones drawn from a seed."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Layout:
    """Start pose (x, y, heading), goal point and circular obstacles (centres, radii)."""

    start: tuple[float, float, float]
    goal: tuple[float, float]
    centres: np.ndarray
    radii: np.ndarray

    def clearance(self, p: np.ndarray) -> np.ndarray:
        """Distance from p to each obstacle's surface (negative inside)."""
        return np.linalg.norm(self.centres - np.asarray(p)[None, :2], axis=1) - self.radii


FIXED = Layout(start=(0.0, 0.0, 0.0), goal=(3.5, 0.0),
               centres=np.array([[1.75, 0.15], [0.9, -0.55], [2.6, 0.55]]),
               radii=np.array([0.3, 0.25, 0.25]))


def random_layout(seed: int, margin: float) -> Layout:
    """The fixed layout with every obstacle moved up to 0.3 m and resized in [0.2, 0.35] m,
    keeping the start and the goal at least ``margin`` + 0.2 m clear."""
    rng = np.random.default_rng(seed)
    for _ in range(100):
        centres = FIXED.centres + rng.uniform(-0.3, 0.3, size=FIXED.centres.shape)
        radii = rng.uniform(0.2, 0.35, size=len(FIXED.radii))
        layout = Layout(FIXED.start, FIXED.goal, centres, radii)
        if (layout.clearance(np.array(FIXED.start[:2])).min() > margin + 0.2
                and layout.clearance(np.array(FIXED.goal)).min() > margin + 0.2):
            return layout
    return FIXED
