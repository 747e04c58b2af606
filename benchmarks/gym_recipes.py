"""The eSMC agent on standard Gymnasium envs with their standard rewards and ``utility="scaled"``, against a
uniformly random policy and against the best any 2-step planner could do with that utility.

For each env and seed: the agent learns online for ``--steps`` env steps; we report the mean episode
length of the episodes that end in the last third of learning, and of ``--eval-episodes`` frozen episodes
(``predict``, drawing as in learning) after it. The random policy plays ``--steps`` steps on the same env
seed. The look-ahead oracle (``--oracle``) tries every movement sequence of T steps in a copy of the env,
scores it with the same utility (-1 at a termination, the same for every other step, as ``"scaled"``
makes of these rewards) and takes the first movement of a random best one: what a T = 2 planner with
perfect predictions would do. Episode length is better longer for CartPole-v1 (max 500) and shorter for
Acrobot-v1 (steps to swing up; truncated at 500) and MountainCar-v0 (steps to the flag; truncated at 200).

    python -m benchmarks.gym_recipes                 # CartPole-v1, Acrobot-v1 (5 seeds), MountainCar-v0 (3)
    python -m benchmarks.gym_recipes --quick         # a smoke run: tiny budget, one seed, no files but results/

Writes ``results/gym_recipes/runs.csv`` (one row per env, policy and seed), ``summary.md`` (the table it
prints) and ``versions.json``.
"""

from __future__ import annotations

import argparse
import copy
import itertools
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import gymnasium as gym
import numpy as np

from benchmarks.common import library_versions, write_json, write_text
from esmc_agent import ESMCAgent

#: env id -> (seeds, "longer" or "shorter" is better)
ENVS = {"CartPole-v1": (5, "longer"), "Acrobot-v1": (5, "shorter"), "MountainCar-v0": (3, "shorter")}


@dataclass
class Args:
    """The arguments (``--help`` lists them)."""

    envs: list[str] = field(default_factory=lambda: list(ENVS))
    steps: int = 5000  # learning budget per run (env steps)
    eval_episodes: int = 5  # frozen episodes after learning
    utility: str = "scaled"
    exploration: str = "momentum"
    oracle: int = 2  # look-ahead of the oracle (0: none)
    oracle_steps: int = 3000  # env steps of each oracle run
    seeds: int | None = None  # None: ENVS' count per env
    out: str = "results/gym_recipes"
    quick: bool = False


