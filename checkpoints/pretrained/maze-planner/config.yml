algo: planner
env: mazes:perfect-11x11
env_kwargs: {}
seed: 0
budget:
  episodes: 300
  timesteps: null
eval_every: 2000
stop_at_optimal: false
max_seconds: null
hyperparams:
  gamma: 0.99
  learning_rate: 0.1
  epsilon: 0.1
  init_log_p: -0.6931471805599453
preset:
  name: null
  sources:
    n_episodes: default
    eval_every: default
    gamma: default
    learning_rate: default
    epsilon: default
  world:
    rows: 11
    cols: 11
split:
  train_seeds:
  - 1000000
  - 4294967296
  test_seeds:
  - 0
  - 100
  test_mazes: 100
  disjoint: 'seed ranges, and layouts: a training draw that is a test maze is redrawn'
