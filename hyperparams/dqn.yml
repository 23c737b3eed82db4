# SB3 DQN presets (RL Zoo convention: exact --env spec, then world kind, then default).
# Tuned on the bundled mazes with benchmarks/deep.py (results: benchmarks/results/deep.md).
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
  train_freq: 1          # one gradient step per env step: fewer env steps than train_freq 4
  gradient_steps: 1      # (regular-9x9: 20k steps against 81k), and fewer seconds too
  target_update_interval: 250
  exploration_fraction: 0.2
  exploration_final_eps: 0.05
  policy_kwargs: {net_arch: [64, 64]}
# Mazes: exploring starts and the study's reward (-1 per step, 0 at the goal), and a Q-network
# without hidden layer: on the one-hot state it is a table of Q-values, trained by SB3's replay
# and target network, each gradient step on a batch of 256 transitions, one step per 4 env
# steps. Measured with benchmarks/deep.py against the [64, 64] MLP of the default (train_freq 1):
# 1.7-4.5x fewer seconds to the optimum on the study mazes (regular-9x9: 12.7 s against 28 s;
# random-15x15: 6.9 s against 31 s, where the MLP missed the 60 s limit for one seed in a
# rerun), though sometimes more env steps (regular-9x9: 25k against 18k); the MLP never reached
# the goal of perfect-29x29 within 120 s.
maze:
  n_timesteps: 300000
  policy_kwargs: {net_arch: []}
  learning_rate: 0.05
  learning_starts: 1000
  batch_size: 256
  train_freq: 4
  target_update_interval: 500
  exploration_fraction: 0.1
  env_kwargs: {random_start: true, step_reward: -1, goal_reward: 0}
# Long perfect mazes: a 100-step training cap resets to a new random start sooner, so values
# spread back from the goal faster.
maze:perfect-15x15: &long_perfect_maze
  env_kwargs: {max_episode_steps: 100}
maze:perfect-29x29: *long_perfect_maze
