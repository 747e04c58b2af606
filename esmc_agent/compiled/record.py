"""One learning step's writes in one call: the context, the new record, the completions of the two
records before it, and the correlation windows (the numpy methods' arithmetic, one by one)."""

from __future__ import annotations

from ._jit import jit
from .records import Completion, NewRecord, SecondCompletion, WindowState
from .windows import window_update


@jit
def within(x, low, high):
    """:return: whether low <= x <= high for every entry (False for a nan)."""
    for i in range(x.size):
        if not (low[i] <= x[i] <= high[i]):
            return False
    return True


@jit
def record_step(new, completion, second, windows):
    """One learning step's writes, as the numpy path does them (``Context.push``, ``Memory.add``,
    ``Memory.complete``, ``Memory.complete_second``, ``CorrelationWindows.update``) in one call.

    :param new: :data:`~esmc_agent.compiled.records.NewRecord`: the context o(t), ..., o(t-H), shifted
        here by one step with o(t+1) in front, and the record of step t+1 written into its reserved column.
    :param completion: :data:`~esmc_agent.compiled.records.Completion`: the previous step's record
        (column -1: none), completed with (m, o(t+1), u) and its sequence codes; ``sizes`` counts it.
    :param second: :data:`~esmc_agent.compiled.records.SecondCompletion`: the record before it (column
        -1: none), given m(t+2) = m and u(t+2) = u.
    :param windows: :data:`~esmc_agent.compiled.records.WindowState` of the step's sequences.
    :return: the window rows whose write position wrapped (see
        :func:`~esmc_agent.compiled.windows.window_update`).
    """
    new, prev, prev2 = NewRecord(*new), Completion(*completion), SecondCompletion(*second)
    obs, x32, X, col, u, m = new.obs, new.x32, new.X, new.col, new.u, new.m
    S = x32.size
    for f in range(obs.size - 1, S - 1, -1):
        obs[f] = obs[f - S]
    for s in range(S):
        obs[s] = x32[s]
        X[s, col] = 0
    for f in range(obs.size):
        X[S + f, col] = obs[f]
    new.u0[col] = u
    new.t_arr[col] = new.t
    if prev.col >= 0:
        for s in range(S):
            prev.X[s, prev.col] = obs[s]
        prev.m1[prev.col] = m
        prev.u1[prev.col] = u
        for h in range(prev.seq_codes.size):
            prev.codes[h, prev.col] = prev.seq_codes[h]
            prev.sizes[h] += 1
        if prev2.col >= 0:
            prev2.m2[prev2.col] = m
            prev2.u2[prev2.col] = u
    return window_update(WindowState(*windows), obs, u, X, new.u0, col)
