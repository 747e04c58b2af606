"""RobotinoBoxVectorEnv: N RobotinoBox robots as one native Gymnasium ``VectorEnv``.

``gym.make_vec("RobotinoBox-v4", num_envs=N)`` (and ``-v0`` to ``-v3``) returns it. Robot i gives the same
observations, rewards, terminations, truncations and infos as a single ``gym.make("RobotinoBox-v4")``
that Gymnasium's ``SyncVectorEnv`` seeds as its env i (``reset(seed=s)``: robot i gets s + i; a list:
one seed each), bit for bit, the noise drawn from each robot's own generator in the single env's
order; the 9,600-epoch time limit is applied inside; the autoreset mode is Gymnasium's default
(``AutoresetMode.NEXT_STEP``, in ``metadata``).

How an epoch runs: the set-point ramps of all robots as one array operation, then the physics, each
robot one ``mujoco.rollout`` of its epoch on its own ``MjData``, spread over ``nthread`` threads
(MuJoCo releases the GIL while it steps), then the sensors' post-processing of all robots at once
(``robotino_env.epoch``: IR table, currents, noise, bumper) and the utility (``robot.utility_terms_batch``).

Why not one rollout call for all robots on MuJoCo's own pool: ``rollout.Rollout(nthread=T)`` runs
its N rollouts on T scratch ``MjData`` (one per worker), so after the call only the last robot of
each worker has its final ``qacc_warmstart`` (the constraint solver's starting point of the next
step, which ``mjSTATE_FULLPHYSICS`` leaves out) and its warning counters. Started from any other
warm start, the next epoch differs: measured on v1, an epoch rolled out from a zero warm start
instead of the carried one changed 1,661 of its 1,900 sensor values, by up to 9.5e-13 (v0: 1,119,
2.3e-14). Bit-for-bit equality with the single env needs every robot's own MjData, so each robot is
one rollout call, and the threads are Python's (``concurrent.futures``), each running its share of
the robots.
"""

from __future__ import annotations

import dataclasses
import math
import os
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.envs.registration import EnvSpec
from gymnasium.error import ResetNeeded
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from robotino_env.box import EpochBuffers, RobotinoBoxEnv, SimulationError
from robotino_env.robot import epoch_observation, utility_terms_batch

__all__ = ["RobotinoBoxVectorEnv", "add_info", "default_threads", "reset_mask", "robot_seeds"]

_ACTIONS = "an integer in 0..3 (0 forward, 1 backward, 2 left, 3 right)"
_TERMS = ("bumper", "motor_avg", "motor_inc", "accel")
_POSE = ("x_position", "y_position", "yaw")
# the keyword arguments of a vector spec that are not the single env's
_VECTOR_KWARGS = ("num_envs", "vectorization_mode", "vector_kwargs", "max_episode_steps", "nthread")


def default_threads() -> int:
    """The cores this process may use (``os.sched_getaffinity`` where there is one)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # macOS, Windows
        return max(1, os.cpu_count() or 1)


def robot_seeds(seed: Any, n: int) -> list[int | None]:
    """Each robot's seed from ``reset(seed=...)``, as ``SyncVectorEnv`` makes them: None, s + i, or the list."""
    if seed is None:
        return [None] * n
    if isinstance(seed, (int, np.integer)) and not isinstance(seed, (bool, np.bool_)):
        return [int(seed) + i for i in range(n)]
    if isinstance(seed, (list, tuple)):
        if len(seed) != n:
            raise ValueError(f"a list of seeds needs one seed per robot ({n}), got {len(seed)}")
        return list(seed)
    raise TypeError(f"seed must be None, an int or a list of {n} seeds, got {seed!r}")


def reset_mask(options: dict[str, Any] | None, n: int) -> tuple[np.ndarray | None, dict[str, Any] | None]:
    """``options["reset_mask"]`` checked as ``SyncVectorEnv`` checks it (or None), and the other options."""
    if options is None or "reset_mask" not in options:
        return None, options
    options = dict(options)
    mask = options.pop("reset_mask")
    if not isinstance(mask, np.ndarray) or mask.shape != (n,) or mask.dtype != np.bool_ or not mask.any():
        raise ValueError(f'options["reset_mask"] must be a numpy bool array of shape ({n},) with a True, got {mask!r}')
    return mask, options or None


