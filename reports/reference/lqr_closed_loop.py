"""Closed-loop spectral radius of each cloned linear policy of an LQR results folder.

A linear-bc policy is u = K x + b (its fitted W = [K'; b']); on x' = A x + B u + w the loop
is stable iff the spectral radius of A + B K is below 1. Prints it per run beside the
Riccati oracle's and the open loop's, with the run's regret. Usage:
``python reports/reference/lqr_closed_loop.py RESULTS/lqr-main-quick``.
"""

from __future__ import annotations

import sys

import numpy as np

from bench.storage.results import Results


def radius(matrix: np.ndarray) -> float:
    """max |eigenvalue|."""
    return float(np.max(np.abs(np.linalg.eigvals(matrix))))


def main(exp_dir: str) -> None:
    """Print the closed-loop radius of every linear-bc run of ``exp_dir``."""
    results = Results(exp_dir)
    runs = results.runs()
    for _, run in runs[runs.method == "linear-bc"].sort_values(["demo_noise", "seed"]).iterrows():
        task = results.task(run["run_id"])
        weights = results.upstream_artifact(run["run_id"], "fit")["weights"]
        gain = weights[: task.a.shape[0]].T  # u = gain @ x + offset
        oracle = radius(task.a - task.b @ task.gain)
        print(f"seed {run['seed']} demo_noise {run['demo_noise']}: closed loop "
              f"{radius(task.a + task.b @ gain):.3f} (oracle {oracle:.3f}, "
              f"open loop {radius(task.a):.3f}), regret {run['regret']:.4g}")


if __name__ == "__main__":
    main(sys.argv[1])
