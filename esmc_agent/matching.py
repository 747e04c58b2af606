"""Matching: distances between the current context and stored eSMCs, and the k nearest (Methods B).

The three metrics, on features scaled to [0, 1] (``inv_range`` folds the scale into the weights):
- ``correlation``: d = sum_tau sum_s |r_pi(s, tau)| * |o_s(tau) - o_s^j(tau)|  (weights |r| * inv_range)
- ``euclidean``:   d = sqrt(sum_tau sum_s (o_s(tau) - o_s^j(tau))^2)          (weights inv_range^2 on squares)
- ``exact``:       d = 0 if the feature vectors are identical, else no match (weights 1; a match is d == 0)

Stored contexts are columns of a channel-major array, so one subtraction covers every stored eSMC of a
block and every history length at once (no Python loop over records); a weighted sum per history
length then gives its distances.
"""

from __future__ import annotations

import numpy as np


def differences(X: np.ndarray, q: np.ndarray, metric: str, out: np.ndarray) -> np.ndarray:
    """Per-entry differences |X - q| (or (X - q)^2 for ``euclidean``) into ``out``.

    :param X: stored values, shape (F, n), one column per eSMC.
    :param q: query values, shape (F,).
    :param metric: ``correlation``, ``euclidean`` or ``exact``.
    :param out: float32 buffer of shape (F, n).
    :return: ``out``.
    """
    np.subtract(X, q[:, None], out=out)
    if metric == "euclidean":
        np.square(out, out=out)
    else:
        np.abs(out, out=out)
    return out


def weights(metric: str, abs_r: np.ndarray, inv_range: np.ndarray) -> np.ndarray:
    """Weight of each (tau, s) entry's difference.

    :param metric: the metric.
    :param abs_r: |r_pi(s, tau)|, shape (..., h + 1, S) (used by ``correlation`` only).
    :param inv_range: 1 / (high - low) per channel, shape (S,).
    :return: float32 weights of the shape of ``abs_r``.
    """
    if metric == "correlation":
        w = abs_r * inv_range
    elif metric == "euclidean":
        w = np.broadcast_to(inv_range * inv_range, abs_r.shape)
    else:
        w = np.ones(abs_r.shape)
    return w.astype(np.float32)


def nearest(d: np.ndarray, k: int, exact: bool) -> np.ndarray:
    """Positions of the k nearest entries of ``d``; ties go to the later (more recent) position.

    :param d: distances of candidates in time order (for ``exact``, any d > 0 is no match).
    :param k: how many.
    :param exact: keep only d == 0.
    :return: positions into ``d``, nearest first.
    """
    _, pos, _ = nearest_rows(d[None, :], k, exact)
    return pos


def nearest_rows(D: np.ndarray, k: int, exact: bool,
                 mask: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The k nearest entries of every row of a distance matrix; ties go to the later column.

    Columns are in time order. The k-th distance of a row is bounded from above by the k-th smallest
    of a strided subset of at least 16 k columns, so only the entries under that bound are sorted.

    :param D: distances, shape (rows, columns).
    :param k: how many per row.
    :param exact: keep only d == 0.
    :param mask: which entries are candidates at all (default: all).
    :return: (row, column, distance) of the selected entries, by row, nearest first.
    """
    if exact:
        cand = D == 0
        if mask is not None:
            cand &= mask
    else:
        Dm = D if mask is None else np.where(mask, D, np.inf)
        sub = Dm[:, :: max(1, D.shape[1] // (16 * k))]
        if sub.shape[1] > k:
            cand = Dm <= np.partition(sub, k - 1, axis=1)[:, k - 1 : k]
            if mask is not None:
                cand &= mask
        else:
            cand = np.ones(D.shape, bool) if mask is None else np.broadcast_to(mask, D.shape)
    ri, ci = np.nonzero(cand)
    d = D[ri, ci]
    order = np.lexsort((-ci, d, ri))
    ri, ci, d = ri[order], ci[order], d[order]
    rank = np.arange(ri.size) - np.searchsorted(ri, ri)
    keep = rank < k
    return ri[keep], ci[keep], d[keep]
