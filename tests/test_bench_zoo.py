"""RL Baselines3 Zoo interoperability: the Zoo's own trainer reads benchmarks/hyperparams/ppo.yml and
trains on RobotinoBox-v2 (a few hundred steps), and saves a model that loads and acts."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rl_zoo3", reason="the RL Zoo check needs the zoo extra")

ROOT = Path(__file__).resolve().parents[1]


def test_rl_zoo_trains_ppo_on_robotino_box_v2(tmp_path):
    """The Zoo command of docs/comparison.md, at a tiny size: a training-only time limit (``--env-kwargs
    max_episode_steps``; RobotinoBox's own is 9,600 epochs, which no short run reaches) makes episodes
    end, so the Zoo logs episode statistics; its EvalCallback evaluates on episodes of their own length;
    the seed comes from the command line."""
    logs = tmp_path / "logs"
    argv = [sys.executable, "-m", "rl_zoo3.train", "--algo", "ppo", "--env", "RobotinoBox-v2", "--gym-packages",
            "robotino_env", "-conf", str(ROOT / "benchmarks" / "hyperparams" / "ppo.yml"), "-n", "512",
            "--seed", "3", "--env-kwargs", "max_episode_steps:32", "--eval-env-kwargs", "max_episode_steps:16",
            "--eval-freq", "256", "--eval-episodes", "2", "-f", str(logs)]
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    run = subprocess.run(argv, cwd=tmp_path, capture_output=True, text=True, timeout=600, env=env)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    assert "ep_rew_mean" in run.stdout and "ep_len_mean" in run.stdout, run.stdout[-3000:]  # episode statistics
    assert "Eval num_timesteps=256, episode_reward=" in run.stdout, run.stdout[-3000:]
    (model,) = (logs / "ppo").glob("RobotinoBox-v2_*/RobotinoBox-v2.zip")
    config = (model.parent / "RobotinoBox-v2" / "config.yml").read_text()
    assert "n_steps" in config and "32" in config  # the tuned block of our file, not the Zoo's defaults
    args = (model.parent / "RobotinoBox-v2" / "args.yml").read_text()
    assert "- - seed\n    - 3\n" in args, args  # (the Zoo writes its arguments as an OrderedDict's items)
    evals = np.load(model.parent / "evaluations.npz")
    assert evals["timesteps"].tolist() == [256, 512] and evals["ep_lengths"].tolist() == [[16, 16], [16, 16]]

    import gymnasium as gym
    from stable_baselines3 import PPO

    import robotino_env  # noqa: F401

    agent = PPO.load(model, device="cpu")
    assert agent.num_timesteps >= 512
    env = gym.make("RobotinoBox-v2")
    obs, _ = env.reset(seed=0)
    action, _ = agent.predict(obs, deterministic=True)
    assert env.action_space.contains(int(action))