def _robots(idx: Any) -> str:
    idx = [int(i) for i in idx]
    return f"robot {idx[0]}" if len(idx) == 1 else f"robots {idx}"


def add_info(vector_infos: dict[str, Any], env_info: dict[str, Any], i: int, num_envs: int) -> dict[str, Any]:
    """Put robot ``i``'s ``info`` into the vector env's ``infos``, as Gymnasium's vector envs do.

    Each key becomes an array over the robots (numbers and numpy arrays in their own dtype,
    anything else an object array; a dict recursively) beside a bool mask ``"_" + key`` that says
    which robots have it; ``"final_obs"`` stays an object array. Returns ``vector_infos``, updated.
    """
    for key, value in env_info.items():
        if key == "final_obs":
            array = vector_infos.get("final_obs")
            if array is None:
                array = np.full(num_envs, fill_value=None, dtype=object)
            array[i] = value
        elif isinstance(value, dict):
            array = add_info(vector_infos.get(key, {}), value, i, num_envs)
        else:
            array = vector_infos.get(key)
            if array is None:
                if type(value) in (int, float, bool) or issubclass(type(value), np.number):
                    array = np.zeros(num_envs, dtype=type(value))
                elif isinstance(value, np.ndarray):
                    array = np.zeros((num_envs, *value.shape), dtype=value.dtype)
                else:
                    array = np.full(num_envs, fill_value=None, dtype=object)
            array[i] = value
        mask = vector_infos.get(f"_{key}")
        if mask is None:
            mask = np.zeros(num_envs, dtype=np.bool_)
        mask[i] = True
        vector_infos[key], vector_infos[f"_{key}"] = array, mask
    return vector_infos


