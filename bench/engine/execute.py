"""Executing a plan: a scheduler over a serial or a Ray executor, the driver writing the store.

The scheduler submits every stage whose inputs are ready, up to the executor's capacity,
and writes each result as it arrives: workers return artifacts, the driver alone writes.
A failing stage fails the cells that depend on it (with its traceback) and the rest of
the grid goes on. A stage running past its time limit is cancelled; a worker that dies is
retried up to the stage's ``retries``, and the stage's meta lists each death (``retries``).
"""

from __future__ import annotations

import logging
import os
import pickle
import socket
import sys
import time
from dataclasses import dataclass, field
from typing import Any, Protocol

from bench.core import kernels
from bench.core.errors import ClusterUnreachableError
from bench.engine.estimate import Times, priorities
from bench.engine.plan import Plan, Stage
from bench.engine.progress import Progress
from bench.engine.provenance import git_commit
from bench.engine.stages import run_stage
from bench.storage.store import ArtifactError, CorruptArtifactError, Store, is_pruned

GRACE_S = 30.0
"""Beyond a stage's own time limit (enforced in the worker), the driver cancels it."""
TABLE_EVERY_S = 2.0
UPSTREAM_FIELDS = ("wall_s", "host", "machine", "diagnostics", "time_limit", "retries")
"""What a run's meta keeps of each stage it used."""


class Executor(Protocol):
    """What runs the stages of a plan (:class:`SerialExecutor`, :class:`RayExecutor`, or a
    user's): it takes the stages the scheduler submits and hands back their results; the
    driver alone writes the store. A handle is whatever ``submit`` returns."""

    name: str
    """Recorded with each stage (``serial``, ``ray``)."""
    capacity: int
    """How many stages may run at once."""

    def put(self, obj: Any) -> Any:
        """A reference to ``obj`` that ``submit``'s inputs may hold (the object itself,
        its pickle, or a cluster's object reference)."""

    def submit(self, stage: Stage, inputs: dict[str, Any]) -> Any:
        """Start ``stage`` with the references of its inputs; a handle."""

    def wait(self, handles: list[Any], timeout: float) -> list[tuple[Any, dict, Any]]:
        """The handles finished within ``timeout`` s: (handle, meta, artifact) each."""

    def artifact_ref(self, handle: Any, artifact: Any) -> Any:
        """A reference to a finished stage's artifact, for the stages that need it."""

    def forget(self, handle: Any) -> None:
        """Release what the executor holds of a finished stage."""

    def cancel(self, handle: Any) -> None:
        """Stop a running stage (past its time limit)."""

    def close(self) -> None:
        """Release the workers."""


class StageStore(Protocol):
    """What the scheduler reads and writes of a results store (:class:`bench.storage.store.Store`,
    or :class:`bench.engine.paper.RoutedStore` over several)."""

    def read_meta(self, stage: Stage) -> dict[str, Any] | None:
        """A stored stage's meta.json, None where it is absent."""

    def damaged(self, stages: list[Stage]) -> dict[str, list[str]]:
        """key -> problems of every stored stage among ``stages`` that fails its checks."""

    def load_artifact(self, stage: Stage) -> Any:
        """A stored stage's artifact (checked against its checksum)."""

    def write_stage(self, stage: Stage, meta: dict[str, Any], artifact: Any) -> None:
        """Store a finished demos, fit or train stage."""

    def write_run(self, stage: Stage, meta: dict[str, Any], result: dict[str, Any] | None,
                  cell: dict[str, Any], upstream: dict[str, Any]) -> None:
        """Store an evaluated (or failed) cell."""

    def write_runs_table(self, plan: Plan) -> Any:
        """Rebuild the runs table from the stored runs."""

    def discard(self, stage: Stage) -> None:
        """Remove a damaged stored stage so that it runs again."""


@dataclass
class Summary:
    """What a run did: stages run, found in the store, failed; cells by status."""

    ran: int = 0
    cached: int = 0
    failed: int = 0
    cells_done: int = 0
    cells_failed: int = 0
    wall_s: float = 0.0
    errors: dict[str, str] = field(default_factory=dict)
    damaged: dict[str, list[str]] = field(default_factory=dict)
    """Stored entries that failed their checks (unreadable meta, checksum) and were rerun."""
    adopted: dict[str, str] = field(default_factory=dict)
    """Stages copied from sibling experiments of the results folder (key -> experiment)."""


