"""RobotinoBox-v0 against the Gymnasium and SB3 contracts, and its handling of bad input."""

import math
import multiprocessing as mp
import pickle
import warnings

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import robotino_env
from robotino_env import CHANNEL_NAMES, DRIVES, RobotinoBoxEnv


@pytest.fixture
def env():
    e = RobotinoBoxEnv()
    yield e
    e.close()


def test_gymnasium_check_env_no_warning(env):
    from gymnasium.utils.env_checker import check_env

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env, skip_render_check=True)
    assert [str(w.message) for w in caught] == []


def test_sb3_check_env_no_warning():
    from stable_baselines3.common.env_checker import check_env

    env = gym.make("RobotinoBox-v0")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env, warn=True)
    assert [str(w.message) for w in caught] == []


def test_spaces_names_and_timing(env):
    assert env.action_space == gym.spaces.Discrete(4)
    assert env.observation_space.shape == (16,) and env.observation_space.dtype == np.float32
    assert np.all(np.isfinite(env.observation_space.low)) and np.all(np.isfinite(env.observation_space.high))
    assert env.channel_names == CHANNEL_NAMES
    assert CHANNEL_NAMES[:7] == ("bumper", "M1", "M2", "M3", "accel_x", "accel_y", "accel_z")
    assert CHANNEL_NAMES[7:] == tuple(f"IR{i}" for i in range(1, 10))
    assert env.dt == 0.5
    assert env.n_samples == 5  # 10 Hz inside a 0.5 s epoch
    assert env.metadata["render_fps"] == 2


def test_registered_with_time_limit():
    spec = gym.spec("RobotinoBox-v0")
    assert spec.max_episode_steps == 9600
    import importlib

    importlib.reload(robotino_env)  # registering again is a no-op, not an error
    assert gym.spec("RobotinoBox-v0").max_episode_steps == 9600


def _make_in_child(queue):
    import gymnasium

    env = gymnasium.make("robotino_env:RobotinoBox-v0")
    obs, _ = env.reset(seed=3)
    queue.put(obs.tolist())


def test_make_with_module_prefix_in_spawned_process():
    ctx = mp.get_context("spawn")
    queue = ctx.Queue()
    proc = ctx.Process(target=_make_in_child, args=(queue,))
    proc.start()
    obs = queue.get(timeout=120)
    proc.join(timeout=60)
    assert proc.exitcode == 0
    here, _ = RobotinoBoxEnv(drive="v0").reset(seed=3)
    np.testing.assert_array_equal(np.array(obs, dtype=np.float32), here)


def test_reward_is_the_sum_of_its_terms_and_info_has_pose(env):
    obs, info = env.reset(seed=1)
    assert set(info) >= {"x_position", "y_position", "yaw"}
    rng = np.random.default_rng(0)
    for _ in range(60):
        obs, reward, terminated, truncated, info = env.step(int(rng.integers(4)))
        terms = info["utility_terms"]
        assert set(terms) == {"bumper", "motor_avg", "motor_inc", "accel"}
        assert all(v <= 0.0 for v in terms.values())
        assert reward == pytest.approx(sum(terms.values()), abs=1e-12)
        assert -3.8 <= reward <= 0.0
        assert terms["bumper"] == -float(obs[0])
        assert not terminated and not truncated
        assert set(info) >= {"x_position", "y_position", "yaw"}


def _rollout(env, seed, n=200):
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    out = [obs]
    for _ in range(n):
        obs, r, *_ = env.step(int(rng.integers(4)))
        out.append(np.append(obs, r))
    return out


def test_same_seed_same_200_epochs_different_seed_different_start():
    a, b = RobotinoBoxEnv(), RobotinoBoxEnv()
    ra, rb = _rollout(a, 7), _rollout(b, 7)
    for x, y in zip(ra, rb):
        np.testing.assert_array_equal(x, y)
    s1 = a.reset(seed=1)[1]
    s2 = a.reset(seed=2)[1]
    assert (s1["x_position"], s1["y_position"], s1["yaw"]) != (s2["x_position"], s2["y_position"], s2["yaw"])


