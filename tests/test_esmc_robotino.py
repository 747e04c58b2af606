"""The correlation controller in RobotinoBox-v0: fixed-seed runs of 3,600 epochs (30 simulated minutes)
for seeds 0, 1, 2, and a uniformly random policy on the same env seeds. About 45 s on one core.

Figures measured (collision rate = share of epochs with bumper = 1, obs channel 0; late = epochs
2,400-3,600; motor current = M1 + M2 + M3 in A, mean per epoch; utility = mean per epoch):
    correlation controller, seeds 0 / 1 / 2: collisions first 600 0.085 / 0.162 / 0.218 (mean 0.155),
        late 0.103 / 0.110 / 0.100 (mean 0.104); motor late 1.06 / 1.08 / 1.06 A; utility late about -0.42
    random policy, seeds 0 / 1 / 2: collisions 0.148 / 0.135 / 0.154 (mean 0.146); motor about 1.5 A;
        utility about -0.76
One seed alone is not a claim: seed 0 starts low by chance (0.085) and is then near its start. Over
80 minutes the same two seeds reach 0.075 and 0.066 in the last 20 minutes (random: 0.160, 0.149).
With the utility's acceleration term in m/s^2 (``utility_accel_unit="m/s^2"``, the spec's unit) the
controller did not beat random at all (seeds 0 / 1 late 0.136 / 0.146; see the env docstring).
Its correlations differentiate the channels as in the paper's Fig. 5 (front IR for forward, rear IR and
a reversed accel_x for backward).
"""

import gymnasium as gym
import numpy as np
import pytest

from esmc_agent import ESMCAgent

robotino_env = pytest.importorskip("robotino_env")

EPOCHS, SEEDS = 3600, (0, 1, 2)


def _learn(seed):
    env = gym.make("RobotinoBox-v0")
    agent = ESMCAgent(env, metric="correlation", seed=seed).learn(EPOCHS)
    log = agent.log.as_arrays()
    return agent, {"bumper": log["obs"][:, 0], "motor": log["obs"][:, 1:4].sum(1), "utility": log["utility"]}


def _random(seed):
    env = gym.make("RobotinoBox-v0")
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    rows = []
    for _ in range(EPOCHS):
        obs, reward, terminated, truncated, _ = env.step(int(rng.integers(4)))
        rows.append((obs[0], obs[1:4].sum(), reward))
        if terminated or truncated:
            env.reset()
    bumper, motor, utility = map(np.array, zip(*rows))
    return {"bumper": bumper, "motor": motor, "utility": utility}


@pytest.fixture(scope="module")
def runs():
    learned = [_learn(s) for s in SEEDS]
    agent = learned[0][0]
    stack = {key: np.stack([r[key] for _, r in learned]) for key in ("bumper", "motor", "utility")}
    randoms = [_random(s) for s in SEEDS]
    random = {key: np.stack([r[key] for r in randoms]) for key in ("bumper", "motor", "utility")}
    return agent, stack, random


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
    late = np.s_[:, 2400:EPOCHS]
    assert learner["motor"][late].mean() < 0.85 * random["motor"].mean()
    assert learner["utility"][late].mean() > 0.75 * random["utility"].mean()  # utilities are <= 0


def test_collision_rate_falls_below_its_start_and_a_random_policy(runs):
    _, learner, random = runs
    late = learner["bumper"][:, 2400:EPOCHS].mean()  # measured 0.104 (mean over seeds 0, 1, 2)
    assert late < 0.8 * learner["bumper"][:, :600].mean()  # measured 0.155
    assert late < 0.8 * random["bumper"].mean()  # measured 0.146
