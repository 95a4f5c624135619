"""How much a SCIM FOP's decision follows the upper level: on each learned run's demo states,
the relative L1 change of the action when every store's target in the demo's subgoal rises
by 20% (the orders' targets unchanged), for the original and the learned FOP.
Usage: ``python reports/reference/scim_subgoal_response.py RESULTS/scim-main-quick``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from heldout_imitation import learned_runs  # noqa: E402

from methods.bilevel import make_fop  # noqa: E402


def responses(exp_dir: str, rise: float = 0.2) -> list[dict]:
    """One row per learned run: seed and the mean relative change of each FOP's action."""
    rows = []
    for run, fitted, task, params, demos in learned_runs(exp_dir):
        stability = params["l"]
        row = {"seed": int(run["seed"])}
        for name, fop in {"original": make_fop(None, stability, 1e3),
                          "learned": make_fop(fitted, stability, 1e3)}.items():
            change = []
            for demo in demos:
                raised = demo.xhat.copy()
                raised[: task.S] *= 1.0 + rise
                a, b = fop.solve(demo.data, demo.xhat), fop.solve(demo.data, raised)
                change.append(np.abs(b.u - a.u).sum() / max(np.abs(a.u).sum(), 1e-9))
            row[name] = float(np.mean(change))
        rows.append(row)
    return rows


if __name__ == "__main__":
    print("| seed | original FOP | learned FOP |")
    print("|---|---|---|")
    for row in responses(sys.argv[1]):
        print(f"| {row['seed']} | {row['original']:.3f} | {row['learned']:.3f} |")
