"""Compiled loops of the per-step hot path (numba), an optional accelerator of the numpy code.

Each kernel does in one call what the numpy path does in tens to hundreds of small array operations:
the step-1 scan of the current block (:func:`scan_block`), the step-2 matches of chained contexts
(:func:`chained_matches`, :func:`one_step_matches`), the values of the candidate plans
(:func:`plan_values`), the distance weights (:func:`sequence_weights`) and the correlation window
updates (:func:`window_update`). Per step the agent makes two main calls: :func:`predict_step`
(weights, scans and plans) and :func:`record_step` (the step's writes to the context, memory and
windows), so that little Python runs between the compiled loops (and :func:`within` checks each
observation's bounds). Scans run over chunks of columns, row by row, so
that the columns of a chunk are independent, vectorised sums, and over the ranges of a block's sorted
copy (:mod:`~esmc_agent.layout`) where the matching columns are contiguous.

They follow the arithmetic of the numpy path operation by operation (float32 distances, float64 sums,
no fast-math), except that a distance's sum over its entries runs in entry order where the numpy path
leaves the order to BLAS (the last bits of a distance may differ); the k nearest follow the spec's rule
exactly (ties to the most recent), whatever order the candidates come in.

``AVAILABLE`` is False where numba is not installed, or where the environment sets
``ESMC_AGENT_NUMBA=0``; the agent then runs the numpy path (same results). Compiled code is cached
on disk (``cache=True``), so only the first run on a machine pays the compile time.
"""

from __future__ import annotations

import os
import types

import numpy as np

try:
    if os.environ.get("ESMC_AGENT_NUMBA", "1") == "0":
        raise ImportError("disabled by ESMC_AGENT_NUMBA=0")
    import numba
except ImportError:
    numba = None

AVAILABLE = numba is not None

#: metric codes of the kernels
CORRELATION, EUCLIDEAN, EXACT = 0, 1, 2
METRIC_CODES = {"correlation": CORRELATION, "euclidean": EUCLIDEAN, "exact": EXACT}


def _jit(fn):
    """Compile ``fn`` with numba (cached on disk), or leave it as it is without numba."""
    return numba.njit(cache=True, nogil=True)(fn) if AVAILABLE else fn


def _jit_parallel(fn):
    """As :func:`_jit`, with ``prange`` loops run by numba's thread pool (``numba.set_num_threads``)."""
    return numba.njit(cache=True, nogil=True, parallel=True)(fn) if AVAILABLE else fn


def _jit_inline(fn):
    """As :func:`_jit`, inlined into every compiled caller (numba's ``inline="always"``): for the small
    helpers of the inner loops, whose calls would otherwise pass arrays by reference count."""
    return numba.njit(cache=True, nogil=True, inline="always")(fn) if AVAILABLE else fn


prange = numba.prange if AVAILABLE else range


def max_threads() -> int:
    """:return: the most threads the parallel kernels can use: numba's pool (``NUMBA_NUM_THREADS``), 1 without numba."""
    return int(numba.config.NUMBA_NUM_THREADS) if AVAILABLE else 1


def _twin(fn, name, globals_=None):
    """A copy of ``fn`` under another name (so that its compiled code has its own disk cache), with
    ``globals_`` as its globals (default: ``fn``'s)."""
    twin = types.FunctionType(fn.__code__, fn.__globals__ if globals_ is None else globals_, name, fn.__defaults__,
                              fn.__closure__)
    twin.__qualname__, twin.__doc__ = name, fn.__doc__
    return twin


def _serial_and_parallel(fn):
    """Two compiled twins of ``fn``: serial (its ``prange`` loops run as ``range``) and parallel."""
    if not AVAILABLE:
        return fn, fn
    return _jit(fn), _jit_parallel(_twin(fn, fn.__name__ + "_parallel"))


@_jit_inline
def _insert(bd, bc, r, cnt, d, c, k):
    """Insert candidate (d, c) into row r of the top-k buffers (bd, bc) of shape (rows, k), whose row
    holds ``cnt`` entries sorted by (d ascending, c descending): c is the candidate's column in time
    order, so ties go to the most recent. :return: the row's new count.
    """
    if cnt == k and (d > bd[r, k - 1] or (d == bd[r, k - 1] and c < bc[r, k - 1])):
        return cnt
    pos = cnt if cnt < k else k - 1
    while pos > 0 and (bd[r, pos - 1] > d or (bd[r, pos - 1] == d and bc[r, pos - 1] < c)):
        pos -= 1
    end = cnt if cnt < k else k - 1
    for i in range(end, pos, -1):
        bd[r, i] = bd[r, i - 1]
        bc[r, i] = bc[r, i - 1]
    bd[r, pos] = d
    bc[r, pos] = c
    return cnt + 1 if cnt < k else k


