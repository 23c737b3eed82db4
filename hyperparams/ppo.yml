# SB3 PPO presets (RL Zoo convention: exact --env spec, then world kind, then default).
# Tuned on the bundled mazes with benchmarks/deep.py (results: benchmarks/results/deep.md).
default:
  n_timesteps: 100000
  eval_every: 1000
  stop_at_optimal: true
  obs: onehot
  n_envs: 4
  n_steps: 128
  batch_size: 128
  n_epochs: 4
  learning_rate: 0.001
  gamma: 0.99
  ent_coef: 0.01
  policy_kwargs: {net_arch: [64, 64]}
# Mazes: exploring starts and the study's reward (-1 per step, 0 at the goal).
# 400k steps: regular-9x9 seed 1 needs 146k (100k stopped it short); stop_at_optimal ends
# most runs far sooner.
maze:
  n_timesteps: 400000
  env_kwargs: {random_start: true, step_reward: -1, goal_reward: 0}
# Long perfect mazes: longer rollouts and GAE horizon, and the count bonus.
maze:perfect-15x15:
  n_timesteps: 400000
  n_steps: 512
  batch_size: 256
  gae_lambda: 0.98
  count_bonus: 0.1
# perfect-29x29: a linear policy and value on the one-hot state (net_arch []), no bonus, and
# 64 envs of 32 steps (the same 2048-step rollout as 8 x 256): the policy's forward pass costs
# about the same for 64 states as for 8, and FiniteVecEnv steps all copies at once. Seeds 0-2
# were optimal after 1.9-2.3M steps and 70-82 s (benchmarks/results/deep.md); 8 x 256 through
# DummyVecEnv needed 1.9-2.6M steps and 150-220 s, beyond the issue's 120 s. The [64, 64]
# preset above never reached the goal in 120 s, nor in 400k steps.
maze:perfect-29x29:
  n_timesteps: 5000000
  eval_every: 10000
  policy_kwargs: {net_arch: []}
  learning_rate: 0.01
  n_envs: 64
  n_steps: 32
  batch_size: 512
