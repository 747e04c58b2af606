"""Observation wrappers for the paper's experiments: IR quantization (Fig. 6), sensor failure (Fig. 7),
and distractor channels (the weighting study, ``benchmarks.paper weighting``).

All work on any env with a 1-D ``Box`` observation; channels are named through
``env.unwrapped.channel_names`` where the env has them, or given as indices.
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import gymnasium as gym
import numpy as np
from gymnasium import spaces

__all__ = ["DistractorChannels", "QuantizeObservation", "SensorFailure", "ir_feature"]


def ir_feature(volts: np.ndarray) -> np.ndarray:
    """The authors' IR feature: 1 below 0.3 V (nothing in range), else log(V / 2) / log(0.15), in [0, 1].

    About 0 near a wall (2 V and above), 1 with nothing in range (0.3 V). Source: AUTHORS
    (eSMCs/eSMCs-Robotino), see ENVIRONMENT.md.
    """
    v = np.asarray(volts, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        x = np.log(np.maximum(v, 1e-12) / 2.0) / math.log(0.15)
    return np.clip(np.where(v < 0.3, 1.0, x), 0.0, 1.0)


def _resolve_channels(env: gym.Env, channels: Sequence[str | int] | str | int) -> list[int]:
    if not isinstance(env.observation_space, spaces.Box) or len(env.observation_space.shape) != 1:
        raise TypeError(f"needs a 1-D Box observation space, got {env.observation_space}")
    n = env.observation_space.shape[0]
    names = tuple(getattr(env.unwrapped, "channel_names", ()))
    if isinstance(channels, (str, int, np.integer)):
        channels = [channels]
    out: list[int] = []
    for c in channels:
        if isinstance(c, str):
            if c not in names:
                allowed = ", ".join(names) if names else "none (this env publishes no channel_names; use indices)"
                raise ValueError(f"unknown channel name {c!r}; allowed names: {allowed}")
            out.append(names.index(c))
        elif isinstance(c, (int, np.integer)) and not isinstance(c, bool):
            if not 0 <= int(c) < n:
                raise ValueError(f"channel index {c} out of range; allowed 0..{n - 1}")
            out.append(int(c))
        else:
            raise TypeError(f"a channel is a name or an index, got {c!r}")
    if not out:
        raise ValueError("channels must name at least one channel")
    if len(set(out)) != len(out):
        raise ValueError(f"channels name a channel twice: {list(channels)}")
    return out


class QuantizeObservation(gym.ObservationWrapper):
    """Quantize a group of channels to ``levels`` equal-width bins of a [0, 1] feature.

    The quantized channels carry the level index 0 .. levels-1 (as float32) and their bounds in the
    observation space become [0, levels - 1]; the other channels pass unchanged.

    The feature before binning is, per channel, ``"log"``: the authors' IR feature (see
    :func:`ir_feature`), or ``"linear"``: (value - low) / (high - low) from the channel's bounds.
    ``scale="auto"`` takes ``"log"`` for channels named IR*, ``"linear"`` for the rest, so
    ``QuantizeObservation(env, 3)`` gives the paper's 3-level IR input and
    ``QuantizeObservation(env, 3, channels=range(16))`` a fully discrete one for exact matching.

    :param env: env with a 1-D Box observation.
    :param levels: number of levels, at least 2.
    :param channels: names or indices; default: every channel named IR* (all channels if unnamed).
    :param scale: "auto", "log" or "linear".
    """

    def __init__(
        self,
        env: gym.Env,
        levels: int,
        channels: Sequence[str | int] | str | int | None = None,
        scale: str = "auto",
    ) -> None:
        if isinstance(levels, bool) or not isinstance(levels, (int, np.integer)) or levels < 2:
            raise ValueError(f"levels must be an integer of at least 2, got {levels!r}")
        if scale not in ("auto", "log", "linear"):
            raise ValueError(f'scale must be "auto", "log" or "linear", got {scale!r}')
        super().__init__(env)
        names = tuple(getattr(env.unwrapped, "channel_names", ()))
        if channels is None:
            channels = [n for n in names if n.startswith("IR")] or list(range(env.observation_space.shape[0]))
        self.levels = int(levels)
        self.channels = np.array(_resolve_channels(env, channels), dtype=np.intp)
        space = env.observation_space
        self._low = space.low[self.channels].astype(np.float64)
        self._span = (space.high[self.channels] - space.low[self.channels]).astype(np.float64)
        if scale == "auto":
            self._log = np.array([bool(names) and names[c].startswith("IR") for c in self.channels])
        else:
            self._log = np.full(len(self.channels), scale == "log")
        if not np.all(np.isfinite(self._span[~self._log])):
            raise ValueError("linear quantization needs finite bounds on every quantized channel")
        low, high = space.low.copy(), space.high.copy()
        low[self.channels], high[self.channels] = 0.0, self.levels - 1
        self.observation_space = spaces.Box(low, high, dtype=space.dtype)

    def feature(self, values: np.ndarray) -> np.ndarray:
        """The [0, 1] feature of the quantized channels' raw values."""
        lin = np.clip((values - self._low) / np.where(self._span > 0, self._span, 1.0), 0.0, 1.0)
        return np.where(self._log, ir_feature(values), lin)

    def observation(self, observation: np.ndarray) -> np.ndarray:
        obs = np.array(observation, dtype=self.observation_space.dtype, copy=True)
        x = self.feature(obs[self.channels].astype(np.float64))
        obs[self.channels] = np.minimum(np.floor(x * self.levels), self.levels - 1)
        return obs


