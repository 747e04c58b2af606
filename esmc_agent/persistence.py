"""Save and load: plain data only, a zip of ``meta.json`` and ``arrays.npz`` (loaded with allow_pickle=False)."""

from __future__ import annotations

import io
import json
import platform
import zipfile
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from .config import ESMCConfig

if TYPE_CHECKING:
    from .agent import ESMCAgent

FORMAT = "esmc_agent"
FORMAT_VERSION = 1


def save(agent: ESMCAgent, path: str) -> None:
    """:param agent: the agent. :param path: the zip file to write."""
    from . import __version__

    if agent._decision is not None:
        raise RuntimeError("save() between act() and observe(): observe the step first")
    obs_space = agent.observation_space
    arrays: dict[str, np.ndarray] = {"obs_low": np.asarray(obs_space.low), "obs_high": np.asarray(obs_space.high),
                                     "memory/sizes": agent.memory.sizes}
    arrays.update({f"scaler/{k}": v for k, v in agent._scaler.state().items()})
    for m, block in enumerate(agent.memory.blocks):
        arrays.update({f"block{m}/{k}": v for k, v in block.state().items()})
    arrays.update({f"corr/{k}": v for k, v in agent._windows.state().items()})
    log_arrays, log_info = agent.log.state()
    arrays.update(log_arrays)
    meta = {
        "format": FORMAT, "format_version": FORMAT_VERSION,
        "versions": {"esmc_agent": __version__, "numpy": np.__version__, "gymnasium": gym.__version__,
                     "python": platform.python_version()},
        "config": agent.config.to_dict(),
        "spaces": {"obs_shape": list(obs_space.shape), "obs_dtype": str(obs_space.dtype),
                   "n_moves": agent.n_moves, "action_start": agent._start},
        "channel_names": list(agent.channel_names), "action_names": list(agent.action_names),
        "num_timesteps": agent.num_timesteps, "env_seeded": agent._env_seeded,
        "memory": {"u_sum": agent.memory.u_sum, "u_count": agent.memory.u_count},
        "rng": agent._rng.bit_generator.state, "eval_rng": agent._eval_rng.bit_generator.state,
        "context": agent._ctx.state(), "eval_contexts": [c.state() for c in agent._eval.contexts],
        "log_info": log_info,
    }
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("meta.json", json.dumps(meta))
        z.writestr("arrays.npz", buf.getvalue())


def load(cls: type[ESMCAgent], path: str, env: gym.Env | None, utility_fn: Any) -> ESMCAgent:
    """:param cls: the agent class. :param path: the file. :param env: env or None. :param utility_fn: or None.
    :return: the agent."""
    from .agent import _names
    from .context import Context

    with zipfile.ZipFile(path) as z:
        meta = json.loads(z.read("meta.json"))
        if meta.get("format") != FORMAT or meta.get("format_version") != FORMAT_VERSION:
            raise ValueError(f"{path} is not an esmc_agent save of format version {FORMAT_VERSION} "
                             f"(found {meta.get('format')!r} version {meta.get('format_version')!r})")
        with np.load(io.BytesIO(z.read("arrays.npz")), allow_pickle=False) as npz:
            arrays = {k: npz[k] for k in npz.files}
    sp = meta["spaces"]
    obs_space = spaces.Box(arrays["obs_low"], arrays["obs_high"], tuple(sp["obs_shape"]), np.dtype(sp["obs_dtype"]))
    action_space = spaces.Discrete(sp["n_moves"], start=sp["action_start"])
    if env is not None:
        eo, ea = env.observation_space, env.action_space
        if not (isinstance(eo, spaces.Box) and eo.shape == obs_space.shape and np.array_equal(eo.low, obs_space.low)
                and np.array_equal(eo.high, obs_space.high)):
            raise ValueError(f"env's observation space {eo!r} differs from the saved {obs_space!r}")
        if ea != action_space:
            raise ValueError(f"env's action space {ea!r} differs from the saved {action_space!r}")
    agent = cls.__new__(cls)
    agent._setup(ESMCConfig(**meta["config"]), obs_space, action_space, meta["channel_names"], meta["action_names"])
    agent.env, agent.utility_fn = env, utility_fn
    if env is not None and _names(env, "channel_names") not in (None, tuple(meta["channel_names"])):
        raise ValueError("env's channel_names differ from the saved ones")
    agent._scaler.set_state({"low": arrays["scaler/low"], "high": arrays["scaler/high"]})
    agent.memory.sizes = arrays["memory/sizes"].astype(np.int64)
    agent.memory.u_sum, agent.memory.u_count = meta["memory"]["u_sum"], meta["memory"]["u_count"]
    for m, block in enumerate(agent.memory.blocks):
        block.set_state({k: arrays[f"block{m}/{k}"] for k in block.FIELDS})
    agent._windows.set_state({k[5:]: v for k, v in arrays.items() if k.startswith("corr/")})
    agent.log.set_state(arrays, meta["log_info"])
    agent.num_timesteps, agent._env_seeded = meta["num_timesteps"], meta["env_seeded"]
    agent._rng.bit_generator.state = meta["rng"]
    agent._eval_rng.bit_generator.state = meta["eval_rng"]
    agent._ctx.set_state(meta["context"])
    agent._eval.contexts = []
    for state in meta["eval_contexts"]:
        ctx = Context(agent.memory.S, agent.config.history, agent.n_moves)
        ctx.set_state(state)
        agent._eval.contexts.append(ctx)
    return agent
