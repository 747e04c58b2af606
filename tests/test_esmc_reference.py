"""Every formula of the reference worked by hand, each chosen so that a plausible wrong version fails, and
the same hand-built memories predicted by both paths (reference and compiled).

The memories are recorded straight into an agent (``remember``): episodes of (movement, observation,
utility) steps, as observe() records them after act(). Each step t stores o(t) with u(t) in the block of
m(t), completed one step later with m(t+1), u(t+1), o(t+1).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces

from esmc_agent import ESMCAgent, compiled, reference


class BoxEnv(gym.Env):
    """Only spaces (the tests record steps themselves): S channels with the given bounds, n_moves movements."""

    def __init__(self, low, high, n_moves: int = 2) -> None:
        self.observation_space = spaces.Box(np.array(low, np.float32), np.array(high, np.float32), dtype=np.float32)
        self.action_space = spaces.Discrete(n_moves)


def remember(agent: ESMCAgent, episodes) -> None:
    """Record episodes of (m, o, u) steps into the agent; the last episode stays the current context."""
    for i, steps in enumerate(episodes):
        if i:
            agent.reset_context()
        ctx = agent._ctx
        for m, o, u in steps:
            x = agent._scaler.check(np.asarray(o, np.float32))
            agent._scaler.update(x)
            agent._record(ctx, m, x.astype(np.float32), float(u))
            ctx.u = float(u)
            agent.num_timesteps += 1


def predictions(agent: ESMCAgent) -> list:
    """The current context's prediction on the reference and (where numba is installed) the compiled path."""
    out = []
    for on in [False] + [True] * compiled.AVAILABLE:
        agent._planner.compiled = on
        out.append(agent._planner.predict(agent._ctx))
    return out


def plans(pred) -> dict:
    return {(int(a), int(b)): float(v) for a, b, v in zip(pred.first, pred.second, pred.values)}


# ----- the formulas, one by one ------------------------------------------------------------------------
def test_correlation_by_hand():
    """o_s = 0, 1, 2, 3 against u = -0.1, -0.3, -0.2, -0.4: deviations (-1.5, -0.5, 0.5, 1.5) and
    (0.15, -0.05, 0.05, -0.15): cov sum -0.4, sums of squares 5 and 0.05, r = -0.4 / sqrt(0.25) = -0.8.
    A constant channel: 0; fewer than 3 repetitions: 1."""
    o = np.array([[[0.0, 1.0]], [[1.0, 1.0]], [[2.0, 1.0]], [[3.0, 1.0]]])  # (n, h + 1 = 1, S = 2)
    u = np.array([-0.1, -0.3, -0.2, -0.4])
    r = reference.correlation(o, u, np.zeros(2), 0.0)
    assert r[0, 0] == pytest.approx(-0.8, abs=1e-12)
    assert r[0, 1] == 0.0
    assert (reference.correlation(o[:2], u[:2], np.zeros(2), 0.0) == 1.0).all()
    assert (reference.correlation(o, np.full(4, -0.5), np.zeros(2), 0.0) == 0.0).all()  # constant utility


# A context of history length h = 1 with S = 2 channels; rows are tau = 0 (o(t)) and tau = 1 (o(t-1)).
QUERY = np.array([[0.2, 0.8], [0.5, 0.5]], np.float32)
STORED = np.array([[0.4, 0.8], [0.5, 0.1]], np.float32)
R = np.array([[0.5, -1.0], [0.0, -0.25]])  # r^pi(s, tau): negative entries must count as |r|


def dist(metric, r, inv_range, stored=STORED, query=QUERY):
    w = reference.weights(metric, np.abs(r), np.asarray(inv_range, float))
    d = float(reference.distance(metric, w, query, stored[:, :, None])[0])
    return np.sqrt(d) if metric == "euclidean" else d


