# Stable-Baselines3 PPO on RobotinoBox-v0, in the RL Baselines3 Zoo layout (hyperparams/ppo.yml).
# `python -m benchmarks.compare --hp-sets default` uses the `default` block alone;
# `--hp-sets zoo` uses `default` updated by the block of the env (RobotinoBox-v0 to -v4).
# The env blocks are whole RL Zoo blocks (policy, n_timesteps), so the Zoo's own trainer reads them:
#   python -m rl_zoo3.train --algo ppo --env RobotinoBox-v2 --gym-packages robotino_env -conf benchmarks/hyperparams/ppo.yml
# benchmarks.compare ignores n_timesteps: its budget comes from `--steps`, every step of every one of
# the n_envs parallel envs counted. No observation normalisation (as the Zoo's CartPole).

# Default, not tuned: SB3's own defaults (PPO.__init__ of stable-baselines3 2.x, the MlpPolicy's
# net_arch pi=[64, 64], vf=[64, 64]), written out so that the report shows them.
default:
  policy: MlpPolicy
  n_envs: 1
  learning_rate: !!float 3e-4
  n_steps: 2048
  batch_size: 64
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5

# Tuned, but for CartPole-v1, not for this env: the RL Zoo's "# Tuned" CartPole-v1 block
# (DLR-RM/rl-baselines3-zoo, hyperparams/ppo.yml; n_timesteps 1e5 there). lin_x = linear from x to 0.
RobotinoBox-v0: &zoo
  policy: MlpPolicy
  n_timesteps: !!float 5e4
  n_envs: 8
  n_steps: 32
  batch_size: 256
  gae_lambda: 0.8
  gamma: 0.98
  n_epochs: 20
  ent_coef: 0.0
  learning_rate: lin_0.001
  clip_range: lin_0.2

# The same values for RobotinoBox-v1 to -v4 (the drive changed, not the task).
RobotinoBox-v1: *zoo
RobotinoBox-v2: *zoo
RobotinoBox-v3: *zoo
RobotinoBox-v4: *zoo
