"""The correlation windows (Methods B) in compiled form: one step's update of the running sums, and the
distance weights of sequences from |r| (the arithmetic of :mod:`esmc_agent.correlations`)."""

from __future__ import annotations

import numpy as np

from ._jit import CORRELATION, EUCLIDEAN, jit


@jit
def window_update(win, x32, u, X, u0, col):
    """Add one step's context to the windows of its sequences; drop the oldest where a window is full
    (as :meth:`esmc_agent.correlations.CorrelationWindows.update`).

    :param win: :data:`~esmc_agent.compiled.records.WindowState`, rows h for history length h.
    :param x32: the context o(t), ..., o(t-H), float32 ((H + 1) * S,). :param u: u(t).
    :param X, u0: the block's contexts (rows S..) and utilities, where the dropped contexts are.
    :param col: the step's column there.
    :return: the rows whose write position wrapped (their sums are recomputed from the window).
    """
    rows, ref_x, ref_u, ring, pos, count, S3, U2, fresh, W = win
    S = ref_x.size
    Hp1 = x32.size // S
    wrapped = np.empty(rows.size, np.int64)
    nw = 0
    for h in range(rows.size):
        row = rows[h]
        p = pos[row]
        full = count[row] == W
        uh = u - ref_u
        uo = 0.0
        oc = ring[row, p]
        if full:
            uo = u0[oc] - ref_u
        for tau in range(Hp1):
            lower = 1.0 if tau <= h else 0.0
            for s in range(S):
                x = (np.float64(x32[tau * S + s]) - ref_x[s]) * lower
                xo = 0.0
                if full:
                    xo = (np.float64(X[S + tau * S + s, oc]) - ref_x[s]) * lower
                S3[row, 0, tau, s] += x - xo
                S3[row, 1, tau, s] += x * x - xo * xo
                S3[row, 2, tau, s] += x * uh - xo * uo
        U2[row, 0] += uh - uo
        U2[row, 1] += uh * uh - uo * uo
        ring[row, p] = col
        p = (p + 1) % W
        pos[row] = p
        count[row] = min(count[row] + 1, W)
        fresh[row] = False
        if p == 0:
            wrapped[nw] = row
            nw += 1
    return wrapped[:nw]


@jit
def abs_r_row(row, count, U2, S3, zero_variance, out):
    """|r| of one window row into ``out[row]`` (the formula of :mod:`~esmc_agent.correlations`)."""
    n = np.float64(count[row])
    su, suu = U2[row, 0], U2[row, 1]
    vu = n * suu - su * su
    zu = vu <= zero_variance * n * suu
    for tau in range(S3.shape[2]):
        for s in range(S3.shape[3]):
            sx, sxx, sxu = S3[row, 0, tau, s], S3[row, 1, tau, s], S3[row, 2, tau, s]
            vx = n * sxx - sx * sx
            cov = n * sxu - sx * su
            if zu or vx <= zero_variance * n * sxx:
                r = 0.0
            else:
                r = cov / np.sqrt(vx * vu)
                r = min(max(r, -1.0), 1.0)
            if n < 3:
                r = 1.0
            out[row, tau, s] = abs(r)


@jit
def sequence_weights(rows, levels, sums, inv_range, metric, zero_variance, out):
    """The distance weights of sequences (their window rows, -1 for an unseen one) at history lengths
    ``levels``: float32 into out (n, H + 1, S), zero for tau > h; |r| * inv_range (correlation),
    inv_range^2 (euclidean), 1 (exact). For correlation, |r| of a row whose window changed is
    recomputed into the cache first.

    :param sums: :data:`~esmc_agent.compiled.records.WindowSums`.
    """
    count, U2, S3, fresh, abs_r = sums
    for i in range(rows.size):
        row, h = rows[i], levels[i]
        if metric == CORRELATION and row >= 0 and not fresh[row]:
            abs_r_row(row, count, U2, S3, zero_variance, abs_r)
            fresh[row] = True
        for tau in range(out.shape[1]):
            for s in range(out.shape[2]):
                if tau > h:
                    out[i, tau, s] = 0
                elif metric == CORRELATION:
                    out[i, tau, s] = np.float32((abs_r[row, tau, s] if row >= 0 else 1.0) * inv_range[s])
                elif metric == EUCLIDEAN:
                    out[i, tau, s] = np.float32(inv_range[s] * inv_range[s])
                else:
                    out[i, tau, s] = 1