def test_correlation_distance_by_hand():
    # d = |0.5 (0.2 - 0.4)| + |-1 (0.8 - 0.8)| + |0 (0.5 - 0.5)| + |-0.25 (0.5 - 0.1)| = 0.1 + 0 + 0 + 0.1 = 0.2
    assert dist("correlation", R, [1, 1]) == pytest.approx(0.2, abs=1e-6)
    # channel 1 on a range of 4 (Box [0, 4]): its feature difference is a quarter: 0.1 + 0.1 / 4 = 0.125
    assert dist("correlation", R, [1, 0.25]) == pytest.approx(0.125, abs=1e-6)
    # a new sequence (r = 1 everywhere): plain L1 = 0.2 + 0 + 0 + 0.4 = 0.6
    assert dist("correlation", np.ones((2, 2)), [1, 1]) == pytest.approx(0.6, abs=1e-6)


def test_euclidean_distance_by_hand():
    # sqrt(0.2^2 + 0^2 + 0^2 + 0.4^2) = sqrt(0.2) = 0.44721; r is not used
    assert dist("euclidean", R, [1, 1]) == pytest.approx(np.sqrt(0.2), abs=1e-6)
    # channel 1 on a range of 4: sqrt(0.2^2 + 0.1^2) = sqrt(0.05)
    assert dist("euclidean", R, [1, 0.25]) == pytest.approx(np.sqrt(0.05), abs=1e-6)


def test_exact_distance_is_zero_only_for_identical_contexts():
    assert dist("exact", R, [1, 1], stored=QUERY) == 0.0
    assert dist("exact", R, [1, 1]) == np.inf  # differs in 2 entries: no match
    almost = QUERY.copy()
    almost[1, 1] = np.nextafter(np.float32(0.5), np.float32(1))  # one float32 ulp off
    assert dist("exact", np.zeros((2, 2)), [1, 1], stored=almost) == np.inf


def test_k_nearest_with_ties_to_the_most_recent():
    d = np.array([0.3, 0.1, 0.3, 0.2, 0.3], np.float32)
    cols = np.arange(5)  # in time order
    # nearest 0.1 (col 1), then 0.2 (col 3), then the tie at 0.3 goes to the latest, col 4
    assert reference.k_nearest(d, cols, 3).tolist() == [1, 3, 4]
    assert reference.k_nearest(d, cols, 10).tolist() == [1, 3, 4, 2, 0]
    assert reference.k_nearest(np.array([0, np.inf, 0, 0], np.float32), cols[:4], 2).tolist() == [3, 2]
    assert reference.k_nearest(np.array([np.inf, np.inf], np.float32), cols[:2], 2).size == 0


def test_plan_values_by_hand():
    """Branch 1: m1 = 0, u1 = -0.2, step-2 matches (0, -0.2), (1, -1.0); branch 2: m1 = 0, u1 = -0.4,
    match (0, -0.2); branch 3: m1 = 1, u1 = -1.0, no match (a plan of length 1, worth u1 * T).
    (0, 0) = mean(-0.4, -0.6) = -0.5; (0, 1) = -1.2; (1,) = -1.0 * 2 = -2.0."""
    branches = [(0, -0.2, [(0, -0.2), (1, -1.0)]), (0, -0.4, [(0, -0.2)]), (1, -1.0, [])]
    values = reference.plan_values(branches, T=2)
    assert values == pytest.approx({(0, 0): -0.5, (0, 1): -1.2, (1, -1): -2.0})


def test_execution_and_momentum_probabilities_by_hand():
    # p = clip(value / T + 1, 0, 1): -0.4 over T = 2 -> 0.8; -3 -> 0 (clipped); a value above 0 -> 1
    assert reference.execution_probability(-0.4, 2) == pytest.approx(0.8)
    assert reference.execution_probability(-1.0, 1) == 0.0
    assert reference.execution_probability(-3.0, 2) == 0.0
    assert reference.execution_probability(0.5, 2) == 1.0
    # momentum: p = clip(1 + u, 0, 1)
    assert reference.momentum_probability(-0.3) == pytest.approx(0.7)
    assert reference.momentum_probability(-1.5) == 0.0
    assert reference.momentum_probability(0.2) == 1.0


