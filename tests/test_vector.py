"""The native vector env: robot i is the single env i of Gymnasium's SyncVectorEnv, bit for bit.

The comparisons run with sensor noise on, the actions mostly into the walls (contacts make the
solver's warm start matter), and a short time limit so that truncations and the next-step autoreset
are compared too. Planted and caught (each once, then reverted): the warm start not carried to the
next epoch (``initial_warmstart`` left out of the robots' rollouts), the noise drawn for all robots
from robot 0's generator, seeds s + 1 + i, the ramp's set-point not stored (``_setpoint`` not
updated), the time limit one epoch late (``>`` for ``>=``), the batched utility's d_accel in m/s^2,
the refused robot's index off by one in the message.
"""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.error import ResetNeeded
from gymnasium.vector import AutoresetMode, SyncVectorEnv

import robotino_env  # noqa: F401
from robotino_env import SimulationError
from robotino_env.robot import epoch_observation, utility, utility_terms, utility_terms_batch
from robotino_env.vector import RobotinoBoxVectorEnv
from helpers import assert_same

pytestmark = pytest.mark.usefixtures("quiet")
ENV_IDS = ["RobotinoBox-v0", "RobotinoBox-v2", "RobotinoBox-v3", "RobotinoBox-v4"]


def _sync(env_id, n, max_episode_steps, **kwargs):
    return SyncVectorEnv([lambda: gym.make(env_id, max_episode_steps=max_episode_steps, **kwargs)] * n)


@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.parametrize("nthread", [1, 2])
def test_robots_equal_sync_vector_env_bit_for_bit(env_id, nthread):
    n, limit = 3, 9
    vec = gym.make_vec(env_id, num_envs=n, vector_kwargs={}, nthread=nthread, max_episode_steps=limit)
    assert isinstance(vec, RobotinoBoxVectorEnv) and vec.nthread == nthread
    sync = _sync(env_id, n, limit)
    actions = np.random.default_rng(3).choice(4, (40, n), p=[0.4, 0.1, 0.4, 0.1])
    for seed in (11, [5, 0, 7]):  # an int s: robot i gets s + i; a list: one seed per robot
        out_v, out_s = vec.reset(seed=seed), sync.reset(seed=seed)
        assert_same(out_v, out_s, "reset")
        for t, a in enumerate(actions):
            out_v, out_s = vec.step(a), sync.step(a)
            for name, x, y in zip(("obs", "reward", "terminated", "truncated", "info"), out_v, out_s):
                assert_same(x, y, f"step {t} {name}")
        assert vec.np_random_seed == sync.np_random_seed
    vec.close()


def test_robots_equal_single_envs_without_noise_and_at_another_timestep():
    kwargs = {"sensor_noise": False, "timestep": 0.002}
    vec = RobotinoBoxVectorEnv(2, nthread=2, max_episode_steps=None, **kwargs)
    singles = [gym.make("RobotinoBox-v4", **kwargs) for _ in range(2)]  # the vector env's default drive
    obs, _ = vec.reset(seed=[3, 9])
    for i, (env, s) in enumerate(zip(singles, (3, 9))):
        np.testing.assert_array_equal(obs[i], env.reset(seed=s)[0])
    bumper = 0
    for a in np.random.default_rng(1).choice(4, (30, 2)):
        obs, rew, _, trunc, info = vec.step(a)
        bumper += obs[:, 0].sum()
        for i, env in enumerate(singles):
            o, r, _, _, inf = env.step(int(a[i]))
            np.testing.assert_array_equal(obs[i], o)
            assert rew[i] == r and info["yaw"][i] == inf["yaw"]
            assert {k: info["utility_terms"][k][i] for k in inf["utility_terms"]} == inf["utility_terms"]
    assert not trunc.any()


def test_time_limit_and_next_step_autoreset():
    vec = RobotinoBoxVectorEnv(2, nthread=1, max_episode_steps=3)
    assert vec.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP
    vec.reset(seed=0)
    truncs = []
    for _ in range(8):
        obs, rew, term, trunc, info = vec.step(np.array([0, 2]))
        truncs.append(trunc.copy())
        if len(truncs) in (4, 8):  # the step after a truncation resets: no reward, no utility terms
            assert (rew == 0).all() and "utility_terms" not in info
    assert [bool(t.all()) for t in truncs] == [False, False, True, False, False, False, True, False]
    assert [bool(t.any()) for t in truncs] == [False, False, True, False, False, False, True, False]


