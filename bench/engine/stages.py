"""Running one stage: the same function on every executor, so results match.

``run_stage(payload, inputs)`` builds the task and method from the registry, seeds every
random source from the cell's seed and the stage kind, captures the log, enforces the
time limit and returns ``(meta, artifact)``. It never raises for a plug-in error: the
meta says ``failed`` and carries the traceback.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import logging
import os
import pickle
import random
import signal
import socket
import threading
import time
import traceback
from typing import Any

import numpy as np
from threadpoolctl import threadpool_limits

from bench.core import registry
from bench.core.api import Context, Trajectory, rollout

STREAMS = {"demos": 1, "fit": 2, "train": 3, "evaluate": 4, "eval_episodes": 5}


class StageTimeout(BaseException):
    """The stage ran past its time limit (a BaseException: ``except Exception`` in a
    plug-in does not swallow it)."""


def stream_seed(seed: int, stream: str, n: int | None = None) -> int | list[int]:
    """Independent 31-bit seeds for a named random stream of a cell seed."""
    ss = np.random.SeedSequence(entropy=seed, spawn_key=(STREAMS[stream],))
    words = ss.generate_state(1 if n is None else n, dtype=np.uint32)
    seeds = [int(w) & 0x7FFFFFFF for w in words]
    return seeds[0] if n is None else seeds


def eval_seeds(seed: int, n: int) -> list[int]:
    """The fixed evaluation episode seeds of a cell seed (the same for every method)."""
    return stream_seed(seed, "eval_episodes", n)  # type: ignore[return-value]


def demo_seeds(seed: int, n: int) -> list[int]:
    """The expert rollout seeds of a cell seed (disjoint stream from evaluation)."""
    return stream_seed(seed, "demos", n)  # type: ignore[return-value]


def torch_module():
    """torch where it is installed (imported now), else None."""
    try:
        import torch
    except ImportError:
        return None
    return torch


def seed_everything(seed: int) -> None:
    """Seed Python, NumPy and torch (where installed); one torch thread for determinism.
    torch is imported here, not only seeded when loaded: plug-ins import it inside their
    stages, after this call, and would otherwise draw from an unseeded generator."""
    random.seed(seed)
    np.random.seed(seed)
    torch = torch_module()
    if torch is not None:
        torch.manual_seed(seed)
        torch.set_num_threads(1)


@contextlib.contextmanager
def _time_limit(seconds: float):
    usable = seconds > 0 and threading.current_thread() is threading.main_thread()
    if not usable:
        yield
        return

    def on_alarm(signum, frame):
        raise StageTimeout(f"stage ran past its time limit of {seconds:g} s")

    previous = signal.signal(signal.SIGALRM, on_alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


@contextlib.contextmanager
def _captured_log(buffer: io.StringIO):
    handler = logging.StreamHandler(buffer)
    handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))
    root = logging.getLogger()
    old_level = root.level
    root.addHandler(handler)
    root.setLevel(min(old_level, logging.INFO) if old_level else logging.INFO)
    try:
        with contextlib.redirect_stdout(buffer), contextlib.redirect_stderr(buffer):
            yield
    finally:
        root.removeHandler(handler)
        root.setLevel(old_level)


def _counters(policy: Any) -> dict[str, float]:
    return {k: float(v) for k, v in dict(getattr(policy, "counters", {}) or {}).items()}


def evaluate(task, policy, seed: int, episodes: int) -> dict[str, Any]:
    """Run ``policy`` on the cell's evaluation seeds, timing every ``act``.

    Returns per-episode metrics, the cell's metrics (means over the distinct episodes, a
    task's ``conditional_metrics`` over the episodes that define them, plus the median and
    95th percentile of the per-step decision time) and the task's recorded arrays. An
    episode identical to an earlier one (same observations, actions and rewards: a
    deterministic policy on a fixed instance) is a copy: it keeps its row, marked
    ``copy_of``, and counts once (``eval_episodes_distinct``).
    """
    rows, records, step_times, fingerprints = [], [], [], []
    for index, ep_seed in enumerate(eval_seeds(seed, episodes)):
        if hasattr(policy, "reset"):
            policy.reset(ep_seed)
        before = _counters(policy)
        traj = rollout(task.make_env(ep_seed), policy, seed=ep_seed, timer=time.perf_counter,
                       reset_policy=False)
        metrics = {k: float(v) for k, v in task.episode_metrics(traj).items()}
        metrics["episode_length"] = float(len(traj))
        after = _counters(policy)
        metrics.update({k: v - before.get(k, 0.0) for k, v in after.items()})
        summary = getattr(policy, "episode_summary", None)
        if callable(summary):
            metrics.update({k: float(v) for k, v in summary().items()})
        rows.append({"episode": index, "episode_seed": ep_seed, **metrics,
                     "step_time_median_s": float(np.median(traj.step_times)) if traj.step_times
                     else float("nan")})
        records.append({k: np.asarray(v) for k, v in task.record(traj).items()})
        fingerprints.append(episode_fingerprint(traj))
        step_times.extend(traj.step_times)
    counter_names = {k for r in rows for k in r} - {k for k in rows[0]}
    for row in rows:  # a counter first seen in a later episode was zero before
        for name in counter_names:
            row.setdefault(name, 0.0)
    distinct = mark_copies(rows, fingerprints)
    names = [k for k in rows[0] if k not in EPISODE_KEYS]
    names += sorted(counter_names)
    conditional = getattr(task, "conditional_metrics", {}) or {}
    summary = {k: _mean([r[k] for r in distinct if k not in conditional
                         or r.get(conditional[k])]) for k in names}
    summary["eval_episodes_distinct"] = float(len(distinct))
    times = np.asarray(step_times) if step_times else np.asarray([np.nan])
    summary["step_time_median_s"] = float(np.median(times))
    summary["step_time_p95_s"] = float(np.percentile(times, 95))
    return {"metrics": summary, "episodes": rows, "records": records,
            "step_times": np.asarray(step_times, dtype=np.float64)}


EPISODE_KEYS = ("episode", "episode_seed", "step_time_median_s", "copy_of")


def _bytes_of(value: Any) -> bytes:
    try:
        return np.ascontiguousarray(np.asarray(value, dtype=np.float64)).tobytes()
    except (TypeError, ValueError):  # structured observations (dicts, graphs)
        return pickle.dumps(value, protocol=4)


def episode_fingerprint(traj: Trajectory) -> str:
    """A hash of an episode's observations, actions and rewards: equal for identical
    copies only."""
    digest = hashlib.sha256()
    for item in (*traj.observations, *traj.actions):
        digest.update(_bytes_of(item))
    digest.update(np.asarray(traj.rewards, dtype=np.float64).tobytes())
    return digest.hexdigest()


def mark_copies(rows: list[dict], fingerprints: list[str]) -> list[dict]:
    """Mark each row that repeats an earlier episode with ``copy_of`` (that episode's index;
    -1 for a first occurrence); returns the distinct rows."""
    first: dict[str, int] = {}
    for i, (row, fp) in enumerate(zip(rows, fingerprints, strict=True)):
        row["copy_of"] = first.get(fp, -1)
        first.setdefault(fp, i)
    return [r for r in rows if r["copy_of"] < 0]


def _mean(values: list[float]) -> float:
    """The plain mean (a NaN or infinite episode value stays visible in the cell); NaN when
    there is no value (a conditional metric no episode defines)."""
    return float(np.mean(values)) if values else float("nan")


MAX_DEMO_EPISODES = 100_000
"""A bound on the expert episodes one demos stage rolls out to reach its steps."""


def _demos(task, seed: int, episodes: int, min_steps: int = 0) -> list[Trajectory]:
    """Expert episodes on the task's training episodes (``Task.training_env``), never on
    the evaluation seeds: ``episodes`` of them, and more (the next seeds of the same
    stream, so a longer set extends a shorter one) until they hold ``min_steps`` steps."""
    expert = task.expert()
    seeds = demo_seeds(seed, MAX_DEMO_EPISODES)
    out = [rollout(task.training_env(s), expert, seed=s) for s in seeds[:episodes]]
    while sum(len(t.actions) for t in out) < min_steps:
        if len(out) == len(seeds):
            raise RuntimeError(f"{len(out)} expert episodes hold fewer than {min_steps} "
                               f"steps")
        s = seeds[len(out)]
        out.append(rollout(task.training_env(s), expert, seed=s))
    return out


def _execute(payload: dict[str, Any], inputs: dict[str, Any], log: logging.Logger,
             notes: dict[str, Any]) -> Any:
    kind, seed = payload["kind"], payload["seed"]
    task = registry.get_task(payload["task"])(**payload["task_params"])
    stage_seed = stream_seed(seed, kind)
    seed_everything(stage_seed)
    if kind == "demos":
        return _demos(task, seed, payload["settings"]["demo_episodes"],
                      payload["settings"].get("demo_steps", 0))
    method = registry.get_method(payload["method"])(**payload["method_params"])
    ctx = Context(
        params=method.params, seed=seed, profile=payload["profile"], budget=payload["budget"],
        rng=np.random.default_rng(stage_seed), log=log, demos=inputs.get("demos"),
        fitted=inputs.get("fit"), trained=inputs.get("train"),
    )
    notes["ctx"] = ctx
    if kind == "fit":
        return method.fit(task, ctx)
    if kind == "train":
        return method.train(task, ctx)
    if kind == "evaluate":
        policy = method.policy(task, ctx)
        return evaluate(task, policy, seed, payload["settings"]["eval_episodes"])
    raise ValueError(f"unknown stage kind {kind!r}")


def run_stage(payload: dict[str, Any], inputs: dict[str, Any]) -> tuple[dict[str, Any], Any]:
    """Run one stage; returns (meta, artifact). ``meta['status']`` is done or failed."""
    from bench.engine.provenance import machine, worker_provenance

    buffer = io.StringIO()
    log = logging.getLogger(f"bench.stage.{payload['kind']}")
    started, t0 = time.time(), time.perf_counter()
    artifact, status, error = None, "done", None
    limit = float(payload.get("timeout_s") or 0)
    notes: dict[str, Any] = {}
    try:
        with _captured_log(buffer):  # discovery and a cold worker's torch import are no
            registry.discover()      # part of the stage's time limit
            registry.import_plugins(payload.get("plugins") or [])
            torch_module()
        t0 = time.perf_counter()
        with _captured_log(buffer), _time_limit(limit), threadpool_limits(1):
            artifact = _execute(payload, inputs, log, notes)
    except BaseException as err:  # noqa: BLE001 - every failure is reported, never raised
        if isinstance(err, KeyboardInterrupt):
            raise
        status, error = "failed", traceback.format_exc()
        artifact = None
    wall = time.perf_counter() - t0
    if status == "done" and limit and wall > limit * 1.05 + 1.0:
        # the alarm could not interrupt (a C extension, or not the main thread)
        status, artifact = "failed", None
        error = f"StageTimeout: ran {wall:.1f} s, past its time limit of {limit:g} s"
    meta = {
        "key": payload["key"], "kind": payload["kind"], "status": status, "error": error,
        "started_at": started, "wall_s": wall,
        "host": socket.gethostname(), "pid": os.getpid(), **worker_provenance(),
        "machine": machine(), "log": buffer.getvalue(),
    }
    ctx = notes.get("ctx")
    if ctx is not None:
        meta["diagnostics"] = dict(ctx.diagnostics)
        meta["time_limit"] = ctx.time_limit
        if ctx.episodes:
            meta["episodes"] = list(ctx.episodes)
    return meta, artifact
