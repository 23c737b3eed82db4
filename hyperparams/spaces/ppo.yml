# Default search space of `sweep.py --algo ppo` (agents/sweeps/search_space.py), the ranges RL Zoo's
# Optuna sampler uses for PPO (rl_zoo3/hyperparams_opt.py), narrowed to small worlds.
learning_rate: {type: float, low: 1.0e-5, high: 1.0e-2, log: true}
gamma: {type: float, low: 0.9, high: 0.9999}
n_steps: {type: categorical, choices: [64, 128, 256, 512, 1024]}
batch_size: {type: categorical, choices: [32, 64]}
ent_coef: {type: float, low: 1.0e-8, high: 0.1, log: true}
clip_range: {type: categorical, choices: [0.1, 0.2, 0.3]}
gae_lambda: {type: float, low: 0.8, high: 1.0}
