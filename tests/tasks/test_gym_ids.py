"""Every task's env under a gymnasium id: made by ``gymnasium.make``, checked by gymnasium's
env checker, the same env as the task's own."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import tasks  # noqa: F401 - registers the ids
from bench.core import registry
from tasks.gym import ENVS, NAMESPACE


def _flat(obs):
    """An observation as one vector (a dict's entries in order)."""
    if isinstance(obs, dict):
        return np.concatenate([np.ravel(v) for v in obs.values()])
    return np.ravel(obs)


@pytest.mark.parametrize("env_name", sorted(ENVS))
def test_every_task_env_is_made_by_its_gymnasium_id_and_passes_the_checker(env_name):
    task_cls = registry.get_task(ENVS[env_name])
    env = gym.make(f"{NAMESPACE}/{env_name}", seed=2, **task_cls.test_params)
    check_env(env.unwrapped, skip_render_check=True)
    own = task_cls(**task_cls.test_params).make_env(2)
    obs, _ = env.reset(seed=5)
    expected, _ = own.reset(seed=5)
    assert np.array_equal(_flat(obs), _flat(expected))


def test_every_registered_task_has_an_id():
    assert set(ENVS.values()) == set(registry.tasks())


def test_a_wrong_task_parameter_names_itself():
    with pytest.raises(Exception, match="stepz"):
        gym.make(f"{NAMESPACE}/LQR-v0", stepz=3)