class SerialExecutor:
    """Runs each stage in this process when submitted: for debugging, and a reference.

    Artifacts travel pickled, as they do to Ray workers, so a stage that mutates its inputs
    cannot change what the next stage receives.
    """

    name = "serial"
    capacity = 1

    def __init__(self) -> None:
        self._results: dict[int, tuple[dict, Any]] = {}
        self._next = 0

    def put(self, obj: Any) -> bytes:
        return pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)

    def submit(self, stage: Stage, inputs: dict[str, bytes]) -> int:
        self._next += 1
        copies = {kind: pickle.loads(blob) for kind, blob in inputs.items()}  # noqa: S301
        self._results[self._next] = run_stage(stage.payload(), copies)
        return self._next

    def wait(self, handles: list[int], timeout: float) -> list[tuple[int, dict, Any]]:
        return [(h, *self._results.pop(h)) for h in handles if h in self._results]

    def artifact_ref(self, handle: int, artifact: Any) -> bytes:
        return self.put(artifact)

    def forget(self, handle: int) -> None:
        pass

    def cancel(self, handle: int) -> None:
        self._results.pop(handle, None)

    def close(self) -> None:
        pass


def _ray_stage(payload: dict[str, Any], kinds: list[str], *artifacts: Any):
    return run_stage(payload, dict(zip(kinds, artifacts, strict=True)))


ADDRESS_TIMEOUT_S = 10.0
"""How long a cluster address may take to accept a connection before the run stops."""


def check_address(address: str, timeout: float = ADDRESS_TIMEOUT_S) -> None:
    """Refuse a ``host:port`` (or ``ray://host:port``) where nothing accepts a TCP
    connection within ``timeout`` (Ray itself would wait for minutes); ``auto`` and
    ``local`` pass as they are."""
    if address in ("auto", "local"):
        return
    target = address.split("://", 1)[-1]
    host, sep, port = target.rpartition(":")
    if not sep or not port.isdigit():
        raise ClusterUnreachableError(f"--address {address!r}: expected HOST:PORT (e.g. the "
                                      f"head's 10.0.0.1:6379), auto or local")
    try:
        with socket.create_connection((host.strip("[]"), int(port)), timeout=timeout):
            pass
    except OSError as err:
        why = err.strerror or type(err).__name__
        raise ClusterUnreachableError(
            f"--address {address}: nothing accepts a connection at {host}:{port} within "
            f"{timeout:g} s ({why}); start Ray there (ray start --head --port={port}) or "
            f"leave out --address for a local Ray") from None


def local_workers(workers: int | None) -> tuple[int, str | None]:
    """The local Ray's CPUs for ``--workers``: at most this machine's cores, with a note
    when ``workers`` asked for more (more workers than cores only add memory and start-up
    time, never speed)."""
    cores = os.cpu_count() or 1
    if workers is None:
        return cores, None
    if workers > cores:
        return cores, (f"--workers {workers}: this machine has {cores} cores; running "
                       f"{cores} workers")
    return workers, None


def init_ray(workers: int | None = None, address: str | None = None):
    """Start an embedded local Ray with ``workers`` CPUs (always a new one, whatever runs on
    the machine), or connect to ``address`` (default ``$RAY_ADDRESS``; ``auto``: the running
    cluster). Workers get one BLAS/torch thread each and the pinned kernels' variables
    (:mod:`bench.core.kernels`) from their start; local workers import from the driver's
    working directory."""
    import ray

    address = address or os.environ.get("RAY_ADDRESS")
    env = {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
           "BENCH_PLUGINS": os.environ.get("BENCH_PLUGINS", ""),
           "BENCH_KERNELS": os.environ.get("BENCH_KERNELS", "pinned"), **kernels.wanted()}
    if not address:
        env["PYTHONPATH"] = os.pathsep.join(
            p for p in (os.getcwd(), os.environ.get("PYTHONPATH", "")) if p)
    kwargs: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False,
                              "logging_level": logging.WARNING,
                              "runtime_env": {"env_vars": env}}
    if address:
        check_address(address)
        ray.init(address=address, **kwargs)
    else:  # "local": a fresh embedded Ray even when a cluster (or its stale address file) is
        # on this machine; `--address auto` opts into that cluster
        ray.init(address="local", num_cpus=local_workers(workers)[0], **kwargs)
    return ray


