# Stable-Baselines3 PPO on RobotinoBox-v0, in the RL Baselines3 Zoo layout (hyperparams/ppo.yml).
# `python -m benchmarks.compare --hyperparams default` uses the `default` block alone;
# `--hyperparams zoo` uses `default` updated by the block of the env (RobotinoBox-v0, RobotinoBox-v1).
# Not in the files: the budget (`n_timesteps` in the Zoo) comes from `--steps`; every step of every
# one of the n_envs parallel envs counts in it. No observation normalisation (as the Zoo's CartPole).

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
  n_envs: 8
  n_steps: 32
  batch_size: 256
  gae_lambda: 0.8
  gamma: 0.98
  n_epochs: 20
  ent_coef: 0.0
  learning_rate: lin_0.001
  clip_range: lin_0.2

# The same values for RobotinoBox-v1 (the drive changed, not the task).
RobotinoBox-v1: *zoo
