# Tabular Q-learning presets, keyed by env (RL Zoo convention): the exact --env spec wins,
# then the world kind (maze), then default. Override any key with --hp KEY=VALUE.
# Measured with benchmarks/tabular.py (results: benchmarks/results/tabular.md).
default:
  n_episodes: 500
  eval_every: 500
  alpha: 0.5          # deterministic worlds tolerate a large step size
  gamma: 0.99
  q_init: 0.0         # with step penalties, 0 is optimistic: untried actions look best
  explore: egreedy
  epsilon: 0.1
  epsilon_schedule: constant
# The compound maze (seed 000): reward 100 minus the action's cost (1 or 3); optimal means
# cheapest from all 368 starts, which each episode samples one at a time.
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
compound:
  n_episodes: 20000
  eval_every: 20000
  alpha: 1.0          # deterministic: the latest sample is the exact backup
  gamma: 1.0          # undiscounted: with gamma < 1 fewer steps can beat a lower cost
  q_init: 100.0       # the goal reward bounds every return: optimistic, so greedy explores
  temperature: 0.1    # Boltzmann / SA: Q is ~100x the mazes' scale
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
