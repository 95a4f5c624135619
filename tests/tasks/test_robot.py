"""Mobile robot: env, NMPC expert, the FOP's safety constraint, the learned lower level."""

import numpy as np
import pytest

from bench import rollout
from bench.engine.check import check_task
from methods.bilevel import FOPDecoder, demos_from
from methods.structured import FOP
from methods.structured.inverse import fit_relu_cost
from tasks.robot import Robot
from tasks.robot.env import repulsive_field, split
from tasks.robot.layout import FIXED, random_layout


def test_task_contract_and_env_checker():
    check_task(Robot)
    check_task(Robot, {"layout": "random", "max_steps": 10, "mpc_horizon": 6})


def test_env_refuses_actions_outside_the_bounds():
    env = Robot().make_env(0)
    env.reset(seed=0)
    for bad in ([1.5, 0.0], [-0.1, 0.0], [0.5, 3.0], [np.nan, 0.0], [0.1]):
        with pytest.raises(ValueError, match="action"):
            env.step(np.array(bad))


def test_nmpc_reaches_the_goal_without_collision_on_the_fixed_layout():
    task = Robot()
    metrics = task.episode_metrics(rollout(task.make_env(0), task.expert(), seed=0))
    assert metrics["success"] == 1.0 and metrics["collisions"] == 0.0
    assert metrics["min_clearance_m"] >= task.params["margin"] - 1e-4
    assert metrics["travel_time_s"] < 5.0
    assert 3.4 <= metrics["path_length_m"] < 4.5  # the goal is 3.5 m away (radius 0.1)


def test_the_expert_pays_the_rewards_control_weight():
    """The expert's effort weight is the reward's c_u: a dearer control makes it drive with
    less effort; expert_r pins the earlier 0.01 whatever c_u."""
    from tasks.robot import expert_weights

    energy = {}
    for c_u in (0.01, 0.5):
        task = Robot(c_u=c_u)
        assert expert_weights(task.params)["r"] == c_u
        energy[c_u] = task.episode_metrics(
            rollout(task.make_env(0), task.expert(), seed=0))["energy_j"]
    assert energy[0.5] < energy[0.01]
    assert expert_weights(Robot(c_u=0.5, expert_r=0.01).params)["r"] == 0.01


def test_the_horizon_reward_expert_reaches_the_goal_but_later():
    """Minus the reward summed over the horizon telescopes to the end distance: the expert
    still reaches the goal, with no reason to hurry (the time cost lies past the horizon)."""
    times = {}
    for cost in ("tracking", "horizon-reward"):
        task = Robot(expert_cost=cost)
        m = task.episode_metrics(rollout(task.make_env(0), task.expert(), seed=0))
        assert m["success"] == 1.0 and m["collisions"] == 0.0
        times[cost] = m["travel_time_s"]
    assert times["horizon-reward"] > times["tracking"]


class Waypoints:
    """The FOP driven by arbitrary waypoints, many aimed into the obstacles."""

    def __init__(self, task, rng):
        self.decode, self.rng = FOPDecoder(task, FOP()), rng

    def act(self, obs):
        return self.decode(obs, self.rng.uniform(-1, 1, size=3))


@pytest.mark.parametrize("layout", ["fixed", "random"])
def test_fop_obstacle_constraint_holds_at_every_step(layout):
    task = Robot(layout=layout, max_steps=120)
    rng = np.random.default_rng(0)
    for seed in range(3):
        traj = rollout(task.make_env(seed), Waypoints(task, rng), seed=seed)
        clearances = [info["clearance"] for info in traj.infos]
        assert min(clearances) >= task.params["margin"] - 1e-6
        assert not any(info["collision"] for info in traj.infos)


def test_fop_recovers_an_unconstrained_action_from_its_next_pose():
    task = Robot(c_u=0.0, c_h=1.0)
    obs, _ = task.make_env(0).reset(seed=0)
    u = np.array([0.6, -0.8])
    xhat = task.subgoal_of(obs, u)
    res = FOP(l=1e-9).solve(task.fop(obs), xhat)
    np.testing.assert_allclose(res.u, u, atol=1e-5)


def test_learned_terms_undo_the_control_penalty_of_the_original_fop():
    task = Robot()
    demos = [rollout(task.make_env(0), task.expert(), seed=0)]
    train = demos_from(task, demos, 20, 0.0, np.random.default_rng(0))
    result = fit_relu_cost(train, 2, rho=1e-4, l=1e-3, restarts=2, time_limit=60)
    assert result.ok

    def error(theta, nu, l):
        errs = [np.linalg.norm(FOP(theta, nu, l=l).solve(d.data, d.xhat).u - d.u)
                for d in train]
        return float(np.mean(errs))

    assert error(result.theta, result.nu, 1e-3) < 0.5 * error(None, None, 0.0)