def test_make_vec_gives_the_native_env_with_the_registered_limit():
    vec = gym.make_vec("RobotinoBox-v0", num_envs=2)
    assert isinstance(vec, RobotinoBoxVectorEnv)
    assert vec.max_episode_steps == 9600 and vec.envs[0].drive.name == "v0"
    assert vec.single_observation_space == vec.envs[0].observation_space
    assert vec.action_space == gym.spaces.MultiDiscrete([4, 4])
    assert isinstance(gym.make_vec("RobotinoBox-v2", num_envs=2, vectorization_mode="sync"), SyncVectorEnv)
    with pytest.raises(ResetNeeded):
        vec.step(np.zeros(2, dtype=int))


def test_bad_actions_and_arguments_name_the_robot():
    vec = RobotinoBoxVectorEnv(3, nthread=1)
    vec.reset(seed=0)
    with pytest.raises(ValueError, match=r"actions\[2\] \(robot 2\).*got 4"):
        vec.step(np.array([0, 1, 4]))
    with pytest.raises(TypeError, match=r"actions\[1\] \(robot 1\)"):
        vec.step([0, True, 1])
    with pytest.raises(TypeError, match="integer array"):
        vec.step(np.array([0.0, 1.0, 2.0]))
    with pytest.raises(ValueError, match=r"shape \(3,\)"):
        vec.step(np.array([0, 1]))
    with pytest.raises(ValueError, match=r"actions\[1\] \(robot 1\).*got 1180591620717411303424"):
        vec.step([0, 2**70, 1])  # too large for an int64: named, not an OverflowError
    with pytest.raises(ValueError, match=r"actions\[0\] \(robot 0\)"):
        vec.step(np.array([-(2**70), 0, 1], dtype=object))
    with pytest.raises(ValueError, match="one seed per robot"):
        vec.reset(seed=[1, 2])
    with pytest.raises(ValueError, match="num_envs"):
        RobotinoBoxVectorEnv(0)
    with pytest.raises(TypeError, match="nthread"):
        RobotinoBoxVectorEnv(2, nthread=1.5)
    with pytest.raises(ValueError, match="speed"):  # the single env's checks
        RobotinoBoxVectorEnv(2, speed=-1.0)


def test_a_refused_robot_is_named_and_reset_alone():
    vec = RobotinoBoxVectorEnv(3, nthread=2)
    vec.reset(seed=0)
    vec.step(np.zeros(3, dtype=int))
    before = [env.data.qpos[:2].copy() for env in vec.envs]
    vec.envs[1].data.qvel[0] = np.nan
    with pytest.raises(SimulationError, match=r"^robot 1 of 3: .*robots \[0, 2\] completed this epoch"):
        vec.step(np.zeros(3, dtype=int))
    assert not np.array_equal(vec.envs[0].data.qpos[:2], before[0])  # the others went on
    with pytest.raises(SimulationError, match=r"robot 1 was refused"):
        vec.step(np.zeros(3, dtype=int))
    obs, info = vec.reset(options={"reset_mask": np.array([False, True, False])})
    assert list(info["_x_position"]) == [False, True, False]
    vec.step(np.zeros(3, dtype=int))  # all three step again


def test_reset_mask_and_seeds_as_sync_vector_env():
    vec, sync = RobotinoBoxVectorEnv(3, nthread=1), _sync("RobotinoBox-v4", 3, 9600)
    assert_same(vec.reset(seed=4), sync.reset(seed=4))
    for a in ([0, 2, 3], [1, 1, 2]):
        assert_same(vec.step(np.array(a)), sync.step(np.array(a)))
    mask = np.array([True, False, True])
    assert_same(vec.reset(seed=[8, 9, 10], options={"reset_mask": mask}),
                sync.reset(seed=[8, 9, 10], options={"reset_mask": mask.copy()}))
    assert_same(vec.step(np.array([3, 0, 2])), sync.step(np.array([3, 0, 2])))


