"""Stage-time estimates and the scheduler's order: longest estimated path to the end first."""

from bench import plan as planner
from bench import spec
from bench.estimate import _params, _signature, priorities, stage_estimate
from bench.execute import SerialExecutor, run_plan
from bench.plan import Stage
from bench.store import Store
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