def test_pickle_round_trip_and_close_twice():
    env = RobotinoBoxEnv(arena_size=(1.2, 0.8), timestep=0.005)
    env.reset(seed=5)
    clone = pickle.loads(pickle.dumps(env))
    assert clone.arena_size == (1.2, 0.8) and clone.model.opt.timestep == 0.005
    np.testing.assert_array_equal(env.reset(seed=9)[0], clone.reset(seed=9)[0])
    np.testing.assert_array_equal(env.step(0)[0], clone.step(0)[0])
    env.close()
    env.close()


def test_pose_option_places_the_robot(env):
    _, info = env.reset(seed=0, options={"pose": (0.2, -0.1, 1.0)})
    assert info["x_position"] == pytest.approx(0.2, abs=1e-3)
    assert info["y_position"] == pytest.approx(-0.1, abs=1e-3)
    assert info["yaw"] == pytest.approx(1.0, abs=1e-3)


def test_random_start_poses_are_free(env):
    hx, hy = 0.75 - 0.185, 0.45 - 0.185
    for seed in range(50):
        _, info = env.reset(seed=seed)
        assert abs(info["x_position"]) < hx and abs(info["y_position"]) < hy


@pytest.mark.parametrize(
    "action, error, words",
    [
        (4, ValueError, "0..3"),
        (-1, ValueError, "0..3"),
        (1.0, TypeError, "integer"),
        ("forward", TypeError, "integer"),
        (True, TypeError, "integer"),
        (np.array([0, 1]), ValueError, "single integer"),
    ],
)
def test_bad_action_is_refused_and_changes_nothing(env, action, error, words):
    env.reset(seed=0)
    qpos = env.data.qpos.copy()
    t = env.data.time
    with pytest.raises(error, match=words):
        env.step(action)
    np.testing.assert_array_equal(env.data.qpos, qpos)
    assert env.data.time == t


def test_numpy_integer_actions_are_accepted(env):
    env.reset(seed=0)
    env.step(np.int64(2))
    env.step(np.array(3))
    env.step(np.array([1]))


@pytest.mark.parametrize("arena", [(0, 0.9), (1.5, -1), (1.5,), (0.3, 0.9)])
def test_bad_arena(arena):
    with pytest.raises(ValueError, match="arena_size"):
        RobotinoBoxEnv(arena_size=arena)


@pytest.mark.parametrize("arena", ["big", 1.5, ("1.5", "0.9")])
def test_arena_of_the_wrong_type(arena):
    with pytest.raises(TypeError, match="arena_size"):
        RobotinoBoxEnv(arena_size=arena)


@pytest.mark.parametrize("pose", [(0.7, 0.0, 0.0), (0.0, 0.4, 0.0), (5, 5, 0), (0, 0), (0, float("nan"), 0)])
def test_bad_pose_is_refused_and_changes_nothing(env, pose):
    env.reset(seed=0)
    qpos = env.data.qpos.copy()
    with pytest.raises(ValueError, match="pose"):
        env.reset(options={"pose": pose})
    np.testing.assert_array_equal(env.data.qpos, qpos)


@pytest.mark.parametrize(
    "kwargs, words",
    [
        ({"timestep": 0.003}, "whole number of physics steps"),
        ({"timestep": -1}, "timestep"),
        ({"speed": 0}, "speed"),
        ({"ir_noise": -0.1}, "ir_noise"),
        ({"render_mode": "ascii"}, "render_mode"),
    ],
)
def test_bad_constructor_arguments(kwargs, words):
    with pytest.raises(ValueError, match=words):
        RobotinoBoxEnv(**kwargs)


def test_rgb_array_frame_is_not_blank():
    env = RobotinoBoxEnv(render_mode="rgb_array", width=160, height=120)
    env.reset(seed=0)
    frame = env.render()
    env.close()
    assert frame.shape == (120, 160, 3) and frame.dtype == np.uint8
    assert frame.std() > 10  # a blank or single-colour frame has std 0
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) > 50


def test_yaw_is_wrapped_to_pi(env):
    # the quaternion of a heading near +-pi has w near 0; 2 atan2(z, w) would leave (-pi, pi]
    for yaw in (3.1, -3.1, math.pi):
        _, info = env.reset(seed=0, options={"pose": (0.0, 0.0, yaw)})
        assert -math.pi < info["yaw"] <= math.pi
        assert math.cos(info["yaw"] - yaw) == pytest.approx(1.0)
    env.reset(seed=0, options={"pose": (0.0, 0.0, 3.1)})
    env.data.qpos[3:7] *= -1.0  # the same rotation, the other sign
    assert env.physics.pose()["yaw"] == pytest.approx(3.1)


