"""Stage-time estimates and the scheduler's order: longest estimated path to the end first."""

from bench import spec
from bench.engine import plan as planner
from bench.engine.estimate import _params, _signature, priorities, schedule, stage_estimate
from bench.engine.execute import SerialExecutor, run_plan
from bench.engine.plan import Stage
from bench.storage.store import Store
from tests.conftest import lqr_exp


def _stage(key, kind="fit", deps=None, **params):
    return Stage(kind, key, "t", {}, 0, "m", params, profile="quick", deps=deps or {})


def test_priority_is_the_longest_estimated_path_to_the_end():
    stages = {"d": _stage("d", "demos"), "f": _stage("f", deps={"demos": "d"}, n=100),
              "e": _stage("e", "evaluate", deps={"fit": "f"}), "g": _stage("g", n=20)}
    times = {_signature(stages["f"]): [(50.0, {}, _params(stages["f"])),
                                       (5.0, {}, _params(stages["g"]))],
             _signature(stages["d"]): [(2.0, {}, "{}")]}
    level = priorities(stages, times)
    # e has no estimate: it counts as the median of the known ones (2, 50, 5 -> 5)
    assert level == {"e": 5.0, "f": 55.0, "d": 57.0, "g": 5.0}
    # with no history every stage counts 1 s: the longest chain of stages goes first
    assert priorities(stages, {}) == {"e": 1.0, "f": 2.0, "d": 3.0, "g": 1.0}


def test_estimate_prefers_the_times_of_the_same_method_parameters():
    big, small, other = _stage("a", n=100), _stage("b", n=20), _stage("c", n=7)
    times = {_signature(big): [(50.0, {}, _params(big)), (60.0, {}, _params(big)),
                               (5.0, {}, _params(small))]}
    assert stage_estimate(big, times) == (55.0, "seen")
    assert stage_estimate(small, times) == (5.0, "seen")
    assert stage_estimate(other, times) == (50.0, "seen")  # the median of all three
    assert stage_estimate(_stage("x", "train"), times) == (None, "unknown")


def test_estimate_prefers_the_times_of_the_same_named_choices():
    """A SCIP fit of parameters never fitted counts as the SCIP fits seen, not as the
    median of every fit (mostly alternating ones, ten times shorter)."""
    scip = [_stage(f"s{n}", n=n, solver="scip") for n in (20, 40)]
    alt = [_stage(f"a{n}", n=n, solver="alternating") for n in (20, 40, 60)]
    times = {_signature(scip[0]): [(2000.0, {}, _params(scip[0])),
                                   (1000.0, {}, _params(scip[1])),
                                   *[(100.0 + n, {}, _params(a)) for n, a in enumerate(alt)]]}
    assert stage_estimate(_stage("s", n=100, solver="scip"), times) == (1500.0, "seen")
    assert stage_estimate(_stage("a", n=100, solver="alternating"), times) == (101.0, "seen")
    # a choice never seen counts as every fit seen
    assert stage_estimate(_stage("b", n=100, solver="bigm"), times) == (102.0, "seen")


def test_a_budget_override_scales_the_estimate_of_its_profile_by_the_counts():
    """A quick training whose budget sets 10x the episodes (an experiment's budget:) is
    estimated at 10x the quick trainings seen, not at their time."""
    seen = Stage("train", "a", "t", {}, 0, "m", {}, profile="quick", budget={"episodes": 1000})
    longer = Stage("train", "b", "t", {}, 0, "m", {}, profile="quick",
                   budget={"episodes": 10000})
    times = {_signature(seen): [(60.0, {"episodes": 1000.0}, _params(seen)),
                                (80.0, {"episodes": 1000.0}, _params(seen))]}
    assert stage_estimate(seen, times) == (70.0, "seen")
    assert stage_estimate(longer, times) == (700.0, "scaled")


