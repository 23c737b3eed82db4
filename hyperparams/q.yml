# Tabular Q-learning presets, keyed by env (RL Zoo convention): the exact --env spec wins,
# then the world kind (maze), then default. Override any key with --hp KEY=VALUE.
default:
  n_episodes: 500
  eval_every: 500
  alpha: 0.5          # deterministic worlds tolerate a large step size
  gamma: 0.99
  q_init: 0.0         # with step penalties, 0 is optimistic: untried actions look best
  explore: egreedy
  epsilon: 0.1
  epsilon_schedule: constant
