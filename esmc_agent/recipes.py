"""Recipes: the eSMC agent on standard Gymnasium envs, each a named utility plus the agent settings.

The rule behind them: the agent plans T = 2 steps ahead, from the utilities its stored eSMCs met, so
the utility must change within 2 steps of the action that causes it. A reward that says only "still
alive" (CartPole's +1 every step) or only "not there yet" (Acrobot's and MountainCar's -1 every step)
does not: under ``utility="scaled"`` every step looks the same until the end, which is either too late
to avoid (the pole past saving) or hundreds of steps away (the goal). A graded utility of a quantity
that the action changes at once (an angular velocity, a mechanical energy) does. Where the utility
stays near 0, the momentum heuristic (continue with p = 1 + u) keeps pushing one way, and near -1 it
never continues; ``exploration="random"`` may then explore better. CartPole's recipe uses it
(seeds 0-4, 5,000 steps: late episodes of 144.1 steps against 120.9 with the momentum default;
paired, +23.1 with a 95 % interval of -0.4 to +44.5); Acrobot's
keeps the momentum default, which keeps a torque and so pumps energy (seed 0: 367 against 500 with
random exploration, shorter is better); on MountainCar both stay at the 200-step limit.

Each utility here is a :class:`~esmc_agent.utility.NamedUtility`: it reads the step's observation,
gives u <= 0 (0 best), and is saved with the agent by its name, so ``ESMCAgent.load`` makes it again
without being passed it::

    from esmc_agent.recipes import RECIPES
    agent = RECIPES["CartPole-v1"].agent(seed=0).learn(5000)    # gym.make("CartPole-v1"), recipe settings
    agent = ESMCAgent(env, utility="cartpole", exploration="random")  # the same by hand

Measured in ``python -m benchmarks.gym_recipes`` (the README's table, "Using the eSMC on your own env").
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym

from .utility import NamedUtility, register


@register
class CartPoleUtility(NamedUtility):
    """CartPole-v1 in the eSMC convention (u <= 0, 0 best): -1 when the pole falls, else
    -(0.5 min(1, |angle| / 0.2095) + 0.5 min(1, |angular velocity| / 2)).

    0.2095 rad (12 degrees) is where the episode terminates; 2 rad/s bounds the angular velocity of
    nearly all upright states. The angular velocity is what makes it learnable: a push changes it within
    the step, so 2 steps of plan see the difference, while the angle alone moves too little in 2 steps.
    (With -1 at the fall and the same utility otherwise, the 2-step horizon sees a fall too late.)
    """

    name = "cartpole"

    def __call__(self, reward: float, terminated: bool, truncated: bool, info: dict, obs: Any) -> float:
        if terminated:
            return -1.0
        return float(-(0.5 * min(1.0, abs(obs[2]) / 0.2095) + 0.5 * min(1.0, abs(obs[3]) / 2.0)))


#: Acrobot-v1's constants (gymnasium's AcrobotEnv): link masses 1, lengths 1, centres of mass 0.5,
#: moments of inertia 1, g = 9.8
_G = 9.8
#: the least energy of a state at the goal (tip 1 above the pivot, at rest): the first link horizontal,
#: the second straight up: V = -g (1.5 cos(theta1) + 0.5 cos(theta1 + theta2)) = g / 2
ACROBOT_GOAL_ENERGY = 0.5 * _G
#: the energy hanging at rest, the least there is
ACROBOT_REST_ENERGY = -2.0 * _G


def acrobot_energy(obs: Any) -> float:
    """The mechanical energy of an Acrobot-v1 state (cos t1, sin t1, cos t2, sin t2, w1, w2), theta 0
    hanging down: kinetic 0.5 w^T M w with M11 = 3.5 + cos t2, M12 = 1.25 + 0.5 cos t2, M22 = 1.25
    (the mass matrix of gymnasium's equations), plus V = -g (1.5 cos t1 + 0.5 cos(t1 + t2))."""
    c1, s1, c2, s2, w1, w2 = (float(v) for v in obs[:6])
    c12 = c1 * c2 - s1 * s2
    kinetic = 0.5 * ((3.5 + c2) * w1 * w1 + 2.0 * (1.25 + 0.5 * c2) * w1 * w2 + 1.25 * w2 * w2)
    return kinetic - _G * (1.5 * c1 + 0.5 * c12)


@register
class AcrobotEnergy(NamedUtility):
    """Acrobot-v1: u = min(0, (E - E_goal) / (E_goal - E_rest)), E the mechanical energy
    (:func:`acrobot_energy`), E_goal the least energy of a goal state (g / 2), E_rest that of hanging at
    rest (-2 g): -1 at rest, 0 from the energy the goal needs; 0 at the goal (``terminated`` is success).
    The torque changes the energy within the step, so 2 steps of plan see which way pumps."""

    name = "acrobot_energy"

    def __call__(self, reward: float, terminated: bool, truncated: bool, info: dict, obs: Any) -> float:
        if terminated:
            return 0.0
        e = acrobot_energy(obs)
        return min(0.0, (e - ACROBOT_GOAL_ENERGY) / (ACROBOT_GOAL_ENERGY - ACROBOT_REST_ENERGY))


#: MountainCar-v0's constants: gravity 0.0025, the flag at x = 0.5; height h(x) = sin(3x) / 3 per unit
#: gravity, so that the env's -gravity cos(3x) is the force of the potential gravity h(x)
_MC_GRAVITY, _MC_GOAL = 0.0025, 0.5
MOUNTAINCAR_GOAL_ENERGY = _MC_GRAVITY * math.sin(3 * _MC_GOAL) / 3.0
MOUNTAINCAR_REST_ENERGY = -_MC_GRAVITY / 3.0  # at rest in the valley, x = -pi / 6


def mountaincar_energy(obs: Any) -> float:
    """The energy of a MountainCar-v0 state (x, v) per unit mass: 0.5 v^2 + gravity sin(3x) / 3."""
    x, v = float(obs[0]), float(obs[1])
    return 0.5 * v * v + _MC_GRAVITY * math.sin(3.0 * x) / 3.0


@register
class MountainCarEnergy(NamedUtility):
    """MountainCar-v0: u = min(0, (E - E_goal) / (E_goal - E_rest)), E = 0.5 v^2 + gravity sin(3x) / 3
    (:func:`mountaincar_energy`), E_goal that of standing at the flag, E_rest that of resting in the
    valley: -1 at rest in the valley, 0 with the energy to reach the flag; 0 at the flag (``terminated``
    is success). A push changes v, and so E, within the step."""

    name = "mountaincar_energy"

    def __call__(self, reward: float, terminated: bool, truncated: bool, info: dict, obs: Any) -> float:
        if terminated:
            return 0.0
        e = mountaincar_energy(obs)
        return min(0.0, (e - MOUNTAINCAR_GOAL_ENERGY) / (MOUNTAINCAR_GOAL_ENERGY - MOUNTAINCAR_REST_ENERGY))


@dataclass(frozen=True)
class Recipe:
    """A named utility and the agent settings for one env.

    :param env_id: the Gymnasium id. :param utility: the registered name of its utility.
    :param settings: further :class:`~esmc_agent.ESMCAgent` keywords (the recipe's exploration).
    :param better: ``"longer"`` or ``"shorter"``: which episode length is better.
    """

    env_id: str
    utility: str
    settings: dict = field(default_factory=dict)
    better: str = "longer"

    def agent(self, env: gym.Env | None = None, seed: int | None = None, **overrides: Any):
        """:return: an :class:`~esmc_agent.ESMCAgent` on ``env`` (default ``gym.make(env_id)``) with this
        recipe's utility and settings; ``overrides`` replace settings."""
        from .agent import ESMCAgent

        return ESMCAgent(gym.make(self.env_id) if env is None else env, utility=self.utility, seed=seed,
                         **{**self.settings, **overrides})


#: the recipes by env id
RECIPES = {
    "CartPole-v1": Recipe("CartPole-v1", "cartpole", {"exploration": "random"}, "longer"),
    "Acrobot-v1": Recipe("Acrobot-v1", "acrobot_energy", {}, "shorter"),
    "MountainCar-v0": Recipe("MountainCar-v0", "mountaincar_energy", {}, "shorter"),
}


class AsReward(gym.Wrapper):
    """An env whose reward is a named utility of its steps (for ``utility="reward"`` agents, or to give
    another learner the same utility): reward = utility(reward, terminated, truncated, info, obs).

    :param env: the env. :param utility: a :class:`~esmc_agent.utility.NamedUtility`.
    """

    def __init__(self, env: gym.Env, utility: NamedUtility) -> None:
        super().__init__(env)
        self.utility = utility

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        return obs, self.utility(reward, terminated, truncated, info, obs), terminated, truncated, info


def cartpole_env() -> gym.Env:
    """CartPole-v1 with :class:`CartPoleUtility` as its reward (the tests' env)."""
    return AsReward(gym.make("CartPole-v1"), CartPoleUtility())


__all__ = ["RECIPES", "AcrobotEnergy", "AsReward", "CartPoleUtility", "MountainCarEnergy", "Recipe",
           "acrobot_energy", "cartpole_env", "mountaincar_energy"]