def _mujoco_pins(name: str) -> list[str]:
    """The ``mujoco`` lines of ``constraints/<name>``."""
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "constraints" / name).read_text()
    return [ln.strip() for ln in text.splitlines() if ln.startswith("mujoco")]


def test_both_constraint_files_pin_the_same_mujoco():
    """constraints/cpu.txt (our machines, CI) and constraints/published.txt (anywhere) pin one MuJoCo."""
    pins = _mujoco_pins("cpu.txt")
    assert pins == _mujoco_pins("published.txt") and len(pins) == 1 and "==" in pins[0]


@pytest.mark.parametrize("env_id", robotino_env.ENV_IDS)
def test_published_trajectories_reproduce(env_id):
    """Each version does what it did when its published numbers were made (``tests/data/env_trajectories.npz``,
    written by ``make_env_trajectories.py`` at 7560662, v2's added later without a change to the others):
    120 epochs, noise on, 13 of them at a wall (v2, v3: 12; v4: 11).

    A change of dynamics must be a new version, and a speed-up must not change a number. The tolerances
    allow for floating-point differences between machines, which this trajectory does not amplify: a 1e-12 m
    shift of the start pose moves no float32 observation and the rewards by under 1e-11 over the 120 epochs.
    They do not allow for another MuJoCo release, whose contacts can differ: on 4.2.0 v1 agrees to 2e-14 m
    until one physics step at a wall in epoch 111 parts the states by 7.6e-5 m (2.9 mm by the end). The
    numbers were made with the MuJoCo of constraints/published.txt.
    """
    import sys
    from pathlib import Path

    data = Path(__file__).parent / "data"
    sys.path.insert(0, str(data))
    try:
        from make_env_trajectories import trajectory
    finally:
        sys.path.remove(str(data))
    stored = np.load(data / "env_trajectories.npz")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # v0 is out of date, on purpose
        now = trajectory(env_id)
    np.testing.assert_array_equal(now["actions"], stored[f"{env_id}/actions"])
    assert stored[f"{env_id}/observations"][:, 0].sum() == {"RobotinoBox-v2": 12, "RobotinoBox-v3": 12, "RobotinoBox-v4": 11}.get(env_id, 13)  # wall contacts
    np.testing.assert_allclose(now["observations"], stored[f"{env_id}/observations"], rtol=0, atol=1e-5,
                               err_msg=f"MuJoCo {mujoco.__version__}; the stored trajectories reproduce with "
                                       f"{_mujoco_pins('published.txt')}")
    for key in ("rewards", "utility_terms", "poses"):
        np.testing.assert_allclose(now[key], stored[f"{env_id}/{key}"], rtol=0, atol=1e-8, err_msg=key)


def test_the_default_version_makes_without_an_out_of_date_notice():
    """The default, v4, makes without Gymnasium's "out of date" notice; v3, v2, v1 and v0 give it, pointing
    to v4; a direct ``RobotinoBoxEnv()`` is v4 too."""
    import subprocess
    import sys

    assert robotino_env.ENV_ID == "RobotinoBox-v4" and RobotinoBoxEnv().drive == DRIVES["v4"]
    code = "import gymnasium as gym, robotino_env; gym.make(robotino_env.ENV_ID); print('made')"
    out = subprocess.run([sys.executable, "-W", "default", "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and out.stdout.strip() == "made", out.stderr
    assert "out of date" not in out.stderr, out.stderr
    for old_id in ("RobotinoBox-v0", "RobotinoBox-v1", "RobotinoBox-v2", "RobotinoBox-v3"):
        old = subprocess.run([sys.executable, "-W", "default", "-c", code.replace("robotino_env.ENV_ID", repr(old_id))],
                             capture_output=True, text=True, timeout=120)  # fmt: skip
        assert f"{old_id} is out of date" in old.stderr and "`v4`" in old.stderr, old.stderr

