# Tabular Q-learning presets, keyed by env (RL Zoo convention): the exact --env spec wins,
# then the world kind (maze), then default. Override any key with --hp KEY=VALUE.
# Measured with benchmarks/tabular.py (results: benchmarks/results/tabular.md).
default:
  n_episodes: 500
  alpha: 0.5          # deterministic worlds tolerate a large step size
  gamma: 0.99
  q_init: 0.0         # with step penalties, 0 is optimistic: untried actions look best
  explore: egreedy
  epsilon: 0.1
  epsilon_schedule: constant
# The compound maze (seed 000): reward 100 minus the action's cost (1 or 3); optimal means
# cheapest from all 368 starts, which each episode samples one at a time.
# Any maze (agents/runs/presets.py: entries by kind and by the world's properties; none names a
# bundled maze). Chosen on the tune split of benchmarks/holdout.py and reported on its report
# split (results: benchmarks/results/holdout.md, seeds and mazes disjoint from the tuning ones).
# Optimistic initial values (Q0 = 1: no return of a maze exceeds its goal reward, +1 by default,
# 0 with the study's -1/0 reward) and greedy selection: every untried action looks best until
# tried, so exploration is systematic and ends by itself, and the final greedy policy is stable
# (e = 0.1 held constant never settles: the ALGORITHMS note in agents/tabular/TABULAR.md). The world is
# deterministic, so alpha = 1 is the exact backup. 50 episodes per start: an open room where
# every cell is a start needs every start's path learned (500 episodes visit 91 starts ~5 times).
# Big mazes (issue 21; measured on a tuning set of block mazes 81-161 a side and a 101x101 room,
# none of them the scale benchmark's): the greedy path becomes optimal after up to 1.2 episodes
# per free cell (the room; dfs mazes 0.14-0.38), so 2 per cell (the evaluation cadence is the
# world's, hyperparams/cadence.yml; benchmarks/results/scale.md, measured at the former 100 steps
# per free cell, has the evaluations' share at every size). Ties go
# to the first best action, as the learned policy picks it: training then walks the very path
# that is scored (with random ties the scored path can end on a stale, tied wall bump).
maze:
  n_episodes: =max(500, 50 * starts, 2 * free_cells)
  ties: first
  alpha: 1.0
  q_init: 1.0
  explore: greedy
compound:
  n_episodes: 20000
  alpha: 1.0          # deterministic: the latest sample is the exact backup
  gamma: 1.0          # undiscounted: with gamma < 1 fewer steps can beat a lower cost
  q_init: 100.0       # the goal reward bounds every return: optimistic, so greedy explores
  temperature: 0.1    # Boltzmann / SA: Q is ~100x the mazes' scale
# The swing (seed 002, issue 19): the phase observation (8 bins x the robot's posture: a table
# that holds at every amplitude), the pendulum reward (the energy the rod's motion carries in the
# current posture: the robot's own moves are not paid for), one decision per state visit and
# exploring starts; e decays from 1 at a constant rate, as the study's. Chosen by measurement on
# run seeds 100-105 (the benchmark reports seeds 0-4; envs/SWING.md, "Learning to pump"): the
# seed's own setup (four states, total energy, a decision every 0.05 s) keeps its measured ceiling
# and is `--preset study`.
swing:
  n_episodes: 100
  env_kwargs: {observation: phase, phase_bins: 8, reward: pendulum, hold_until_change: true,
               random_start: true}
  epsilon: 1.0
  epsilon_schedule: exponential
  epsilon_decay: 0.95
  epsilon_end: 0.0
# Seated pumping pays each move at once, so the learner is best myopic (gamma 0: all 6 tuning
# seeds end >= 95% of the reference; gamma 0.3: 4 of 6, the next visit's value carries the
# amplitude the phase leaves out). Exploring starts as wide as the swings it will make.
swing:rotational:
  gamma: 0.0
  env_kwargs: {random_start_deg: 20}
# Standing pumping's crouch pays at the ends and its stand-up at the bottom, a step or two
# apart: gamma 0.3. Starts up to 60 deg, as big as the swings it reaches (56 deg).
swing:parametric:
  gamma: 0.3
  env_kwargs: {random_start_deg: 60}
swing:combined:
  gamma: 0.3
  env_kwargs: {random_start_deg: 60}
# The study's own setup on the swing (seed 002, section 2.4): its four states (signs of angle and
# velocity), the total energy as reward, a decision every 0.05 s, from the default start, e
# decaying from 1: `train.py --preset study` (benchmarks/swing_learning.py measures its ceiling).
study:
  swing:
    n_episodes: 100
    # The one learner cadence kept (hyperparams/cadence.yml sets the others): a decision every
    # 0.05 s makes 4x the swing world's decisions per second, so an evaluation every 5 episodes
    # of 60 s (1200 decisions each), as the reproduction was measured.
    eval_every: 6000
    env_kwargs: {observation: discrete, reward: energy, hold_until_change: false,
                 random_start: false}
    gamma: 0.99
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
# The NAO-like robot (issue 35): commands 0.2 s late with jitter, sensor noise and +-5-20 %
# model error (`robot: nao`, envs/swing/robot.py), and a state that knows what is in flight
# (`in_flight: predicted`: the phase 0.2 s on, the posture last asked for; envs/ROBOT.md):
# `train.py --preset nao`. alpha 0.2, self_start_s 5 and phase_bins 14 as bqsa's nao preset
# (hyperparams/bqsa.yml says why; measured for this learner seated on seeds 0-3:
# envs/ROBOT-TARGETS.md, "Part C" and "Part D").
nao:
  swing:
    alpha: 0.2
    env_kwargs: {robot: nao, in_flight: predicted, self_start_s: 5, phase_bins: 14}
