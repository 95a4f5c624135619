"""Distances between decisions, used by tasks' metrics (so part of their stage keys)."""

from __future__ import annotations

import numpy as np


def cosine_similarity(a, b) -> float:
    """a.b / (|a| |b|) of the flattened vectors (1 when both are zero, 0 when one is)."""
    a, b = np.ravel(a).astype(float), np.ravel(b).astype(float)
    na, nb = np.linalg.norm(a), np.linalg.norm(b)
    if na == 0 and nb == 0:
        return 1.0
    if na == 0 or nb == 0:
        return 0.0
    return float(a @ b / (na * nb))


def manhattan_distance(a, b) -> float:
    """sum |a - b| of the flattened vectors."""
    return float(np.abs(np.ravel(a).astype(float) - np.ravel(b).astype(float)).sum())
