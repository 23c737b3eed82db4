# SB3 PPO presets (RL Zoo convention: exact --env spec, then world kind, then default).
# Entries by world kind and properties (agents/runs/presets.py); none names a bundled maze.
# Measured with benchmarks/deep.py (bundled mazes) and benchmarks/holdout.py (held-out mazes).
default:
  n_timesteps: 100000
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
# Any maze. Exploring starts and the study's reward (-1 per step, 0 at the goal); a linear
# policy and value on the one-hot state (net_arch []: the [64, 64] MLP of the default entry
# never reached the goal of a 112-move maze in 120 s, nor in 400k steps: benchmarks/deep.py);
# 64 copies of 32 steps (a 2048-step rollout), all stepped at once by FiniteVecEnv, whose
# forward pass costs about the same for 64 states as for 8. Chosen on the tune split of
# benchmarks/holdout.py, reported on its report split. gamma 0.999, which DQN needs, left PPO
# short of the tune split's 200-move maze (0/3 in 150 s).
maze:
  n_timesteps: 5000000
  policy_kwargs: {net_arch: []}
  learning_rate: 0.01
  n_envs: 64
  n_steps: 32
  batch_size: 512
  env_kwargs: {random_start: true, step_reward: -1, goal_reward: 0}
# One route between any two cells: a faster policy cannot settle on a longer route, so twice the
# learning rate. Tune split, the 200-move maze: 2.1-2.2M steps and 58-64 s at 0.02 against
# 2.6-3.6M steps and 90-140 s at 0.01. With loops 0.02 settled on longer routes (3 of 12 loop-maze
# runs ended at 0.93-0.98 of optimal; 0.01: 24 of 24 loop and room runs optimal).
maze where loops == 0:
  learning_rate: 0.02
# Loops, ten starts (issue 38 item 5, benchmarks/tenstarts.py): two routes a few moves apart.
# With the fixed ent_coef 0.01 the actor's softmax saturated on a route 2 moves longer before
# the critic told the routes apart (the shorter route's action at 1e-4, entropy 0.004 nats):
# 3 loop 31x31 runs of 32 ended at 0.984-0.996 after 5,000,000 steps. An entropy bonus of 0.5
# falling linearly to 0 over the first 1,500,000 steps keeps both routes sampled while the
# critic learns; the greedy action is the shorter route's. Tuned on the tune split's
# loops-31x31-10s-b seed 0 (0.984 -> 1.000 at 870,016 steps, 42.2 CPU s); then every loop run
# of both splits reached 1.000 within 1,080,000 steps and 43 CPU s (docs/RELIABILITY.md
# section 5, with ten other changes, none of which held on every run); benchmarks/holdout.py's
# report-split loop mazes: 24 of 24 runs optimal. Not measured at 1000 free cells and above
# (the image entry below keeps its own settings).
maze where loops == 1 and free_cells < 1000:
  ent_coef: 0.5
  ent_coef_schedule: linear
  ent_coef_decay: 1500000
# Large mazes: the image through the value-propagation network
# (agents/deep/value_propagation.py), as for the maze families below, its map read from the walls and the goal only (one map per
# maze, so the rounds run once per batch, not once per image), with the same PPO settings as
# `mazes:`, exploring starts, and training episodes capped at 200 steps so that they end. The
# one-hot linear policy of `maze:` settled on a 244-move route of the 61x61 block maze of
# benchmarks/scale.py (0.885 of optimal). Chosen on two 61x61 block mazes that no benchmark
# uses (perfect_maze(61, 61, seed=5061 and 6061, extra_openings=61), 212 and 216 moves, run
# seed 0): optimal at 80,016 steps and 182 s, and at 100,016 steps and 224 s. The bound is a
# guess between the held-out family's largest maze (perfect 31x31) and these; not measured in
# between, nor above.
maze where free_cells >= 1000:
  obs: image
  image_net: vprop
  gamma: 1.0
  n_epochs: 10
  n_envs: 16
  n_steps: 32
  batch_size: 256
  learning_rate: 0.003
  vf_coef: 1.0
  policy_kwargs: {net_arch: [], features_extractor_kwargs: {map_sees_agent: false}}
  env_kwargs: {random_start: true, step_reward: -1, goal_reward: 0, max_episode_steps: 200}
