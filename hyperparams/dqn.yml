# SB3 DQN presets (RL Zoo convention: exact --env spec, then world kind, then default).
# Entries by world kind and properties (agents/runs/presets.py); none names a bundled maze.
# Measured with benchmarks/deep.py (bundled mazes) and benchmarks/holdout.py (held-out mazes).
default:
  n_timesteps: 100000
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
# Any maze. Exploring starts and the study's reward (-1 per step, 0 at the goal), a 100-step
# training cap (a new random start sooner, so values spread back from the goal faster), and a
# Q-network without hidden layer: on the one-hot state a table of Q-values, trained by SB3's
# replay and target network (several times faster than the [64, 64] MLP of the default entry,
# which never reached the goal of a 112-move maze within 120 s: benchmarks/results/deep.md).
# Chosen on the tune split of benchmarks/holdout.py, reported on its report split:
# - gamma 0.999: with -1 per step, neighbouring states' values differ by gamma^d, 0.99^200 =
#   0.13 at 200 moves from the goal, less than the network's noise (0.99 left 21 of 511 states
#   of a 200-move maze with a wrong greedy action after 230k steps, 0/3 seeds optimal in
#   150 s); 0.999^200 = 0.82 (3/3 seeds optimal).
# - 8 copies stepped at once (FiniteVecEnv), 2 gradient steps of 256 per 8 transitions: the
#   same updates per transition as train_freq 4 on one copy, at 1.7x the steps per second
#   (the 200-move maze: 122-160k steps, 50-64 s, against 175-258k steps, 100-149 s).
maze:
  n_timesteps: 300000
  gamma: 0.999
  n_envs: 8
  policy_kwargs: {net_arch: []}
  learning_rate: 0.05
  learning_starts: 1000
  batch_size: 256
  train_freq: 1
  gradient_steps: 2
  target_update_interval: 500
  exploration_fraction: 0.1
  env_kwargs: {random_start: true, step_reward: -1, goal_reward: 0, max_episode_steps: 100}
# Large mazes: the one-hot table trained as a table (agents/deep/DQN.md). Adam moves each weight by
# about the learning rate whatever its error, so a Q-value of -200 takes thousands of updates:
# the `maze:` entry left the 61x61 tuning maze at 0.00 after 300,000 steps (learning rates 0.3
# and 1.0, target every 50 steps: 0.00 at 700,000).
# Here plain SGD with learning rate batch_size / 2 moves each sampled Q(s, a) half way to its
# target; -1 / free_cells per step keeps every value in [-1, 0] (the Huber loss's quadratic
# part: the error's own size); every value starts at -1.5, below any true one, so values rise
# from the goal backwards; gamma 1; the target network renewed at every vector step (8 copies:
# 8 steps); a replay buffer that keeps every transition of the run; and a random behaviour
# policy throughout (Q-learning is off-policy): with epsilon falling over half the run, a seed
# settled on a 244-move route (212 optimal) from 82,000 to 300,000 steps, its greedy policy
# never trying the actions whose values still sat at -1.5. Chosen on the two 61x61 block mazes
# of PPO's entry (perfect_maze(61, 61, seed=5061 and 6061, extra_openings=61)), run seeds 0
# and 1: optimal at 147,008 and 133,008 steps, and at 255,008 and 109,008 (two runs at a time);
# hence twice the `maze:` budget. benchmarks/scale.py reports its own maze. The bound is PPO's:
# not measured below it (benchmarks/holdout.py's mazes, all under it, keep `maze:`).
maze where free_cells >= 1000:
  n_timesteps: 600000
  optimizer: sgd
  q_init: -1.5
  batch_size: 256
  learning_rate: =batch_size / 2
  gamma: 1.0
  target_update_interval: 8
  buffer_size: 1000000
  exploration_initial_eps: 1.0
  exploration_final_eps: 1.0
  env_kwargs: {step_reward: =-1 / free_cells}
# A maze drawn anew each episode (mazes:<family>-<rows>x<cols>), scored on its test mazes: the
# image, read by the value-propagation network (agents/deep/value_propagation.py) with a linear Q
# head, the study's reward (-1 per step) as for PPO's entry. Chosen while SB3 still spread its
# exploration schedule over an unbounded number of steps under an episode budget, so that
# epsilon stayed 1 and the Q-network learned off-policy from a random walk: on
# mazes:perfect-11x11, run seed 0, test seeds 0-99, held-out optimality 0.52 after 872
# episodes, 0.53 at 935, then 0.38 at 1,037 (PPO's entry: 0.98 at 691); lr 0.003 with gamma
# 0.99 reached 0.35 at 121 episodes and fell back to 0.25-0.3. Since epsilon follows an episode
# budget (agents/deep/sb3.py `BudgetProgress`), a random behaviour policy has to be asked for: with
# SB3's default fall to 0.05 over the first 10% of episodes the greedy policy's loops ran each
# episode to the step cap and the held-out ratio stayed at 0.01-0.12 for 711 episodes (run seed
# 10 of a benchmark run, since stopped and its split retired; the setting below is not chosen
# on it, it is the one the measurement above was made with).
# stop_at_optimal off: the test set must not decide when training ends.
mazes:
  obs: image
  image_net: vprop
  n_episodes: 3000
  n_timesteps: null
  stop_at_optimal: false
  n_envs: 4
  train_freq: 4
  gradient_steps: 1
  learning_rate: 0.001
  gamma: 0.999
  batch_size: 128
  target_update_interval: 1000
  exploration_initial_eps: 1.0
  exploration_final_eps: 1.0
  policy_kwargs: {net_arch: []}
  env_kwargs: {step_reward: -1, goal_reward: 0}
# The swing (issue 19): the tabular presets' phase observation (8 bins x the robot's posture,
# one-hot here), the pendulum reward, one decision per state visit and exploring starts. On the
# Box observation with a decision every 0.05 s neither learned to pump in 24,000 steps (tuning
# seeds 100-101: 0.0-0.6 deg seated, 0-8 deg standing, with either reward); on the phase states
# both did. Chosen on run seeds 100-101 (the benchmark reports 0-2; envs/SWING.md).
swing:
  n_timesteps: 24000
  env_kwargs: {observation: phase, phase_bins: 8, reward: pendulum, hold_until_change: true,
               random_start: true}
swing:rotational:
  gamma: 0.0          # seated pumping pays each move at once (tabular presets: the same)
  env_kwargs: {random_start_deg: 20}
swing:parametric:
  gamma: 0.3          # 55.4 deg on both tuning seeds (reference 56.0)
  env_kwargs: {random_start_deg: 60}
# Combined (32 states x 4 actions): 8-step returns with gamma 0.99, exploration over the first
# half, a target network renewed every 1,000 steps and twice the budget. Tuning seeds 100-103,
# final: 73.9, 62.6, 70.5, 71.2 deg (reference 69.2; 139-167 s each, two runs at once). Before:
# gamma 0.3 one-step 64.1, 35.7; gamma 0.99 one-step 13.4, 32.3; gamma 0.9 4-step 50.8, 64.9;
# 0.99 8-step at 24,000 steps 71.9, 60.7; with learning rate 0.0003 (48,000) 59.6, 77.1.
swing:combined:
  n_timesteps: 48000
  gamma: 0.99
  n_steps: 8
  exploration_fraction: 0.5
  target_update_interval: 1000
  env_kwargs: {random_start_deg: 60}