@_jit
def _entry(x, q, metric):
    """One entry's difference: |x - q|, or (x - q)^2 for euclidean (float32)."""
    a = x - q
    return a * a if metric == EUCLIDEAN else abs(a)


#: columns per chunk of a scan (the kernels' ``chunk``): each row is streamed over a chunk once, its
#: entries computed once and added into every sum that uses them, the columns vectorised (sums run in order
#: of entries). Measured at 1e6 stored eSMCs (paired per-step times, same fill and trajectory): 8192 took
#: 0.76-0.85 of the step time of 512, 4096 0.90, 16384 0.93; at 4e4 and 1e3 0.98-0.99 (neutral).
CHUNK = 8192


@_jit_inline
def _threshold(bd, cnt, r, k, metric):
    """The largest distance that may still enter row r of a top-k buffer (ties then go by column, in
    :func:`_insert`): its k-th distance, inf while it has fewer; at most 0 for exact matching (distances
    are never negative, so ``d <= threshold`` is then ``d == 0``). One compare per candidate in the scans;
    a nan distance never enters (step 2 marks the candidates it leaves out so; observations are finite)."""
    thr = bd[r, k - 1] if cnt[r] == k else np.float32(np.inf)
    return min(thr, np.float32(0)) if metric == EXACT else thr


@_jit_inline
def _add_row(a, xr, qf, w, metric):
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


@_jit
def _sums(X, j0, m, q, S, rows, W, first, offset, n_sums, acc, metric):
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
                _add_row(acc[g, :m], xr, qf, W[first + g, offset + f], metric)


@_jit
def _sums_in(X, j0, starts, ends, q, S, rows, W, n_sums, acc, metric):
    """As :func:`_sums` (first 0, offset 0), sum g only over the chunk's columns j0 + starts[g] ..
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
                _add_row(acc[g, s:e], X[S + f, j0 + s : j0 + e], qf, W[g, f], metric)


@_jit
def _range(keys, key, lo, hi):
    """The positions lo' .. hi' of [lo, hi) where the (there ascending) ``keys`` equal ``key``."""
    a, b = lo, hi
    while a < b:
        mid = (a + b) // 2
        if keys[mid] < key:
            a = mid + 1
        else:
            b = mid
    start = a
    b = hi
    while a < b:
        mid = (a + b) // 2
        if keys[mid] <= key:
            a = mid + 1
        else:
            b = mid
    return start, a


@_jit
def _ranges(codes_s, m1s, ccodes, n_moves):
    """The sorted copy's ranges: lo[v, h] .. hi[v, h] are its columns with next movement v that match
    the current sequence for history length h (nested in h)."""
    L = ccodes.size
    lo = np.zeros((n_moves, L), np.int64)
    hi = np.zeros((n_moves, L), np.int64)
    for v in range(n_moves):
        a, b = _range(m1s, v, 0, m1s.size)
        for h in range(L):
            a, b = _range(codes_s[h], ccodes[h], a, b)
            lo[v, h], hi[v, h] = a, b
    return lo, hi


@_jit
def _depths(codes, ccodes, lo, hi, j0, m, depth):
    """depth[jj]: for how many history lengths column j0 + jj matches the current sequence, from the
    nested ranges lo[h] .. hi[h] (the sorted copy; ``codes`` unused) or, where ``lo`` is empty, from the
    block's codes. :return: the largest."""
    L = ccodes.size
    deepest = 0
    for jj in range(m):
        j = j0 + jj
        d = 0
        if lo.size:
            while d < L and lo[d] <= j < hi[d]:
                d += 1
        else:
            while d < L and codes[d, j] == ccodes[d]:
                d += 1  # a longer sequence cannot match where a shorter one does not
        depth[jj] = d
        deepest = max(deepest, d)
    return deepest


@_jit
def _shares(threads, n_tasks, rows, k):
    """One contiguous share of the tasks per thread: :return: the number of shares P and their top-k
    buffers (distances (P, rows, k), columns (P, rows, k), counts (P, rows)), merged by :func:`_merge`."""
    P = max(1, min(threads, n_tasks))
    return P, np.empty((P, rows, k), np.float32), np.empty((P, rows, k), np.int64), np.zeros((P, rows), np.int64)


