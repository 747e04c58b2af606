"""Sensor-utility correlations r_pi(s, tau) against numpy.corrcoef on the same sliding window."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces
from test_esmc_envs import CorridorEnv

from esmc_agent import ESMCAgent


class OneMoveEnv(gym.Env):
    """One movement only, so every step repeats the sequences (0,), (0, 0), ...; channel 0 drives the
    utility, channel 1 is noise, channel 2 is constant (zero variance)."""

    def __init__(self, constant_utility: bool = False) -> None:
        self.observation_space = spaces.Box(0.0, 1.0, (3,), np.float32)
        self.action_space = spaces.Discrete(1)
        self.constant_utility = constant_utility

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return np.zeros(3, np.float32), {}

    def step(self, action):
        o = np.array([self.np_random.random(), self.np_random.random(), 0.5], np.float32)
        u = -0.5 if self.constant_utility else float(-o[0] + 0.3 * self.np_random.random())
        return o, u, False, False, {}


def expected_r(obs, u, tau, start):
    """corrcoef over the steps ``start ..`` of (o(t - tau), u(t)); zero variance -> 0; < 3 samples -> 1."""
    t = np.arange(start, len(u))
    if t.size < 3:
        return np.ones(obs.shape[1])
    r = np.zeros(obs.shape[1])
    for s in range(obs.shape[1]):
        x = obs[t - tau, s]
        if x.std() > 0 and u[t].std() > 0:
            r[s] = np.corrcoef(x, u[t])[0, 1]
    return r


def learned(n, **env_kw):
    env = OneMoveEnv(**env_kw)
    agent = ESMCAgent(env, seed=0, window=100).learn(n)
    log = agent.log.as_arrays()
    obs = np.array(agent_obs(agent, n))
    return agent, obs, log["utility"]


def agent_obs(agent, n):
    """The observations o(1..n) as the agent stored them (column t holds o(t) at tau = 0)."""
    b = agent.memory.blocks[0]
    S = agent.memory.S
    return [b.X[S : 2 * S, t].astype(np.float64) for t in range(n)]


@pytest.mark.parametrize("n", [2, 3, 50, 100, 101, 102, 250, 1000])
def test_correlations_match_corrcoef_over_the_sliding_window(n):
    agent, obs, u = learned(n)
    # pi = (0,): the last 100 steps; pi = (0, 0): the last 100 steps with a previous one (t >= 1)
    r0 = agent.correlations([0])
    assert r0.shape == (1, 3)
    np.testing.assert_allclose(r0[0], expected_r(obs, u, 0, max(0, n - 100)), atol=1e-9)
    r1 = agent.correlations([0, 0])
    assert r1.shape == (2, 3)
    for tau in (0, 1):
        np.testing.assert_allclose(r1[tau], expected_r(obs, u, tau, max(1, n - 100)), atol=1e-9)
    if n >= 3:
        assert r0[0, 2] == 0.0  # the constant channel
    if n >= 50:
        assert r0[0, 0] < -0.5  # channel 0 drives the utility


def test_the_101st_repetition_drops_the_first():
    agent, obs, u = learned(101)
    r = agent.correlations([0])[0]
    np.testing.assert_allclose(r, expected_r(obs, u, 0, 1), atol=1e-9)
    assert not np.allclose(r[:2], expected_r(obs[:100], u[:100], 0, 0)[:2], atol=1e-6)


def test_new_sequences_have_r_one_and_constant_utility_r_zero():
    agent, _, _ = learned(2)
    assert (agent.correlations([0]) == 1).all()  # 2 samples
    assert (agent.correlations([0, 0, 0]) == 1).all()  # never seen (0 samples)
    agent, _, _ = learned(20, constant_utility=True)
    assert (agent.correlations([0]) == 0).all()  # zero variance of u


def test_sequences_by_name_most_recent_first():
    env = CorridorEnv()
    agent = ESMCAgent(env, seed=0).learn(400)
    assert agent.channel_names == ("bumper",) and agent.action_names == ("left", "right")
    r = agent.correlations(("right", "left"))  # m(t) = right after m(t-1) = left
    assert r.shape == (2, 1)
    np.testing.assert_array_equal(r, agent.correlations([1, 0]))
    with pytest.raises(ValueError, match="unknown movement 'up'"):
        agent.correlations(["up"])
    with pytest.raises(ValueError, match="1 to 4 movements"):
        agent.correlations([0] * 5)
