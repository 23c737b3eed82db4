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