@_jit
def _merge(TD, TC, TN, k):
    """Merge per-thread top-k buffers (P, rows, k) into one (rows, k): the same order (distance, then the
    later column), so the k nearest of the union, whatever the shares were. :return: (bd, bc, cnt)."""
    rows = TD.shape[1]
    bd = np.empty((rows, k), np.float32)
    bc = np.empty((rows, k), np.int64)
    cnt = np.zeros(rows, np.int64)
    for th in range(TD.shape[0]):
        for i in range(rows):
            for r in range(TN[th, i]):
                d = TD[th, i, r]
                if cnt[i] < k or d <= bd[i, k - 1]:  # the threshold rule of the scans (the exact rule already held)
                    cnt[i] = _insert(bd, bc, i, cnt[i], d, TC[th, i, r], k)
    return bd, bc, cnt


@_jit
def _scan_tasks(lo, hi, n_sorted, n, L, n_moves, chunk):
    """The chunks of a step-1 scan as tasks (movement v or -1 for the tail, first column, end)."""
    count = 0
    for v in range(n_moves):
        count += (hi[v, 0] - lo[v, 0] + chunk - 1) // chunk
    count += (n - n_sorted + chunk - 1) // chunk
    tasks = np.empty((count, 3), np.int64)
    i = 0
    for v in range(n_moves):
        for j0 in range(lo[v, 0], hi[v, 0], chunk):
            tasks[i, 0], tasks[i, 1], tasks[i, 2] = v, j0, min(j0 + chunk, hi[v, 0])
            i += 1
    for j0 in range(n_sorted, n, chunk):
        tasks[i, 0], tasks[i, 1], tasks[i, 2] = -1, j0, min(j0 + chunk, n)
        i += 1
    return tasks


