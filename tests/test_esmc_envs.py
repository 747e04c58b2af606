"""Small Gymnasium envs for the eSMC agent's tests (and a check that they are valid envs)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.utils.env_checker import check_env

#: utilities of the corridor's movements
U_LEFT, U_RIGHT = -0.2, -1.0


class CorridorEnv(gym.Env):
    """A corridor with a wall on the right: "right" always collides (bumper 1, u = -1.0), "left" is free
    (bumper 0, u = -0.2, the cost of driving). The corridor is long enough never to end on the left."""

    metadata = {"render_modes": []}
    channel_names = ("bumper",)
    action_names = ("left", "right")

    def __init__(self) -> None:
        self.observation_space = spaces.Box(0.0, 1.0, (1,), np.float32)
        self.action_space = spaces.Discrete(2)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return np.zeros(1, np.float32), {}

    def step(self, action):
        bump = int(action) == 1
        obs = np.array([1.0 if bump else 0.0], np.float32)
        return obs, U_RIGHT if bump else U_LEFT, False, False, {"utility_terms": {"bumper": float(bump)}}


class RandomEnv(gym.Env):
    """Observations and utilities drawn at random, episodes ending at random: any movement history.

    :param n_obs: channels. :param n_moves: actions. :param levels: quantize observations to this many
        levels in [0, 1] (0: continuous). :param p_end: probability that a step ends the episode.
    """

    metadata = {"render_modes": []}

    def __init__(self, n_obs: int = 3, n_moves: int = 3, levels: int = 0, p_end: float = 0.05) -> None:
        self.observation_space = spaces.Box(0.0, 1.0, (n_obs,), np.float32)
        self.action_space = spaces.Discrete(n_moves)
        self.levels, self.p_end = levels, p_end

    def _obs(self):
        x = self.np_random.random(self.observation_space.shape[0])
        if self.levels:
            x = np.round(x * (self.levels - 1)) / (self.levels - 1)
        return x.astype(np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return self._obs(), {}

    def step(self, action):
        u = -float(self.np_random.random())
        return self._obs(), u, bool(self.np_random.random() < self.p_end), False, {"x_position": u}


class CartPoleUtility(gym.Wrapper):
    """CartPole-v1 with a utility in the eSMC convention (u <= 0, 0 best): -1 when the pole falls, else
    -(0.5 |angle| / 0.2095 + 0.5 min(1, |angular velocity| / 2)). (With -1 at the fall and 0 otherwise the
    2-step horizon sees a fall too late, and the momentum heuristic never turns: episodes stay ~9 steps.)"""

    def __init__(self) -> None:
        super().__init__(gym.make("CartPole-v1"))

    def step(self, action):
        obs, _, terminated, truncated, info = self.env.step(action)
        u = -1.0 if terminated else -(0.5 * min(1.0, abs(obs[2]) / 0.2095) + 0.5 * min(1.0, abs(obs[3]) / 2.0))
        return obs, float(u), terminated, truncated, info


def test_envs_pass_the_gymnasium_checker():
    for env in (CorridorEnv(), RandomEnv(), RandomEnv(levels=3)):
        check_env(env, skip_render_check=True)