def test_repulsive_field_is_the_nonconvex_cost():
    task = Robot(nonconvex=True)
    assert task.field == (1.0, 0.3)
    near, far = FIXED.centres[0] + [0.45, 0.0], np.array([10.0, 10.0])
    assert repulsive_field(near, FIXED, 1.0, 0.3) > 0.2 > repulsive_field(far, FIXED, 1.0, 0.3)


def test_random_layouts_follow_the_seed_and_keep_start_and_goal_clear():
    a, b, a2 = random_layout(1, 0.1), random_layout(2, 0.1), random_layout(1, 0.1)
    assert not np.allclose(a.centres, b.centres)
    np.testing.assert_array_equal(a.centres, a2.centres)
    for layout in (a, b):
        assert layout.clearance(np.array(layout.start[:2])).min() > 0.3
        assert layout.clearance(np.array(layout.goal)).min() > 0.3
    obs, _ = Robot().training_env(5).reset(seed=5)
    pose, seen = split(obs)
    np.testing.assert_array_equal(seen.centres, random_layout(5, 0.1).centres)


def test_direct_action_spans_the_bounds():
    task = Robot()
    np.testing.assert_allclose(task.direct_action(None, [-1, -1]), [0.0, -2.0])
    np.testing.assert_allclose(task.direct_action(None, [1, 1]), [1.0, 2.0])


def test_demos_come_from_the_training_layouts_not_the_evaluation_one():
    from bench.engine.stages import _demos

    task = Robot(max_steps=3, mpc_horizon=5)
    demos = _demos(task, seed=0, episodes=2)
    layouts = [split(d.observations[0])[1] for d in demos]
    assert all(not np.allclose(lay.centres, FIXED.centres) for lay in layouts)
    assert not np.allclose(layouts[0].centres, layouts[1].centres)


def test_spread_demo_sampling_covers_every_episode():
    task = Robot(max_steps=6, mpc_horizon=5)
    demos = [rollout(task.training_env(s), task.expert(), seed=s) for s in (0, 1)]
    rng = np.random.default_rng(0)

    def episodes_of(selected):
        return {i for d in selected for i, tr in enumerate(demos)
                if any(np.allclose(d.u, u, atol=1e-6) for u in tr.actions)}

    assert episodes_of(demos_from(task, demos, 4, 0.0, rng)) == {0}  # the first 4 steps
    assert episodes_of(demos_from(task, demos, 4, 0.0, rng, "spread")) == {0, 1}
    with pytest.raises(ValueError, match="demo_sampling"):
        demos_from(task, demos, 4, 0.0, rng, "random")


def test_demos_add_their_mirror_images_and_the_expert_is_mirror_equivariant():
    task = Robot(max_steps=4, mpc_horizon=8)
    demo = rollout(task.training_env(3), task.expert(), seed=3)
    obs, u = demo.observations[3], np.asarray(demo.actions[3], float)
    (mirrored, mirrored_u), = task.demo_symmetries(obs, u)
    pose, layout = split(obs)
    m_pose, m_layout = split(mirrored)
    np.testing.assert_allclose(m_pose, pose * [1, -1, -1])
    np.testing.assert_allclose(m_layout.centres, layout.centres * [1, -1])
    np.testing.assert_allclose(mirrored_u, u * [1, -1])
    # the mirrored problem's expert action is the mirror of the expert's action
    np.testing.assert_allclose(task.expert().act(mirrored), mirrored_u, atol=2e-3)
    assert len(demos_from(task, [demo], 3, 0.0, np.random.default_rng(0))) == 3  # the paper's
    selected = demos_from(task, [demo], 3, 0.0, np.random.default_rng(0), symmetries=True)
    assert len(selected) == 6
    for first, image in zip(selected[::2], selected[1::2], strict=True):
        np.testing.assert_allclose(image.u, first.u * [1, -1], atol=1e-9)
        np.testing.assert_allclose(image.xhat, first.xhat * [1, -1, -1], atol=1e-9)


class Standstill:
    def act(self, obs):
        return np.zeros(2)


def test_fixed_layout_copies_count_once_and_failed_runs_have_no_path_length():
    from bench.engine.stages import evaluate

    task = Robot(max_steps=5)
    out = evaluate(task, Standstill(), seed=0, episodes=3)
    rows = out["episodes"]
    assert [r["copy_of"] for r in rows] == [-1, 0, 0]  # the same episode three times
    assert out["metrics"]["eval_episodes_distinct"] == 1.0
    assert out["metrics"]["success"] == 0.0
    assert out["metrics"]["travel_time_s"] == pytest.approx(5 * task.params["ts"])
    # path length and energy are means over successful episodes: none here
    assert np.isnan(out["metrics"]["path_length_m"]) and np.isnan(out["metrics"]["energy_j"])
    random = evaluate(Robot(max_steps=5, layout="random"), Standstill(), seed=0, episodes=3)
    assert random["metrics"]["eval_episodes_distinct"] == 3.0
