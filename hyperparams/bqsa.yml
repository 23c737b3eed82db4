# Backward Q-learning based SARSA presets (RL Zoo convention: exact --env spec, then world
# kind, then default). `--hp backward_base=q` runs backward Q-learning on Q-learning.
# Measured with benchmarks/tabular.py (results: benchmarks/results/tabular.md).
default:
  n_episodes: 500
  eval_every: 500
  alpha: 0.5
  gamma: 0.99
  q_init: 0.0
  explore: egreedy
  epsilon: 0.1
  epsilon_schedule: constant
  backward_base: sarsa
  # alpha_b 1 solves perfect mazes in 2-3 episodes but locks onto the first route found in
  # mazes with loops (random-15x15: 4 of 5 seeds never optimal); 0.5 solved all 20 seeds.
  alpha_b: 0.5
  gamma_b: 0.99
# Any maze (agents/presets.py: entries by kind and by the world's properties; none names a
# bundled maze). Chosen on the tune split of benchmarks/holdout.py and reported on its report
# split (results: benchmarks/results/holdout.md, seeds and mazes disjoint from the tuning ones).
# Optimistic initial values (Q0 = 1: no return of a maze exceeds its goal reward, +1 by default,
# 0 with the study's -1/0 reward) and greedy selection: every untried action looks best until
# tried, so exploration is systematic and ends by itself, and the final greedy policy is stable
# (e = 0.1 held constant never settles: the ALGORITHMS note in agents/TABULAR.md). The world is
# deterministic, so alpha = 1 is the exact backup. 50 episodes per start: an open room where
# every cell is a start needs every start's path learned (500 episodes visit 91 starts ~5 times).
# Big mazes (issue 21; measured on a tuning set of block mazes 81-161 a side and a 101x101 room,
# none of them the scale benchmark's): the greedy path becomes optimal after up to 1.2 episodes
# per free cell (the room; dfs mazes 0.14-0.38), so 2 per cell; the evaluation every 100 steps
# per free cell keeps scoring and checkpoints under a tenth of the learning time from about 10,000
# cells up (benchmarks/results/scale.md has the fraction at every size). Ties go
# to the first best action, as the learned policy picks it: training then walks the very path
# that is scored (with random ties the scored path can end on a stale, tied wall bump).
maze:
  n_episodes: =max(500, 50 * starts, 2 * free_cells)
  eval_every: =max(500, 100 * free_cells)
  ties: first
  alpha: 1.0
  q_init: 1.0
  explore: greedy
  alpha_b: 1.0
compound:
  n_episodes: 20000
  eval_every: 20000
  alpha: 1.0
  gamma: 1.0
  gamma_b: 1.0
  q_init: 100.0
  explore: greedy     # as sarsa.yml: epsilon > 0 keeps the on-policy values unsettled
  temperature: 0.1
# The swing (seed 002): the study's four states, and its e decaying from 1 at a constant rate.
swing:
  n_episodes: 100
  eval_every: 6000    # every 5 episodes of 60 s (1200 decisions each)
  env_kwargs: {observation: discrete}
  epsilon: 1.0
  epsilon_schedule: exponential
  epsilon_decay: 0.95
  epsilon_end: 0.0
# The first wave's maze defaults, e-greedy with e = 0.1 and alpha = 0.5 held constant from
# Q0 = 0 (the seeds' runs hold their settings constant): `train.py --preset first-wave` (mazes only;
# elsewhere it changes nothing).
# Kept for the reproduction tables; its final policy often flips between optimal and failing
# (`python benchmarks/holdout.py --split tune --preset first-wave` measures it).
first-wave:
  maze:
    n_episodes: 500
    alpha: 0.5
    q_init: 0.0
    explore: egreedy
    epsilon: 0.1
    epsilon_schedule: constant
    alpha_b: 0.5
