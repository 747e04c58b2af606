"""Distances of the three metrics, worked by hand, and the k-nearest selection with its tie rule."""

import numpy as np
import pytest

from esmc_agent.matching import differences, nearest, nearest_rows, weights


def distance(metric, stored, query, abs_r, inv_range):
    """The agent's distance of one stored context (tau rows, channel columns) to a query."""
    X = np.asarray(stored, np.float32).reshape(-1, 1)
    q = np.asarray(query, np.float32).reshape(-1)
    A = differences(X, q, metric, np.empty_like(X))
    w = weights(metric, np.asarray(abs_r, float), np.asarray(inv_range, float)).reshape(-1)
    d = float(np.dot(w, A)[0])
    return np.sqrt(d) if metric == "euclidean" else d


# A context of history length h = 1 with S = 2 channels; rows are tau = 0 (o(t)) and tau = 1 (o(t-1)).
QUERY = [[0.2, 0.8], [0.5, 0.5]]
STORED = [[0.4, 0.8], [0.5, 0.1]]
R = [[0.5, -1.0], [0.0, 0.25]]  # r_pi(s, tau), used as |r|


def test_correlation_distance_by_hand():
    # d = |0.5 (0.2 - 0.4)| + |-1 (0.8 - 0.8)| + |0 (0.5 - 0.5)| + |0.25 (0.5 - 0.1)| = 0.1 + 0 + 0 + 0.1 = 0.2
    assert distance("correlation", STORED, QUERY, np.abs(R), [1, 1]) == pytest.approx(0.2, abs=1e-6)
    # channel ranges of 2 (Box [0, 2]): features are half the raw values, so d halves: 0.1
    assert distance("correlation", STORED, QUERY, np.abs(R), [0.5, 0.5]) == pytest.approx(0.1, abs=1e-6)
    # a new sequence (r = 1 everywhere): plain L1 = 0.2 + 0 + 0 + 0.4 = 0.6
    assert distance("correlation", STORED, QUERY, np.ones((2, 2)), [1, 1]) == pytest.approx(0.6, abs=1e-6)


def test_euclidean_distance_by_hand():
    # sqrt(0.2^2 + 0^2 + 0^2 + 0.4^2) = sqrt(0.2) = 0.44721; r is not used
    assert distance("euclidean", STORED, QUERY, np.abs(R), [1, 1]) == pytest.approx(np.sqrt(0.2), abs=1e-6)
    # ranges of 2: sqrt(0.1^2 + 0.2^2) = sqrt(0.05) = 0.22361
    assert distance("euclidean", STORED, QUERY, np.abs(R), [0.5, 0.5]) == pytest.approx(np.sqrt(0.05), abs=1e-6)


def test_exact_distance_is_zero_only_for_identical_contexts():
    assert distance("exact", QUERY, QUERY, np.abs(R), [1, 1]) == 0.0
    assert distance("exact", STORED, QUERY, np.abs(R), [1, 1]) > 0  # differs in 2 entries: no match
    almost = np.array(QUERY, np.float32)
    almost[1, 1] = np.nextafter(np.float32(0.5), np.float32(1))  # one float32 ulp off
    assert distance("exact", almost, QUERY, np.zeros((2, 2)), [1, 1]) > 0


def test_k_nearest_with_ties_to_the_most_recent():
    d = np.array([0.3, 0.1, 0.3, 0.2, 0.3])  # positions in time order
    # nearest 0.1 (pos 1), then 0.2 (pos 3), then the tie at 0.3 goes to the latest, pos 4
    assert nearest(d, 3, exact=False).tolist() == [1, 3, 4]
    assert nearest(d, 10, exact=False).tolist() == [1, 3, 4, 2, 0]
    assert nearest(np.array([0.0, 0.1, 0.0, 0.0]), 2, exact=True).tolist() == [3, 2]
    assert nearest(np.array([0.1, 0.2]), 2, exact=True).size == 0


@pytest.mark.parametrize("n", [50, 5000])
def test_k_nearest_matches_a_full_sort(n):
    rng = np.random.default_rng(n)
    d = rng.integers(0, 40, n).astype(np.float32)  # many ties
    for k in (1, 3, 10):
        expect = np.lexsort((-np.arange(n), d))[:k]
        assert nearest(d, k, exact=False).tolist() == expect.tolist()


def test_k_nearest_per_row():
    D = np.array([[0.3, 0.1, 0.3, 0.2], [0.0, 0.5, 0.0, 0.0]])
    qi, ci, d = nearest_rows(D, 2, exact=False)
    assert list(zip(qi.tolist(), ci.tolist())) == [(0, 1), (0, 3), (1, 3), (1, 2)]
    assert d.tolist() == [0.1, 0.2, 0.0, 0.0]
    qi, ci, _ = nearest_rows(D, 2, exact=True)
    assert list(zip(qi.tolist(), ci.tolist())) == [(1, 3), (1, 2)]
    # a mask takes entries out: row 0 without column 1
    mask = np.ones(D.shape, bool)
    mask[0, 1] = False
    qi, ci, _ = nearest_rows(D, 2, exact=False, mask=mask)
    assert list(zip(qi.tolist(), ci.tolist())) == [(0, 3), (0, 2), (1, 3), (1, 2)]
    rng = np.random.default_rng(0)
    for shape, k in [((4, 30), 6), ((3, 5000), 10)]:  # the second takes the strided-bound path
        D = rng.integers(0, 7, shape).astype(np.float32)
        mask = rng.random(shape) < 0.7
        qi, ci, _ = nearest_rows(D, k, exact=False, mask=mask)
        for q in range(shape[0]):
            cols = np.flatnonzero(mask[q])
            expect = cols[np.lexsort((-cols, D[q, cols]))[:k]]
            assert ci[qi == q].tolist() == expect.tolist()


def test_nearest_rows_broadcasts_a_row_mask_when_a_block_has_at_most_k_columns():
    """Regression: with <= k columns and a (1, n) mask, every row (not only the first) gets its matches."""
    from esmc_agent.matching import nearest_rows

    D = np.array([[0.3, 0.1, 0.2], [0.5, 0.4, 0.6], [0.0, 0.9, 0.8]], np.float32)
    mask = np.array([[True, False, True]])  # column 1 is no candidate
    rows, cols, dist = nearest_rows(D, k=10, exact=False, mask=mask)
    assert rows.tolist() == [0, 0, 1, 1, 2, 2]
    assert cols.tolist() == [2, 0, 0, 2, 0, 2]  # nearest first within a row
    np.testing.assert_allclose(dist, [0.2, 0.3, 0.5, 0.6, 0.0, 0.8])
