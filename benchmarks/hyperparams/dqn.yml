# Stable-Baselines3 DQN on RobotinoBox-v0, in the RL Baselines3 Zoo layout (hyperparams/dqn.yml).
# `python -m benchmarks.compare --hp-sets default` uses the `default` block alone;
# `--hp-sets zoo` uses `default` updated by the block of the env (RobotinoBox-v0 to -v4).
# The env blocks are whole RL Zoo blocks (policy, n_timesteps) for `python -m rl_zoo3.train`;
# benchmarks.compare ignores n_timesteps: its budget comes from `--steps`, and exploration_fraction
# is a share of it. No observation normalisation (as the Zoo's CartPole).

# Default, not tuned: SB3's own defaults (DQN.__init__ of stable-baselines3 2.x, the MlpPolicy's
# net_arch [64, 64]), written out so that the report shows them. A 1e6 buffer is larger than any
# budget here, so nothing is ever dropped from it.
default:
  policy: MlpPolicy
  n_envs: 1
  learning_rate: !!float 1e-4
  buffer_size: 1000000
  learning_starts: 100
  batch_size: 32
  tau: 1.0
  gamma: 0.99
  train_freq: 4
  gradient_steps: 1
  target_update_interval: 10000
  exploration_fraction: 0.1
  exploration_initial_eps: 1.0
  exploration_final_eps: 0.05
  max_grad_norm: 10

# Almost tuned, and for CartPole-v1, not for this env: the RL Zoo's "# Almost Tuned" CartPole-v1
# block (DLR-RM/rl-baselines3-zoo, hyperparams/dqn.yml; n_timesteps 5e4 there).
RobotinoBox-v0: &zoo
  policy: MlpPolicy
  n_timesteps: !!float 5e4
  learning_rate: !!float 2.3e-3
  batch_size: 64
  buffer_size: 100000
  learning_starts: 1000
  gamma: 0.99
  target_update_interval: 10
  train_freq: 256
  gradient_steps: 128
  exploration_fraction: 0.16
  exploration_final_eps: 0.04
  policy_kwargs:
    net_arch: [256, 256]

# The same values for RobotinoBox-v1 to -v4 (the drive changed, not the task).
RobotinoBox-v1: *zoo
RobotinoBox-v2: *zoo
RobotinoBox-v3: *zoo
RobotinoBox-v4: *zoo