class _RayTask:
    """One stage on Ray across its attempts: the current object refs and the failures of
    the attempts before (a worker that died)."""

    def __init__(self, stage: Stage, inputs: dict[str, Any]) -> None:
        self.stage, self.inputs = stage, inputs
        self.meta_ref: Any = None
        self.art_ref: Any = None
        self.retries: list[dict[str, Any]] = []


def _worker_died(ray: Any) -> tuple[type[BaseException], ...]:
    """Ray's exceptions for a stage whose process (or node) died: a system failure, retried;
    an exception the stage raised is not."""
    names = ("WorkerCrashedError", "NodeDiedError", "LocalRayletDiedError", "OutOfMemoryError")
    return tuple(getattr(ray.exceptions, n) for n in names if hasattr(ray.exceptions, n))


class RayExecutor:
    """Ray tasks: an embedded local Ray by default, a cluster given ``address``.

    A stage whose worker dies is submitted again by the driver, up to the stage's
    ``retries``; each such failure is recorded under ``retries`` in the stage's meta.
    If Ray is already initialized in this process it is used as it is (and left running).
    """

    name = "ray"
    capacity = 1
    """Set from the workers the cluster grants, when it starts."""

    def __init__(self, workers: int | None = None, address: str | None = None) -> None:
        import ray

        if address or os.environ.get("RAY_ADDRESS"):
            check_address(address or os.environ["RAY_ADDRESS"])  # before the lock is held long
        self.ray = ray
        self._owns = not ray.is_initialized()
        self._reaper = None
        if self._owns:
            init_ray(workers, address)
            if not (address or os.environ.get("RAY_ADDRESS")):  # an embedded Ray is ours
                from bench.engine.reaper import watch

                self._reaper = watch()
        cpus = int(ray.cluster_resources().get("CPU", 1))
        self.capacity = max(1, min(workers, cpus) if workers else cpus)
        self.note = None  # more workers asked for than Ray has CPUs: said, and capped
        if workers and workers > self.capacity:
            self.note = (f"--workers {workers}: Ray has {cpus} CPUs here; running "
                         f"{self.capacity} workers")
        self._remote = ray.remote(num_cpus=1)(_ray_stage)
        self._died = _worker_died(ray)
        self._by_ref: dict[Any, _RayTask] = {}

    def put(self, obj: Any) -> Any:
        return self.ray.put(obj)

    def _launch(self, task: _RayTask) -> None:
        kinds = list(task.inputs)
        task.meta_ref, task.art_ref = self._remote.options(
            num_returns=2, max_retries=0, retry_exceptions=False
        ).remote(task.stage.payload(), kinds, *(task.inputs[k] for k in kinds))
        self._by_ref[task.meta_ref] = task

    def submit(self, stage: Stage, inputs: dict[str, Any]) -> _RayTask:
        task = _RayTask(stage, inputs)
        self._launch(task)
        return task

    def wait(self, handles: list[_RayTask], timeout: float
             ) -> list[tuple[_RayTask, dict, Any]]:
        if not handles:
            return []
        refs = [h.meta_ref for h in handles]
        ready, rest = self.ray.wait(refs, num_returns=1, timeout=timeout)
        if ready and rest:  # collect whatever else is finished, without waiting
            ready += self.ray.wait(rest, num_returns=len(rest), timeout=0)[0]
        out = []
        for ref in ready:
            task = self._by_ref.pop(ref)
            try:
                meta = self.ray.get(ref)
                artifact = self.ray.get(task.art_ref) if meta["status"] == "done" else None
            except self._died as err:
                task.retries.append({"error": f"{type(err).__name__}: {err}".strip()[:2000],
                                     "at": time.time()})
                if len(task.retries) <= task.stage.retries:
                    logging.getLogger(__name__).warning(
                        "%s: its worker died (%s); attempt %d of %d", task.stage.label,
                        type(err).__name__, len(task.retries) + 1, task.stage.retries + 1)
                    self._launch(task)
                    continue
                meta = {"status": "failed", "error": task.retries[-1]["error"],
                        "wall_s": None, "log": ""}
                artifact = None
            except Exception as err:  # noqa: BLE001 - reported with the stage, never hidden
                meta = {"status": "failed", "error": f"{type(err).__name__}: {err}",
                        "wall_s": None, "log": ""}
                artifact = None
            if task.retries:
                meta = {**meta, "retries": task.retries}
            out.append((task, meta, artifact))
        return out

    def artifact_ref(self, handle: _RayTask, artifact: Any) -> Any:
        ref, handle.art_ref = handle.art_ref, None
        return ref if ref is not None else self.ray.put(artifact)

    def forget(self, handle: _RayTask) -> None:
        """Drop the artifact reference of a finished stage nobody consumes."""
        handle.art_ref = None

    def cancel(self, handle: _RayTask) -> None:
        self._by_ref.pop(handle.meta_ref, None)
        self.ray.cancel(handle.meta_ref, force=True)
        handle.art_ref = None

    def close(self) -> None:
        if self._owns:
            self.ray.shutdown()
        if self._reaper is not None:
            self._reaper.kill()
            self._reaper.wait()
            self._reaper = None


