"""Planning: predictions from the similar eSMCs, chained to T = 2, and the value of each plan (Methods C).

Step 1. For each history length h with stored eSMCs of the current sequence pi_h = (m(t), ..., m(t-h)),
the k nearest are the *similar eSMCs*; each (j) predicts m1 = m_j(t+1), u1 = u_j(t+1), o1 = o_j(t+1).
Longest context wins (choice): a first movement m1 is predicted by the longest h whose similar eSMCs
contain it; shorter ones count for it only when no longer one has it.

Step 2 (T = 2). Each such branch j chains the predicted context [m1 o1, m(t) o(t), ..., m(t-h+1) o(t-h+1)]
(same h, oldest pair dropped) and matches it the same way, with the correlations of its sequence
pi' = (m1, m(t), ..., m(t-h+1)); each of its k nearest (i) gives (m2, u2) and the branch value u1 + u2.
A branch without a match is a plan of length 1 with value u1 * T (choice). The value of a plan is the
mean over the branches that produce it.

How step 2 is found without a second scan: a stored eSMC i of pi' (h >= 1) is the successor of a stored
eSMC c of pi_{h-1} (step t_i - 1) whose next movement is m1, and the distance of the chained context to
i is the weighted difference between o1 and o(t_c + 1), plus the differences between the current
context and c over h steps: the latter are already in step 1's difference array. So step 2 only needs
the columns c of the current block, with (m2, u2) = (m(t_c + 2), u(t_c + 2)). Candidates whose shared
part alone exceeds a known k-th distance are skipped (exact pruning). For h = 0, pi' = (m1) and i are
the eSMCs of block m1.

Two implementations give the same predictions: the numpy path below (``Planner.predict``), and, where
numba is installed, the compiled kernels of :mod:`~esmc_agent.kernels` on the sorted copies of
:mod:`~esmc_agent.layout` (``Planner._predict_compiled``: the same steps in one call,
:func:`esmc_agent.kernels.predict_step`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import kernels, layout
from .context import Context
from .correlations import ZERO_VARIANCE, CorrelationWindows
from .features import FeatureScaler
from .matching import differences, nearest_rows, weights
from .memory import Block, Memory

#: entries per temporary array when many queries meet many candidates
CHUNK = 1 << 20
#: records a block needs before its scans run on threads (``threads`` > 1): below, one thread is faster
#: (measured with 512-column chunks: 0.15 ms a step on 1 thread, 0.19 ms on 2, at 1e3 stored eSMCs; with
#: 8192-column chunks, blocks of about 2,500 records (1e4 stored) take the same time on 1 and 2 threads)
PARALLEL_MIN = 1024


@dataclass
class Prediction:
    """Candidate plans of one step and what the step found.

    :param first: first movement of each candidate plan.
    :param second: second movement, -1 for a plan of length 1.
    :param values: value of each plan.
    :param level: history length that predicted each first movement (longest context wins).
    :param n_similar: similar eSMCs of the current context, summed over history lengths.
    :param max_distance: the largest distance among them.
    :param u0: u(t) of the similar eSMCs of the longest history length.
    """

    first: np.ndarray
    second: np.ndarray
    values: np.ndarray
    level: dict[int, int]
    n_similar: int
    max_distance: float
    u0: np.ndarray

    @property
    def u_estimate(self) -> float:
        """:return: the mean of ``u0``: a stand-in for the current utility where it is unknown (in
        ``predict``); computed when asked (learning knows u(t))."""
        return float(self.u0.mean())


class Planner:
    """Finds the similar eSMCs of a context and values the plans they predict (read-only on memory).

    :param memory: the stored eSMCs. :param windows: the correlation windows. :param scaler: the features.
    :param metric: the metric. :param k: matches per history length. :param horizon: T, 1 or 2.

    ``compiled`` (default: :data:`esmc_agent.kernels.AVAILABLE`) runs :meth:`predict` through the compiled
    kernels; False runs the numpy path. Both give the same predictions.
    """

    def __init__(self, memory: Memory, windows: CorrelationWindows, scaler: FeatureScaler,
                 metric: str, k: int, horizon: int) -> None:
        self.memory, self.windows, self.scaler = memory, windows, scaler
        self.metric, self.k, self.T = metric, k, horizon
        self.exact = metric == "exact"
        self.S, self.H, self.A = memory.S, memory.H, memory.n_moves
        self.base = memory.n_moves + 1
        self._buf = np.zeros(((self.H + 1) * self.S, 0), np.float32)
        tau = np.arange(self.H + 1)
        self._lower = (tau[None, :] <= tau[:, None])[:, :, None]  # [h, tau]: tau <= h
        self.compiled = kernels.AVAILABLE
        self.threads = 1  # threads of the compiled scans (see ESMCAgent.threads)
        self.parallel_min = PARALLEL_MIN
        self.chunk = kernels.CHUNK  # columns per chunk of the compiled scans (tests use smaller ones)
        self._metric_code = kernels.METRIC_CODES[metric]
        self._sorted = [layout.SortedBlock(self.S, self.H) for _ in range(self.A)]
        self._levels: dict[tuple[int, bool], np.ndarray] = {}  # history lengths of the weight rows, by (L, T == 2)
        # their window rows, by (codes, T == 2), with the windows' row count they were looked up at (-1: all found)
        self._rows: dict[tuple[tuple[int, ...], bool], tuple[np.ndarray, int]] = {}

    def _weights(self, codes: list[int], levels: np.ndarray) -> np.ndarray:
        """Weights of sequences ``codes`` (history lengths ``levels``): shape (len, H + 1, S), zero beyond h
        (the numpy path; the compiled one is inside :func:`esmc_agent.kernels.predict_step`)."""
        shape = (len(codes), self.H + 1, self.S)
        abs_r = self.windows.abs_r(codes) if self.metric == "correlation" else np.ones(shape)
        return weights(self.metric, abs_r, self.scaler.inv_range) * self._lower[levels]

    def _weight_rows(self, ctx: Context, second: bool) -> np.ndarray:
        """The window rows of the compiled path's weight rows: the current sequences and, for step 2, those
        of (a, m(t), ..., m(t-h+1)) for every first movement a and h < L (-1 for a sequence not seen); kept
        per context, and looked up again only when the windows have made rows for new sequences since (a
        sequence's row never changes; one not seen yet gets one only as a new row)."""
        key = (tuple(ctx.codes), second)
        kept = self._rows.get(key)
        n_rows = self.windows.n_rows
        if kept is not None and kept[1] in (-1, n_rows):
            return kept[0]
        A, L = self.A, ctx.length
        codes2 = [a + 1 + self.base * c for a in range(A) for c in [0] + ctx.codes[: L - 1]] if second else []
        rows = self.windows.rows_of(ctx.codes + codes2)
        self._rows[key] = (rows, -1 if rows.min() >= 0 else n_rows)  # -1: every sequence has its row
        return rows

    def predict(self, ctx: Context) -> Prediction | None:
        """:param ctx: the current context (L >= 1). :return: the candidate plans, or None without predictions."""
        if self.compiled:
            return self._predict_compiled(ctx)
        S, k, L = self.S, self.k, ctx.length
        b = self.memory.blocks[ctx.moves[0]]
        n = b.n
        if n == 0:
            return None
        if self._buf.shape[1] < n:
            self._buf = np.zeros(((self.H + 1) * S, max(2 * self._buf.shape[1], n, 1024)), np.float32)
        A = differences(b.X[S : S + L * S, :n], ctx.obs[: L * S], self.metric, self._buf[: L * S, :n])
        # step 1, all history lengths at once: one weight row per h, one top-k over the (L, n) distances
        W = self._weights(ctx.codes, np.arange(L))[:, :L].reshape(L, L * S)
        D = _rows_dot(W, A)
        members = b.codes[:L, :n] == np.array(ctx.codes)[:, None]
        level, col, dist = nearest_rows(D, k, self.exact, members)
        if level.size == 0:
            return None
        max_d = float(dist.max())
        if self.metric == "euclidean":
            max_d = float(np.sqrt(max_d))
        # longest context wins: the branches of a first movement are its similar eSMCs of the longest h
        m1 = b.m1[col]
        hstar = np.full(self.A, -1)
        np.maximum.at(hstar, m1, level)
        is_branch = level == hstar[m1]
        q, qa = col[is_branch], m1[is_branch]
        u1 = b.u1[q]
        first, second, value = [qa], [np.full(q.size, -1)], [u1 * self.T]
        if self.T == 2:
            qi, m2, u2 = self._second_step(b, A, ctx, members, hstar, q, qa)
            value[0][qi] = np.nan  # matched branches are not plans of length 1
            first.append(qa[qi])
            second.append(m2)
            value.append(u1[qi] + u2)
        first_, second_, value_ = np.concatenate(first), np.concatenate(second), np.concatenate(value)
        keep = ~np.isnan(value_)
        code = first_[keep] * self.base + second_[keep] + 1
        uniq, inv_idx = np.unique(code, return_inverse=True)
        means = np.bincount(inv_idx, weights=value_[keep]) / np.bincount(inv_idx)
        longest = level == level.max()
        return Prediction(first=uniq // self.base, second=uniq % self.base - 1, values=means,
                          level={int(a): int(hstar[a]) for a in np.flatnonzero(hstar >= 0)},
                          n_similar=int(level.size), max_distance=max_d,
                          u0=b.u0[col[longest]])

    def _predict_compiled(self, ctx: Context) -> Prediction | None:
        """:meth:`predict` through the compiled kernels: the same steps in one call
        (:func:`esmc_agent.kernels.predict_step`, or its ``_parallel`` twin on threads)."""
        m = ctx.moves[0]
        b = self.memory.blocks[m]
        if b.n == 0:
            return None
        L, second = ctx.length, self.T == 2
        levels = self._levels.get((L, second))
        if levels is None:
            levels = self._levels[L, second] = np.tile(np.arange(L), 1 + self.A * second)
        rows = self._weight_rows(ctx, second)
        sb = self._sorted[m]
        if sb.stale(b):
            sb.refresh(b, max(int(bb.t[bb.n - 1]) for bb in self.memory.blocks if bb.n) - 2)
        blocks = self.memory.blocks
        threads = self.threads if b.n > self.parallel_min else 1  # a small block: not worth starting threads
        predict_step = kernels.predict_step if threads == 1 else kernels.predict_step_parallel
        first, second_moves, values, hstar, n_similar, max_d, u0, _ = predict_step(
            b.X, b.codes, b.m1, b.m2, b.u0, b.u1, b.u2, b.n, sb.X, sb.codes, sb.orig, sb.m1, sb.m2, ctx.obs,
            np.array(ctx.codes, np.int64), rows, levels, *self.windows.sums(), self.scaler.inv_range, ZERO_VARIANCE,
            self.S, self.k, self.T, self._metric_code, tuple([bb.X for bb in blocks]),
            tuple([bb.codes[0] for bb in blocks]), tuple([bb.m1 for bb in blocks]), tuple([bb.u1 for bb in blocks]),
            tuple([bb.n for bb in blocks]), self.chunk, threads)
        if n_similar == 0:
            return None
        return Prediction(first=first, second=second_moves, values=values,
                          level={a: h for a, h in enumerate(hstar.tolist()) if h >= 0}, n_similar=n_similar,
                          max_distance=max_d, u0=u0)

    def _second_step(self, b: Block, A: np.ndarray, ctx: Context, members: np.ndarray, hstar: np.ndarray,
                     q: np.ndarray, qa: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Match the chained context of every branch (column ``q`` of ``b``, first movement ``qa``), in the
        history length ``hstar[qa]`` that predicted it, with the correlations of its sequence.

        :return: (branch index, m2, u2) of every match.
        """
        S, k, n = self.S, self.k, b.n
        groups = np.nonzero(hstar >= 0)[0].tolist()
        hs = [int(hstar[a]) for a in groups]
        W = self._weights([a + 1 + self.base * ctx.codes[h - 1] if h else a + 1 for a, h in zip(groups, hs)],
                          np.array(hs))
        Q = b.X[:S, q]  # o1 of each branch
        qi_all, m2_all, u2_all = [np.zeros(0, np.int64)], [np.zeros(0, np.int64)], [np.zeros(0)]
        cands, Cs, owners, w0s = [], [], [], []
        complete2 = b.m2[:n] >= 0
        for g, (a, h) in enumerate(zip(groups, hs)):
            if h == 0:  # the chained context is (a o1): the eSMCs of block a
                bb = self.memory.blocks[a]
                sel = np.nonzero(qa == a)[0]
                D = self._query_part(W[g, 0], bb.X[S : 2 * S, : bb.n], Q[:, sel])
                qi, ci, _ = nearest_rows(D, k, self.exact, (bb.codes[0, : bb.n] >= 0)[None, :])
                qi_all.append(sel[qi])
                m2_all.append(bb.m1[ci].astype(np.int64))
                u2_all.append(bb.u1[ci])
                continue
            # successors of the eSMCs c of (m(t), ..., m(t-h+1)) whose next movement is a
            cand = np.nonzero(members[h - 1] & complete2 & (b.m1[:n] == a))[0]
            if cand.size == 0:
                continue
            w = W[g, : h + 1].reshape(-1)
            C = np.dot(w[S:], A[: h * S])[cand]  # the shared part: current context vs c over h steps
            if self.exact:
                keep = C == 0
                cand, C = cand[keep], C[keep]
            elif cand.size > 4 * k:
                pre = np.argpartition(C, k - 1)[:k]
                bound = (C[pre] + self._query_part(w[:S], b.X[:S, cand[pre]], Q[:, qa == a])).max()
                keep = C <= bound  # beyond it, d >= C > every branch's k-th distance
                cand, C = cand[keep], C[keep]
            cands.append(cand)
            Cs.append(C)
            owners.append(np.full(cand.size, a))
            w0s.append((g, cand.size))
        if cands:  # all groups at once: one distance matrix, entries of other groups masked out
            cand, C, owner = np.concatenate(cands), np.concatenate(Cs), np.concatenate(owners)
            # w |x - y| = |w x - w y| (w (x - y)^2 = (sqrt(w) x - sqrt(w) y)^2): scale each candidate and
            # each branch by its group's weights; pairs of different groups are masked out below
            W0 = W[:, 0] if self.metric != "euclidean" else np.sqrt(W[:, 0])
            gq = np.searchsorted(np.array(groups), qa)
            Qw = Q * W0[gq].T
            Ow = b.X[:S, cand] * np.repeat(W0[[g for g, _ in w0s]], [m for _, m in w0s], axis=0).T
            diff = Ow[:, None, :] - Qw[:, :, None]
            diff = np.square(diff, out=diff) if self.metric == "euclidean" else np.abs(diff, out=diff)
            D = C + diff.sum(0)
            qi, ci, _ = nearest_rows(D, k, self.exact, qa[:, None] == owner[None, :])
            qi_all.append(qi)
            m2_all.append(b.m2[cand[ci]].astype(np.int64))
            u2_all.append(b.u2[cand[ci]])
        return np.concatenate(qi_all), np.concatenate(m2_all), np.concatenate(u2_all)

    def _query_part(self, w0: np.ndarray, O: np.ndarray, Q: np.ndarray) -> np.ndarray:
        """Weighted differences of one step: O (S, n) against each query column of Q (S, nq) -> (nq, n)."""
        nq, n = Q.shape[1], O.shape[1]
        out = np.empty((nq, n), np.float32)
        if n == 0:
            return out
        step = max(1, CHUNK // max(1, n * self.S))
        for s in range(0, nq, step):
            diff = O[:, None, :] - Q[:, s : s + step, None]
            diff = np.square(diff, out=diff) if self.metric == "euclidean" else np.abs(diff, out=diff)
            out[s : s + step] = np.dot(w0, diff.reshape(self.S, -1)).reshape(-1, n)
        return out


def _rows_dot(W: np.ndarray, A: np.ndarray) -> np.ndarray:
    """W @ A for a few weight rows; row by row where A is wide (a skinny BLAS product is slow there), each
    over only the nonzero leading part of its row (the taus of its history length)."""
    if A.shape[1] <= 8192:
        return W @ A
    out = np.empty((W.shape[0], A.shape[1]), np.float32)
    for h in range(W.shape[0]):
        width = W.shape[1] * (h + 1) // W.shape[0]
        out[h] = np.dot(W[h, :width], A[:width])
    return out
