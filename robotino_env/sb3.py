"""A Stable-Baselines3 ``VecEnv`` over a Gymnasium vector env: SB3 trains on RobotinoBoxVectorEnv.

SB3 takes its own ``VecEnv`` and refuses Gymnasium's ``VectorEnv`` (DLR-RM/stable-baselines3 issues
1608 and 1745). :class:`SB3VecEnv` speaks SB3's conventions over any Gymnasium vector env with the
next-step autoreset (``gym.make_vec("RobotinoBox-v4", N)``, with vector wrappers or
``robotino_env.wrappers.PerRobot`` on it):

- ``reset()`` returns the observations alone (infos in ``reset_infos``), seeded by ``seed()`` /
  ``first_seeds`` once; ``step_wait()`` returns ``(obs, rewards, dones, infos)``, rewards float32
  (as DummyVecEnv's buffer), ``infos`` a list of one dict per robot (the single env's keys);
- a robot whose episode ended is reset in the same step (``reset(options={"reset_mask": ...})`` of the
  vector env, unseeded, as DummyVecEnv's ``env.reset()``): its info holds ``terminal_observation``, and
  ``TimeLimit.truncated`` is set as DummyVecEnv sets it;
- ``monitor=True`` (default) adds ``info["episode"] = {"r", "l", "t"}`` at an episode's end, as
  ``VecMonitor`` does, and ``env_is_wrapped(Monitor)`` says True, so ``evaluate_policy`` reads them.

In ``robotino_env`` (behind the ``baselines`` extra, which brings SB3) rather than in ``benchmarks``:
it is the env's interface to SB3 for any user, and needs nothing of the benchmarks.
"""

from __future__ import annotations

import time
from copy import deepcopy
from typing import Any, Sequence

import gymnasium as gym
import numpy as np

try:
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices
except ImportError as e:  # pragma: no cover - the baselines extra is missing
    raise ImportError("robotino_env.sb3 needs Stable-Baselines3: pip install 'robotino-esmc[baselines]'") from e

from robotino_env.wrappers import robot_info

__all__ = ["SB3VecEnv"]