def make_executor(kind: str, workers: int | None = None, address: str | None = None):
    """``serial`` or ``ray`` (``workers`` local CPUs, or a cluster ``address``)."""
    if kind == "serial":
        return SerialExecutor()
    if kind == "ray":
        executor = RayExecutor(workers=workers, address=address)
        if executor.note:
            print(f"bench: {executor.note}", file=sys.stderr)
        return executor
    raise ValueError(f"unknown executor {kind!r}; valid executors: ray, serial")


def pruned_inputs(stages: dict[str, Stage], todo, done: set[str], store: Store) -> set[str]:
    """The pruned stages (:meth:`Store.prune`) among ``done`` that a stage of ``todo`` needs,
    transitively (a pruned stage that runs again needs its own inputs' artifacts): the ones
    a run computes again. A pruned stage nothing still to run needs stays done."""
    out: set[str] = set()
    queue = list(todo)
    while queue:
        for dep in stages[queue.pop()].deps.values():
            if dep in done and dep not in out and is_pruned(store.read_meta(stages[dep])):
                out.add(dep)
                queue.append(dep)
    return out


def done_stages(plan: Plan, store: StageStore,
                damaged: dict[str, list[str]] | None = None) -> set[str]:
    """The stages of ``plan`` that ``store`` holds finished and intact (``damaged``: what
    :meth:`StageStore.damaged` says, read here when not given), less the pruned ones that a
    stage still to run needs (:func:`pruned_inputs`): the stages a run does not compute."""
    stages = plan.stages
    damaged = store.damaged(stages.values()) if damaged is None else damaged
    done = {k for k, s in stages.items() if k not in damaged
            and (store.read_meta(s) or {}).get("status") == "done"}
    return done - pruned_inputs(stages, [k for k in stages if k not in done], done, store)


def _cell_info(plan: Plan, key: str) -> dict[str, Any]:
    stage = plan.stages[key]
    cell = plan.cells[stage.cells[0]]
    return {"experiment": plan.experiment.name, "profile": plan.experiment.profile,
            "task": cell.task, "task_params": cell.task_params, "method": cell.method,
            "method_params": cell.method_params, "seed": cell.seed, "axes": cell.axes}


