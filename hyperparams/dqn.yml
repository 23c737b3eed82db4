# SB3 DQN presets (RL Zoo convention: exact --env spec, then world kind, then default).
default:
  n_timesteps: 100000
  eval_every: 1000
  stop_at_optimal: true
  obs: onehot
  learning_rate: 0.001
  buffer_size: 50000
  learning_starts: 500
  batch_size: 64
  gamma: 0.99
  train_freq: 1
  gradient_steps: 1
  target_update_interval: 250
  exploration_fraction: 0.2
  exploration_final_eps: 0.05
  policy_kwargs: {net_arch: [64, 64]}
maze:
  env_kwargs: {random_start: true, step_reward: -1, goal_reward: 0}