def test_batched_utility_and_observation_equal_the_single_definitions():
    rng = np.random.default_rng(0)
    samples = rng.uniform(0.0, 2.0, (50, 6, 16))
    samples[:, :, 0] = rng.integers(0, 2, (50, 6))
    samples[:, :, 4:7] = rng.normal(0.0, 3.0, (50, 6, 3))
    samples[:3, :, 4:7] *= 10  # d_accel clipped at 2
    obs = epoch_observation(samples[:, 1:])
    for g in (9.80665, 1.0):
        batch = utility_terms_batch(obs[:, 0], samples[:, :, 1:4], samples[:, :, 4:7], g)
        no_currents = utility_terms_batch(obs[:, 0], None, samples[:, :, 4:7], g)
        for i in range(50):
            np.testing.assert_array_equal(obs[i], epoch_observation(samples[i, 1:]), strict=True)
            one = utility_terms(obs[i, 0], samples[i, :, 1:4], samples[i, :, 4:7], g)
            assert {k: float(v[i]) for k, v in batch.items()} == one
            assert utility({k: float(v[i]) for k, v in batch.items()}) == utility(one)
            assert {k: float(v[i]) for k, v in no_currents.items()} == utility_terms(
                obs[i, 0], None, samples[i, :, 4:7], g)
    assert (batch["accel"][:3] == -0.4).all()


def test_the_identified_v2_drive_steps_alike_in_the_vector_env():
    """drive="v2" (dead time, axle friction: the servo's shortfall and its no-load current) goes through
    the vector env's batched ramp and post-processing as through the single env (planted: the vector
    env without the servo shortfall, or without v2's no-load current: fails)."""
    kw = dict(drive="v2", surface="gray")
    vec = gym.make_vec("RobotinoBox-v2", num_envs=3, nthread=1, **kw)
    singles = [gym.make("RobotinoBox-v2", **kw) for _ in range(3)]
    obs, _ = vec.reset(seed=5)
    np.testing.assert_array_equal(obs, np.stack([e.reset(seed=5 + i)[0] for i, e in enumerate(singles)]))
    actions = np.random.default_rng(0).integers(0, 4, (20, 3))
    for a in actions:
        o, r, *_ = vec.step(a)
        res = [e.step(int(a[i])) for i, e in enumerate(singles)]
        np.testing.assert_array_equal(o, np.stack([x[0] for x in res]))
        np.testing.assert_array_equal(r, np.array([x[1] for x in res]))
    vec.close()


def test_call_get_attr_set_attr_and_render_as_sync_vector_env():
    """The robots' attributes through the vector env, as SyncVectorEnv gives them (spec included)."""
    vec = gym.make_vec("RobotinoBox-v2", num_envs=2, sensor_noise=False)
    sync = gym.make_vec("RobotinoBox-v2", num_envs=2, vectorization_mode="sync", sensor_noise=False)
    for name in ("spec", "dt", "speed", "channel_names", "n_samples"):
        assert vec.get_attr(name) == sync.get_attr(name), name
    assert vec.get_attr("spec")[0].kwargs == {"drive": "v2", "sensor_noise": False}
    assert vec.call("get_wrapper_attr", "surface") == sync.call("get_wrapper_attr", "surface")
    vec.set_attr("note", ["a", "b"])
    assert vec.get_attr("note") == ("a", "b")
    vec.set_attr("note", 7)
    assert vec.get_attr("note") == (7, 7)
    with pytest.raises(ValueError, match="list or tuple of 2"):
        vec.set_attr("note", [1, 2, 3])
    with pytest.raises(AttributeError):  # a checked setting is not set behind the config's back
        vec.set_attr("speed", 0.2)
    vec.reset(seed=0)
    sync.reset(seed=0)
    assert vec.render() == sync.render() == (None, None)  # no render mode: one None per robot
    assert RobotinoBoxVectorEnv(2).get_attr("spec") == (None, None)  # made directly: no spec, as a bare env

