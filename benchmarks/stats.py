"""Aggregate statistics over seeds, as ``rliable`` computes them (Agarwal et al., NeurIPS 2021).

- :func:`iqm`: the interquartile mean, the mean of the middle 50 % of the scores
  (``scipy.stats.trim_mean(x, 0.25)``; rliable's ``aggregate_iqm``).
- :func:`stratified_bootstrap`: resample runs with replacement *within each task* (rliable's
  ``StratifiedBootstrap``). With one task, as in every use here (one env), it *is* the plain
  percentile bootstrap over seeds, which tends to give intervals too narrow at 5-10 seeds; and
  :func:`interval_estimate`: the statistic with its percentile confidence interval (rliable's
  ``get_interval_estimates(..., method="percentile")``).
- :func:`curve_interval`: the same per point of a learning curve, resampling whole runs.
- :func:`trailing_mean`, :func:`steps_to_threshold` (the first trailing window at or below a level)
  and :func:`sustained_threshold` (the first step after which every trailing window stays there), with
  :func:`censored_median` for the runs that never got there, and :func:`area_under_curve` (the
  per-step mean of a binned curve up to a step): learning speed.
- :func:`paired_difference`: the mean of per-seed differences with a bootstrap interval over seeds.
- :func:`probability_of_improvement`: rliable's P(X > Y) (the Mann-Whitney U statistic over all pairs
  of runs, ties half) with its stratified-bootstrap interval.
- :func:`performance_profile`: rliable's score distribution, the share of runs better than tau, with
  a bootstrap band.

numpy/scipy only; ``rliable`` itself pulls arch, statsmodels, pandas and seaborn.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.stats import trim_mean

__all__ = ["iqm", "stratified_bootstrap", "interval_estimate", "curve_interval", "trailing_mean",
           "steps_to_threshold", "sustained_threshold", "censored_median", "area_under_curve", "paired_difference",
           "probability_of_improvement", "performance_profile"]


def iqm(scores: np.ndarray, axis: int | None = None) -> np.ndarray | float:
    """Interquartile mean: the mean after cutting 25 % of the scores at each end.

    :param scores: scores, e.g. (runs, tasks); ``axis=None`` pools them all, as rliable does.
    :param axis: the axis to aggregate over.
    :return: the IQM (a float for ``axis=None``). With fewer than 4 scores nothing is cut (the mean).
    """
    out = trim_mean(np.asarray(scores, dtype=np.float64), 0.25, axis=axis)
    return float(out) if axis is None else out


def _as_runs_by_tasks(scores: np.ndarray) -> np.ndarray:
    x = np.asarray(scores, dtype=np.float64)
    if x.ndim == 1:
        x = x[:, None]
    if x.ndim != 2 or x.shape[0] < 1:
        raise ValueError(f"scores must be (runs,) or (runs, tasks) with at least one run, got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError("scores must be finite (a run without a value has to be left out or counted at a bound)")
    return x


def stratified_bootstrap(scores: np.ndarray, statistic: Callable[[np.ndarray], np.ndarray] | None = None,
                         reps: int = 10_000, seed: int = 0) -> np.ndarray:
    """Bootstrap distribution of a statistic, resampling runs with replacement within each task.

    :param scores: (runs, tasks) or (runs,) for a single task.
    :param statistic: maps a batch of resampled score matrices, shape (reps, runs, tasks), to (reps,);
        default: the IQM of all scores of each resample.
    :param reps: bootstrap replications.
    :param seed: seed of the resampling (the result is reproducible).
    :return: the statistic of each resample, shape (reps,).
    """
    x = _as_runs_by_tasks(scores)
    n, m = x.shape
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, n, size=(reps, n, m))  # run index per (replicate, slot, task)
    resampled = x[idx, np.arange(m)[None, None, :]]  # stays inside each task's column
    if statistic is None:
        return trim_mean(resampled.reshape(reps, n * m), 0.25, axis=1)
    return np.asarray(statistic(resampled), dtype=np.float64)


def _percentile_interval(dist: np.ndarray, confidence: float, axis: int | None = None):
    """The central ``confidence`` percentile interval of a bootstrap distribution (per point along
    ``axis=0`` for curves): (low, high)."""
    alpha = 100.0 * (1.0 - confidence) / 2.0
    low, high = np.percentile(dist, [alpha, 100.0 - alpha], axis=axis)
    return (float(low), float(high)) if axis is None else (low, high)


def interval_estimate(scores: np.ndarray, reps: int = 10_000, confidence: float = 0.95,
                      seed: int = 0) -> tuple[float, float, float]:
    """IQM of the scores with its stratified-bootstrap percentile interval.

    :param scores: (runs,) or (runs, tasks).
    :param reps: bootstrap replications. :param confidence: interval coverage.
    :param seed: resampling seed.
    :return: (iqm, low, high).
    """
    x = _as_runs_by_tasks(scores)
    dist = stratified_bootstrap(x, reps=reps, seed=seed)
    return (iqm(x), *_percentile_interval(dist, confidence))


def curve_interval(curves: np.ndarray, reps: int = 2_000, confidence: float = 0.95,
                   seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """IQM over runs at every point of a learning curve, with a bootstrap band (whole runs resampled).

    :param curves: (runs, points).
    :return: (iqm, low, high), each of shape (points,).
    """
    x = np.asarray(curves, dtype=np.float64)
    if x.ndim != 2:
        raise ValueError(f"curves must be (runs, points), got shape {x.shape}")
    n = x.shape[0]
    idx = np.random.default_rng(seed).integers(0, n, size=(reps, n))
    dist = trim_mean(x[idx], 0.25, axis=1)  # (reps, points)
    return (trim_mean(x, 0.25, axis=0), *_percentile_interval(dist, confidence, axis=0))


def trailing_mean(bins: np.ndarray, window_bins: int) -> np.ndarray:
    """Mean over the last ``window_bins`` bins at every bin (fewer at the start, where there are fewer).

    :param bins: per-bin means of equal-sized bins, shape (..., n_bins).
    :return: same shape; entry j is the mean of bins max(0, j - window_bins + 1) .. j.
    """
    b = np.asarray(bins, dtype=np.float64)
    c = np.cumsum(b, axis=-1)
    shifted = np.zeros_like(c)
    shifted[..., window_bins:] = c[..., :-window_bins]
    count = np.minimum(np.arange(1, b.shape[-1] + 1), window_bins)
    return (c - shifted) / count


def steps_to_threshold(bin_ends: np.ndarray, bins: np.ndarray, window_bins: int, threshold: float,
                       budget: int) -> tuple[int, bool]:
    """First step at which the trailing-window mean of a binned curve is at or below a threshold.

    Only full windows count (from the ``window_bins``-th bin on), so a lucky start does not count.

    :param bin_ends: the env step at the end of each bin. :param bins: the per-bin means.
    :param window_bins: window length in bins. :param threshold: the level to reach.
    :param budget: the value for a run that never reaches it.
    :return: (step, reached).
    """
    means = trailing_mean(bins, window_bins)
    ok = np.flatnonzero(means[window_bins - 1 :] <= threshold + 1e-12)  # cumsum rounding
    if ok.size == 0:
        return int(budget), False
    return int(np.asarray(bin_ends)[window_bins - 1 + ok[0]]), True


def sustained_threshold(bin_ends: np.ndarray, bins: np.ndarray, window_bins: int, threshold: float,
                        budget: int) -> tuple[int, bool]:
    """First step after which every later trailing-window mean stays at or below a threshold.

    Full windows only. Where the last full window is above the threshold, the run never got there
    (it counts as ``budget``); where every full window is at or below it, the first full window's end.

    :return: (step, reached).
    """
    means = trailing_mean(bins, window_bins)[window_bins - 1 :]
    above = np.flatnonzero(means > threshold + 1e-12)
    if means.size == 0 or (above.size and above[-1] == means.size - 1):
        return int(budget), False
    first_ok = 0 if above.size == 0 else above[-1] + 1
    return int(np.asarray(bin_ends)[window_bins - 1 + first_ok]), True


def censored_median(values: np.ndarray, reached: np.ndarray, reps: int = 10_000, confidence: float = 0.95,
                    seed: int = 0) -> tuple[float, float, float]:
    """The median of a time-to-event over runs of which some never got there (right-censored at the
    horizon: their time is only known to be beyond it), with a percentile bootstrap interval over runs.

    A censored run counts as +inf, which is right for any order statistic: every censored time exceeds
    every observed one (all observed times are within the horizon). The median is exact while more than
    half the runs got there, +inf ("beyond the horizon") otherwise; the interval's ends are order
    statistics of the resamples (no interpolation, so +inf stays +inf). An average over runs that puts
    the censored ones at the horizon would be a lower bound that reads like a value.

    :param values: per run, the step it got there (anything where it did not). :param reached: per run, bool.
    :return: (median, low, high), +inf where beyond the horizon.
    """
    x = np.where(np.asarray(reached, bool), np.asarray(values, dtype=np.float64), np.inf)
    if x.ndim != 1 or not x.size:
        raise ValueError("values and reached must be non-empty 1-D arrays of equal length")
    idx = np.random.default_rng(seed).integers(0, x.size, size=(reps, x.size))
    dist = np.sort(x[idx], axis=1)
    n = x.size
    med = dist[:, (n - 1) // 2] if n % 2 else np.where(np.isinf(dist[:, n // 2]), np.inf,
                                                       0.5 * (dist[:, n // 2 - 1] + dist[:, n // 2]))
    s = np.sort(x)
    mid = s[(n - 1) // 2] if n % 2 else (np.inf if np.isinf(s[n // 2]) else 0.5 * (s[n // 2 - 1] + s[n // 2]))
    alpha = (1.0 - confidence) / 2.0
    low, high = np.quantile(med, [alpha, 1.0 - alpha], method="inverted_cdf")
    return float(mid), float(low), float(high)


def area_under_curve(bins: np.ndarray, n_bins: int | None = None) -> np.ndarray | float:
    """The area under a binned curve normalised per step: the mean of its first ``n_bins`` bins (of
    equal size), i.e. the mean of the per-step values up to that step.

    :param bins: (..., n_bins) per-bin means.
    """
    b = np.asarray(bins, dtype=np.float64)
    n = b.shape[-1] if n_bins is None else int(n_bins)
    if not 1 <= n <= b.shape[-1]:
        raise ValueError(f"n_bins must be in 1..{b.shape[-1]}, got {n}")
    out = b[..., :n].mean(axis=-1)
    return float(out) if out.ndim == 0 else out


def paired_difference(x: np.ndarray, y: np.ndarray, reps: int = 10_000, confidence: float = 0.95,
                      seed: int = 0) -> tuple[float, float, float]:
    """Mean of the paired differences x_i - y_i (run i of both on the same seed), with a percentile
    bootstrap interval that resamples the pairs.

    :return: (mean difference, low, high).
    """
    d = np.asarray(x, dtype=np.float64) - np.asarray(y, dtype=np.float64)
    if d.ndim != 1 or d.size < 1 or not np.all(np.isfinite(d)):
        raise ValueError("x and y must be equal-length 1-D arrays of finite paired scores")
    idx = np.random.default_rng(seed).integers(0, d.size, size=(reps, d.size))
    return (float(d.mean()), *_percentile_interval(d[idx].mean(axis=1), confidence))


def _p_improve(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """P(X > Y) + P(X = Y) / 2 over all pairs; x (..., n), y (..., m) -> (...)."""
    gt = (x[..., :, None] > y[..., None, :]).mean(axis=(-2, -1))
    eq = (x[..., :, None] == y[..., None, :]).mean(axis=(-2, -1))
    return gt + 0.5 * eq


def probability_of_improvement(x: np.ndarray, y: np.ndarray, reps: int = 10_000, confidence: float = 0.95,
                               seed: int = 0) -> tuple[float, float, float]:
    """rliable's probability of improvement of X over Y (higher scores better): the share of pairs of
    runs (one of X, one of Y) in which X's score is higher, ties counted half (the Mann-Whitney U
    statistic over n m), with a percentile interval from resampling the runs of X and of Y separately.
    For a lower-is-better score pass its negative.

    :return: (P, low, high).
    """
    x, y = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
    if x.ndim != 1 or y.ndim != 1 or not x.size or not y.size:
        raise ValueError("x and y must be non-empty 1-D arrays of scores")
    rng = np.random.default_rng(seed)
    xb = x[rng.integers(0, x.size, size=(reps, x.size))]
    yb = y[rng.integers(0, y.size, size=(reps, y.size))]
    return (float(_p_improve(x, y)), *_percentile_interval(_p_improve(xb, yb), confidence))


def paired_probability_of_improvement(x: np.ndarray, y: np.ndarray, reps: int = 10_000, confidence: float = 0.95,
                                      seed: int = 0) -> tuple[float, float, float]:
    """The paired form of the probability of improvement: the share of pairs (x_i, y_i), run i of both on
    the same seed, in which X's score is higher, ties counted half; with a percentile interval from
    resampling the pairs. Where a seed fixes much of a run (start pose, noise), the unpaired form
    compares across seeds and lets their spread hide a consistent difference. For a lower-is-better
    score pass its negative.

    :return: (P, low, high).
    """
    x, y = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
    if x.ndim != 1 or x.shape != y.shape or not x.size:
        raise ValueError("x and y must be equal-length, non-empty 1-D arrays of paired scores")
    win = (x > y) + 0.5 * (x == y)
    idx = np.random.default_rng(seed).integers(0, x.size, size=(reps, x.size))
    return (float(win.mean()), *_percentile_interval(win[idx].mean(axis=1), confidence))


def performance_profile(scores: np.ndarray, taus: np.ndarray, reps: int = 2_000, confidence: float = 0.95,
                        seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """rliable's performance profile (run-score distribution): the share of runs whose score is above
    each tau (higher better; pass negatives for lower-is-better scores), with a bootstrap band over runs.

    :return: (share, low, high), each of shape (len(taus),).
    """
    s = np.asarray(scores, dtype=np.float64).reshape(-1)
    t = np.asarray(taus, dtype=np.float64)
    share = (s[:, None] > t[None, :]).mean(axis=0)
    idx = np.random.default_rng(seed).integers(0, s.size, size=(reps, s.size))
    dist = (s[idx][:, :, None] > t[None, None, :]).mean(axis=1)  # (reps, taus)
    return (share, *_percentile_interval(dist, confidence, axis=0))