# ----- hand-built memories, predicted by both paths ------------------------------------------------------
def test_each_channel_is_scaled_by_its_range():
    """Euclidean, channel 0 on [0, 1], channel 1 on [0, 4]. Query (0.5, 2.0); stored A = (0.8, 2.0)
    (predicts m1 = 1), B = (0.5, 3.0) (predicts m1 = 0), F = (0, 0). Scaled: d(A) = 0.3, d(B) = 1 / 4 =
    0.25, d(F) = sqrt(0.25 + 0.25): B is the nearest (k = 1), plan (0,) worth u1 = -0.4. Without the
    scale d(B) = 1.0 and A would be nearest."""
    agent = ESMCAgent(BoxEnv([0, 0], [1, 4]), metric="euclidean", history=0, k=1, horizon=1, seed=0)
    remember(agent, [[(0, (0.8, 2.0), -0.1), (1, (0.0, 0.0), -0.2), (0, (0.5, 3.0), -0.3),
                      (0, (0.0, 0.0), -0.4), (0, (0.5, 2.0), -0.5)]])
    for pred in predictions(agent):
        assert plans(pred) == pytest.approx({(0, -1): -0.4})
        assert pred.max_distance == 0.25 and pred.n_similar == 1


def test_correlation_weights_are_absolute_and_scaled():
    """Correlation metric, channel 1 on [0, 4]. Sequence (0,)'s window holds A = (0.6, 2.0), B = (0.5, 3.0),
    F = (0.0, 0.4) and the query Q = (0.5, 2.0) with u = -0.2, -0.6, -0.1, -0.3: both r are negative
    (about -0.51 and -0.89). With |r| and the scale: d(A) = 0.0513 (predicts m1 = 1, u1 = -0.3),
    d(B) = 0.2224 (m1 = 0, u1 = -0.1), d(F) = 0.6122 (m1 = 1, u1 = -0.9): the k = 2 nearest are A and B.
    With r itself every distance is negative and F comes first; without the scale the largest distance
    is |r1| * 1.0 = 0.8895."""
    env = BoxEnv([0, 0], [1, 4])
    agent = ESMCAgent(env, metric="correlation", history=0, k=2, horizon=1, seed=0)
    remember(agent, [[(0, (0.6, 2.0), -0.2), (1, (0.9, 3.9), -0.3), (0, (0.5, 3.0), -0.6),
                      (0, (0.0, 0.4), -0.1), (1, (0.9, 3.9), -0.9), (0, (0.5, 2.0), -0.3)]])
    o = np.array([[0.6, 2.0], [0.5, 3.0], [0.0, 0.4], [0.5, 2.0]])
    u = np.array([-0.2, -0.6, -0.1, -0.3])
    r = np.array([np.corrcoef(o[:, s], u)[0, 1] for s in range(2)])
    assert (r < -0.5).all()
    np.testing.assert_allclose(agent.correlations([0])[0], r, atol=1e-12)
    d_b = abs(r[1]) * 0.25 * 1.0
    for pred in predictions(agent):
        assert plans(pred) == pytest.approx({(0, -1): -0.1, (1, -1): -0.3})
        assert pred.max_distance == pytest.approx(d_b, rel=1e-6)


@pytest.mark.parametrize("metric", ["correlation", "euclidean", "exact"])
def test_ties_go_to_the_most_recent(metric):
    """Two stored eSMCs identical to the query (d = 0): the earlier predicts m1 = 1, the later m1 = 0;
    k = 1 takes the later, plan (0,) worth u1 = -0.4 (the earlier's would be (1,) worth -0.2)."""
    agent = ESMCAgent(BoxEnv([0], [1]), metric=metric, history=0, k=1, horizon=1, seed=0)
    remember(agent, [[(0, (0.5,), -0.1), (1, (0.1,), -0.2), (0, (0.5,), -0.3), (0, (0.9,), -0.4),
                      (0, (0.5,), -0.5)]])
    for pred in predictions(agent):
        assert plans(pred) == pytest.approx({(0, -1): -0.4})
        assert pred.max_distance == 0.0