def test_a_method_never_timed_takes_its_kind_and_task_from_the_other_methods():
    """A robot training of a new method is estimated as the robot trainings of the methods
    seen (their median), not as the median of every stage of the plan; other tasks and
    other profiles do not count, and a kind never timed on the task stays unknown."""
    sac = Stage("train", "a", "robot", {}, 0, "bilevel-original", {}, profile="quick")
    td3 = Stage("train", "b", "robot", {}, 0, "e2e-rl", {}, profile="quick")
    other_task = Stage("train", "c", "av", {}, 0, "e2e-rl", {}, profile="quick")
    paper = Stage("train", "d", "robot", {}, 0, "e2e-rl", {}, profile="paper")
    times = {_signature(sac): [(400.0, {}, "")], _signature(td3): [(600.0, {}, ""),
                                                                    (800.0, {}, "")],
             _signature(other_task): [(5.0, {}, "")], _signature(paper): [(9000.0, {}, "")]}
    new = Stage("train", "n", "robot", {}, 0, "bilevel-cvxpy", {}, profile="quick")
    assert stage_estimate(new, times) == (600.0, "kindred")
    fit = Stage("fit", "f", "robot", {}, 0, "bilevel-cvxpy", {}, profile="quick")
    assert stage_estimate(fit, times) == (None, "unknown")
    # a method seen at this task keeps its own times
    assert stage_estimate(sac, times) == (400.0, "seen")


class _Recording(SerialExecutor):
    def __init__(self) -> None:
        super().__init__()
        self.order: list[Stage] = []

    def submit(self, stage, inputs):
        self.order.append(stage)
        return super().submit(stage, inputs)


def test_the_scheduler_submits_the_longest_fits_first(write_exp, tmp_path):
    exp = spec.load(write_exp(lqr_exp(grid={"seed": [0, 1], "linear-bc.n_demos": [1, 2]},
                                      methods={"linear-bc": {}}), "e.yaml"))
    plan = planner.build(exp)
    fits = [s for s in plan.stages.values() if s.kind == "fit"]
    assert {s.method_params["n_demos"] for s in fits} == {1, 2}
    times = {_signature(fits[0]): [(100.0 if s.method_params["n_demos"] == 2 else 1.0, {},
                                    _params(s)) for s in fits]}
    executor = _Recording()
    store = Store(tmp_path / "r", exp.id)
    with store.locked():
        summary = run_plan(plan, store, executor, times=times)
    assert summary.failed == 0
    order = [s.method_params["n_demos"] for s in executor.order if s.kind == "fit"]
    assert order == sorted(order, reverse=True) and order[0] == 2
    # the order changes no number: the same runs as in plan order
    plain = Store(tmp_path / "p", exp.id)
    with plain.locked():
        run_plan(plan, plain, SerialExecutor())
    cols = ["method", "seed", "reward"]
    a, b = (s.runs_table(plan)[cols].sort_values(cols).reset_index(drop=True)
            for s in (store, plain))
    assert a.equals(b)


def test_the_schedule_replays_the_scheduler_on_the_estimates():
    """d1 (10 s) -> f1 (100 s) -> e1 (1 s), d2 (10 s) -> f2 (50 s), g (30 s) on 2 workers:
    d1 and d2 at 0, f1 and f2 at 10, g at 60 (when f2 ends), e1 at 110: 111 s in all;
    201 s on one worker; with d1 done f1 starts at once."""
    walls = {"d1": 10.0, "f1": 100.0, "e1": 1.0, "d2": 10.0, "f2": 50.0, "g": 30.0}
    stages = {"d1": _stage("d1", "demos", n=1), "f1": _stage("f1", deps={"d": "d1"}, n=1),
              "e1": _stage("e1", "evaluate", deps={"f": "f1"}, n=1),
              "d2": _stage("d2", "demos", n=2), "f2": _stage("f2", deps={"d": "d2"}, n=2),
              "g": _stage("g", "train", n=3)}
    times: dict = {}
    for key, stage in stages.items():
        times.setdefault(_signature(stage), []).append((walls[key], {}, _params(stage)))
    assert schedule(stages, times, 2) == 111.0
    assert schedule(stages, times, 1) == sum(walls.values())
    assert schedule(stages, times, 2, done={"d1"}) == 101.0  # f1 0-100, e1 to 101
    assert schedule(stages, times, 2, done=set(stages)) == 0.0


def test_dry_run_prints_the_estimated_wall_time(write_exp, tmp_path):
    from tests.conftest import run_cli

    path = write_exp(lqr_exp(), "e.yaml")
    results = tmp_path / "res"
    out = run_cli("run", str(path), "--results", str(results), "--dry-run", "--workers", "2")
    assert out.returncode == 0, out.stderr
    assert "estimated: 0.00 CPU hours" in out.stdout and "on 2 workers" in out.stdout
    assert "count as the median" in out.stdout  # nothing timed yet
    run = run_cli("run", str(path), "--results", str(results), "--executor", "serial")
    assert run.returncode == 0, run.stderr
    again = run_cli("run", str(path), "--results", str(results), "--dry-run")
    assert "nothing to run" in again.stdout