class _Scheduler:
    """One run of a plan: the stages left to run, those running, and what each step does.

    ``run`` loops over three steps until nothing is left: :meth:`submit_ready` (every stage
    whose inputs are done, longest estimated path first, up to the executor's capacity; a
    stage below a failed one fails without running), :meth:`collect` (store each finished
    stage) and :meth:`enforce_limits` (cancel a stage past its time limit)."""

    def __init__(self, plan: Plan, store: StageStore, executor: Executor,
                 progress: Progress | None,
                 times: Times | None = None) -> None:
        self.plan, self.store, self.executor = plan, store, executor
        self.stages = stages = plan.stages
        self.summary = Summary()
        self.summary.damaged = store.damaged(stages.values())
        for key, problems in self.summary.damaged.items():
            logging.getLogger(__name__).warning("rerunning %s (%s): %s", key,
                                                stages[key].label, problems[0])
        self.done = done_stages(plan, store, self.summary.damaged)
        self.summary.cached = len(self.done)
        self.priority = priorities(stages, times or {})
        self.todo = sorted((k for k in stages if k not in self.done),
                           key=lambda k: -self.priority[k])
        """Longest estimated path to the end first (:func:`bench.engine.estimate.priorities`)."""
        self.failed: dict[str, str] = {}
        self.metas: dict[str, dict[str, Any]] = {
            k: store.read_meta(stages[k]) or {} for k in self.done
            if stages[k].kind != "evaluate"}
        self.refs: dict[str, Any] = {}
        self.pending_users: dict[str, int] = {}
        for key in self.todo:
            for dep in stages[key].deps.values():
                self.pending_users[dep] = self.pending_users.get(dep, 0) + 1
        self.running: dict[Any, tuple[str, float]] = {}
        self.progress = progress or Progress(total=0, stream=None)
        self.progress.total, self.progress.cached = len(self.todo), len(self.done)
        self.provenance = {"git": git_commit(), "executor": executor.name}

    # -- bookkeeping -----------------------------------------------------------------------
    def ref_of(self, dep: str) -> Any:
        """The executor's handle on a finished stage's artifact (loaded once)."""
        if dep not in self.refs:
            self.refs[dep] = self.executor.put(self.store.load_artifact(self.stages[dep]))
        return self.refs[dep]

    def release(self, stage: Stage) -> None:
        """``stage`` no longer needs its inputs: drop those nobody else waits for."""
        for dep in stage.deps.values():
            self.pending_users[dep] -= 1
            if self.pending_users[dep] <= 0:
                self.refs.pop(dep, None)

    def upstream(self, key: str) -> dict[str, Any]:
        """What a run's meta keeps of each stage it used."""
        return {kind: {"key": dep, **{k: self.metas.get(dep, {}).get(k)
                                      for k in UPSTREAM_FIELDS}}
                for kind, dep in self.stages[key].deps.items()}

    def fail(self, key: str, error: str, meta: dict[str, Any] | None = None,
             upstream_failure: bool = False) -> None:
        """Record a failed stage; a failed evaluation is stored as a failed run."""
        self.failed[key] = error
        self.summary.failed += 1
        stage = self.stages[key]
        if not upstream_failure:
            self.summary.errors[stage.label] = (error.strip().splitlines() or ["?"])[-1]
        if stage.kind == "evaluate":
            self.summary.cells_failed += 1
            meta = {**(meta or {}), "key": key, "kind": "evaluate", "status": "failed",
                    "error": error, **self.provenance}
            self.store.write_run(stage, meta, None, _cell_info(self.plan, key),
                                 self.upstream(key))
        self.progress.update(failed=1)

    # -- the three steps -------------------------------------------------------------------
    def submit_ready(self) -> None:
        """Submit the stages whose inputs are done, up to the executor's capacity; fail those
        below a failed stage; rerun an input whose stored artifact is damaged."""
        for key in list(self.todo):
            stage = self.stages[key]
            bad = [d for d in stage.deps.values() if d in self.failed]
            if bad:
                self.todo.remove(key)
                self.release(stage)
                dep = self.stages[bad[0]]
                self.fail(key, f"upstream stage {dep.key} ({dep.label}) failed:\n"
                               f"{self.failed[bad[0]]}", upstream_failure=True)
                continue
            if len(self.running) >= self.executor.capacity:
                continue
            if not all(d in self.done for d in stage.deps.values()):
                continue
            try:
                inputs = {kind: self.ref_of(dep) for kind, dep in stage.deps.items()}
            except CorruptArtifactError as err:  # a damaged entry: run it again
                self._rerun_damaged(stage, err)
                break
            except ArtifactError as err:  # intact but unreadable: say so, run nothing
                self.todo.remove(key)
                self.release(stage)
                self.fail(key, str(err))
                continue
            self.todo.remove(key)
            handle = self.executor.submit(stage, inputs)
            self.running[handle] = (key, time.monotonic())
            self.progress.update(running=len(self.running))

    def _rerun_damaged(self, stage: Stage, err: Exception) -> None:
        dep = next(d for d in stage.deps.values() if d not in self.refs)
        logging.getLogger(__name__).warning("rerunning %s: %s", dep, err)
        self.store.discard(self.stages[dep])
        self.done.discard(dep)
        self.summary.cached -= 1
        self.todo.insert(0, dep)
        for up in self.stages[dep].deps.values():
            self.pending_users[up] = self.pending_users.get(up, 0) + 1
        self.progress.total += 1

    def collect(self, timeout: float = 0.25) -> None:
        """Store every stage that finished (the driver alone writes)."""
        for handle, meta, artifact in self.executor.wait(list(self.running), timeout=timeout):
            key, _ = self.running.pop(handle)
            stage = self.stages[key]
            self.release(stage)
            meta = {**meta, **self.provenance}
            if meta["status"] != "done" or stage.kind == "evaluate" or \
                    not self.pending_users.get(key, 0):
                self.executor.forget(handle)
            if meta["status"] != "done":
                self.fail(key, meta.get("error") or "unknown failure", meta)
            elif stage.kind == "evaluate":
                self.store.write_run(stage, meta, artifact, _cell_info(self.plan, key),
                                     self.upstream(key))
                self.summary.cells_done += 1
                self.summary.ran += 1
                self.done.add(key)
                self.progress.update(done=1, running=len(self.running))
            else:
                self.store.write_stage(stage, meta, artifact)
                self.metas[key] = meta
                if self.pending_users.get(key, 0) > 0:
                    self.refs[key] = self.executor.artifact_ref(handle, artifact)
                self.done.add(key)
                self.summary.ran += 1
                self.progress.update(done=1, running=len(self.running))
            self.progress.update(running=len(self.running))

    def enforce_limits(self) -> None:
        """Cancel a stage past its time limit (the worker's own alarm fires first, once per
        attempt; this is the driver's backstop)."""
        now = time.monotonic()
        for handle, (key, started) in list(self.running.items()):
            stage = self.stages[key]
            limit = stage.timeout_s * (stage.retries + 1) + GRACE_S if stage.timeout_s else 0
            if limit and now - started > limit:
                self.executor.cancel(handle)
                self.running.pop(handle)
                self.release(stage)
                self.fail(key, f"StageTimeout: cancelled by the driver after "
                               f"{now - started:.0f} s (stage limit {stage.timeout_s:g} s)")

    def run(self) -> Summary:
        t_start = time.perf_counter()
        last_table = 0.0
        try:
            while self.todo or self.running:
                self.submit_ready()
                self.collect()
                self.enforce_limits()
                if time.monotonic() - last_table > TABLE_EVERY_S:
                    self.store.write_runs_table(self.plan)
                    last_table = time.monotonic()
        except BaseException:
            for handle in self.running:
                self.executor.cancel(handle)
            raise
        finally:
            self.store.write_runs_table(self.plan)
            self.progress.close()
        self.summary.cells_done = sum(1 for k in set(self.plan.cell_keys) if k in self.done)
        self.summary.wall_s = time.perf_counter() - t_start
        return self.summary


def run_plan(plan: Plan, store: StageStore, executor: Executor,
             progress: Progress | None = None,
             times: Times | None = None) -> Summary:
    """Run every stage of ``plan`` not yet in ``store``, the ready stage with the longest
    estimated path to the end first (estimates from ``times``, :mod:`bench.engine.estimate`);
    the caller holds the store lock."""
    return _Scheduler(plan, store, executor, progress, times).run()


def log_to_stderr() -> None:
    """Plain logging for the CLI."""
    logging.basicConfig(stream=sys.stderr, level=logging.WARNING, format="%(message)s")