# Three episodes (exact matching, one channel on [0, 1]); the last is the current context
# [m(t) = 0 o = 0.5, m(t-1) = 0 o = 0.5]. Stored records of (0,) with o = 0.5: s1 (m1 = 0, u1 = -0.2),
# s2 (m1 = 1, u1 = -0.9), s5 (m1 = 1, u1 = -0.5), s7 (m1 = 0, u1 = -0.1); of (0, 0) with (0.5, 0.5): s2 only.
BACK_OFF = [[(0, (0.5,), -0.1), (0, (0.5,), -0.2), (1, (0.3,), -0.9)],
            [(1, (0.3,), -0.1), (0, (0.5,), -0.3), (1, (0.7,), -0.5)],
            [(0, (0.5,), -0.1), (0, (0.5,), -0.1)]]


def test_longest_context_wins_and_backs_off_per_first_movement():
    """T = 1. First movement 1 is predicted by h = 1 (s2): its branches are s2's alone, (1,) = -0.9
    (mixing in h = 0's s2 and s5 would give -0.77, the shortest context -0.7). First movement 0 has no
    h = 1 prediction, so h = 0 backs off for it: s1 and s7, (0,) = mean(-0.2, -0.1) = -0.15 (without
    back-off there would be no plan (0,))."""
    agent = ESMCAgent(BoxEnv([0], [1]), metric="exact", history=1, k=10, horizon=1, seed=0)
    remember(agent, BACK_OFF)
    for pred in predictions(agent):
        assert plans(pred) == pytest.approx({(0, -1): -0.15, (1, -1): -0.9})
        assert pred.level == {0: 0, 1: 1}
        assert pred.n_similar == 5  # 4 of h = 0, 1 of h = 1
        assert pred.u_estimate == pytest.approx(-0.2)  # u(t) of the h = 1 match, s2


def test_chaining_and_plans_of_length_one():
    """T = 2 on the same memory. Branch s2 (m1 = 1, o1 = 0.3, h = 1) chains [1 0.3, 0 0.5]: the only
    stored eSMC of (1, 0) with that context is s3, never completed, so s2 is a plan of length 1 worth
    u1 * T = -1.8 (not u1 = -0.9). Branches s1 and s7 (m1 = 0, o1 = 0.5, h = 0) chain [0 0.5], matched by
    s1, s2, s5, s7: (0, 0) = mean(-0.2 - 0.2, -0.2 - 0.1, -0.1 - 0.2, -0.1 - 0.1) = -0.3 and
    (0, 1) = mean(-0.2 - 0.9, -0.2 - 0.5, -0.1 - 0.9, -0.1 - 0.5) = -0.85."""
    agent = ESMCAgent(BoxEnv([0], [1]), metric="exact", history=1, k=10, horizon=2, seed=0)
    remember(agent, BACK_OFF)
    for pred in predictions(agent):
        assert plans(pred) == pytest.approx({(0, 0): -0.3, (0, 1): -0.85, (1, -1): -1.8})


def test_the_map_at_the_top_names_what_runs():
    """Every target in the "here" column of the module's map exists, and the utility row points to the one
    contract the agent calls (:mod:`esmc_agent.utility`), not to a second copy in the reference."""
    import importlib
    import re

    from esmc_agent import agent as agent_module

    doc = reference.__doc__
    table = doc[doc.index("part    ") : doc.index("The memory these functions read")]
    targets = re.findall(r":(?:func|class):`([\w.]+)`", table)
    assert len(targets) == 10
    for target in targets:
        if "." in target:
            module, _, name = target.rpartition(".")
            obj = getattr(importlib.import_module(module), name)
        else:
            obj = getattr(reference, target)
        assert callable(obj), target
    utility_row = next(line for line in table.splitlines() if line.startswith("utility "))
    assert ":class:`esmc_agent.utility.Utility`" in utility_row
    assert agent_module.Utility is importlib.import_module("esmc_agent.utility").Utility
    assert not hasattr(reference, "utility")  # one place for the utility
