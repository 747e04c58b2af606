"""benchmarks.stats: IQM, stratified bootstrap, trailing windows, steps to threshold, by hand."""

import numpy as np
import pytest

from benchmarks import stats


def test_iqm_hand_values():
    # 8 scores, sorted [-50, 1, 2, 3, 4, 5, 6, 100]: 2 cut at each end -> mean(2, 3, 4, 5) = 3.5
    assert stats.iqm([100, 1, 2, 3, 4, 5, 6, -50]) == pytest.approx(3.5)
    # 5 scores: int(0.25 * 5) = 1 cut at each end -> mean(1, 2, 3) = 2
    assert stats.iqm([0, 50, 1, 2, 3]) == pytest.approx(2.0)
    # 3 scores: nothing is cut -> the mean
    assert stats.iqm([1, 2, 6]) == pytest.approx(3.0)
    # (runs, tasks) is pooled, as rliable's aggregate_iqm: [[0, 10], [1, 11], [2, 12], [3, 13]] -> mean(2, 3, 10, 11)
    assert stats.iqm(np.array([[0, 10], [1, 11], [2, 12], [3, 13]])) == pytest.approx(6.5)


def test_bootstrap_of_two_runs_matches_enumeration():
    # runs [0, 1]: resamples (0,0), (0,1), (1,0), (1,1) with probability 1/4 each; IQM of 2 = mean
    dist = stats.stratified_bootstrap(np.array([0.0, 1.0]), reps=20_000, seed=1)
    assert set(np.unique(dist)) == {0.0, 0.5, 1.0}
    assert np.mean(dist == 0.0) == pytest.approx(0.25, abs=0.01)
    assert np.mean(dist == 0.5) == pytest.approx(0.50, abs=0.01)
    mid, lo, hi = stats.interval_estimate([0.0, 1.0], reps=20_000, seed=1)
    assert (mid, lo, hi) == (0.5, 0.0, 1.0)  # 2.5th and 97.5th percentiles of {0: .25, .5: .5, 1: .25}


def test_bootstrap_is_stratified_by_task():
    # task 0 always scores 0, task 1 always 1: resampling runs *within* each task keeps four 0s and four 1s,
    # so every resample's IQM is mean(0, 0, 1, 1) = 0.5 (a bootstrap across tasks would vary)
    scores = np.column_stack([np.zeros(4), np.ones(4)])
    dist = stats.stratified_bootstrap(scores, reps=500, seed=0)
    np.testing.assert_array_equal(dist, 0.5)


def test_interval_contains_iqm_and_is_reproducible():
    x = np.array([0.31, 0.12, 0.25, 0.40, 0.18, 0.22, 0.09])
    a = stats.interval_estimate(x, reps=5_000, seed=3)
    b = stats.interval_estimate(x, reps=5_000, seed=3)
    c = stats.interval_estimate(x, reps=5_000, seed=4)
    assert a == b
    assert a[1:] != c[1:]
    mid, lo, hi = a
    assert mid == pytest.approx(stats.iqm(x))
    assert lo < mid < hi
    assert x.min() <= lo and hi <= x.max()
    mid, lo, hi = stats.interval_estimate(np.full(5, 0.7), reps=100)
    assert mid == pytest.approx(0.7) and lo == pytest.approx(0.7) and hi == pytest.approx(0.7)


def test_curve_interval_per_point():
    curves = np.array([[0.0, 1.0, 2.0], [0.0, 3.0, 2.0]])
    mid, lo, hi = stats.curve_interval(curves, reps=4_000, seed=0)
    np.testing.assert_allclose(mid, [0.0, 2.0, 2.0])
    np.testing.assert_allclose(lo, [0.0, 1.0, 2.0])
    np.testing.assert_allclose(hi, [0.0, 3.0, 2.0])


def test_trailing_mean_and_steps_to_threshold_hand_values():
    bins = np.array([0.5, 0.3, 0.1, 0.0, 0.0])
    # window 2: [0.5, (0.5+0.3)/2, (0.3+0.1)/2, (0.1+0)/2, 0]
    np.testing.assert_allclose(stats.trailing_mean(bins, 2), [0.5, 0.4, 0.2, 0.05, 0.0])
    ends = np.array([100, 200, 300, 400, 500])
    assert stats.steps_to_threshold(ends, bins, 2, 0.05, 500) == (400, True)
    assert stats.steps_to_threshold(ends, bins, 2, 0.2, 500) == (300, True)
    # a lucky first bin does not count: only full windows (from bin 2 on) do
    assert stats.steps_to_threshold(ends, np.array([0.0, 0.5, 0.5, 0.5, 0.5]), 2, 0.05, 500) == (500, False)
    # never reached: counted at the budget
    assert stats.steps_to_threshold(ends, np.full(5, 0.3), 3, 0.05, 12_345) == (12_345, False)
