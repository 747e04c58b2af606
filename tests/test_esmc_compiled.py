"""The compiled kernels (numba) against the numpy path: the same predictions, correlations, actions and
memory; the sorted copy of a block; and the numpy path where numba is absent or switched off."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest
from test_esmc_envs import RandomEnv

from esmc_agent import ESMCAgent, kernels
from esmc_agent.correlations import CorrelationWindows
from esmc_agent.layout import MIN_TAIL, SortedBlock
from esmc_agent.memory import Block, sequence_code

needs_numba = pytest.mark.skipif(not kernels.AVAILABLE, reason="numba is not installed (or ESMC_AGENT_NUMBA=0)")


def use_numpy(agent: ESMCAgent) -> ESMCAgent:
    agent._planner.compiled = agent._windows.compiled = False
    return agent


def same_prediction(p1, p2) -> bool:
    if p1 is None or p2 is None:
        return p1 is None and p2 is None
    return (np.array_equal(p1.first, p2.first) and np.array_equal(p1.second, p2.second)
            and np.array_equal(p1.values, p2.values) and p1.level == p2.level and p1.n_similar == p2.n_similar
            and p1.u_estimate == p2.u_estimate
            # BLAS sums the numpy path's distances in its own order: the last bits of a float32 may differ
            and p1.max_distance == pytest.approx(p2.max_distance, rel=1e-5, abs=1e-7))


def both_paths_agree(planner, agent: ESMCAgent) -> bool:
    """Predict the agent's current context on the numpy path and on the compiled one (the planner's
    setting restored), assert they agree. :return: whether there was a prediction."""
    learning_path = planner.compiled
    predictions = []
    for compiled in (False, True):
        planner.compiled = compiled
        predictions.append(planner.predict(agent._ctx))
    planner.compiled = learning_path
    assert same_prediction(*predictions), agent.num_timesteps
    return predictions[0] is not None


@needs_numba
@pytest.mark.parametrize("metric,levels,T", [("correlation", 0, 2), ("euclidean", 4, 2), ("exact", 2, 2),
                                              ("correlation", 0, 1)])
def test_compiled_predictions_equal_the_numpy_path(metric, levels, T):
    """At every step of a run on the numpy path, the compiled planner predicts the same plans and values
    (bit for bit): with blocks of <= k records early on, sorted copies (> MIN_TAIL records) and tails later."""
    env = RandomEnv(n_obs=3, n_moves=3, levels=levels, p_end=0.2 if metric == "exact" else 0.03)
    agent = use_numpy(ESMCAgent(env, metric=metric, history=3, k=4, horizon=T, window=12, seed=1))
    planner = agent._planner
    found = []

    def check(a):
        if a._ctx.length:
            found.append(both_paths_agree(planner, a))

    agent.learn(1600, callback=check)
    assert sum(found) > 1000
    assert max(sb.covered for sb in planner._sorted) > MIN_TAIL  # the sorted copies were used


@needs_numba
@pytest.mark.parametrize("metric,threads", [("correlation", 1), ("euclidean", 1), ("correlation", 2),
                                             ("euclidean", 2), ("exact", 2)])
def test_compiled_predictions_equal_the_numpy_path_over_many_chunks(metric, threads, monkeypatch):
    """Blocks whose sorted copies hold several scan chunks (level ranges that start and end inside a
    chunk): the compiled planner, serial or on threads, still predicts exactly what the numpy path does."""
    if threads > kernels.max_threads():
        pytest.skip(f"numba's thread pool has {kernels.max_threads()} thread(s)")
    env = RandomEnv(n_obs=3, n_moves=2, p_end=0.01, levels=2 if metric == "exact" else 0)
    agent = ESMCAgent(env, metric=metric, history=3, k=4, window=12, seed=2, threads=threads)
    planner = agent._planner
    checked = []

    def check(a):
        if a.num_timesteps >= 3000 and a.num_timesteps % 7 == 0 and a._ctx.length:
            checked.append(both_paths_agree(planner, a))

    assert agent.threads == threads
    planner.parallel_min = 0  # threads from the first sorted copy on
    planner.chunk = 256  # many chunks per block
    on_threads = []
    for name in ("predict_step", "predict_step_parallel"):
        def counted(*args, _kernel=getattr(kernels, name), _parallel=name.endswith("_parallel")):
            on_threads.append(_parallel and args[-1] == threads)
            return _kernel(*args)
        monkeypatch.setattr(kernels, name, counted)
    agent.learn(4200, callback=check)
    assert sum(checked) > 150
    assert sum(on_threads) > (1000 if threads > 1 else -1) and (threads > 1 or not any(on_threads))
    assert min(sb.covered for sb in planner._sorted) > 3 * planner.chunk


@needs_numba
@pytest.mark.parametrize("metric", ["correlation", "euclidean", "exact"])
def test_compiled_and_numpy_agents_learn_the_same(metric):
    env_a, env_b = RandomEnv(n_obs=2, n_moves=3, levels=3), RandomEnv(n_obs=2, n_moves=3, levels=3)
    a = ESMCAgent(env_a, metric=metric, seed=4).learn(1500)
    b = use_numpy(ESMCAgent(env_b, metric=metric, seed=4)).learn(1500)
    la, lb = a.log.as_arrays(), b.log.as_arrays()
    for key in ("action", "branch", "n_similar", "value", "p_execute", "plan_history", "obs"):
        np.testing.assert_array_equal(la[key], lb[key], err_msg=key)
    np.testing.assert_allclose(la["max_distance"], lb["max_distance"], rtol=1e-5)
    for ba, bb in zip(a.memory.blocks, b.memory.blocks):
        for name, value in ba.state().items():
            np.testing.assert_array_equal(value, bb.state()[name], err_msg=name)
    for name, value in a._windows.state().items():  # the window sums, bit for bit
        np.testing.assert_array_equal(value, b._windows.state()[name], err_msg=name)


@needs_numba
def test_compiled_correlations_are_bit_identical():
    rng = np.random.default_rng(0)
    S, H, W = 3, 2, 5
    block = Block(S, H)
    wins = [CorrelationWindows(S, H, W), CorrelationWindows(S, H, W)]
    wins[1].compiled = False
    for t in range(60):
        col = block.append(rng.normal(size=(H + 1) * S).astype(np.float32), float(rng.normal()), t)
        codes = [1, 1 + 4 * int(rng.integers(1, 3)), 7 + 16 * int(rng.integers(1, 3))][: 1 + t % 3]
        for w in wins:
            w.update(codes, block, col)
    for name in ("U2", "S3", "count", "pos", "ring"):
        np.testing.assert_array_equal(getattr(wins[0], name), getattr(wins[1], name), err_msg=name)
    codes = list(wins[0].rows)
    np.testing.assert_array_equal(wins[0].abs_r(codes), wins[1].abs_r(codes))


def test_weight_rows_follow_sequences_that_get_windows_later():
    """The planner keeps the window rows of a context's weight rows; a sequence without a window (-1)
    gets its row as soon as the windows make one, and rows are not looked up again while none is made."""
    agent = ESMCAgent(RandomEnv(n_obs=2, n_moves=3), history=2, k=2, seed=0).learn(4)
    planner, ctx, win = agent._planner, agent._ctx, agent._windows
    L = ctx.length
    codes = list(ctx.codes) + [sequence_code([a] + ctx.moves[:h], agent.n_moves) for a in range(agent.n_moves)
                               for h in range(L)]  # the current sequences, then (a, m(t), ..., m(t-h+1))

    def expected():
        return np.array([win.rows.get(c, -1) for c in codes])

    first = planner._weight_rows(ctx, True)
    np.testing.assert_array_equal(first, expected())
    assert planner._weight_rows(ctx, True) is first  # kept
    missing = int(np.flatnonzero(first < 0)[0])  # four steps cannot have seen every sequence
    level = missing % L  # its history length: the current sequences, then L per first movement
    win._row(codes[missing], level)  # its first context: the windows make its row
    now = planner._weight_rows(ctx, True)
    assert now[missing] == win.rows[codes[missing]] >= 0
    np.testing.assert_array_equal(now, expected())


def test_sorted_block_ranges_and_rebuild():
    """The copy holds the final records ordered by (m1, codes), each with its block column, and is
    rebuilt once the tail is long, or when the block is replaced."""
    rng = np.random.default_rng(1)
    S, H = 2, 1
    block = Block(S, H)
    n = MIN_TAIL + 40
    for t in range(n):
        col = block.append(rng.random((H + 1) * S).astype(np.float32), 0.0, t)
        block.codes[:, col] = [1, 1 + 3 * int(rng.integers(1, 3))]
        block.m1[col] = rng.integers(0, 2)
    sb = SortedBlock(S, H)
    sb.refresh(block, t_final=n - 3)
    assert sb.covered == n - 2  # the last two records are not final yet
    key = np.lexsort(tuple(sb.codes[::-1]) + (sb.m1,))
    assert (key == np.arange(sb.covered)).all()  # already in (m1, codes[0], codes[1]) order
    np.testing.assert_array_equal(sb.X, block.X[:, sb.orig])
    np.testing.assert_array_equal(np.sort(sb.orig), np.arange(sb.covered))
    block.t[:] += 1000  # "replaced": the copy notices and starts over
    sb.refresh(block, t_final=n + 1000)
    assert sb.covered == n
    small = Block(S, H)  # replaced by a smaller block: no copy until it has MIN_TAIL records
    small.append(np.zeros((H + 1) * S, np.float32), 0.0, 0)
    sb.refresh(small, t_final=0)
    assert sb.covered == 0 and sb.X.shape[1] == 0 and sb.m1.size == 0


def test_numpy_path_without_numba():
    """ESMC_AGENT_NUMBA=0 runs the numpy path: kernels report unavailable and the agent still learns."""
    code = ("from esmc_agent import kernels, ESMCAgent; import sys; sys.path.insert(0, 'tests');"
            "from test_esmc_envs import RandomEnv; assert not kernels.AVAILABLE;"
            "a = ESMCAgent(RandomEnv(), seed=0).learn(300); assert not a._planner.compiled; print(len(a.log))")
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    out = subprocess.run([sys.executable, "-c", code], cwd=root, env={**os.environ, "ESMC_AGENT_NUMBA": "0"},
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "300"


@needs_numba
def test_threads_learn_the_same_and_bad_threads_are_rejected():
    """An agent on 2 threads takes the same actions and stores the same memory as one on 1."""
    if kernels.max_threads() < 2:
        pytest.skip("numba's thread pool has 1 thread")
    a = ESMCAgent(RandomEnv(n_obs=2, n_moves=3), seed=5).learn(1500)
    b = ESMCAgent(RandomEnv(n_obs=2, n_moves=3), seed=5, threads=2)
    b._planner.parallel_min = 0
    b.learn(1500)
    np.testing.assert_array_equal(a.log.as_arrays()["action"], b.log.as_arrays()["action"])
    for ba, bb in zip(a.memory.blocks, b.memory.blocks):
        np.testing.assert_array_equal(ba.state()["X"], bb.state()["X"])
    with pytest.raises(ValueError, match="allowed: 1 or more"):
        a.threads = 0
    with pytest.raises(TypeError, match="threads must be an int"):
        a.threads = 1.5
    with pytest.raises(ValueError, match="NUMBA_NUM_THREADS"):
        a.threads = kernels.max_threads() + 1


def kernel_inputs(args):
    """The scan_block and chained_matches arguments (threads left off) that predict_step builds from its own
    (``args``, as recorded); chained is None where step 2 has no group of history length >= 1."""
    (X, codes, m1, m2, u0, u1, u2, n, Xs, codes_s, orig, m1s, m2s, q, ccodes, rows, levels, count, U2, S3, fresh,
     abs_r, inv_range, zero_variance, S, k, T, metric, bX, bc0, bm1, bu1, bn, chunk, _) = args
    L, A, H1 = ccodes.size, len(bn), S3.shape[2]
    Wall = np.empty((rows.size, H1, S), np.float32)
    kernels.sequence_weights(rows, levels, count, U2, S3, fresh.copy(), abs_r.copy(), inv_range, metric,
                             zero_variance, Wall)
    W2 = np.ascontiguousarray(Wall[L:].reshape(A, L, H1 * S))
    W0 = np.ascontiguousarray(np.sqrt(W2[:, :, :S]) if metric == kernels.EUCLIDEAN else W2[:, :, :S])
    scan = (X, codes, n, Xs, codes_s, orig, m1s, q, ccodes, S, np.ascontiguousarray(Wall[:L, :L].reshape(L, L * S)),
            k, metric, A, chunk)
    level, col, dist, lo, hi = kernels.scan_block(*scan, 1)
    if level.size == 0:
        return scan, None
    hstar, qcol, qa, _, _ = kernels.branches(level, col, dist, m1, A)
    if hstar.max() < 1:
        return scan, None
    return scan, (X, codes, m1, m2, u2, n, Xs, orig, m2s, lo, hi, q, ccodes, S, hstar, W2, W0, qcol, qa, k, metric, chunk)


@needs_numba
@pytest.mark.parametrize("metric", ["correlation", "euclidean", "exact"])
def test_parallel_twins_return_exactly_what_the_serial_kernels_do(metric, monkeypatch):
    """The scans' parallel twins, on 2, 3 and 5 shares (more shares than numba's pool is allowed), return
    arrays equal to the serial ones on the calls of a run, with many distance ties (3 levels); so does the
    whole compiled prediction with them (predict_step_parallel against predict_step)."""
    env = RandomEnv(n_obs=3, n_moves=2, levels=3, p_end=0.01)
    agent = ESMCAgent(env, metric=metric, history=3, k=4, window=12, seed=3)
    agent._planner.chunk = 128  # many chunks to share out
    calls = []

    def recorded(*args, _kernel=kernels.predict_step):
        if agent.num_timesteps >= 2500 and agent.num_timesteps % 5 == 0:
            calls.append([a.copy() if isinstance(a, np.ndarray) else a for a in args])  # the windows change
        return _kernel(*args)

    monkeypatch.setattr(kernels, "predict_step", recorded)
    agent.learn(3200)
    monkeypatch.undo()
    assert len(calls) > 100
    ties = chained_calls = 0
    for args in calls:
        expected = kernels.predict_step(*args[:-1], 1)
        scan, chained = kernel_inputs(args)
        scan_expected = kernels.scan_block(*scan, 1)
        ties += len(scan_expected[2]) - len(np.unique(scan_expected[2]))
        chained_expected = None if chained is None else kernels.chained_matches(*chained, 1)
        chained_calls += chained is not None
        for threads in (2, 3, 5):
            got = kernels.predict_step_parallel(*args[:-1], threads)
            assert all(np.array_equal(e, g) for e, g in zip(expected, got)), ("predict_step_parallel", threads)
            got = kernels.scan_block_parallel(*scan, threads)
            assert all(np.array_equal(e, g) for e, g in zip(scan_expected, got)), ("scan_block", threads)
            if chained is not None:
                got = kernels.chained_matches_parallel(*chained, threads)
                assert all(np.array_equal(e, g) for e, g in zip(chained_expected, got)), ("chained_matches", threads)
    assert ties > 100  # equal distances, where the tie rule (the later column) decides
    assert chained_calls > 50