# A maze drawn anew each episode (mazes:<family>-<rows>x<cols>), scored on its test mazes: the
# image, read by the value-propagation network (agents/deep/value_propagation.py) with linear heads,
# the policy's on the four step features, the value's on the distance. Chosen on
# mazes:perfect-11x11, run seed 0, test seeds 0-99 (envs/GENERALIZATION.md has the variants
# tried); benchmarks/generalization.py reports other run seeds on other test mazes. -1 per step
# and no discount (gamma 1) make a cell's value minus its distance, which the critic's linear
# head regresses straight off the network's distance feature: the default reward left the
# held-out ratio at 0.21 after 1,500 episodes, -1 per step with gamma 0.999 reached 1.00 by
# 1,933 but did not stay there (in a first benchmark run, since retired with its split: 1.00 at
# 717 episodes, 0.76 at 1,658, 0.95 at 2,000; another seed 0.04 after 634); with gamma 1 the
# tuning seeds 0, 4, 5, 6 all ended at 1.00 after
# 2,000 episodes (1.00 first at 828, 1,358, 1,260, 750): with a discount the value is not linear
# in the distance, and fitting it bends the distances the policy follows. A stalled seed (7,
# 0.03 throughout: the policy head leaning on the clamped distance feature) split the heads;
# with the split, seeds 0, 4, 5, 6, 7 all end at 1.00 after 2,000 episodes. stop_at_optimal off:
# the periodic evaluation plays the test set, which must not decide when training ends.
mazes:
  obs: image
  image_net: vprop
  n_episodes: 3000
  n_timesteps: null
  stop_at_optimal: false
  n_envs: 16
  n_steps: 32
  batch_size: 256
  learning_rate: 0.003
  n_epochs: 10           # 11x11: 1.00 from 1,308 episodes (4 epochs: from 1,933); 21x21 below
  gamma: 1.0
  vf_coef: 1.0
  policy_kwargs: {net_arch: []}
  env_kwargs: {step_reward: -1, goal_reward: 0}
# Smaller mazes: train on larger ones. The learned map makes a wall cost a number of free steps
# that settles just above the detours the training mazes show (envs/GENERALIZATION.md), and an
# 11x11 maze trained on 11x11 mazes alone settled at 57-69: run seed 4 failed 1 of 1,000 tuning
# mazes (test seeds 100-1,099), and every report seed failed the one held-out maze of split
# 16-18/50,000 whose way round a wall was 57 steps (11x11 mazes' longest detours: median 46,
# max 62 over test seeds 100-399). Training mazes of 5 to rows + 4 cells a side in a
# (rows + 4)-square frame (the test mazes walled into its top-left corner): run seeds 0, 4, 5,
# 6, 7 fail none of the 1,000, the wall at 81-95 free steps. Without the small sides (11-15)
# seed 4 stalled (0.05-0.20 for 1,200 episodes); a curriculum growing the smallest side from 5
# to 11 did as well as sides 5-15 throughout and was not kept. 15 measured for 11x11 only: the
# margin for other sizes is a guess.
mazes where rows < 15:
  env_kwargs: {min_train_size: 5, max_train_size: =rows + 4}
# Larger mazes: a curriculum. A random walk rarely finds the goal of a 21x21 maze within its
# 964-step cap, so from scratch PPO (4 epochs) had 0.00 held-out after 150 episodes of 21x21 and
# was stopped; training mazes of 5 to 21 cells a side, each walled into the 21x21 frame (the
# network has no size-bound weights), with 10 epochs: 0.78 at 905 episodes, 0.58 at 1,858,
# 0.99 at 2,070 and 2,415, 1.00 at 2,731 (run seed 0, test seeds 0-99; 4 epochs: 0.00 at 294
# episodes; learning rate 0.01: 0.01 at 592); with gamma 1 (above): seed 4 0.99 at 1,808 and
# 0.71 at 2,153, seed 0 still 0.00 at 389 (both stopped). Not measured between 11 and 21: the
# bound is a guess. The small mazes teach no long detour beside a wall, so the learned wall cost
# settles too low for the longest detours of 21x21 test mazes (envs/GENERALIZATION.md), and
# sides 19-21 from the start stalled one seed in five: the smallest side grows from 5 to rows - 2
# over each copy's first 100 episodes (the first 1,600 of 16 copies), then full-size mazes only.
# Tuning run seeds 0, 4, 5, 6 (3,000 episodes, final policies on test seeds 100-1,099): 2, 0,
# 1 and 1 failures of 1,000 (97.3%, 100%, 98.6%, 98.6% of optimal steps; sides 5-21 throughout:
# 6 and 5 on seeds 0 and 4, 92-93%), each 1.00 on test seeds 0-99 from 1,930, 1,729, 1,765 and
# 1,965 episodes to the end.
mazes where rows >= 15:
  env_kwargs: {min_train_size: 5, final_min_train_size: =rows - 2, curriculum_episodes: 100}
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
  gamma: 0.99         # 55.4 deg on both tuning seeds; gamma 0 to 0.6 settle on a 45-50 deg table
  env_kwargs: {random_start_deg: 60}
swing:combined:
  gamma: 0.99         # 67.5 and 71.1 deg (reference 69.2)
  env_kwargs: {random_start_deg: 60}
# The NAO-like robot seated (issue 35): `train.py --algo ppo --env swing:rotational --preset
# nao`, the same world as bqsa's nao preset (the profile, the in-flight state, seed 002's
# self-start, 14 phase bins; hyperparams/bqsa.yml says why). Seeds 0 and 1: 13.45 / 13.46 deg
# at 200 / 300 ms told the delay, as bqsa's (envs/ROBOT-TARGETS.md, "Part D"). Standing ppo
# keeps `--hp env.robot=nao env.in_flight=predicted` (8 bins; not tried with this preset).
nao:
  swing:
    env_kwargs: {robot: nao, in_flight: predicted, self_start_s: 5, phase_bins: 14}
