"""How much a SCIM FOP's decision follows the upper level: on each learned run's demo states,
the relative L1 change of the action when every store's target in the demo's subgoal rises
by 20% (the orders' targets unchanged), for the original and the learned FOP.
Usage: ``python reports/reference/scim_subgoal_response.py RESULTS/scim-main-quick``.
"""

from __future__ import annotations

import sys

import numpy as np

from bench.results import Results
from methods.bilevel import demos_from, make_fop


def responses(exp_dir: str, rise: float = 0.2) -> list[dict]:
    """One row per learned run: seed and the mean relative change of each FOP's action."""
    results = Results(exp_dir)
    rows = []
    for _, run in results.runs().sort_values("seed").iterrows():
        fitted = results.upstream_artifact(run["run_id"], "fit")
        if not (isinstance(fitted, dict) and fitted.get("theta") is not None):
            continue
        task = results.task(run["run_id"])
        trajectories = results.upstream_artifact(run["run_id"], "demos")
        steps = sum(len(t.actions) for t in trajectories)
        demos = demos_from(task, trajectories, steps, 0.0, np.random.default_rng(0))
        l = results.run_spec(run["run_id"])["method_params"]["l"]
        row = {"seed": int(run["seed"])}
        for name, fop in {"original": make_fop(None, l, 1e3),
                          "learned": make_fop(fitted, l, 1e3)}.items():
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