def _scan_block(X, codes, n, Xs, codes_s, orig, m1s, q, ccodes, S, W, k, metric, n_moves, chunk, threads):
    """Step 1: the k nearest completed eSMCs of the current context, for every history length h < L.

    The block's first ``orig.size`` columns are read from its sorted copy (Xs, codes_s, orig, m1s; see
    :mod:`~esmc_agent.layout`), where the matches of each history length are one range per next
    movement; the rest (the tail) from the block itself, in time order.

    :param X: the block's contexts, (F, capacity) float32; rows S.. hold o(t), o(t-1), ...
    :param codes: the block's sequence codes, (H + 1, capacity). :param n: used columns.
    :param q: the current context o(t), o(t-1), ..., float32 ((H + 1) * S,).
    :param ccodes: the current sequence codes for h = 0 .. L-1. :param S: channels per observation.
    :param W: float32 weights (L, L * S), row h nonzero over its (h + 1) * S entries.
    :param k: matches per history length. :param metric: a metric code. :param n_moves: movements.
    :param chunk: columns per chunk (:data:`CHUNK`; smaller in tests, for many chunks on small blocks).
    :param threads: the threads to spread the chunks over (the ``_parallel`` twin; the serial one runs
        them in order, with 1): each thread keeps its own k nearest per level over a contiguous share of
        the chunks, merged at the end by the same order (distance, then the later column), so the result
        does not depend on the number of threads.
    :return: (level, column, distance) of the matches, by level, nearest first (ties: later column);
        the sorted copy's ranges (lo, hi), each (n_moves, L), from :func:`_ranges`.
    """
    L = ccodes.size
    lo, hi = _ranges(codes_s, m1s, ccodes, n_moves)
    tasks = _scan_tasks(lo, hi, orig.size, n, L, n_moves, chunk)
    nt = tasks.shape[0]
    P, TD, TC, TN = _shares(threads, nt, L, k)
    for th in prange(P):
        bd, bc, cnt = TD[th], TC[th], TN[th]
        width = min(chunk, n)  # a task has at most that many columns
        acc = np.empty((L, width), np.float32)
        rows = np.empty(L, np.int64)
        starts = np.empty(L, np.int64)
        ends = np.empty(L, np.int64)
        depth = np.empty(width, np.int64)
        none = np.empty(0, np.int64)
        for t in range(th * nt // P, (th + 1) * nt // P):
            v, j0, j1 = tasks[t, 0], tasks[t, 1], tasks[t, 2]
            m = j1 - j0
            if v >= 0:  # a chunk of the sorted copy
                deepest = 0
                while deepest < L and lo[v, deepest] < j1 and hi[v, deepest] > j0:
                    rows[deepest] = (deepest + 1) * S
                    starts[deepest] = max(lo[v, deepest], j0) - j0
                    ends[deepest] = min(hi[v, deepest], j1) - j0
                    deepest += 1
                _sums_in(Xs, j0, starts, ends, q, S, rows, W, deepest, acc, metric)
                for h in range(deepest):
                    thr = _threshold(bd, cnt, h, k, metric)
                    for jj in range(starts[h], ends[h]):
                        d = acc[h, jj]
                        if d <= thr:
                            cnt[h] = _insert(bd, bc, h, cnt[h], d, orig[j0 + jj], k)
                            thr = _threshold(bd, cnt, h, k, metric)
            else:  # a chunk of the tail
                deepest = _depths(codes, ccodes, none, none, j0, m, depth)
                for h in range(deepest):
                    rows[h] = (h + 1) * S
                _sums(X, j0, m, q, S, rows, W, 0, 0, deepest, acc, metric)
                for h in range(deepest):
                    thr = _threshold(bd, cnt, h, k, metric)
                    for jj in range(m):
                        d = acc[h, jj]
                        if d <= thr and depth[jj] > h:
                            cnt[h] = _insert(bd, bc, h, cnt[h], d, j0 + jj, k)
                            thr = _threshold(bd, cnt, h, k, metric)
    bd, bc, cnt = _merge(TD, TC, TN, k)
    total = cnt.sum()
    level = np.empty(total, np.int64)
    col = np.empty(total, np.int64)
    dist = np.empty(total, np.float32)
    i = 0
    for h in range(L):
        for r in range(cnt[h]):
            level[i], col[i], dist[i] = h, bc[h, r], bd[h, r]
            i += 1
    return level, col, dist, lo, hi


scan_block, scan_block_parallel = _serial_and_parallel(_scan_block)


@_jit
def branches(level, col, dist, m1, n_moves):
    """Longest context wins: the history length hstar[a] that predicts each first movement a, and the
    branches (similar eSMCs of that length), in step-1 order.

    :param level, col, dist: the step-1 matches (by level, as :func:`scan_block` returns them).
    :return: (hstar (-1: not predicted), branch columns, their first movements, the largest distance of
        the matches, the first match of the longest history length).
    """
    max_d = dist[0]
    for i in range(dist.size):
        max_d = max(max_d, dist[i])
    longest = level.size - 1
    while longest > 0 and level[longest - 1] == level[level.size - 1]:
        longest -= 1
    hstar = np.full(n_moves, -1, np.int64)
    for i in range(level.size):
        a = m1[col[i]]
        if level[i] > hstar[a]:
            hstar[a] = level[i]
    nb = 0
    for i in range(level.size):
        if level[i] == hstar[m1[col[i]]]:
            nb += 1
    q = np.empty(nb, np.int64)
    qa = np.empty(nb, np.int64)
    nb = 0
    for i in range(level.size):
        a = m1[col[i]]
        if level[i] == hstar[a]:
            q[nb], qa[nb] = col[i], a
            nb += 1
    return hstar, q, qa, max_d, longest


@_jit
def _worst(bd, cnt, members, nm, k):
    """The largest k-th distance over a group's branches (inf while one has fewer than k)."""
    worst = np.float32(-1.0)
    for r in range(nm):
        i = members[r]
        if cnt[i] < k:
            return np.float32(np.inf)
        worst = max(worst, bd[i, k - 1])
    return worst


@_jit
def _one_step_parts(X, j0, m, S, W0g, Qws, nm, out, metric):
    """out[r, jj] = the one-step part of column j0 + jj for branch r: the sum over channels s, in order,
    of |w0 o_s(t + 1) - w0 o1_s| (squared for euclidean), as ``sum(0)`` of the numpy path."""
    out[:nm, :m] = 0
    for s in range(S):
        xr = X[s, j0 : j0 + m]
        w = W0g[s]
        for r in range(nm):
            qs = Qws[r, s]
            o = out[r]
            if metric == EUCLIDEAN:
                for jj in range(m):
                    x = xr[jj] * w - qs
                    o[jj] += x * x
            else:
                for jj in range(m):
                    o[jj] += abs(xr[jj] * w - qs)


@_jit
def _gather(cnt, bc, moves, utils):
    """Flatten per-row top-k lists: (row, moves[c], utils[c]) for each kept column c, by row, nearest first."""
    total = cnt.sum()
    qi = np.empty(total, np.int64)
    mm = np.empty(total, np.int64)
    uu = np.empty(total, np.float64)
    j = 0
    for i in range(cnt.shape[0]):
        for r in range(cnt[i]):
            c = bc[i, r]
            qi[j], mm[j], uu[j] = i, moves[c], utils[c]
            j += 1
    return qi, mm, uu


def _chained_matches(X, codes, m1, m2, u2, n, Xs, orig, m2s, lo, hi, q, ccodes, S, hstar, W2, W0,
                     Qcol, qa, k, metric, chunk, threads):
    """Step 2 for the groups of history length h >= 1: the k nearest successors of every branch.

    A candidate c of group (a, h) is a completed eSMC of (m(t), ..., m(t-h+1)) whose next movement is a
    and whose successor is completed; its distance to a branch's chained context is the shared part C
    (the current context against c over h steps, weights of taus 1..h of (a, m(t), ..., m(t-h+1))) plus
    the one-step part |w0 o(t_c + 1) - w0 o1|. Candidates come from the sorted copy's range
    lo[a, h - 1] .. hi[a, h - 1] (from :func:`scan_block`) and from the block's tail; those whose C
    exceeds every branch's k-th distance are skipped (D >= C: exact pruning).

    :param hstar: the history length of each first movement's branches (groups: those >= 1).
    :param W2: the weights, float32 (n_moves, L, (H + 1) * S): [a, h] those of (a, m(t), ..., m(t-h+1)).
    :param W0: the one-step factors, float32 (n_moves, L, S) (sqrt of the weights for euclidean).
    :param Qcol: each branch's column (its o1 is X[:S, Qcol]). :param qa: each branch's first movement.
    :param chunk: as :func:`scan_block`.
    :param threads: as :func:`scan_block` (contiguous shares of the chunks of every group, merged).
    :return: (branch, m2, u2) of every match, by branch, nearest first.
    """
    nb = Qcol.size
    n_moves = hstar.size
    n_tail = n - orig.size
    count = 0
    for a in range(n_moves):
        if hstar[a] >= 1:
            count += (hi[a, hstar[a] - 1] - lo[a, hstar[a] - 1] + chunk - 1) // chunk + (n_tail + chunk - 1) // chunk
    tasks = np.empty((count, 4), np.int64)  # group a, tail or not, first column, end
    i = 0
    for a in range(n_moves):
        h = hstar[a]
        if h < 1:
            continue
        for j0 in range(lo[a, h - 1], hi[a, h - 1], chunk):
            tasks[i, 0], tasks[i, 1], tasks[i, 2], tasks[i, 3] = a, 0, j0, min(j0 + chunk, hi[a, h - 1])
            i += 1
        for j0 in range(orig.size, n, chunk):
            tasks[i, 0], tasks[i, 1], tasks[i, 2], tasks[i, 3] = a, 1, j0, min(j0 + chunk, n)
            i += 1
    gstart = np.zeros(n_moves + 1, np.int64)  # the branches by group: order[gstart[a] : gstart[a + 1]]
    for i in range(nb):
        gstart[qa[i] + 1] += 1
    for a in range(n_moves):
        gstart[a + 1] += gstart[a]
    order = np.empty(nb, np.int64)
    fill = gstart[:n_moves].copy()
    for i in range(nb):
        order[fill[qa[i]]] = i
        fill[qa[i]] += 1
    Qws = np.empty((nb, S), np.float32)  # each branch's o1, weighted for its group, in that order
    for r in range(nb):
        i = order[r]
        a = qa[i]
        for s in range(S):
            Qws[r, s] = X[s, Qcol[i]] * W0[a, hstar[a], s]
    widest = 0  # the most branches in a group
    for a in range(n_moves):
        widest = max(widest, gstart[a + 1] - gstart[a])
    P, TD, TC, TN = _shares(threads, count, nb, k)
    for th in prange(P):
        bd, bc, cnt = TD[th], TC[th], TN[th]
        width = min(chunk, n)  # a task has at most that many columns
        acc = np.empty((1, width), np.float32)
        depth = np.empty(width, np.int64)
        rows = np.empty(1, np.int64)
        ok = np.empty(width, np.bool_)
        none = np.empty(0, np.int64)
        part_d = np.empty((widest, width), np.float32)
        group = -1
        worst = np.float32(np.inf)
        for t in range(th * count // P, (th + 1) * count // P):
            a, tail, j0, j1 = tasks[t, 0], tasks[t, 1] == 1, tasks[t, 2], tasks[t, 3]
            h = hstar[a]
            m = j1 - j0
            g0, nm = gstart[a], gstart[a + 1] - gstart[a]
            if a != group:  # tasks of a group are contiguous
                group = a
                worst = _worst(bd, cnt, order[g0 : g0 + nm], nm, k) if metric != EXACT else np.float32(np.inf)
            rows[0] = h * S
            Xp, m2p = (X, m2) if tail else (Xs, m2s)
            if tail:
                _depths(codes, ccodes, none, none, j0, m, depth)
            _sums(Xp, j0, m, q, S, rows, W2[a, h : h + 1], 0, S, 1, acc, metric)
            n_ok = 0
            for jj in range(m):
                j = j0 + jj
                C = acc[0, jj]
                ok[jj] = not (m2p[j] < 0 or C > worst or (metric == EXACT and C != 0)
                              or (tail and (m1[j] != a or depth[jj] < h)))
                n_ok += ok[jj]
            if n_ok == 0:
                continue
            _one_step_parts(Xp, j0, m, S, W0[a, h], Qws[g0 : g0 + nm], nm, part_d, metric)
            for r in range(nm):
                i = order[g0 + r]
                dr = part_d[r]
                for jj in range(m):  # the distances, nan (never entering) for the candidates left out
                    dr[jj] = acc[0, jj] + dr[jj] if ok[jj] else np.float32(np.nan)
                thr = _threshold(bd, cnt, i, k, metric)
                for jj in range(m):
                    d = dr[jj]
                    if d <= thr:
                        cnt[i] = _insert(bd, bc, i, cnt[i], d, j0 + jj if tail else orig[j0 + jj], k)
                        thr = _threshold(bd, cnt, i, k, metric)
            if metric != EXACT:
                worst = _worst(bd, cnt, order[g0 : g0 + nm], nm, k)
    bd, bc, cnt = _merge(TD, TC, TN, k)
    return _gather(cnt, bc, m2, u2)


chained_matches, chained_matches_parallel = _serial_and_parallel(_chained_matches)


@_jit
def one_step_matches(X, codes0, m1, u1, n, S, w0, Q, k, metric, chunk):
    """Step 2 for a group of history length 0: the k nearest eSMCs of block a to each branch's o1.

    :param X, codes0, m1, u1, n: block a (its contexts, level-0 codes, completions, used columns).
    :param w0: the weights of sequence (a), float32 (S,). :param Q: the branches' o1, float32 (nq, S).
    :param chunk: columns per chunk, as :func:`scan_block`.
    :return: (row of Q, m2, u2) of every match, by row, nearest first.
    """
    nq = Q.shape[0]
    bd = np.empty((nq, k), np.float32)
    bc = np.empty((nq, k), np.int64)
    cnt = np.zeros(nq, np.int64)
    acc = np.empty((nq, min(chunk, n)), np.float32)
    for j0 in range(0, n, chunk):
        m = min(chunk, n - j0)
        acc[:, :m] = 0
        for s in range(S):  # o(t) of each column, row by row, for all the branches
            xr = X[S + s, j0 : j0 + m]
            w = w0[s]
            for r in range(nq):
                _add_row(acc[r, :m], xr, Q[r, s], w, metric)
        for r in range(nq):
            thr = _threshold(bd, cnt, r, k, metric)
            for jj in range(m):
                d = acc[r, jj]
                if d <= thr and codes0[j0 + jj] >= 0:
                    cnt[r] = _insert(bd, bc, r, cnt[r], d, j0 + jj, k)
                    thr = _threshold(bd, cnt, r, k, metric)
    return _gather(cnt, bc, m1, u1)


@_jit
def plan_values(qa, u1, T, qi, m2, u2, base):
    """The candidate plans and their values: the mean over the branches that produce each.

    Plans of length 1 (branches without a step-2 match, worth u1 * T) come first, then the matches in
    the given order; each plan's sum runs in that order (as ``np.bincount`` does).

    :return: (the plans' first movements, second movements (-1 for a plan of length 1), values), by
        plan code first * base + second + 1, ascending.
    """
    nb = qa.size
    size = base * base + 1
    sums = np.zeros(size, np.float64)
    counts = np.zeros(size, np.int64)
    matched = np.zeros(nb, np.bool_)
    for j in range(qi.size):
        matched[qi[j]] = True
    for i in range(nb):
        if not matched[i]:
            code = qa[i] * base
            sums[code] += u1[i] * T
            counts[code] += 1
    for j in range(qi.size):
        i = qi[j]
        code = qa[i] * base + m2[j] + 1
        sums[code] += u1[i] + u2[j]
        counts[code] += 1
    nu = 0
    for c in range(size):
        if counts[c]:
            nu += 1
    first = np.empty(nu, np.int64)
    second = np.empty(nu, np.int64)
    values = np.empty(nu, np.float64)
    nu = 0
    for c in range(size):
        if counts[c]:
            first[nu], second[nu], values[nu] = c // base, c % base - 1, sums[c] / counts[c]
            nu += 1
    return first, second, values


@_jit
def window_update(rows, x32, u, ref_x, ref_u, X, u0, ring, pos, count, S3, U2, fresh, col, W):
    """Add one step's context to the windows of its sequences; drop the oldest where a window is full.

    :param rows: the window rows of the step's sequences, row h for history length h.
    :param x32: the context o(t), ..., o(t-H), float32 ((H + 1) * S,). :param u: u(t).
    :param ref_x, ref_u: the shift of observations and utility. :param X, u0: the block's contexts
        (rows S..) and utilities, where the dropped contexts are. :param col: the step's column there.
    :return: the rows whose write position wrapped (their sums are recomputed from the window).
    """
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


@_jit
def within(x, low, high):
    """:return: whether low <= x <= high for every entry (False for a nan)."""
    for i in range(x.size):
        if not (low[i] <= x[i] <= high[i]):
            return False
    return True


@_jit
def record_step(obs, x32, X, u0, t_arr, col, u, t, pX, pm1, pu1, pcodes, pcol, prev_codes, sizes, ppm2, ppu2, ppcol,
                m, rows, ref_x, ref_u, ring, pos, count, S3, U2, fresh, W):
    """One learning step's writes, as the numpy path does them (``Context.push``, ``Memory.add``,
    ``Memory.complete``, ``Memory.complete_second``, ``CorrelationWindows.update``) in one call.

    :param obs: the context o(t), ..., o(t-H) (float32), shifted here by one step with x32 = o(t+1) in front.
    :param X, u0, t_arr, col: the block of the movement m = m(t+1) and the reserved column of its record;
        u = u(t+1), t its step.
    :param pX, pm1, pu1, pcodes, pcol: the block and column of the previous step's record (pcol -1:
        none), completed here with (m, o(t+1), u) and its sequence codes ``prev_codes``; ``sizes`` counts it.
    :param ppm2, ppu2, ppcol: the record before it (ppcol -1: none), given m(t+2) = m and u(t+2) = u.
    :param rows, ref_x, ref_u, ring, pos, count, S3, U2, fresh, W: the correlation windows, as
        :func:`window_update`.
    :return: the window rows whose write position wrapped (see :func:`window_update`).
    """
    S = x32.size
    for f in range(obs.size - 1, S - 1, -1):
        obs[f] = obs[f - S]
    for s in range(S):
        obs[s] = x32[s]
        X[s, col] = 0
    for f in range(obs.size):
        X[S + f, col] = obs[f]
    u0[col] = u
    t_arr[col] = t
    if pcol >= 0:
        for s in range(S):
            pX[s, pcol] = obs[s]
        pm1[pcol] = m
        pu1[pcol] = u
        for h in range(prev_codes.size):
            pcodes[h, pcol] = prev_codes[h]
            sizes[h] += 1
        if ppcol >= 0:
            ppm2[ppcol] = m
            ppu2[ppcol] = u
    return window_update(rows, obs, u, ref_x, ref_u, X, u0, ring, pos, count, S3, U2, fresh, col, W)


@_jit
def _abs_r_row(row, count, U2, S3, zero_variance, out):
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


@_jit
def abs_r_rows(rows, count, U2, S3, zero_variance, out):
    """|r| of the given window rows into ``out[row]``."""
    for row in rows:
        _abs_r_row(row, count, U2, S3, zero_variance, out)


@_jit
def sequence_weights(rows, levels, count, U2, S3, fresh, abs_r, inv_range, metric, zero_variance, out):
    """The distance weights of sequences (their window rows, -1 for an unseen one) at history lengths
    ``levels``, as ``matching.weights(...) * (tau <= h)``: float32 into out (n, H + 1, S). For
    correlation, |r| of a row whose window changed is recomputed into the cache ``abs_r`` first."""
    for i in range(rows.size):
        row, h = rows[i], levels[i]
        if metric == CORRELATION and row >= 0 and not fresh[row]:
            _abs_r_row(row, count, U2, S3, zero_variance, abs_r)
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


def _predict_step(X, codes, m1, m2, u0, u1, u2, n, Xs, codes_s, orig, m1s, m2s, q, ccodes, rows, levels,
                 count, U2, S3, fresh, abs_r, inv_range, zero_variance, S, k, T, metric,
                 blocks_X, blocks_codes0, blocks_m1, blocks_u1, blocks_n, chunk, threads):
    """The compiled planner's whole prediction in one call: the weights (:func:`sequence_weights`), step 1
    (:func:`scan_block`), the branches (:func:`branches`), step 2 (:func:`one_step_matches` for the
    groups of history length 0, then :func:`chained_matches`) and the plans (:func:`plan_values`), in
    the order and arithmetic of the separate kernels.

    :param X, codes, m1, m2, u0, u1, u2, n: the current block. :param Xs, codes_s, orig, m1s, m2s: its
        sorted copy. :param q: the current context (float32). :param ccodes: its sequence codes.
    :param rows, levels: the window rows and history lengths of the weight rows: the L current
        sequences, then (T = 2) those of (a, m(t), ..., m(t-h+1)) for each first movement a and h < L.
    :param count, U2, S3, fresh, abs_r: the correlation windows' sums (``CorrelationWindows.sums()``).
    :param blocks_X, blocks_codes0, blocks_m1, blocks_u1, blocks_n: every block's contexts, level-0
        codes, m1, u1 and used columns, by movement (for the groups of history length 0).
    :param chunk: columns per chunk of the scans (:data:`CHUNK`).
    :param threads: the threads of the scans: :func:`predict_step` runs the serial scans (they split
        the work into that many shares, on one thread), :func:`predict_step_parallel` their parallel
        twins. Two compiled functions, so that a run on one thread never compiles the parallel twins.
    :return: (first movements, second movements, values) of the plans; the history length predicting
        each first movement (-1: none); the number of similar eSMCs (0: no prediction); their largest
        distance (the square root for euclidean); u(t) of those of the longest history length; and the
        step-1 distances.
    """
    L = ccodes.size
    n_moves = len(blocks_n)
    H1 = S3.shape[2]
    Wall = np.empty((rows.size, H1, S), np.float32)
    sequence_weights(rows, levels, count, U2, S3, fresh, abs_r, inv_range, metric, zero_variance, Wall)
    W = np.empty((L, L * S), np.float32)
    for h in range(L):
        for tau in range(L):
            for s in range(S):
                W[h, tau * S + s] = Wall[h, tau, s]
    n2 = n_moves if T == 2 else 0
    W2 = np.empty((n2, L, H1 * S), np.float32)
    W0 = np.empty((n2, L, S), np.float32)
    for a in range(n2):
        for h in range(L):
            for tau in range(H1):
                for s in range(S):
                    W2[a, h, tau * S + s] = Wall[L + a * L + h, tau, s]
            for s in range(S):
                W0[a, h, s] = np.sqrt(W2[a, h, s]) if metric == EUCLIDEAN else W2[a, h, s]
    scan_args = (X, codes, n, Xs, codes_s, orig, m1s, q, ccodes, S, W, k, metric, n_moves, chunk, threads)
    level, col, dist, lo, hi = _scan(*scan_args)
    hstar = np.full(n_moves, -1, np.int64)
    if level.size == 0:
        empty = np.zeros(0, np.int64)
        return empty, empty, np.zeros(0), hstar, 0, 0.0, np.zeros(0), dist
    hstar, qcol, qa, max_d, longest = branches(level, col, dist, m1, n_moves)
    max_d64 = np.sqrt(np.float64(max_d)) if metric == EUCLIDEAN else np.float64(max_d)
    u1q = u1[qcol]
    nb = qcol.size
    qi = np.empty(nb * k, np.int64)  # every branch has at most k matches
    mm = np.empty(nb * k, np.int64)
    uu = np.empty(nb * k, np.float64)
    c = 0
    if T == 2:
        deepest = -1
        for a in range(n_moves):
            deepest = max(deepest, hstar[a])
            if hstar[a] != 0:
                continue
            sel = np.flatnonzero(qa == a)  # the chained context is (a o1): the eSMCs of block a
            Q = np.empty((sel.size, S), np.float32)
            for r in range(sel.size):
                for s in range(S):
                    Q[r, s] = X[s, qcol[sel[r]]]
            w0 = np.ascontiguousarray(W2[a, 0, :S])
            pi, pm, pu = one_step_matches(blocks_X[a], blocks_codes0[a], blocks_m1[a], blocks_u1[a], blocks_n[a], S,
                                          w0, Q, k, metric, chunk)
            for j in range(pi.size):
                qi[c], mm[c], uu[c] = sel[pi[j]], pm[j], pu[j]
                c += 1
        if deepest > 0:
            chained_args = (X, codes, m1, m2, u2, n, Xs, orig, m2s, lo, hi, q, ccodes, S, hstar, W2, W0, qcol, qa, k,
                            metric, chunk, threads)
            pi, pm, pu = _chained(*chained_args)
            for j in range(pi.size):
                qi[c], mm[c], uu[c] = pi[j], pm[j], pu[j]
                c += 1
    first, second, values = plan_values(qa, u1q, T, qi[:c], mm[:c], uu[:c], n_moves + 1)
    return first, second, values, hstar, level.size, max_d64, u0[col[longest:]], dist


def _with_scans(fn, scan, chained, suffix):
    """``fn`` compiled with its ``_scan`` and ``_chained`` bound to the given kernels (see :func:`_twin`)."""
    return _jit(_twin(fn, fn.__name__.lstrip("_") + suffix, dict(fn.__globals__, _scan=scan, _chained=chained)))


predict_step = _with_scans(_predict_step, scan_block, chained_matches, "")
predict_step_parallel = _with_scans(_predict_step, scan_block_parallel, chained_matches_parallel, "_parallel")
