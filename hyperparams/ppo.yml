# SB3 PPO presets (RL Zoo convention: exact --env spec, then world kind, then default).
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
maze:
  env_kwargs: {random_start: true, step_reward: -1, goal_reward: 0}
