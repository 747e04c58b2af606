"""Model-free episodic control (MFEC; Blundell et al. 2016, "Model-Free Episodic Control",
arXiv:1606.04460), the eSMC's nearest relative among learning-speed baselines: both act from a memory of
what happened near the current observation, without gradients.

The method, as the paper defines it:

- a fixed random projection ``phi(o) = A o`` (A drawn once from a standard Gaussian) makes the key of
  an observation;
- one table Q^EC(., a) per action holds (key, value) pairs. Its estimate at a key is the stored value
  where that key is stored, else the mean value of the ``k`` = 11 nearest stored keys (Euclidean);
- the agent acts epsilon-greedily on these estimates;
- the return that followed a step is written back: where (key, a) is stored, its value becomes the
  larger of the two (``max``), else the pair is added; a full table replaces its least recently used
  pair.

What we chose, because RobotinoBox episodes are 9,600 epochs (80 minutes) long and a comparison run of
1,200 or 9,600 steps may never see one end:

- **a windowed discounted return.** The paper writes back the return of the episode's rest once the
  episode ends. Here step t's value is ``R_t = sum_{j=0}^{H-1} gamma^j r_{t+j}``, written back as soon as
  its window of ``horizon`` = H steps has been observed (H steps later), with gamma = 0.99 (SB3 DQN's
  discount) and H = 460, where gamma^H < 0.01: the rewards beyond the window would weigh less than 1 %
  of the first. When an episode ends (terminated or truncated), the steps still waiting are written
  back with the return of the episode's rest (the window cut at the episode's end), as in the paper.
  Learning that stops at a budget writes back nothing more: a checkpoint of a long run holds the same
  table as a run of that budget, so MFEC has no schedule (``schedule-free`` in the comparison);
- a table without any pair estimates +inf, so each action is tried before its estimates are compared;
  ties (among +inf, or equal values) are broken by the agent's generator;
- epsilon = 0.005 and a projection to 64 dimensions are the paper's Atari settings (also the defaults
  of public reimplementations); the observation is projected raw, as the paper projects raw pixels;
- capacity 1,000,000 pairs per action (the paper's), which no comparison run reaches (50,000 steps).

SB3-shaped: ``learn(total_timesteps, callback=None)``, ``predict(obs, state=None, episode_start=None,
deterministic=False) -> (action, state)``, ``save(path)``, ``MFECAgent.load(path)``. The saved zip holds
the parameters (JSON) and the projection and tables (npz); the steps not yet written back are not saved
(a frozen model does not learn).
"""

from __future__ import annotations

import io
import json
import zipfile
from collections import deque
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

FORMAT = 1


@dataclass(frozen=True)
class MFECConfig:
    """MFEC's parameters (the paper's where marked, ours otherwise; see the module docstring)."""

    k: int = 11  # nearest neighbours of an estimate (paper)
    epsilon: float = 0.005  # epsilon-greedy (paper, Atari)
    dims: int = 64  # random projection's dimension (paper, Atari)
    gamma: float = 0.99  # discount (ours: SB3 DQN's)
    horizon: int = 460  # write-back window in steps (ours: gamma^460 < 0.01)
    capacity: int = 1_000_000  # pairs per action (paper)
    seed: int | None = None

    def __post_init__(self) -> None:
        for name in ("k", "dims", "horizon", "capacity"):
            if not isinstance(getattr(self, name), int) or getattr(self, name) < 1:
                raise ValueError(f"{name} must be a positive integer, got {getattr(self, name)!r}")
        if not 0.0 <= self.epsilon <= 1.0:
            raise ValueError(f"epsilon must be in [0, 1], got {self.epsilon!r}")
        if not 0.0 < self.gamma <= 1.0:
            raise ValueError(f"gamma must be in (0, 1], got {self.gamma!r}")

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


