"""The SB3 bridge: SB3VecEnv over the vector env is DummyVecEnv over single envs, bit for bit.

DummyVecEnv is SB3's reference for its own conventions (same-step reset, ``terminal_observation``,
``TimeLimit.truncated``, float32 rewards); the comparison's input (``ContextStack`` through
``PerRobot``) and first seeds (s + 1000 i) are used on both sides. Planted and caught (each once,
then reverted): the done robots not reset in the same step, the first seeds ignored, rewards left
float64 (caught by the DummyVecEnv comparison; PPO's rollout buffer stores float32 either way, so the
PPO test alone passed with it).
"""

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
from stable_baselines3 import PPO  # noqa: E402
from stable_baselines3.common.evaluation import evaluate_policy  # noqa: E402
from stable_baselines3.common.monitor import Monitor  # noqa: E402
from stable_baselines3.common.utils import set_random_seed  # noqa: E402
from stable_baselines3.common.vec_env import DummyVecEnv, VecCheckNan, VecMonitor  # noqa: E402

import robotino_env  # noqa: E402,F401
from benchmarks.baselines import ContextStack, FirstResetSeed  # noqa: E402
from robotino_env.sb3 import SB3VecEnv  # noqa: E402
from robotino_env.vector import RobotinoBoxVectorEnv  # noqa: E402
from robotino_env.wrappers import PerRobot  # noqa: E402

pytestmark = pytest.mark.usefixtures("quiet")
SEED, LIMIT = 4, 12


def _dummy(n, stack=True, limit=LIMIT):
    def make(i):
        env = gym.make("RobotinoBox-v4", max_episode_steps=limit)  # the vector env's default drive
        return FirstResetSeed(ContextStack(env, history=3) if stack else env, SEED + 1000 * i)

    return DummyVecEnv([lambda i=i: make(i) for i in range(n)])


def _bridge(n, stack=True, limit=LIMIT, monitor=True, nthread=2):
    vec = RobotinoBoxVectorEnv(n, nthread=nthread, max_episode_steps=limit)
    if stack:
        vec = PerRobot(vec, lambda e: ContextStack(e, history=3))
    return SB3VecEnv(vec, first_seeds=[SEED + 1000 * i for i in range(n)], monitor=monitor)


def _same_info(a: dict, b: dict, where: str) -> None:
    assert set(a) == set(b), (where, set(a) ^ set(b))
    for k in a:
        if isinstance(a[k], np.ndarray):
            np.testing.assert_array_equal(a[k], b[k], err_msg=f"{where} {k}", strict=True)
        else:
            assert a[k] == b[k] and type(a[k]) is type(b[k]), (where, k, a[k], b[k])


@pytest.mark.parametrize("stack", [False, True])
def test_bridge_equals_dummy_vec_env(stack):
    n = 3
    bridge, dummy = _bridge(n, stack, monitor=False), _dummy(n, stack)
    assert bridge.observation_space == dummy.observation_space and bridge.action_space == dummy.action_space
    np.testing.assert_array_equal(bridge.reset(), dummy.reset(), strict=True)
    for i in range(n):
        _same_info(bridge.reset_infos[i], dummy.reset_infos[i], "reset")
    dones = 0
    for t, a in enumerate(np.random.default_rng(0).choice(4, (30, n))):
        out_b, out_d = bridge.step(a), dummy.step(a)
        for x, y in zip(out_b[:3], out_d[:3]):
            np.testing.assert_array_equal(x, y, err_msg=f"step {t}", strict=True)
        for i in range(n):
            _same_info(out_b[3][i], out_d[3][i], f"step {t} robot {i}")
            _same_info(bridge.reset_infos[i], dummy.reset_infos[i], f"step {t} reset info {i}")
        dones += out_b[2].sum()
    assert dones == 2 * n  # episodes of 12 epochs ended twice per robot: same-step resets compared
    bridge.seed(77)
    np.testing.assert_array_equal(bridge.reset(), (dummy.seed(77), dummy.reset())[1], strict=True)


