import pytest

from methods.structured.metrics import cosine_similarity, forward_instability, manhattan_distance
from methods.structured.planted import planted_instance


def test_cosine_and_manhattan_known_values():
    assert cosine_similarity([1, 0], [0, 1]) == 0.0
    assert cosine_similarity([1, 2], [2, 4]) == pytest.approx(1.0)
    assert cosine_similarity([1, 2], [-1, -2]) == pytest.approx(-1.0)
    assert cosine_similarity([0, 0], [0, 0]) == 1.0
    assert manhattan_distance([[1, 2], [3, 4]], [[0, 2], [5, 4]]) == 3.0


def test_forward_instability_is_zero_for_the_planted_terms_only():
    planted = planted_instance(5, 2, 6, seed=0)
    assert forward_instability(planted.demos, planted.theta, planted.nu, planted.l) < 1e-4
    assert forward_instability(planted.demos, None, None, planted.l) > 0.05
