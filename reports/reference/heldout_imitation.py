"""Held-out imitation of the expert by the original and the learned FOP.

For every run of a results folder whose fit stage learned ReLU terms, take the expert steps
of its demos that the fit did not use, give each FOP the subgoal the expert's action attains
(the demo's label), and measure the relative L1 distance ||u_FOP - u_expert||_1 /
||u_expert||_1. Usage: ``python reports/reference/heldout_imitation.py RESULTS/EXPERIMENT``.
"""

from __future__ import annotations

import sys

import numpy as np

from bench.storage.results import Results
from methods.bilevel import demos_from, make_fop


def learned_runs(exp_dir: str):
    """(run row, fitted terms, task, method parameters, every demo step as a Demo) of each
    run whose fit stage learned ReLU terms, by seed."""
    results = Results(exp_dir)
    for _, run in results.runs().sort_values("seed").iterrows():
        fitted = results.outputs(run["run_id"])  # the learned terms the method declares
        if fitted.get("theta") is None:
            continue
        task = results.task(run["run_id"])
        trajectories = results.upstream_artifact(run["run_id"], "demos")
        every = sum(len(t.actions) for t in trajectories)
        steps = demos_from(task, trajectories, every, 0.0, np.random.default_rng(0))
        yield run, fitted, task, results.run_spec(run["run_id"])["method_params"], steps


def heldout_errors(exp_dir: str) -> list[dict]:
    """One row per learned run: seed, steps held out, mean error of each FOP."""
    rows = []
    for run, fitted, _task, params, steps in learned_runs(exp_dir):
        every = len(steps)
        used = set(range(params["n_demos"]))
        if params.get("demo_sampling") == "spread":
            used = set(np.linspace(0, every - 1, params["n_demos"]).round().astype(int))
        held = [d for i, d in enumerate(steps) if i not in used]
        fops = {"original": make_fop(None, params["l"], 1e3),
                "learned": make_fop(fitted, params["l"], 1e3)}
        error = {}
        for name, fop in fops.items():
            out = []
            for demo in held:
                solved = fop.solve(demo.data, demo.xhat)
                u = solved.u if solved.ok else np.zeros_like(demo.u)
                out.append(np.abs(u - demo.u).sum() / max(np.abs(demo.u).sum(), 1e-9))
            error[name] = float(np.mean(out))
        rows.append({"method": run["method"], "seed": int(run["seed"]), "held_out": len(held),
                     **error})
    return rows


if __name__ == "__main__":
    print("| method | seed | held-out steps | original FOP | learned FOP |")
    print("|---|---|---|---|---|")
    for row in heldout_errors(sys.argv[1]):
        print(f"| {row['method']} | {row['seed']} | {row['held_out']} | "
              f"{row['original']:.3f} | {row['learned']:.3f} |")
