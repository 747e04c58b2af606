"""The env refuses bad inputs and bad states, and says what was wrong and what is allowed."""

import math
import pickle

import gymnasium as gym
from gymnasium.envs.registration import load_env_creator
import numpy as np
import pytest

import robotino_env
from robotino_env import SimulationError
from robotino_env.robotino_box import TIMESTEP_MAX

ENV_IDS = ["RobotinoBox-v0"]


@pytest.fixture(autouse=True)
def _mujoco_log_in_tmp(tmp_path, monkeypatch):
    """MuJoCo appends each warning to MUJOCO_LOG.TXT in the working directory: keep it out of the repo."""
    monkeypatch.chdir(tmp_path)


def construct(env_id, **kwargs):
    """The env class of ``env_id`` with its registered kwargs, bypassing gym.make's own render_mode
    handling (which trips over a non-string render_mode before the env can refuse it)."""
    spec = gym.spec(env_id)
    return load_env_creator(spec.entry_point)(**{**spec.kwargs, **kwargs})


@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.parametrize(
    "kwargs, error, words",
    [
        ({"speed": True}, TypeError, "speed must be a real number"),
        ({"speed": "0.15"}, TypeError, "speed"),
        ({"speed": 0.0}, ValueError, "speed must be finite and > 0 m/s"),
        ({"speed": math.nan}, ValueError, "speed"),
        ({"speed": 0.5}, ValueError, "speed must be at most 0.4 m/s"),  # ctrlrange +-10 rad/s
        ({"epoch_duration": False}, TypeError, "epoch_duration"),
        ({"epoch_duration": 0.55}, ValueError, "whole number of samples"),
        ({"sample_rate": -10.0}, ValueError, "sample_rate"),
        ({"timestep": True}, TypeError, "timestep"),
        ({"timestep": 0.0}, ValueError, "timestep"),
        ({"timestep": 0.1}, ValueError, "timestep must be"),
        ({"timestep": 0.003}, ValueError, "whole number of physics steps"),
        ({"sensor_noise": 1}, TypeError, "sensor_noise must be True or False"),
        ({"sensor_noise": "no"}, TypeError, "sensor_noise"),
        ({"ir_noise": -0.1}, ValueError, r"ir_noise must be in \[0, 1\]"),
        ({"ir_noise": 1.5}, ValueError, "ir_noise"),
        ({"ir_noise": True}, TypeError, "ir_noise"),
        ({"current_noise": math.inf}, ValueError, "current_noise"),
        ({"accel_noise": -1.0}, ValueError, "accel_noise"),
        ({"current_offset": 2.5}, ValueError, r"current_offset must be in \[0, 2\] A"),
        ({"torque_constant": 0}, ValueError, "torque_constant"),
        ({"bumper_threshold": -1.0}, ValueError, "bumper_threshold"),
        ({"bumper_threshold": None}, TypeError, "bumper_threshold"),
        ({"start_clearance": -0.01}, ValueError, "start_clearance"),
        ({"start_clearance": 0.3}, ValueError, "leaves no room"),
        ({"utility_accel_unit": "G"}, ValueError, "utility_accel_unit"),
        ({"utility_accel_unit": 9.81}, TypeError, "utility_accel_unit"),
        ({"render_mode": "ascii"}, ValueError, "render_mode"),
        ({"render_mode": 1}, TypeError, "render_mode"),
        ({"width": 0}, ValueError, "width must be a whole number of pixels >= 1"),
        ({"height": -5}, ValueError, "height"),
        ({"width": 100.0}, TypeError, "width"),
        ({"height": True}, TypeError, "height"),
        ({"width": 10_000}, ValueError, r"width must be in 1\.\.640"),  # the scene's offscreen buffer
        ({"arena_size": (True, 0.9)}, TypeError, "bools are not numbers"),
        ({"arena_size": 1.5}, TypeError, "arena_size"),
        ({"arena_size": (1.5, math.nan)}, ValueError, "arena_size"),
        ({"arena_size": (1.5, 0.9, 0.25)}, ValueError, "3 values"),
        ({"xml_file": "/no/such/scene.xml"}, FileNotFoundError, "not a file"),
        ({"xml_file": 3}, TypeError, "xml_file"),
    ],
)
def test_bad_constructor_argument_is_refused(env_id, kwargs, error, words):
    with pytest.raises(error, match=words):
        construct(env_id, **kwargs)