def episode_lengths(terminated: np.ndarray, truncated: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:return: (lengths, index of the last step) of the episodes that ended."""
    ends = np.flatnonzero(terminated | truncated)
    return np.diff(np.r_[-1, ends]), ends


def run_agent(env_id: str, seed: int, a: Args) -> dict:
    env = gym.make(env_id)
    agent = ESMCAgent(env, utility=a.utility, exploration=a.exploration, seed=seed).learn(a.steps)
    log = agent.log.as_arrays()
    lengths, ends = episode_lengths(log["terminated"], log["truncated"])
    late = lengths[ends >= a.steps - a.steps // 3]
    eval_env = gym.make(env_id)
    frozen = []
    for i in range(a.eval_episodes):
        obs, _ = eval_env.reset(seed=10_000 + 100 * seed + i)
        start, n, done = True, 0, False
        while not done:
            action, _ = agent.predict(obs, episode_start=np.array([start]))
            obs, _, term, trunc, _ = eval_env.step(int(action))
            start, n, done = False, n + 1, term or trunc
        frozen.append(n)
    return {"episodes": len(lengths), "mean_length": lengths.mean() if len(lengths) else np.nan,
            "late_length": late.mean() if len(late) else np.nan,
            "frozen_length": np.mean(frozen) if frozen else np.nan, "reached": int(log["terminated"].sum())}


def run_random(env_id: str, seed: int, steps: int) -> dict:
    env = gym.make(env_id)
    env.reset(seed=seed)
    env.action_space.seed(seed)
    term_, trunc_ = np.zeros(steps, bool), np.zeros(steps, bool)
    for t in range(steps):
        _, _, term_[t], trunc_[t], _ = env.step(env.action_space.sample())
        if term_[t] or trunc_[t]:
            env.reset()
    lengths, _ = episode_lengths(term_, trunc_)
    m = lengths.mean() if len(lengths) else np.nan
    return {"episodes": len(lengths), "mean_length": m, "late_length": m, "frozen_length": np.nan,
            "reached": int(term_.sum())}


def run_oracle(env_id: str, seed: int, horizon: int, steps: int) -> dict:
    """T-step look-ahead in a copy of the env: the first movement of a random sequence of the highest
    utility (-1 at a termination within T steps, 0 otherwise)."""
    env = gym.make(env_id)
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    core, limit = env.unwrapped, env.spec.max_episode_steps
    n_moves = int(env.action_space.n)
    sequences = list(itertools.product(range(n_moves), repeat=horizon))
    term_, trunc_ = np.zeros(steps, bool), np.zeros(steps, bool)
    n = 0
    for t in range(steps):
        scores = []
        for seq in sequences:
            sim = copy.deepcopy(core)
            u = 0.0
            for m in seq:
                if sim.step(m)[2]:
                    u = -1.0
                    break
            scores.append(u)
        best = [seq[0] for seq, s in zip(sequences, scores) if s == max(scores)]
        _, _, term_[t], _, _ = env.step(int(best[rng.integers(len(best))]))
        n += 1
        trunc_[t] = not term_[t] and n >= limit
        if term_[t] or trunc_[t]:
            env.reset()
            n = 0
    lengths, _ = episode_lengths(term_, trunc_)
    m = lengths.mean() if len(lengths) else np.nan
    return {"episodes": len(lengths), "mean_length": m, "late_length": m, "frozen_length": np.nan,
            "reached": int(term_.sum())}


def summary(rows: list[dict], a: Args) -> str:
    lines = [f"eSMC agent, utility={a.utility!r}, exploration={a.exploration!r}, {a.steps} learning steps; "
             f"mean episode length over seeds (min-max); late = episodes ending in the last third of learning, "
             f"frozen = {a.eval_episodes} predict() episodes after it",
             "", "| env | better | policy | seeds | late (learning) | frozen | episodes reaching `terminated` |",
             "|---|---|---|---|---|---|---|"]
    for env_id in a.envs:
        for policy in ("esmc", "random", f"oracle T={a.oracle}"):
            rs = [r for r in rows if r["env"] == env_id and r["policy"] == policy]
            if not rs:
                continue
            late, frozen = np.array([r["late_length"] for r in rs]), np.array([r["frozen_length"] for r in rs])
            def cell(x: np.ndarray) -> str:
                return "-" if np.isnan(x).all() else f"{np.nanmean(x):.1f} ({np.nanmin(x):.1f}-{np.nanmax(x):.1f})"
            lines.append(f"| {env_id} | {ENVS.get(env_id, (0, '?'))[1]} | {policy} | {len(rs)} | {cell(late)} | "
                         f"{cell(frozen)} | {sum(r['reached'] for r in rs)} of {sum(r['episodes'] for r in rs)} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> list[dict]:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    d = Args()
    p.add_argument("--envs", nargs="+", default=d.envs)
    for name in ("steps", "eval_episodes", "oracle", "oracle_steps", "seeds"):
        p.add_argument(f"--{name.replace('_', '-')}", type=int, default=getattr(d, name))
    p.add_argument("--utility", default=d.utility, choices=["reward", "scaled"])
    p.add_argument("--exploration", default=d.exploration, choices=["momentum", "random", "other"])
    p.add_argument("--out", default=d.out)
    p.add_argument("--quick", action="store_true", help="smoke run: 300 steps, 1 seed, 1 frozen episode")
    a = Args(**vars(p.parse_args(argv)))
    if a.quick:
        a.steps, a.eval_episodes, a.seeds, a.oracle_steps = 300, 1, 1, 100
    rows = []
    for env_id in a.envs:
        n_seeds = a.seeds or ENVS.get(env_id, (3, ""))[0]
        for seed in range(n_seeds):
            t0 = time.time()
            rows.append({"env": env_id, "policy": "esmc", "seed": seed, **run_agent(env_id, seed, a)})
            rows.append({"env": env_id, "policy": "random", "seed": seed, **run_random(env_id, seed, a.steps)})
            if a.oracle:
                rows.append({"env": env_id, "policy": f"oracle T={a.oracle}", "seed": seed,
                             **run_oracle(env_id, seed, a.oracle, a.oracle_steps)})
            print(f"{env_id} seed {seed}: " + ", ".join(f"{r['policy']} {r['late_length']:.1f}" for r in rows[-3:])
                  + f" ({time.time() - t0:.0f} s)", flush=True)
    out = Path(a.out)
    cols = list(rows[0])
    lines = [",".join(cols)] + [",".join(str(r[c]) for c in cols) for r in rows]
    write_text(out / "runs.csv", "\n".join(lines) + "\n")
    table = summary(rows, a)
    write_text(out / "summary.md", table)
    write_json(out / "versions.json", {"args": asdict(a), "versions": library_versions()})
    print(table)
    return rows


if __name__ == "__main__":
    main()
