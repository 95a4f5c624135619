"""Imitation: the regressors fit planted decisions, and the decoded actions stay feasible."""

import numpy as np
import pytest

from bench import rollout
from methods.imitation import ImitationPolicy, state_features
from methods.supervised.regressors import regressor
from tasks.robot import Robot
from tasks.scim import SCIM

PARAMS = {"neighbours": 1, "trees": 50, "hidden": 64, "epochs": 400, "lr": 3e-3}


@pytest.fixture(scope="module")
def scim_demos():
    task = SCIM()
    steps = []
    for seed in range(4):
        expert = task.expert()
        expert.reset(seed)
        traj = rollout(task.make_env(seed), expert, seed=seed)
        steps += list(zip(traj.observations, traj.actions, strict=False))
    x = np.stack([state_features(task, o) for o, _ in steps])
    y = np.stack([task.demo_subgoal(o, u) for o, u in steps])
    return task, x, y


def test_knn_with_one_neighbour_reproduces_its_training_decisions(scim_demos):
    _, x, y = scim_demos
    model = regressor("knn", PARAMS, len(x), seed=0).fit(x, y)
    np.testing.assert_allclose(model.predict(x), y, atol=1e-9)


@pytest.mark.parametrize("model", ["forest", "mlp"])
def test_forest_and_mlp_beat_a_constant_on_held_out_decisions(scim_demos, model):
    _, x, y = scim_demos
    train, test = slice(0, 90), slice(90, None)  # three episodes against the fourth
    fitted = regressor(model, PARAMS, 90, seed=0).fit(x[train], y[train])
    error = np.mean((fitted.predict(x[test]) - y[test]) ** 2)
    constant = np.mean((y[train].mean(axis=0) - y[test]) ** 2)
    assert error < 0.8 * constant


def test_a_fit_is_the_same_for_the_same_seed(scim_demos):
    _, x, y = scim_demos
    a = regressor("mlp", PARAMS, len(x), seed=3).fit(x, y).predict(x[:5])
    b = regressor("mlp", PARAMS, len(x), seed=3).fit(x, y).predict(x[:5])
    np.testing.assert_array_equal(a, b)


def test_decoded_actions_are_feasible_on_every_step(scim_demos):
    """The env refuses any infeasible action, so a finished episode shows every decoded
    action was feasible; the projection's shift is counted."""
    task, x, y = scim_demos
    for target, labels in (("subgoal", y), ("action", None)):
        if labels is None:  # regress the raw actions instead, without the FOP
            expert = task.expert()
            expert.reset(0)
            traj = rollout(task.make_env(0), expert, seed=0)
            labels = np.stack([np.asarray(a) for a in traj.actions])
            x_fit = np.stack([state_features(task, o) for o in traj.observations[:-1]])
        else:
            x_fit = x
        model = regressor("knn", {**PARAMS, "neighbours": 3}, len(x_fit), 0).fit(x_fit, labels)
        policy = ImitationPolicy(task, model, target, 0.01)
        traj = rollout(task.make_env(7), policy, seed=7)
        assert len(traj) == task.params["steps"]
        assert policy.counters["fop_failures"] == 0 and policy.counters["projection_shift"] >= 0


def test_the_robot_imitates_from_its_feature_vector():
    task = Robot(max_steps=40)
    traj = rollout(task.make_env(0), task.expert(), seed=0)
    x = np.stack([state_features(task, o) for o in traj.observations[:-1]])
    assert x.shape[1] == len(task.features(traj.observations[0]))
    model = regressor("knn", PARAMS, len(x), 0).fit(x, np.stack(traj.actions))
    out = rollout(task.make_env(0), ImitationPolicy(task, model, "action", 0.01), seed=0)
    assert len(out) >= 1


def test_the_demo_budget_follows_n_demos(tmp_path):
    """The demos stage rolls out expert episodes until it holds the decisions the method
    asks for (beyond the profile's demo_episodes), and a longer set extends a shorter one."""
    from bench.engine.stages import _demos
    from tasks.shelf import Shelf

    task = Shelf(steps=8)
    short, long = _demos(task, 0, 1, min_steps=20), _demos(task, 0, 1, min_steps=50)
    assert sum(len(t.actions) for t in short) >= 20 and len(short) == 3
    assert sum(len(t.actions) for t in long) >= 50 and len(long) == 7
    for a, b in zip(short, long, strict=False):
        assert a.seed == b.seed and np.array_equal(a.rewards, b.rewards)
    from bench.core.registry import get_method
    from bench.engine.check import check_method

    # 50 decisions from 8-step episodes with demo_episodes 2 (check_method's setting)
    check_method(get_method("imitation"), Shelf, {"n_demos": 50, "trees": 3},
                 {"steps": 8})


def test_the_robot_regresses_its_subgoal_in_its_own_frame():
    """The robot's features are in its own frame, so the regressed subgoal is the next pose
    there (the step ahead and the turn, the same at every place and heading) and maps back
    exactly; kNN with one neighbour then decodes the expert's own pose at its states."""
    from methods.imitation import decoded_subgoal, regression_target

    task = Robot(max_steps=40)
    traj = rollout(task.make_env(0), task.expert(), seed=0)
    obs, u = traj.observations[5], np.asarray(traj.actions[5])
    s = task.subgoal_of(obs, u)
    f = regression_target(task, obs, s)
    ts = task.params["ts"]
    np.testing.assert_allclose(f, [ts * u[0], 0.0, ts * u[1]], atol=1e-12)
    np.testing.assert_allclose(decoded_subgoal(task, obs, f), s, atol=1e-12)
    steps = list(zip(traj.observations[:-1], traj.actions, strict=True))
    x = np.stack([state_features(task, o) for o, _ in steps])
    y = np.stack([regression_target(task, o, task.subgoal_of(o, a)) for o, a in steps])
    model = regressor("knn", PARAMS, len(x), 0).fit(x, y)
    predicted = decoded_subgoal(task, obs, model.predict(x[5:6])[0])
    np.testing.assert_allclose(predicted, s, atol=1e-9)
