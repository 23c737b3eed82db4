# SARSA presets (RL Zoo convention: exact --env spec, then world kind, then default).
# Measured with benchmarks/tabular.py (results: benchmarks/results/tabular.md).
default:
  n_episodes: 500
  eval_every: 500
  alpha: 0.5          # 0.8 and above: on-policy noise, perfect-29x29 no longer converges
  gamma: 0.99
  q_init: 0.0
  explore: egreedy
  epsilon: 0.1
  epsilon_schedule: constant
compound:
  n_episodes: 20000
  eval_every: 20000
  alpha: 1.0
  gamma: 1.0
  q_init: 100.0
  # With epsilon > 0 the on-policy values of this maze's runs-to-wall never settle on the
  # cheapest action from every start (0/5 seeds in 20000 episodes); optimism explores instead.
  explore: greedy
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