class SensorFailure(gym.Wrapper):
    """Replace one channel between ``start`` and ``end`` simulated seconds (Fig. 7's failing IR1).

    The clock counts the simulated time of the steps taken through this wrapper, ``env.unwrapped.dt``
    per step (1 if the env has no ``dt``), over the wrapper's whole life, across episode resets
    unless ``per_episode=True``. A step whose clock lies in [start, end) is a failed step.

    :param env: env with a 1-D Box observation.
    :param channel: name (e.g. "IR1") or index.
    :param start: start of the failure in simulated seconds (>= 0).
    :param end: end of the failure in simulated seconds (> start).
    :param mode: "random": uniform values between the channel's bounds, from the wrapper's own
        generator (seeded by ``reset(seed=...)``); "stuck": the last reading before the failure;
        "zero": 0 (clipped into the bounds).
    :param per_episode: restart the clock at every reset.
    """

    MODES = ("random", "stuck", "zero")

    def __init__(
        self,
        env: gym.Env,
        channel: str | int,
        start: float,
        end: float,
        mode: str = "random",
        per_episode: bool = False,
    ) -> None:
        if mode not in self.MODES:
            raise ValueError(f"mode must be one of {self.MODES}, got {mode!r}")
        if not (math.isfinite(start) and math.isfinite(end)) or start < 0:
            raise ValueError(f"start must be a finite number of seconds >= 0, got start={start!r}, end={end!r}")
        if end <= start:
            raise ValueError(f"the failure window must end after it starts: got start={start} s, end={end} s")
        super().__init__(env)
        (self.channel,) = _resolve_channels(env, channel)
        self.start, self.end, self.mode, self.per_episode = float(start), float(end), mode, per_episode
        self.step_seconds = float(getattr(env.unwrapped, "dt", 1.0))
        box = env.observation_space
        self._low, self._high = float(box.low[self.channel]), float(box.high[self.channel])
        if mode == "random" and not (math.isfinite(self._low) and math.isfinite(self._high)):
            raise ValueError("mode='random' needs finite bounds on the failing channel")
        self.elapsed = 0.0  # simulated seconds through this wrapper
        self._last_good = 0.0
        self._rng = np.random.default_rng()

    @property
    def failing(self) -> bool:
        """Whether the next step falls inside the failure window."""
        return self.start <= self.elapsed < self.end

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        if seed is not None:  # a stream of its own, apart from the env's (seeded with the same seed)
            self._rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(0x5F41,)))
        if self.per_episode:
            self.elapsed = 0.0
        obs, info = self.env.reset(seed=seed, options=options)
        self._last_good = float(obs[self.channel])
        info["sensor_failure"] = False
        return obs, info

    def step(self, action: Any):
        failing = self.failing
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.elapsed += self.step_seconds
        if failing:
            obs = np.array(obs, copy=True)
            if self.mode == "random":
                obs[self.channel] = self._rng.uniform(self._low, self._high)
            elif self.mode == "stuck":
                obs[self.channel] = self._last_good
            else:
                obs[self.channel] = np.clip(0.0, self._low, self._high)
        else:
            self._last_good = float(obs[self.channel])
        info["sensor_failure"] = failing
        return obs, reward, terminated, truncated, info


class DistractorChannels(gym.ObservationWrapper):
    """Append ``n`` channels of pure noise: irrelevant variance for the matching metrics to ignore.

    Each distractor is drawn anew every step, independent of everything else: uniform on [0, 1]
    (``distribution="uniform"``, the channel's whole Box range, so after a bounds scaler it varies as
    much as any channel can), or a normal with mean 0.5 and sigma 1/6 clipped to [0, 1]
    (``"normal"``). The generator is the wrapper's own, seeded by ``reset(seed=...)`` apart from the
    env's streams. The appended channels are named ``D1 .. Dn`` in :attr:`channel_names`.

    :param env: env with a 1-D Box observation.
    :param n: number of distractor channels, at least 1.
    :param distribution: "uniform" or "normal".
    """

    DISTRIBUTIONS = ("uniform", "normal")

    def __init__(self, env: gym.Env, n: int, distribution: str = "uniform") -> None:
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            raise ValueError(f"n must be an integer of at least 1, got {n!r}")
        if distribution not in self.DISTRIBUTIONS:
            raise ValueError(f"distribution must be one of {self.DISTRIBUTIONS}, got {distribution!r}")
        space = env.observation_space
        if not isinstance(space, spaces.Box) or len(space.shape) != 1:
            raise TypeError(f"needs a 1-D Box observation space, got {space}")
        super().__init__(env)
        self.n, self.distribution = int(n), distribution
        names = tuple(getattr(env.unwrapped, "channel_names", ())) or tuple(f"ch{i}" for i in range(space.shape[0]))
        self.channel_names = names + tuple(f"D{i + 1}" for i in range(self.n))
        self.observation_space = spaces.Box(np.concatenate([space.low, np.zeros(self.n, space.dtype)]),
                                            np.concatenate([space.high, np.ones(self.n, space.dtype)]), dtype=space.dtype)
        self._rng = np.random.default_rng()

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        if seed is not None:  # a stream of its own, apart from the env's (seeded with the same seed)
            self._rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(0xD157,)))
        return super().reset(seed=seed, options=options)

    def observation(self, observation: np.ndarray) -> np.ndarray:
        if self.distribution == "uniform":
            extra = self._rng.uniform(0.0, 1.0, self.n)
        else:
            extra = np.clip(self._rng.normal(0.5, 1.0 / 6.0, self.n), 0.0, 1.0)
        return np.concatenate([np.asarray(observation), extra.astype(self.observation_space.dtype)])