class RobotinoBoxVectorEnv(VectorEnv):
    """N RobotinoBox robots, each in its own box, stepped together (see the module docstring).

    :param num_envs: the number of robots, at least 1.
    :param nthread: threads that run the robots' physics (None: the cores this process may use;
        never more than ``num_envs``). 1 runs every robot on the calling thread.
    :param max_episode_steps: the time limit in epochs (None: none); ``gym.make_vec`` passes the
        registered 9,600.
    :param env_kwargs: the arguments of ``RobotinoBoxEnv`` (``drive``, ``sensor_noise``, ...), checked as
        there; ``render_mode`` may be None or ``"rgb_array"`` (``render()`` gives one frame per robot).

    ``envs[i]`` is robot i's ``RobotinoBoxEnv``: read it (``get_state()``, ``data``, ``dt``), step it only
    through this env. A refused epoch (``SimulationError``: MuJoCo warned, or a robot left the box)
    names the robot; the other robots have then completed the epoch, and ``step`` is refused until the
    named robots are reset: ``reset()`` (all), or ``reset(options={"reset_mask": mask})`` (those in the
    mask, as in ``SyncVectorEnv``).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 2, "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int = 1,
        *,
        nthread: int | None = None,
        max_episode_steps: int | None = 9600,
        **env_kwargs: Any,
    ) -> None:
        for name, value, none_ok in (("num_envs", num_envs, False), ("nthread", nthread, True),
                                     ("max_episode_steps", max_episode_steps, True)):  # fmt: skip
            if value is None and none_ok:
                continue
            if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) or value < 1:
                raise (ValueError if isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))
                       else TypeError)(f"{name} must be a whole number >= 1{' or None' if none_ok else ''}, got {value!r}")
        if env_kwargs.get("render_mode") == "human":
            raise ValueError('render_mode="human" is not offered for many robots; use "rgb_array" (a frame per robot)')
        self.num_envs = int(num_envs)
        self.envs = [RobotinoBoxEnv(**env_kwargs) for _ in range(self.num_envs)]
        self._spec: EnvSpec | None = None
        first = self.envs[0]
        self.render_mode = first.render_mode
        self.max_episode_steps = None if max_episode_steps is None else int(max_episode_steps)
        self.nthread = min(default_threads() if nthread is None else int(nthread), self.num_envs)
        self.single_observation_space = first.observation_space
        self.single_action_space = first.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.metadata = {**self.metadata, "render_fps": first.metadata["render_fps"]}
        self.channel_names, self.action_names = first.channel_names, first.action_names
        self.dt = first.dt

        # the robots' buffers as rows of shared arrays: each robot's physics (reset, get_state, the
        # rollout, the checks) works on its row, the epoch's array operations on all rows at once
        n = self.num_envs
        self._buffers = EpochBuffers(first.model, first.config, n)
        for i, env in enumerate(self.envs):
            env.physics.use_buffers(self._buffers, i)
        self._physics = [env.physics for env in self.envs]
        self._ramp = first.physics.ramp  # the same for every robot
        self._action_setpoints = first.physics.action_setpoints
        self._frame_skip = first.frame_skip
        self._elapsed = np.zeros(n, dtype=np.int64)
        self._autoreset = np.zeros(n, dtype=np.bool_)
        self._refused: dict[int, str] = {}
        self._needs_reset = True
        self._pool = ThreadPoolExecutor(self.nthread - 1, thread_name_prefix="robotino") if self.nthread > 1 else None
        self.closed = False

    # ------------------------------------------------------------------ Gymnasium API
    @property
    def np_random_seed(self) -> tuple[int | None, ...]:
        """Each robot's seed, as ``SyncVectorEnv.np_random_seed``."""
        return tuple(env.np_random_seed for env in self.envs)

    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset every robot (or those in ``options["reset_mask"]``), seeded as ``SyncVectorEnv`` seeds.

        ``seed``: None (each robot from fresh entropy, or going on with its generator), an int s
        (robot i: s + i) or a list of one seed per robot. The other options go to every robot's reset.
        """
        n = self.num_envs
        seeds = robot_seeds(seed, n)
        mask, options = reset_mask(options, n)
        if mask is not None:
            if self._needs_reset and not mask.all():
                raise ResetNeeded("the first reset() must reset every robot (no reset_mask)")
        else:
            mask = np.ones(n, dtype=np.bool_)
        obs = np.zeros((n, *self.single_observation_space.shape), dtype=self.single_observation_space.dtype)
        infos: dict[str, Any] = {}
        for i in np.flatnonzero(mask):
            try:
                obs[i], info = self.envs[i].reset(seed=seeds[i], options=options)
            except SimulationError as e:
                self._refused[int(i)] = str(e)
                raise SimulationError(f"robot {i} of {n}, in reset's settling sample: {e}") from e
            infos = add_info(infos, info, int(i), n)
            self._refused.pop(int(i), None)
        self._elapsed[mask] = 0
        self._autoreset[mask] = False
        self._needs_reset = False
        if not mask.all():  # the robots not reset keep their last observation
            for i in np.flatnonzero(~mask):
                obs[i] = self._last_obs[i]
        self._last_obs = obs.copy()
        return obs, infos

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        a = self._check_actions(actions)
        if self._needs_reset:
            raise ResetNeeded("call reset() before step(): this RobotinoBoxVectorEnv has not been reset yet")
        if self._refused:
            bad = sorted(self._refused)
            raise SimulationError(
                f"call reset() first: an earlier step of {_robots(bad)} was refused ({self._refused[bad[0]]}); "
                f"reset(options={{'reset_mask': mask}}) with {_robots(bad)} in the mask resets only those"
            )
        n = self.num_envs
        resetting = np.flatnonzero(self._autoreset)
        active = np.flatnonzero(~self._autoreset)
        everyone = resetting.size == 0
        obs = np.empty((n, *self.single_observation_space.shape), dtype=self.single_observation_space.dtype)
        rewards = np.zeros(n, dtype=np.float64)
        terminated = np.zeros(n, dtype=np.bool_)
        infos: dict[str, Any] = {}
        terms = None
        if active.size:
            refused = self._advance(active, a[active], everyone)
            done = active if not refused else np.array([i for i in active if i not in refused], dtype=np.intp)
            if done.size:
                obs[done], rewards[done], terms = self._post_process(done, everyone and not refused)
                self._elapsed[done] += 1
            if refused:
                self._last_obs[done] = obs[done]
                self._raise_refused(refused, done, resetting)
        for i in resetting:  # Gymnasium's next-step autoreset: this step only resets the robot
            obs[i], info = self.envs[i].reset()
            infos = add_info(infos, info, int(i), n)
            self._elapsed[i] = 0
        # the single env's info: its pose, and after a step its utility terms
        poses = [p.pose() for p in self._physics]
        for key in _POSE:
            infos[key] = np.array([p[key] for p in poses])
            infos["_" + key] = np.ones(n, dtype=np.bool_)
        if terms is not None:
            stepped = np.zeros(n, dtype=np.bool_)
            stepped[active] = True
            sub: dict[str, Any] = {}
            for key in _TERMS:
                if key in terms:
                    sub[key] = np.zeros(n)
                    sub[key][active] = terms[key]
                    sub["_" + key] = stepped.copy()
            infos["utility_terms"], infos["_utility_terms"] = sub, stepped
        truncated = np.zeros(n, dtype=np.bool_)
        if self.max_episode_steps is not None:
            truncated[active] = self._elapsed[active] >= self.max_episode_steps
        self._autoreset = terminated | truncated
        self._last_obs = obs.copy()
        return obs, rewards, terminated, truncated, infos

    def render(self) -> tuple[np.ndarray | None, ...]:
        """One frame per robot (``render_mode="rgb_array"``); without a render mode, as
        ``SyncVectorEnv``, a tuple of each robot's None (each warns)."""
        return tuple(env.render() for env in self.envs)

    # ------------------------------------------------------------------ the robots' attributes, as SyncVectorEnv
    @property
    def spec(self) -> EnvSpec | None:
        """The vector env's spec (``gym.make_vec`` sets it); each robot then carries its single env's."""
        return self._spec

    @spec.setter
    def spec(self, spec: EnvSpec | None) -> None:
        self._spec = spec
        single = None
        if spec is not None:  # the single env's spec, as SyncVectorEnv's robots have it
            kwargs = {k: v for k, v in spec.kwargs.items() if k not in _VECTOR_KWARGS}
            single = dataclasses.replace(spec, kwargs=kwargs)
        for env in self.envs:
            env.spec = single

    def call(self, name: str, *args: Any, **kwargs: Any) -> tuple[Any, ...]:
        """Each robot's ``name``: called with the arguments if it is callable, else its value.

        As ``SyncVectorEnv.call``; a method that steps or resets a robot (``step``, ``reset``,
        ``set_state``) takes it out of step with this env's own bookkeeping, so use ``reset()`` after.
        """
        out = []
        for env in self.envs:
            value = env.get_wrapper_attr(name)
            out.append(value(*args, **kwargs) if callable(value) else value)
        return tuple(out)

    def get_attr(self, name: str) -> tuple[Any, ...]:
        """Each robot's attribute ``name`` (a method is called with no arguments), as ``SyncVectorEnv``."""
        return self.call(name)

    def set_attr(self, name: str, values: Any) -> None:
        """Set each robot's attribute ``name``: one value for all, or a list or tuple of one per robot.

        The settings of a RobotinoBox (``speed``, ``drive``, ...) are checked once and cannot be set:
        make a new env with other arguments instead.
        """
        if not isinstance(values, (list, tuple)):
            values = [values] * self.num_envs
        if len(values) != self.num_envs:
            raise ValueError(f"set_attr takes one value for every robot or a list or tuple of {self.num_envs}, "
                             f"got {len(values)} values")  # fmt: skip
        for env, value in zip(self.envs, values):
            env.set_wrapper_attr(name, value)

    def close_extras(self, **kwargs: Any) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None
        for env in self.envs:
            env.close()

    # ------------------------------------------------------------------ the epoch
    def _check_actions(self, actions: Any) -> np.ndarray:
        n = self.num_envs
        arr = np.asarray(actions)
        if arr.shape != (n,):
            raise ValueError(f"actions must hold one action per robot, shape ({n},), each {_ACTIONS}; got shape {arr.shape}")
        if isinstance(actions, (list, tuple)) or arr.dtype == object:  # the first that is not an integer is named
            for i, v in enumerate(actions if isinstance(actions, (list, tuple)) else arr):
                if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, np.integer)):
                    raise TypeError(f"actions[{i}] (robot {i}) must be {_ACTIONS}, got {v!r} of type {type(v).__name__}")
                if not 0 <= v <= 3:  # before the cast: 2**70 does not fit an int64
                    raise ValueError(f"actions[{i}] (robot {i}) must be {_ACTIONS}, got {v!r}")
            arr = arr.astype(np.int64)
        if not np.issubdtype(arr.dtype, np.integer):
            raise TypeError(f"actions must be {_ACTIONS} each (an integer array), got dtype {arr.dtype}: "
                            f"robot 0 got {arr[0].item()!r}")  # fmt: skip
        bad = np.flatnonzero((arr < 0) | (arr > 3))
        if bad.size:
            raise ValueError(f"actions[{bad[0]}] (robot {bad[0]}) must be {_ACTIONS}, got {arr[bad[0]].item()!r}"
                             + (f"; also {_robots(bad[1:])}" if bad.size > 1 else ""))  # fmt: skip
        return arr.astype(np.intp, copy=False)

    def _advance(self, active: np.ndarray, a: np.ndarray, everyone: bool) -> dict[int, str]:
        """Ramp the set-points of the ``active`` robots and roll out their epoch; the refusals, by robot."""
        target = self._action_setpoints[a]  # (k, nu)
        buf = self._buffers
        if everyone:  # the single env's ramp, on every row at once
            self._ramp.epoch_control(buf.setpoint, target, buf.control)
        else:
            control = np.empty((active.size, *buf.control.shape[1:]))
            buf.control[active] = self._ramp.epoch_control(buf.setpoint[active], target, control)
        buf.setpoint[slice(None) if everyone else active] = target
        for i in active:
            self._physics[i].epoch += 1
        if self._pool is None:
            self._roll(active)
        else:  # the calling thread runs the first share, the pool's threads the others
            groups = [g for g in np.array_split(active, self.nthread) if g.size]
            futures = [self._pool.submit(self._roll, g) for g in groups[1:]]
            self._roll(groups[0])
            for f in futures:
                f.result()
        refused: dict[int, str] = {}
        for i in active:
            try:
                self._physics[i].check(self._frame_skip)
            except SimulationError as e:
                refused[int(i)] = str(e)
        return refused

    def _roll(self, idx: np.ndarray) -> None:
        """One rollout of an epoch per robot in ``idx``, each on its own MjData (``BoxPhysics.roll``)."""
        for i in idx:
            self._physics[i].roll(self._frame_skip)

    def _post_process(self, idx: np.ndarray, everyone: bool) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
        """The samples, observations, rewards and utility terms of the robots ``idx``, as array operations."""
        first, config = self._physics[0], self._physics[0].config
        if config.sensor_noise:  # each robot's noise from its own generator, in the single env's order
            noise = np.stack([self.envs[i].np_random.standard_normal((config.n_samples, 15)) for i in idx])
        else:
            noise = None
        buf = self._buffers
        raw = buf.sensordata if everyone else buf.sensordata[idx]
        samples = buf.samples if everyone else buf.samples[idx]
        new = first.samples_of(raw, samples, noise)
        if not everyone:
            buf.samples[idx] = samples
        obs = epoch_observation(new)
        terms = utility_terms_batch(obs[:, 0], samples[:, :, 1:4], samples[:, :, 4:7], config.accel_scale)
        reward = terms["bumper"] + terms["motor_avg"] + terms["motor_inc"] + terms["accel"]
        return obs, reward, terms

    def _raise_refused(self, refused: dict[int, str], done: np.ndarray, resetting: np.ndarray) -> None:
        self._refused.update(refused)
        bad = sorted(refused)
        others = (f"{_robots(done)} completed this epoch (their physics and samples went on; this step's "
                  f"observations of them are not returned)" if done.size else "no other robot stepped")  # fmt: skip
        if resetting.size:
            others += f"; {_robots(resetting)} waited for their autoreset, which the next step still does"
        raise SimulationError(
            f"{_robots(bad)} of {self.num_envs}: {refused[bad[0]]}. The others: {others}. "
            f"step() is refused until {_robots(bad)} are reset: reset() (all robots), or "
            f"reset(options={{'reset_mask': mask}}) with {_robots(bad)} in the mask"
        )

