import numpy as np
import pytest

from bench import stats


def test_bootstrap_ci_brackets_the_mean_and_matches_normal_theory():
    rng = np.random.default_rng(0)
    x = rng.normal(10.0, 2.0, size=400)
    low, high = stats.bootstrap_ci(x)
    half = 1.96 * x.std(ddof=1) / np.sqrt(x.size)
    assert low < x.mean() < high
    assert low == pytest.approx(x.mean() - half, abs=0.05)
    assert high == pytest.approx(x.mean() + half, abs=0.05)


def test_bootstrap_ci_is_seeded_and_handles_degenerate_input():
    x = [1.0, 2.0, 4.0]
    assert stats.bootstrap_ci(x, seed=3) == stats.bootstrap_ci(x, seed=3)
    assert stats.bootstrap_ci([5.0, 5.0]) == (5.0, 5.0)
    assert all(np.isnan(stats.bootstrap_ci([1.0])))


def test_summarize_drops_non_finite_values():
    s = stats.summarize([1.0, 3.0, float("nan")])
    assert (s.mean, s.n) == (2.0, 2)
    assert s.std == pytest.approx(np.sqrt(2.0))


def test_iqm_ignores_outliers():
    assert stats.iqm([1, 2, 3, 4, 5, 6, 7, 1000]) == pytest.approx(4.5)


def test_gap_closed_matches_the_papers_av_numbers():
    # the paper's AV table: original 33406, learned 35019, MPC 35725 -> 0.6955
    assert stats.gap_closed(35019, 33406, 35725) == pytest.approx(0.6955, abs=1e-4)
    assert np.isnan(stats.gap_closed(1.0, 2.0, 2.0))


def test_probability_of_improvement():
    assert stats.probability_of_improvement([3, 4, 5], [0, 1, 2]) == 1.0
    assert stats.probability_of_improvement([0, 1], [2, 3]) == 0.0
    assert stats.probability_of_improvement([1, 2], [1, 2]) == 0.5
