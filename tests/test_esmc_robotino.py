"""The correlation controller in RobotinoBox-v0: one fixed-seed run of 3,600 epochs (30 simulated minutes)
and a uniformly random policy on the same env seed. About 15 s on one core.

Figures measured with seed 0 (collision rate = share of epochs with bumper = 1, obs channel 0; late =
epochs 2,400-3,600; motor current = M1 + M2 + M3 in A, mean per epoch; utility = mean per epoch):
    correlation controller: collisions first 600 0.170, late 0.068; motor late 1.00 A; utility late -0.353
    random policy:          collisions 0.148 (late 0.170);          motor 1.51 A;      utility -0.767
    (seed 1: correlation collisions 0.147 -> 0.072, random 0.135.)
With the utility's acceleration term in m/s^2 (``utility_accel_unit="m/s^2"``, the spec's unit) the
same run gave 0.135 -> 0.136 against random 0.148: no learning to avoid the walls (see the env docstring).
Its correlations differentiate the channels as in the paper's Fig. 5 (front IR for forward, rear IR and
a reversed accel_x for backward).
"""

import gymnasium as gym
import numpy as np
import pytest

from esmc_agent import ESMCAgent

robotino_env = pytest.importorskip("robotino_env")

EPOCHS, SEED = 3600, 0


@pytest.fixture(scope="module")
def runs():
    env = gym.make("RobotinoBox-v0")
    agent = ESMCAgent(env, metric="correlation", seed=SEED).learn(EPOCHS)
    log = agent.log.as_arrays()
    learner = {"bumper": log["obs"][:, 0], "motor": log["obs"][:, 1:4].sum(1), "utility": log["utility"]}
    env.reset(seed=SEED)
    rng = np.random.default_rng(SEED)
    rows = []
    for _ in range(EPOCHS):
        obs, reward, terminated, truncated, _ = env.step(int(rng.integers(4)))
        rows.append((obs[0], obs[1:4].sum(), reward))
        if terminated or truncated:
            env.reset()
    bumper, motor, utility = map(np.array, zip(*rows))
    return agent, learner, {"bumper": bumper, "motor": motor, "utility": utility}


def test_correlations_differentiate_the_channels_by_context(runs):
    agent, _, _ = runs
    ch = {name: i for i, name in enumerate(agent.channel_names)}
    fwd = agent.correlations(("forward",) * 3)  # r[tau, s]
    back = agent.correlations(("backward",) * 3)
    for tau in range(3):  # the distance ahead matters: front IR going forward, rear IR going backward
        assert fwd[tau, ch["IR1"]] < -0.5 and abs(fwd[tau, ch["IR5"]]) < 0.4
        assert back[tau, ch["IR5"]] < -0.5 and abs(back[tau, ch["IR1"]]) < 0.5
    assert fwd[0, ch["bumper"]] < -0.9 and back[0, ch["bumper"]] < -0.9
    assert fwd[0, ch["accel_x"]] > 0.5 and back[0, ch["accel_x"]] < -0.5  # accel_x reversed


def test_correlation_controller_moves_more_efficiently_than_random(runs):
    _, learner, random = runs
    late = slice(2400, EPOCHS)
    assert learner["motor"][late].mean() < 0.85 * random["motor"].mean()
    assert learner["utility"][late].mean() > 0.75 * random["utility"].mean()  # utilities are <= 0


def test_collision_rate_falls_below_its_start_and_a_random_policy(runs):
    _, learner, random = runs
    late = learner["bumper"][2400:EPOCHS].mean()  # measured 0.068
    assert late < 0.6 * learner["bumper"][:600].mean()  # measured 0.170
    assert late < 0.6 * random["bumper"].mean()  # measured 0.148
