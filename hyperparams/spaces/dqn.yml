# Default search space of `sweep.py --algo dqn` (agents/sweeps/search_space.py), the ranges RL Zoo's
# Optuna sampler uses for DQN (rl_zoo3/hyperparams_opt.py), narrowed to small worlds.
learning_rate: {type: float, low: 1.0e-5, high: 1.0e-2, log: true}
gamma: {type: float, low: 0.9, high: 0.9999}
batch_size: {type: categorical, choices: [16, 32, 64, 128]}
exploration_fraction: {type: float, low: 0.05, high: 0.5}
exploration_final_eps: {type: float, low: 0.0, high: 0.2}
target_update_interval: {type: categorical, choices: [1, 100, 1000]}
count_bonus: {type: float, low: 0.0, high: 0.5}
