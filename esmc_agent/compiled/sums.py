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
def sums(chunk, q, plan, acc, settings):
    """acc[g, jj] = sum over entries f < plan.rows[g] of plan.W[plan.first + g, plan.offset + f] * entry f of
    column chunk.j0 + jj, for g < plan.n, in order of f; entry f of a column is |X[S + f] - q[f]| (squared
    for euclidean). Each row of X is read once, over the chunk, for all the sums.

    :param chunk: :data:`~esmc_agent.compiled.records.Chunk`. :param q: the query's entries, float32.
    :param plan: :data:`~esmc_agent.compiled.records.SumRows`. :param acc: float32 (>= plan.n, >= chunk.m).
    :param settings: :data:`~esmc_agent.compiled.records.Settings` (S, metric).
    """
    X, j0, m = chunk.X, chunk.j0, chunk.m
    rows, W, first, offset = plan.rows, plan.W, plan.first, plan.offset
    S, metric = settings.S, settings.metric
    deepest = 0
    for g in range(plan.n):
        deepest = max(deepest, rows[g])
        acc[g, :m] = 0
    for f in range(deepest):
        qf = q[f]
        xr = X[S + f, j0 : j0 + m]
        for g in range(plan.n):
            if f < rows[g]:
                add_row(acc[g, :m], xr, qf, W[first + g, offset + f], metric)


@jit
def sums_in(chunk, ranges, q, plan, acc, settings):
    """As :func:`sums`, sum g only over the chunk's columns chunk.j0 + ranges.starts[g] .. chunk.j0 +
    ranges.ends[g] - 1 (a level's range of the sorted copy; nested: deeper levels inside).

    :param ranges: :data:`~esmc_agent.compiled.records.Ranges`; the rest as :func:`sums`.
    """
    X, j0 = chunk.X, chunk.j0
    starts, ends = ranges.starts, ranges.ends
    rows, W, first, offset = plan.rows, plan.W, plan.first, plan.offset
    S, metric = settings.S, settings.metric
    deepest = 0
    for g in range(plan.n):
        deepest = max(deepest, rows[g])
        acc[g, starts[g] : ends[g]] = 0
    for f in range(deepest):
        qf = q[f]
        for g in range(plan.n):
            if f < rows[g]:
                s, e = starts[g], ends[g]  # slices: plain indices, so the loops vectorise
                add_row(acc[g, s:e], X[S + f, j0 + s : j0 + e], qf, W[first + g, offset + f], metric)