class EpisodicTable:
    """Q^EC(., a) for one action: keys (n, dims), values (n,), and when each pair was last used."""

    def __init__(self, dims: int, capacity: int) -> None:
        self.capacity = int(capacity)
        size = min(1024, self.capacity)
        self.keys = np.zeros((size, dims))
        self.values = np.zeros(size)
        self.norms = np.zeros(size)  # |key|^2, for the distances as one matrix-vector product
        self.used = np.zeros(size, dtype=np.int64)
        self.n = 0

    def _distances(self, key: np.ndarray) -> np.ndarray:
        n = self.n
        return self.norms[:n] - 2.0 * (self.keys[:n] @ key) + key @ key

    def _exact(self, key: np.ndarray, d2: np.ndarray) -> int | None:
        """The index where ``key`` itself is stored, else None."""
        i = int(np.argmin(d2))
        return i if np.array_equal(self.keys[i], key) else None

    def estimate(self, key: np.ndarray, k: int, t: int) -> float:
        """The stored value at ``key``, else the mean of its ``k`` nearest pairs' values (+inf: empty)."""
        if self.n == 0:
            return float("inf")
        d2 = self._distances(key)
        i = self._exact(key, d2)
        if i is not None:
            self.used[i] = t
            return float(self.values[i])
        kk = min(k, self.n)
        idx = np.argpartition(d2, kk - 1)[:kk] if kk < self.n else np.arange(self.n)
        self.used[idx] = t
        return float(self.values[idx].mean())

    def write(self, key: np.ndarray, value: float, t: int) -> None:
        """``max`` into a stored key, else add the pair (replacing the least recently used one if full)."""
        if self.n:
            i = self._exact(key, self._distances(key))
            if i is not None:
                self.values[i] = max(self.values[i], value)
                self.used[i] = t
                return
        if self.n < self.capacity:
            if self.n == len(self.values):
                grow = min(2 * self.n, self.capacity)
                self.keys = np.concatenate([self.keys, np.zeros((grow - self.n, self.keys.shape[1]))])
                for name in ("values", "norms", "used"):
                    a = getattr(self, name)
                    setattr(self, name, np.concatenate([a, np.zeros(grow - self.n, a.dtype)]))
            i = self.n
            self.n += 1
        else:
            i = int(np.argmin(self.used))
        self.keys[i], self.values[i], self.norms[i], self.used[i] = key, value, key @ key, t

    def arrays(self) -> dict[str, np.ndarray]:
        return {"keys": self.keys[: self.n], "values": self.values[: self.n], "used": self.used[: self.n]}


