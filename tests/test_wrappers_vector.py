"""The wrappers on the vector env: robot i of the wrapped RobotinoBoxVectorEnv is env i of a
SyncVectorEnv of wrapped single envs, bit for bit, through the single wrappers' own code.

A 9-epoch time limit makes the comparison cross autoresets (the clock of ``per_episode=True``
restarts there). Planted and caught (each once, then reverted): the failure clock not restarted at
an autoreset, robot i's generator seeded with s instead of s + i, the distractors of the robots not
in a reset_mask drawn anew; PerRobot: the chain's step() called for a robot the vector env reset
(its autoreset step), every chain reset with robot 0's seed.
"""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import SyncVectorEnv

import robotino_env  # noqa: F401
from robotino_env.vector import RobotinoBoxVectorEnv
from robotino_env.wrappers import (
    DistractorChannels,
    PerRobot,
    QuantizeObservation,
    SensorFailure,
    VectorDistractorChannels,
    VectorQuantizeObservation,
    VectorSensorFailure,
)
from helpers import assert_same

pytestmark = pytest.mark.usefixtures("quiet")


STACKS = {  # (single wrappers, vector wrappers), applied innermost first
    "quantize3": ([lambda e: QuantizeObservation(e, 3)], [lambda v: VectorQuantizeObservation(v, 3)]),
    "all3+distractors": (
        [lambda e: QuantizeObservation(e, 3, channels=range(16)), lambda e: DistractorChannels(e, 4, "normal")],
        [lambda v: VectorQuantizeObservation(v, 3, channels=range(16)), lambda v: VectorDistractorChannels(v, 4, "normal")],
    ),
    "failure-random-per-episode": ([lambda e: SensorFailure(e, "IR1", 1.0, 3.0, per_episode=True)],
                                   [lambda v: VectorSensorFailure(v, "IR1", 1.0, 3.0, per_episode=True)]),
    "failure-stuck+distractors": (
        [lambda e: SensorFailure(e, "IR3", 2.0, 9.0, mode="stuck"), lambda e: DistractorChannels(e, 2)],
        [lambda v: VectorSensorFailure(v, "IR3", 2.0, 9.0, mode="stuck"), lambda v: VectorDistractorChannels(v, 2)],
    ),
}


def _pair(stack, n=3, limit=9):
    singles, vectors = STACKS[stack]

    def make():
        env = gym.make("RobotinoBox-v4", max_episode_steps=limit)  # the vector env's default drive
        for w in singles:
            env = w(env)
        return env

    vec = RobotinoBoxVectorEnv(n, nthread=2, max_episode_steps=limit)
    for w in vectors:
        vec = w(vec)
    return vec, SyncVectorEnv([make] * n)


@pytest.mark.parametrize("stack", sorted(STACKS))
def test_wrapped_vector_env_equals_sync_vector_env_of_wrapped_envs(stack):
    vec, sync = _pair(stack)
    assert vec.single_observation_space == sync.single_observation_space
    assert_same(vec.reset(seed=21), sync.reset(seed=21), "reset")
    failed = 0
    for t, a in enumerate(np.random.default_rng(2).choice(4, (25, 3))):
        out_v, out_s = vec.step(a), sync.step(a)
        assert_same(out_v, out_s, f"step {t}")
        failed += int(np.sum(out_v[4].get("sensor_failure", 0)))
    if "failure" in stack:
        assert failed > 0  # the window was crossed
    mask = np.array([False, True, True])
    assert_same(vec.reset(seed=[1, 2, 3], options={"reset_mask": mask}),
                sync.reset(seed=[1, 2, 3], options={"reset_mask": mask.copy()}), "masked reset")
    assert_same(vec.step(np.array([0, 1, 2])), sync.step(np.array([0, 1, 2])), "after the masked reset")


def test_vector_wrappers_check_their_arguments_as_the_single_ones():
    vec = RobotinoBoxVectorEnv(2, nthread=1)
    with pytest.raises(ValueError, match="unknown channel name 'IR10'"):
        VectorSensorFailure(vec, "IR10", 1.0, 2.0)
    with pytest.raises(ValueError, match="levels"):
        VectorQuantizeObservation(vec, 1)
    assert VectorDistractorChannels(vec, 2).channel_names[-2:] == ("D1", "D2")


def test_per_robot_runs_single_wrappers_as_sync_vector_env():
    from benchmarks.baselines import ContextStack

    n, limit = 3, 7
    vec = PerRobot(RobotinoBoxVectorEnv(n, nthread=2, max_episode_steps=limit),
                   lambda e: ContextStack(e, history=2), lambda e: SensorFailure(e, "IR2", 1.0, 2.5, per_episode=True))
    sync = SyncVectorEnv([lambda: SensorFailure(ContextStack(gym.make("RobotinoBox-v4", max_episode_steps=limit), 2),
                                                "IR2", 1.0, 2.5, per_episode=True)] * n)
    assert vec.single_observation_space == sync.single_observation_space
    assert_same(vec.reset(seed=5), sync.reset(seed=5), "reset")
    for t, a in enumerate(np.random.default_rng(4).choice(4, (20, n))):
        assert_same(vec.step(a), sync.step(a), f"step {t}")  # autoresets after epochs 7 and 15
    mask = np.array([True, False, False])
    assert_same(vec.reset(options={"reset_mask": mask}), sync.reset(options={"reset_mask": mask.copy()}), "masked")
    assert_same(vec.step(np.array([1, 2, 3])), sync.step(np.array([1, 2, 3])), "after the masked reset")