def test_episode_statistics_as_vec_monitor():
    bridge, mon = _bridge(2, stack=False), VecMonitor(_dummy(2, stack=False))
    bridge.reset(), mon.reset()
    for a in np.random.default_rng(1).choice(4, (LIMIT + 1, 2)):
        (_, _, done_b, info_b), (_, _, done_d, info_d) = bridge.step(a), mon.step(a)
        for ib, idd in zip(info_b, info_d):
            assert ("episode" in ib) == ("episode" in idd)
            if "episode" in ib:
                assert ib["episode"]["r"] == idd["episode"]["r"] and ib["episode"]["l"] == idd["episode"]["l"] == LIMIT
    assert bridge.env_is_wrapped(gym.Wrapper) == [False, False]
    from stable_baselines3.common.monitor import Monitor
    assert bridge.env_is_wrapped(Monitor) == [True, True]


def test_ppo_learns_on_the_bridge_as_on_dummy_vec_env_and_evaluate_policy_runs():
    params = {}
    for make in (_bridge, _dummy):
        set_random_seed(SEED)
        model = PPO("MlpPolicy", VecCheckNan(make(2), raise_exception=True), n_steps=16, batch_size=32, n_epochs=2,
                    seed=None, device="cpu", verbose=0)
        model.action_space.seed(SEED)
        model.learn(64)
        params[make.__name__] = [p.detach().clone() for p in model.policy.parameters()]
    for pb, pd in zip(params["_bridge"], params["_dummy"]):
        assert (pb == pd).all()  # the same updates, to the bit
    mean, std = evaluate_policy(model, _bridge(2, limit=5), n_eval_episodes=4, deterministic=True)
    assert -3.8 * 5 <= mean <= 0.0 and std >= 0.0


def test_bridge_refuses_what_it_cannot_do():
    vec = RobotinoBoxVectorEnv(2, nthread=1)
    with pytest.raises(ValueError, match="one seed per robot"):
        SB3VecEnv(vec, first_seeds=[1])
    bridge = SB3VecEnv(vec)
    bridge.set_options([{"pose": (0, 0, 0)}, {}])
    with pytest.raises(ValueError, match="one options dict"):
        bridge.reset()
    assert bridge.get_attr("dt") == [0.5, 0.5] and bridge.get_attr("render_mode") == [None, None]
    with pytest.raises(TypeError, match="not one; for a single env use gym.make_vec"):
        SB3VecEnv(gym.make("RobotinoBox-v2"))


def test_bridge_spec_and_wrappers_as_dummy_vec_env():
    bridge = SB3VecEnv(gym.make_vec("RobotinoBox-v2", num_envs=2, sensor_noise=False))
    dummy = DummyVecEnv([lambda: gym.make("RobotinoBox-v2", sensor_noise=False)] * 2)
    assert bridge.get_attr("spec") == dummy.get_attr("spec")
    assert bridge.env_is_wrapped(gym.wrappers.TimeLimit) == dummy.env_is_wrapped(gym.wrappers.TimeLimit) == [True] * 2
    assert bridge.env_is_wrapped(gym.wrappers.ClipAction) == [False, False]
    unlimited = SB3VecEnv(RobotinoBoxVectorEnv(2, max_episode_steps=None), monitor=False)
    assert unlimited.env_is_wrapped(gym.wrappers.TimeLimit) == [False, False]
    assert unlimited.env_is_wrapped(Monitor) == [False, False]


def test_compare_ppo_uses_the_bridge_with_the_same_first_resets():
    from benchmarks.baselines import load_hyperparams, make_env, make_sb3

    model, n_envs = make_sb3("ppo", load_hyperparams("ppo", "zoo"), "RobotinoBox-v2", "stack", seed=3)
    assert isinstance(model.env, SB3VecEnv) and n_envs == 8 and model.env.venv.unwrapped.nthread == 1
    obs = model.env.reset()  # what learn() does first
    for i in (0, 5):
        np.testing.assert_array_equal(obs[i], make_env("RobotinoBox-v2", "stack").reset(seed=3 + 1000 * i)[0])
    dqn, _ = make_sb3("dqn", {"policy_kwargs": {"net_arch": [8]}}, "RobotinoBox-v2", "plain", seed=3)
    assert isinstance(dqn.env, DummyVecEnv)