class MFECAgent:
    """MFEC on a Gymnasium env with a ``Discrete`` action space and a ``Box`` observation (flattened).

    :param env: the env (learning resets it with ``seed`` first); None for a loaded, frozen agent.
    :param seed: seeds the projection, the epsilon-greedy draws and the first reset.
    """

    def __init__(self, env: Any, config: MFECConfig | None = None, *, obs_dim: int | None = None,
                 n_actions: int | None = None, action_start: int = 0, **kwargs: Any) -> None:
        self.config = config if config is not None else MFECConfig(**kwargs)
        self.env = env
        if env is not None:
            obs_dim = int(np.prod(env.observation_space.shape))
            n_actions, action_start = int(env.action_space.n), int(env.action_space.start)
        if obs_dim is None or n_actions is None:
            raise ValueError("MFECAgent needs an env, or obs_dim and n_actions")
        self.obs_dim, self.n_actions, self.action_start = obs_dim, n_actions, action_start
        c = self.config
        self.projection = np.random.default_rng([0 if c.seed is None else c.seed, 0]).standard_normal((c.dims, obs_dim))
        self.rng = np.random.default_rng([0 if c.seed is None else c.seed, 1])
        self.tables = [EpisodicTable(c.dims, c.capacity) for _ in range(n_actions)]
        self.powers = c.gamma ** np.arange(c.horizon)
        self.pending: deque[tuple[np.ndarray, int, float]] = deque()
        self.t = 0  # env steps learned
        self.num_timesteps = 0
        self._obs = None

    # ------------------------------------------------------------------------------ acting
    def key(self, observation: Any) -> np.ndarray:
        return self.projection @ np.asarray(observation, dtype=np.float64).reshape(-1)

    def q_values(self, key: np.ndarray) -> np.ndarray:
        return np.array([table.estimate(key, self.config.k, self.t) for table in self.tables])

    def _greedy(self, q: np.ndarray, rng: np.random.Generator | None) -> int:
        best = np.flatnonzero(q == q.max())
        return int(best[0] if rng is None or best.size == 1 else rng.choice(best))

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = False) -> tuple[np.int64, Any]:
        """Greedy on the estimates (ties: the first action) with ``deterministic``, else epsilon-greedy
        with random tie-breaks; learns nothing."""
        q = self.q_values(self.key(observation))
        if deterministic:
            a = self._greedy(q, None)
        elif self.rng.random() < self.config.epsilon:
            a = int(self.rng.integers(self.n_actions))
        else:
            a = self._greedy(q, self.rng)
        return np.int64(a + self.action_start), state

    # ---------------------------------------------------------------------------- learning
    def _write_back(self, partial: bool = False) -> None:
        """Write the oldest waiting step's windowed return back (all of them, cut at the episode's end,
        with ``partial``)."""
        while self.pending and (partial or len(self.pending) >= self.config.horizon):
            rewards = np.fromiter((r for _, _, r in self.pending), float, count=min(len(self.pending),
                                                                                   self.config.horizon))
            key, a, _ = self.pending.popleft()
            self.tables[a].write(key, float(rewards @ self.powers[: rewards.size]), self.t)

    def learn(self, total_timesteps: int, callback: Callable[[np.ndarray, float], None] | None = None) -> MFECAgent:
        """Act and learn for ``total_timesteps`` env steps (the first call resets the env with the seed);
        ``callback(obs, reward)`` after every step, with the observation after it."""
        if self.env is None:
            raise ValueError("a loaded MFECAgent has no env to learn on")
        if self._obs is None:
            self._obs, _ = self.env.reset(seed=self.config.seed)
        for _ in range(int(total_timesteps)):
            key = self.key(self._obs)
            q = self.q_values(key)
            a = int(self.rng.integers(self.n_actions)) if self.rng.random() < self.config.epsilon else self._greedy(q, self.rng)
            obs, reward, terminated, truncated, _ = self.env.step(a + self.action_start)
            self.t += 1
            self.num_timesteps += 1
            self.pending.append((key, a, float(reward)))
            self._write_back(partial=terminated or truncated)
            if callback is not None:
                callback(obs, float(reward))
            self._obs = obs
            if terminated or truncated:
                self._obs, _ = self.env.reset()
        return self

    def table_sizes(self) -> list[int]:
        return [t.n for t in self.tables]

    # ------------------------------------------------------------------------------ saving
    def save(self, path: str | Path) -> None:
        """A zip: ``params.json`` (format, config, sizes, steps) and ``tables.npz`` (projection, tables)."""
        arrays = {"projection": self.projection}
        for a, table in enumerate(self.tables):
            arrays.update({f"{name}{a}": v for name, v in table.arrays().items()})
        buf = io.BytesIO()
        np.savez(buf, **arrays)
        params = {"format": FORMAT, "config": self.config.to_dict(), "obs_dim": self.obs_dim,
                  "n_actions": self.n_actions, "action_start": self.action_start, "t": self.t}
        with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
            z.writestr("params.json", json.dumps(params, indent=1))
            z.writestr("tables.npz", buf.getvalue())

    @classmethod
    def load(cls, path: str | Path, env: Any = None, seed: int | None = None) -> MFECAgent:
        """The saved agent, frozen unless ``env`` is given; ``seed`` seeds its epsilon-greedy draws (default
        the saved seed's generator, from its start)."""
        with zipfile.ZipFile(path) as z:
            params = json.loads(z.read("params.json"))
            data = np.load(io.BytesIO(z.read("tables.npz")))
            arrays = {k: data[k] for k in data.files}
        if params.get("format") != FORMAT:
            raise ValueError(f"{path}: MFEC format {params.get('format')!r}, this code reads {FORMAT}")
        agent = cls(env, MFECConfig(**params["config"]), obs_dim=params["obs_dim"], n_actions=params["n_actions"],
                    action_start=params["action_start"])
        agent.projection, agent.t = arrays["projection"], int(params["t"])
        for a, table in enumerate(agent.tables):
            keys = arrays[f"keys{a}"]
            table.n = len(keys)
            size = max(len(keys), 1)
            table.keys = np.zeros((size, keys.shape[1]))
            table.keys[: table.n] = keys
            table.values = np.zeros(size)
            table.values[: table.n] = arrays[f"values{a}"]
            table.used = np.zeros(size, np.int64)
            table.used[: table.n] = arrays[f"used{a}"]
            table.norms = np.einsum("ij,ij->i", table.keys, table.keys)
        if seed is not None:
            agent.rng = np.random.default_rng(seed)
        return agent
