"""The recipes of esmc_agent.recipes: their utilities worked by hand, the energies checked against the envs'
own dynamics, the named-utility contract (saved by name, loaded without passing it again)."""

from __future__ import annotations

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest

from esmc_agent import ESMCAgent
from esmc_agent.recipes import (RECIPES, AcrobotEnergy, CartPoleUtility, MountainCarEnergy, acrobot_energy,
                                cartpole_env, mountaincar_energy)
from esmc_agent.utility import NAMED, NamedUtility, Utility


def test_cartpole_utility_by_hand():
    """angle 0.1, angular velocity -1: -(0.5 * 0.1 / 0.2095 + 0.5 * 1 / 2) = -0.488663...; the angular
    velocity saturates at 2 rad/s, the angle at 0.2095; a fall is -1 whatever the state."""
    u = CartPoleUtility()
    assert u(1.0, False, False, {}, np.array([0.3, 0.2, 0.1, -1.0], np.float32)) == pytest.approx(
        -(0.05 / 0.2095 + 0.25), rel=1e-6)
    assert u(1.0, False, False, {}, np.array([0.0, 0.0, 0.0, 3.0])) == -0.5
    assert u(1.0, False, False, {}, np.array([0.0, 0.0, -0.3, -2.5])) == -1.0
    assert u(1.0, True, False, {}, np.zeros(4)) == -1.0
    assert u(1.0, False, True, {}, np.zeros(4)) == 0.0  # truncation is no fall


def test_acrobot_energy_by_hand_and_conserved_by_the_env():
    """Hanging at rest: V = -9.8 (1.5 + 0.5) = -19.6, u = (-19.6 - 4.9) / 24.5 = -1; the least goal state
    (first link horizontal, second up) at rest: V = 4.9, u = 0; w1 = w2 = 1 straight down: kinetic
    0.5 (4.5 + 2 * 1.75 + 1.25) = 4.625. Without torque (action 1) the env conserves the energy (to the
    accuracy of its RK4 step), which a wrong mass matrix or potential does not."""
    assert acrobot_energy([1, 0, 1, 0, 0, 0]) == pytest.approx(-19.6)
    assert acrobot_energy([0, 1, 0, 1, 0, 0]) == pytest.approx(4.9)
    assert acrobot_energy([1, 0, 1, 0, 1, 1]) == pytest.approx(-19.6 + 4.625)
    assert acrobot_energy([1, 0, 1, 0, 0, 2]) == pytest.approx(-19.6 + 2.5)
    u = AcrobotEnergy()
    assert u(-1.0, False, False, {}, [1, 0, 1, 0, 0, 0]) == pytest.approx(-1.0)
    assert u(-1.0, False, False, {}, [0, 1, 0, 1, 0, 0]) == pytest.approx(0.0, abs=1e-12)
    assert u(-1.0, False, False, {}, [0, 1, 0, 1, 3, 0]) == 0.0  # more than the goal needs: 0, never above
    assert u(0.0, True, False, {}, [1, 0, 1, 0, 0, 0]) == 0.0  # the goal reached is the best
    env = gym.make("Acrobot-v1")
    env.reset(seed=0)
    env.unwrapped.state = np.array([1.0, 0.5, 0.0, 0.0])  # released from 57 degrees, below the velocity limits
    energies = [acrobot_energy(env.unwrapped._get_ob())]
    for _ in range(40):
        energies.append(acrobot_energy(env.step(1)[0]))
    assert abs(energies[0] - (-9.8 * (1.5 * math.cos(1.0) + 0.5 * math.cos(1.5)))) < 1e-5  # float32 observations
    assert np.ptp(energies) < 0.1  # 0.069 (RK4 at dt = 0.2); swings of 11 J of potential


