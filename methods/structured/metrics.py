"""How close a learned FOP is to the expert: duality gaps, forward instability, distances."""

from __future__ import annotations

import numpy as np

from bench.core.distances import cosine_similarity, manhattan_distance
from methods.structured.forward import FOP
from methods.structured.inverse import demo_terms, gaps_given_theta
from tasks.fop import Demo


def duality_gaps(demos: list[Demo], theta: np.ndarray, nu: np.ndarray, l: float) -> np.ndarray:
    """eps_t per demo: the smallest duality gap of u_t under (theta, nu) over the multipliers."""
    return gaps_given_theta(demo_terms(demos, l), np.atleast_2d(theta), np.asarray(nu))[0]


def forward_solutions(demos: list[Demo], theta: np.ndarray | None, nu: np.ndarray | None,
                      l: float, weight: np.ndarray | None = None) -> np.ndarray:
    """FOP_theta(data_t, xhat_t) for every demo (rows), with learned tracking weights
    ``weight`` where given; NaN rows where the solve failed."""
    fop = FOP(theta, nu, l=l, weight=weight)
    out = np.full((len(demos), demos[0].data.m), np.nan)
    for i, d in enumerate(demos):
        res = fop.solve(d.data, d.xhat)
        if res.ok:
            out[i] = res.u
    return out


def forward_instability(demos: list[Demo], theta: np.ndarray | None, nu: np.ndarray | None,
                        l: float) -> float:
    """max_t ||u*_t - u_t||: the largest distance between a forward solution and its demo."""
    u_star = forward_solutions(demos, theta, nu, l)
    return float(np.max(np.linalg.norm(u_star - np.stack([d.u for d in demos]), axis=1)))


__all__ = ["cosine_similarity", "duality_gaps", "forward_instability", "forward_solutions",
           "manhattan_distance"]