class SB3VecEnv(VecEnv):
    """SB3's ``VecEnv`` over a Gymnasium vector env (see the module docstring).

    :param env: a Gymnasium vector env with ``AutoresetMode.NEXT_STEP``.
    :param first_seeds: the seeds of the first ``reset()`` that comes without ``seed()`` (SB3's
        ``learn()`` resets unseeded), one per robot; e.g. ``[s + 1000 * i for i in range(n)]``, the
        comparison's first seeds.
    :param monitor: add VecMonitor's episode statistics to the infos.
    """

    def __init__(self, env: gym.vector.VectorEnv, first_seeds: Sequence[int] | None = None, monitor: bool = True) -> None:
        if not isinstance(env, gym.vector.VectorEnv):
            raise TypeError(
                f"SB3VecEnv takes a Gymnasium vector env (gym.make_vec(id, num_envs=N)), got {type(env).__name__}, "
                f"which is not one; for a single env use gym.make_vec(id, num_envs=1), or SB3's "
                f"DummyVecEnv([lambda: env])"
            )
        mode = env.metadata.get("autoreset_mode")
        if mode is not gym.vector.AutoresetMode.NEXT_STEP:
            raise ValueError(f"SB3VecEnv needs a vector env with the next-step autoreset, got {mode!r}")
        if first_seeds is not None and len(first_seeds) != env.num_envs:
            raise ValueError(f"first_seeds needs one seed per robot ({env.num_envs}), got {len(first_seeds)}")
        self.venv = env
        self._first_seeds = None if first_seeds is None else [int(s) for s in first_seeds]
        self.monitor = bool(monitor)
        super().__init__(env.num_envs, env.single_observation_space, env.single_action_space)
        self.metadata = {**env.metadata, **self.metadata}
        n = env.num_envs
        self._actions: np.ndarray | None = None
        self.episode_returns = np.zeros(n, dtype=np.float32)
        self.episode_lengths = np.zeros(n, dtype=np.int32)
        self.t_start = time.time()

    # ------------------------------------------------------------------ SB3 API
    def reset(self):
        seeds = self._seeds
        if all(s is None for s in seeds) and self._first_seeds is not None:
            seeds = self._first_seeds
        self._first_seeds = None
        options = self._options
        if any(o != options[0] for o in options):
            raise ValueError("the vector env takes one options dict for every robot; set_options() gave them different ones")
        obs, infos = self.venv.reset(seed=list(seeds), options=deepcopy(options[0]) or None)
        self.reset_infos = [robot_info(infos, i) for i in range(self.num_envs)]
        self._reset_seeds()
        self._reset_options()
        self.episode_returns[:] = 0
        self.episode_lengths[:] = 0
        return np.array(obs, copy=True)

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self):
        if self._actions is None:
            raise RuntimeError("step_wait() without step_async()")
        actions, self._actions = self._actions, None
        obs, rewards, terminated, truncated, infos = self.venv.step(actions)
        obs = np.array(obs, copy=True)
        rewards = np.asarray(rewards, dtype=np.float32)
        dones = np.logical_or(terminated, truncated)
        out = [robot_info(infos, i) for i in range(self.num_envs)]
        for i, info in enumerate(out):
            info["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
        if self.monitor:
            self.episode_returns += rewards
            self.episode_lengths += 1
        if dones.any():
            done = np.flatnonzero(dones)
            for i in done:
                out[i]["terminal_observation"] = obs[i].copy()
                if self.monitor:
                    out[i]["episode"] = {"r": self.episode_returns[i], "l": self.episode_lengths[i],
                                         "t": round(time.time() - self.t_start, 6)}  # fmt: skip
                    self.episode_returns[i], self.episode_lengths[i] = 0, 0
            new, reset_infos = self.venv.reset(options={"reset_mask": dones})
            for i in done:  # the same step's reset, as DummyVecEnv's
                obs[i] = new[i]
                self.reset_infos[i] = robot_info(reset_infos, i)
        return obs, rewards, dones, out

    def close(self) -> None:
        self.venv.close()

    def get_images(self) -> Sequence[np.ndarray | None]:
        frames = self.venv.render()
        return [None] * self.num_envs if frames is None else list(frames)

    # ------------------------------------------------------------------ attributes of the robots
    def _robots(self, indices: VecEnvIndices) -> list[Any]:
        base = self.venv.unwrapped
        robots = getattr(base, "envs", None)
        if robots is None:
            raise AttributeError(f"{type(base).__name__} has no per-robot envs to read attributes from")
        return [robots[i] for i in self._get_indices(indices)]

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        if attr_name == "render_mode":
            return [self.venv.render_mode for _ in self._get_indices(indices)]
        return [getattr(r, attr_name) for r in self._robots(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        for r in self._robots(indices):
            setattr(r, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices: VecEnvIndices = None, **method_kwargs) -> list[Any]:
        return [getattr(r, method_name)(*method_args, **method_kwargs) for r in self._robots(indices)]

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        """True for SB3's ``Monitor`` where ``monitor=True`` (the infos carry its statistics), for
        Gymnasium's ``TimeLimit`` where the vector env applies a time limit (``max_episode_steps``),
        and for a wrapper class some robot's wrapper chain holds; else False."""
        limited = getattr(self.venv.unwrapped, "max_episode_steps", None) is not None
        if (wrapper_class is Monitor and self.monitor) or (wrapper_class is gym.wrappers.TimeLimit and limited):
            return [True for _ in self._get_indices(indices)]
        robots = getattr(self.venv.unwrapped, "envs", None)
        if robots is None:
            return [False for _ in self._get_indices(indices)]
        return [_wraps(robots[i], wrapper_class) for i in self._get_indices(indices)]


def _wraps(env: gym.Env, wrapper_class: type[gym.Wrapper]) -> bool:
    while isinstance(env, gym.Wrapper):
        if isinstance(env, wrapper_class):
            return True
        env = env.env
    return False
