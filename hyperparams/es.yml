# Evolutionary neural network presets (`--algo es`, agents/evolution/es.py; RL Zoo convention:
# exact --env spec, then world kind, then default). Measured with benchmarks/evolution.py
# (results: benchmarks/results/evolution.md).
default:
  n_timesteps: 1000000
  population: 32
  elite: 2
  selection: truncation
  parents: 8
  crossover: 0.0
  init_scale: 1.0
  sigma: 0.3
  sigma_schedule: exponential
  sigma_end: 0.02
  sigma_decay: 0.98
  rollouts: 1
  fitness: return
  hidden: [16]
  activation: relu      # tanh with sigma 0.3: near-linear policies that do not pump (module doc)
  workers: 1
# The swing: angle / 0.5 rad and rate / 1.25 rad/s (a 30-degree swing gives about +-1 on
# both; posture inputs stay in [0, 1]). Training rollouts of 20 s (400 decisions) cost a third
# of whole 60-s episodes, and the policies they evolve pump as well over the 60 s that
# evaluation plays (parametric >= 95% of the reference by generation 16, seeds 0-3 all
# above 1.01 at 50). 50 generations of 32 x 400 steps.
swing:
  n_timesteps: 640000
  obs_scale: [2.0, 0.8]
  rollout_steps: 400
# Seated pumping starts from rest, and on the Box no network evolved to start it (0.0-0.1 deg
# after 640,000 steps, also with exploring starts and the pendulum reward). On the tabular
# presets' phase states (8 bins x posture, one-hot, no hidden layer, sparse mutations as for
# mazes) it does: what is evolved is where in the swing the robot leans back and forward again
# (the best such table: 13.9 deg, reference 13.25). Exploring starts within +-8 deg (near rest
# as well as near the settled amplitude), 4 rollouts of 400 decisions (about 54 s) per genome.
# Tuning seeds 100-103, final amplitudes 12.2, 12.8, 13.9, 0.0 deg (the last never found a table
# that starts the swing); from rest only: 10.5-13.9 on 4 seeds with 320,000 steps, but 0.5 on
# one of two with whole 300-s rollouts; starts within +-20: 2 of 4 stuck at 0 (envs/SWING.md).
swing:rotational:
  obs_scale: null
  hidden: []
  sigma: 1.0
  sigma_schedule: constant
  mutation_rate: 0.05
  rollouts: 4
  env_kwargs: {observation: phase, phase_bins: 8, reward: pendulum, hold_until_change: true,
               random_start: true, random_start_deg: 8}
# Standing: a linear policy (no hidden layer) on the phase's harmonics (observation=harmonics),
# which holds the reference's family (stand up a fixed time before each bottom) and does not
# depend on the amplitude, trained from where the reference settles under the default bearings
# (56 deg, `evaluate.py --optimum`; with other bearings start at theirs) with the pendulum
# reward, so a genome's fitness is what it gains or loses there. Tuning seeds 100-102: 1.003,
# 1.004, 1.004 of the reference. The Box network of `swing:` settled at 0.98-0.99 (55.2, 52.3,
# 53.6 deg): its 20-s fitness from the 30-deg push does not tell 55.7 deg from 56.2; the same
# linear policy with that fitness 1.000, 1.002, 1.000 (envs/SWING.md).
swing:parametric:
  obs_scale: null
  hidden: []
  env_kwargs: {observation: harmonics, reward: pendulum, random_start: true,
               random_start_min_deg: 56, random_start_deg: 56}
# Finite worlds: the state one-hot. No hidden layer (a table of action preferences: a hidden
# layer only couples the states, so one mutation breaks states it was not meant for), sparse
# mutations (5% of the genes, sigma 1: each changes about one state's action) at a constant
# sigma, strong selection, exploring starts (as the dqn and ppo presets) and 16 rollouts per
# genome from random cells, each genome of a generation from the same cells. Stops once optimal
# from the maze's own starts (regular-5x5: 87 generations, 1.7M steps).
maze:
  n_timesteps: 5000000
  stop_at_optimal: true
  hidden: []
  sigma: 1.0
  sigma_schedule: constant
  mutation_rate: 0.05
  parents: 4
  rollouts: 16
  env_kwargs: {random_start: true}
# Every non-goal cell of the compound maze is a start already. A 40-step training cap keeps the
# rollouts that never reach a goal short (with the default 4 x 368 a generation took 1.5M
# steps). Not a good fit: 368 states x 8 actions is a large table to evolve one mutation at a
# time; cost_ratio 0.26 after 310 generations (8.6M steps, 90 s with 2 workers).
compound:
  n_timesteps: 10000000
  stop_at_optimal: true
  hidden: []
  sigma: 1.0
  sigma_schedule: constant
  mutation_rate: 0.02
  parents: 4
  rollouts: 32
  env_kwargs: {max_episode_steps: 40}
