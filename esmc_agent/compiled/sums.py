"""The distance sums of the scans: weighted per-entry differences, added in entry order, float32.

An entry's difference is |x - q| (correlation, exact) or (x - q)^2 (euclidean); its weight is |r| times
the channel's 1 / range (correlation), 1 / range^2 (euclidean) or 1 (exact) (see
:func:`esmc_agent.compiled.windows.sequence_weights`). Each row of a block is streamed over a chunk of
columns once and added into every sum that uses it; the columns of a chunk are independent, so the
inner loops vectorise. No fast-math: every sum runs in entry order, as :mod:`esmc_agent.reference` sums.
"""

from __future__ import annotations

from ._jit import EUCLIDEAN, jit, jit_inline


@jit_inline
def add_row(a, xr, qf, w, metric):
    """a[jj] += w * entry for each column jj of one row xr: |x - qf|, or (x - qf)^2 for euclidean (float32,
    multiplied then added, as every distance sum here). Inlined where it is called (the scans call it
    once per row and chunk)."""
    if metric == EUCLIDEAN:
        for jj in range(xr.size):
            x = xr[jj] - qf
            a[jj] += w * (x * x)
    else:
        for jj in range(xr.size):
            a[jj] += w * abs(xr[jj] - qf)


@jit
def sums(X, j0, m, q, S, rows, W, first, offset, n_sums, acc, metric):
    """acc[g, jj] = sum over entries f < rows[g] of W[first + g, offset + f] * entry f of column j0 + jj,
    for g < n_sums, in order of f; entry f of a column is |X[S + f] - q[f]| (squared for euclidean).
    Each row of X is read once, over the chunk, for all the sums."""
    deepest = 0
    for g in range(n_sums):
        deepest = max(deepest, rows[g])
        acc[g, :m] = 0
    for f in range(deepest):
        qf = q[f]
        xr = X[S + f, j0 : j0 + m]
        for g in range(n_sums):
            if f < rows[g]:
                add_row(acc[g, :m], xr, qf, W[first + g, offset + f], metric)


@jit
def sums_in(X, j0, starts, ends, q, S, rows, W, n_sums, acc, metric):
    """As :func:`sums` (first 0, offset 0), sum g only over the chunk's columns j0 + starts[g] ..
    j0 + ends[g] - 1 (a level's range of the sorted copy; nested: deeper levels inside)."""
    deepest = 0
    for g in range(n_sums):
        deepest = max(deepest, rows[g])
        acc[g, starts[g] : ends[g]] = 0
    for f in range(deepest):
        qf = q[f]
        for g in range(n_sums):
            if f < rows[g]:
                s, e = starts[g], ends[g]  # slices: plain indices, so the loops vectorise
                add_row(acc[g, s:e], X[S + f, j0 + s : j0 + e], qf, W[g, f], metric)
