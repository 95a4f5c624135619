"""The cvxpylayers learner: it learns, it is deterministic, it refuses an LP."""

import numpy as np
import pytest

from methods.structured.gradient import fit_relu_cost_gradient
from methods.structured.metrics import forward_solutions
from methods.structured.planted import planted_instance


def _mean_error(planted, theta, nu):
    u_star = forward_solutions(planted.demos, theta, nu, planted.l)
    return np.linalg.norm(u_star - np.stack([d.u for d in planted.demos]), axis=1).mean()


def test_gradient_learner_reduces_the_imitation_error():
    planted = planted_instance(2, 1, 6, seed=1)
    result = fit_relu_cost_gradient(planted.demos, 1, l=planted.l, epochs=60, lr=0.05,
                                    init_scale=0.5, seed=0)
    assert result.history[-1] < 0.2 * result.history[0]
    assert _mean_error(planted, result.theta, result.nu) < 0.2 * _mean_error(planted, None, None)
    assert result.gaps.shape == (6,) and np.all(result.gaps >= 0)


def test_gradient_learner_is_deterministic_for_a_seed():
    planted = planted_instance(3, 2, 4, seed=2)
    runs = [fit_relu_cost_gradient(planted.demos, 2, l=planted.l, epochs=5, seed=3)
            for _ in range(2)]
    np.testing.assert_array_equal(runs[0].theta, runs[1].theta)
    assert runs[0].history == runs[1].history
    other = fit_relu_cost_gradient(planted.demos, 2, l=planted.l, epochs=5, seed=4)
    assert not np.array_equal(other.theta, runs[0].theta)


def test_gradient_learner_refuses_an_lp():
    planted = planted_instance(3, 1, 4, seed=0, l=0.0)
    with pytest.raises(ValueError, match="strongly convex"):
        fit_relu_cost_gradient(planted.demos, 1, l=0.0)