def test_mountaincar_energy_by_hand_and_conserved_by_the_env():
    """At rest in the valley (x = -pi / 6): 0.0025 sin(-pi / 2) / 3 = -0.000833, u = -1; at rest at the flag
    (x = 0.5): u = 0; x = 0, v = 0.02: E = 0.0002, u = (0.0002 - 0.0008312) / 0.0016645 = -0.3792. Coasting
    (action 1) the env keeps the energy to within 1e-6 (its Euler step), which a wrong sign does not."""
    assert mountaincar_energy([-math.pi / 6, 0.0]) == pytest.approx(-0.0025 / 3)
    u = MountainCarEnergy()
    assert u(-1.0, False, False, {}, [-math.pi / 6, 0.0]) == pytest.approx(-1.0)
    assert u(-1.0, False, False, {}, [0.5, 0.0]) == pytest.approx(0.0, abs=1e-12)
    goal = 0.0025 * math.sin(1.5) / 3
    assert u(-1.0, False, False, {}, [0.0, 0.02]) == pytest.approx((0.0002 - goal) / (goal + 0.0025 / 3))
    assert u(-1.0, False, False, {}, [0.0, 0.02]) == pytest.approx(-0.3792, abs=1e-4)
    assert u(0.0, True, False, {}, [0.5, 0.0]) == 0.0
    env = gym.make("MountainCar-v0")
    obs, _ = env.reset(seed=0)
    energies = [mountaincar_energy(obs)]
    for _ in range(60):
        energies.append(mountaincar_energy(env.step(1)[0]))
    assert np.ptp(energies) < 1e-6  # 8.4e-7 over a swing of about 0.0002 of potential


def test_cartpole_env_gives_the_utility_as_reward():
    env = cartpole_env()
    obs, _ = env.reset(seed=0)
    plain = gym.make("CartPole-v1")
    plain.reset(seed=0)
    for a in [0, 1, 1, 0, 1]:
        obs, r, term, trunc, info = env.step(a)
        o2, _, term2, _, _ = plain.step(a)
        assert r == CartPoleUtility()(1.0, term2, False, {}, o2) and np.array_equal(obs, o2)


def test_a_named_utility_gets_the_observation_and_is_saved_by_name(tmp_path):
    """An agent with a recipe's utility, saved mid-run, loads without being passed the utility and goes
    on exactly as the saved one (no warning about code not saved); the log's utility is the recipe's
    utility of each step's observation."""
    recipe = RECIPES["CartPole-v1"]
    agent = recipe.agent(seed=3)
    assert agent.utility.name == "cartpole" and agent.config.exploration == "random"
    agent.learn(300)
    log = agent.log.as_arrays()
    f = CartPoleUtility()
    want = [f(1.0, bool(t), False, {}, o) for t, o in zip(log["terminated"], log["obs"])]
    np.testing.assert_array_equal(log["utility"], want)
    path = tmp_path / "cartpole.zip"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        agent.save(str(path))
    loaded = ESMCAgent.load(str(path), env=gym.make("CartPole-v1"))
    assert isinstance(loaded.utility, CartPoleUtility) and loaded.config.exploration == "random"
    # the same continuation: both agents on the same env state
    twin = ESMCAgent.from_state(agent.state(), env=gym.make("CartPole-v1"))
    for a in (agent, twin, loaded):
        a.env.reset(seed=11)
        a._learn_obs = a.env.reset(seed=11)[0]
        a.reset_context()
        a.learn(200)
    np.testing.assert_array_equal(loaded.log.as_arrays()["action"], twin.log.as_arrays()["action"])
    np.testing.assert_array_equal(loaded.log.as_arrays()["utility"], agent.log.as_arrays()["utility"])
    assert ESMCAgent(gym.make("CartPole-v1"), utility="cartpole").utility.name == "cartpole"


def test_named_utilities_validated():
    class Unregistered(NamedUtility):
        name = "unregistered"

        def __call__(self, reward, terminated, truncated, info, obs):
            return 0.0

    with pytest.raises(ValueError, match="not registered"):
        Utility(Unregistered())
    with pytest.raises(ValueError, match="'cartpole', 'acrobot_energy', 'mountaincar_energy'"):
        Utility("cart_pole")
    assert {"cartpole", "acrobot_energy", "mountaincar_energy"} <= set(NAMED)
    state = ESMCAgent(gym.make("CartPole-v1"), utility="cartpole").state()
    state["utility"]["name"] = "gone"
    with pytest.raises(ValueError, match="named utility 'gone', which is not registered"):
        ESMCAgent.from_state(state)