def test_timestep_refusal_gives_the_measured_range():
    with pytest.raises(ValueError, match="timestep") as caught:
        construct(ENV_IDS[0], timestep=0.1)
    message = str(caught.value)
    assert f"{TIMESTEP_MAX:g}" in message and "measured" in message


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_limits_and_numpy_scalars_are_accepted_and_pickle(env_id):
    env = gym.make(
        env_id, timestep=TIMESTEP_MAX, speed=np.float64(0.4), width=np.int64(640), height=1,
        ir_noise=0.0, current_noise=2.0, start_clearance=0, sensor_noise=np.bool_(False),
    )  # fmt: skip
    env.reset(seed=0)
    obs, *_ = env.step(0)
    assert np.all(np.isfinite(obs))
    clone = pickle.loads(pickle.dumps(env.unwrapped))
    assert clone.model.opt.timestep == TIMESTEP_MAX and clone.speed == 0.4
    np.testing.assert_array_equal(clone.reset(seed=3)[0], env.unwrapped.reset(seed=3)[0])


@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.parametrize(
    "options, error, words",
    [
        ({"posee": (0.0, 0.0, 0.0)}, ValueError, r"unknown reset option\(s\) \['posee'\]; the allowed key is \"pose\""),
        ({"pose": (0.0, 0.0, 0.0), "seed": 3}, ValueError, "'seed'"),
        ([("pose", (0.0, 0.0, 0.0))], TypeError, "options must be None or a dict"),
        ("pose", TypeError, "options"),
    ],
)
def test_bad_reset_options_are_refused(env_id, options, error, words):
    env = gym.make(env_id).unwrapped
    with pytest.raises(error, match=words):
        env.reset(seed=0, options=options)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_empty_or_none_options_give_a_random_pose(env_id):
    env = gym.make(env_id).unwrapped
    a = env.reset(seed=2, options={})[1]
    b = env.reset(seed=2, options={"pose": None})[1]
    c = env.reset(seed=2)[1]
    assert a == b == c


def _step_after(env, qvel):
    env.reset(seed=0, options={"pose": (0.1, 0.0, 0.0)})
    env.step(0)
    env.data.qvel[0] = qvel
    return env.step(0)


@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.parametrize(
    "qvel, words",
    [
        (math.nan, "mjWARN_BADQVEL"),  # NaN velocity: MuJoCo's check before the step
        (1e11, "mjWARN_BADQVEL"),  # beyond MuJoCo's 1e10 limit
        (1e3, "mjWARN_BADQACC"),  # 1 km/s into the wall: the contact diverges
        (100.0, "is not physical"),  # 100 m/s tunnels through the wall without a warning
    ],
)
def test_a_diverged_or_escaped_state_is_refused(env_id, qvel, words):
    env = gym.make(env_id).unwrapped
    with pytest.raises(SimulationError, match=words) as caught:
        _step_after(env, qvel)
    message = str(caught.value)
    assert "epoch 2 after reset" in message and "simulated time 0.600-1.100 s" in message
    assert "call reset()" in message and "timestep" in message
    assert isinstance(caught.value, RuntimeError)
    # no teleported robot comes back: every later step is refused until reset
    with pytest.raises(SimulationError, match="call reset"):
        env.step(0)
    obs, _ = env.reset(seed=0, options={"pose": (0.1, 0.0, 0.0)})
    obs, reward, *_ , info = env.step(0)
    assert np.all(np.isfinite(obs)) and info["x_position"] == pytest.approx(0.1 + 0.07, abs=0.02)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_a_refused_reset_does_not_clear_the_refusal(env_id):
    env = gym.make(env_id).unwrapped
    with pytest.raises(SimulationError):
        _step_after(env, math.nan)
    with pytest.raises(ValueError, match="pose"):
        env.reset(options={"pose": (5.0, 5.0, 0.0)})
    with pytest.raises(ValueError, match="posee"):
        env.reset(options={"posee": (0.0, 0.0, 0.0)})
    with pytest.raises(SimulationError, match="call reset"):
        env.step(0)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_the_refusal_passes_through_the_wrappers(env_id):
    env = gym.make(env_id)  # TimeLimit, OrderEnforcing, PassiveEnvChecker
    env.reset(seed=0, options={"pose": (0.1, 0.0, 0.0)})
    env.unwrapped.data.qvel[0] = math.nan
    with pytest.raises(SimulationError, match="BADQVEL"):
        env.step(0)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_a_diverging_reset_is_refused(env_id):
    env = gym.make(env_id).unwrapped
    env.model.opt.gravity[2] = -1e12  # set behind the constructor's back: the settling sample diverges
    with pytest.raises(SimulationError, match="reset's settling sample"):
        env.reset(seed=0)
    env.model.opt.gravity[2] = -9.81
    obs, _ = env.reset(seed=0)
    assert np.all(np.isfinite(obs))


def test_simulation_error_is_exported():
    assert robotino_env.SimulationError is SimulationError and issubclass(SimulationError, RuntimeError)
