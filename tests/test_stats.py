import numpy as np
import pytest

from bench.reporting import stats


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


def test_t_interval_is_the_textbook_one_and_wider_than_a_bootstrap_over_three():
    x = np.array([1.0, 2.0, 4.0])
    low, high = stats.t_interval(x)
    half = 4.302653 * x.std(ddof=1) / np.sqrt(3)  # t_{0.975, 2}
    assert low == pytest.approx(x.mean() - half, rel=1e-5)
    assert high == pytest.approx(x.mean() + half, rel=1e-5)
    b_low, b_high = stats.bootstrap_ci(x)
    assert high - low > 2 * (b_high - b_low)
    assert all(np.isnan(stats.t_interval([1.0])))


def test_iqm_is_left_out_below_its_minimum_n():
    assert np.isnan(stats.summarize([1.0, 2.0, 3.0, 4.0, 5.0]).iqm)
    assert stats.summarize(range(stats.IQM_MIN_N)).iqm == pytest.approx(3.5)


def test_wins_count_shared_seeds_only_and_follow_the_direction():
    a, b = {0: 3.0, 1: 1.0, 2: 5.0, 7: 9.0}, {0: 2.0, 1: 2.0, 2: 4.0}
    assert stats.wins(a, b) == (2, 3)
    assert stats.wins(a, b, higher=False) == (1, 3)


def test_welch_p_matches_scipy_and_its_degenerate_cases():
    from scipy import stats as sps

    x, y = [1.0, 2.0, 3.5, 4.0], [2.5, 3.0, 6.0]
    assert stats.welch_p(x, y) == pytest.approx(sps.ttest_ind(x, y, equal_var=False).pvalue)
    assert stats.welch_p([1.0, 1.0], [1.0, 1.0]) == 1.0
    assert stats.welch_p([1.0, 1.0], [2.0, 2.0]) == 0.0
    assert np.isnan(stats.welch_p([1.0], [2.0, 3.0]))


def test_probability_of_improvement_interval_brackets_the_estimate():
    x, y = [5.0, 6.0, 4.0, 7.0, 5.5], [4.0, 5.0, 4.5, 3.0, 6.5]
    p = stats.probability_of_improvement(x, y)
    low, high = stats.probability_of_improvement_ci(x, y)
    assert low <= p <= high and 0.0 <= low < high <= 1.0
    assert stats.probability_of_improvement_ci([3, 4, 5], [0, 1, 2]) == (1.0, 1.0)


def test_gap_closed_interval_brackets_the_point_and_uses_shared_seeds():
    oracle = {0: 10.0, 1: 11.0, 2: 10.5, 3: 9.5}
    original = {0: 5.0, 1: 6.0, 2: 5.5, 3: 4.0}
    learned = {0: 8.0, 1: 7.0, 2: 9.0, 3: 6.0, 9: 100.0}  # seed 9 has no partner
    point = stats.gap_closed(np.mean([8, 7, 9, 6]), np.mean([5, 6, 5.5, 4]),
                             np.mean([10, 11, 10.5, 9.5]))
    low, high = stats.gap_closed_ci(learned, original, oracle)
    assert low <= point <= high and high < 1.0


def test_relative_difference_and_its_interval():
    from bench.reporting import stats

    assert stats.relative_difference([11.0, 11.0], [10.0, 10.0]) == pytest.approx(0.1)
    assert stats.relative_difference([-9.0], [-10.0]) == pytest.approx(0.1)  # |B| below
    low, high = stats.relative_difference_ci([11.0, 11.0], [10.0, 10.0])
    assert low == pytest.approx(0.1) and high == pytest.approx(0.1)
    rng = np.random.default_rng(0)
    x, y = 102 + rng.normal(size=8), 100 + rng.normal(size=8)
    low, high = stats.relative_difference_ci(x, y)
    assert low < stats.relative_difference(x, y) < high and low > 0
    assert np.isnan(stats.relative_difference_ci([1.0], [1.0, 2.0])[0])
