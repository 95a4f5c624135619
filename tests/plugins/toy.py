"""Methods with controlled failure modes, registered only when a test imports this module.

They act on the real ``lqr`` task with a fixed affine policy; their ``fit`` stage is where
the failure (or the delay) happens, so the harness's handling of it can be observed.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np

from bench import Method, Param, method


class ZeroPolicy:
    def __init__(self, m: int) -> None:
        self.m = m

    def act(self, obs):
        return np.zeros(self.m)


class _Base(Method):
    parameters = {
        "sleep_s": Param(0.0, "seconds the fit stage sleeps", low=0.0),
        "gain": Param(0.0, "evaluation-only gain", stage="evaluate"),
    }

    def fit(self, task, ctx):
        time.sleep(ctx["sleep_s"])
        return {"seed": ctx.seed, "draw": float(ctx.rng.normal())}

    def policy(self, task, ctx):
        return ZeroPolicy(task.params["m"])


@method
class Sleepy(_Base):
    """Sleeps ``sleep_s`` in fit (for kill-and-resume tests)."""

    name = "toy-sleepy"


@method
class Flaky(_Base):
    """Raises in fit for the seeds listed in ``fail_seeds``."""

    name = "toy-flaky"
    parameters = {**_Base.parameters, "fail_seeds": Param([1], "seeds that fail", type=list)}

    def fit(self, task, ctx):
        if ctx.seed in ctx["fail_seeds"]:
            raise RuntimeError(f"planned failure for seed {ctx.seed}")
        return super().fit(task, ctx)


@method
class Hang(_Base):
    """Never finishes fit (for time-limit tests)."""

    name = "toy-hang"

    def fit(self, task, ctx):
        while True:
            time.sleep(0.05)


@method
class Crashy(_Base):
    """Kills its worker process the first time it runs for a marker folder."""

    name = "toy-crashy"
    parameters = {**_Base.parameters, "marker_dir": Param("", "folder for crash markers")}

    def fit(self, task, ctx):
        marker = Path(ctx["marker_dir"]) / f"crashed-{ctx.seed}"
        if not marker.exists():
            marker.write_text(str(os.getpid()))
            os._exit(17)
        return super().fit(task, ctx)


@method
class Counting(_Base):
    """Appends one line per executed fit to ``log_file`` (to count executions)."""

    name = "toy-counting"
    parameters = {**_Base.parameters, "log_file": Param("", "file that counts fits")}

    def fit(self, task, ctx):
        time.sleep(ctx["sleep_s"])
        with open(ctx["log_file"], "a") as fh:
            fh.write(f"{ctx.seed}\n")
        return {"seed": ctx.seed}


class _ListPolicy:
    def __init__(self, items: list, m: int) -> None:
        items.append(1)  # mutates the fitted artifact it was given
        self.gain, self.m = float(len(items)), m

    def act(self, obs):
        return np.full(self.m, -0.1 * self.gain * float(np.sum(obs)))


@method
class Mutating(_Base):
    """Its policy mutates ``ctx.fitted``: executors must hand every stage its own copy."""

    name = "toy-mutating"

    def fit(self, task, ctx):
        return {"items": []}

    def policy(self, task, ctx):
        return _ListPolicy(ctx.fitted["items"], task.params["m"])


@method
class Stubborn(_Base):
    """Swallows every Exception in a loop that never ends (a time limit must still hold)."""

    name = "toy-stubborn"

    def fit(self, task, ctx):
        while True:
            try:
                time.sleep(0.05)
            except Exception:  # noqa: BLE001, S112 - deliberately bad plug-in code
                continue


class _CountingPolicy:
    def __init__(self, m: int) -> None:
        self.m = m
        self.counters = {"fop_solves": 0}

    def reset(self, seed):
        self.counters = {"fop_solves": 0}

    def act(self, obs):
        self.counters["fop_solves"] += 1
        return np.zeros(self.m)


@method
class Counters(_Base):
    """A policy whose counters restart at every reset."""

    name = "toy-counters"

    def policy(self, task, ctx):
        return _CountingPolicy(task.params["m"])


class _DivergingPolicy:
    """Its ``score`` counter is NaN in the cells of seed 1 (a diverged estimate)."""

    def __init__(self, m: int, diverged: bool) -> None:
        self.m, self.diverged = m, diverged
        self.counters = {"score": 0.0}

    def act(self, obs):
        self.counters["score"] = float("nan") if self.diverged else 1.0
        return np.zeros(self.m)


@method
class NanMetric(_Base):
    """A policy whose per-episode ``score`` diverges (NaN) on seed 1."""

    name = "toy-nan-metric"

    def policy(self, task, ctx):
        return _DivergingPolicy(task.params["m"], ctx.seed == 1)


@method
class ScaledRiccati(Method):
    """u = -scale K x with the task's Riccati gain K: its regret is 0 at scale 1 and grows
    on either side (a known optimum for the tuner)."""

    name = "toy-scaled-riccati"
    parameters = {"scale": Param(0.5, "multiplier of the Riccati gain", stage="evaluate"),
                  "fail_above": Param(10.0, "fit fails when scale is above this",
                                      stage="evaluate")}

    def policy(self, task, ctx):
        if ctx["scale"] > ctx["fail_above"]:
            raise RuntimeError(f"planned failure for scale {ctx['scale']}")
        from tasks.lqr import RiccatiPolicy

        return RiccatiPolicy(ctx["scale"] * task.gain, task.params["u_max"])
