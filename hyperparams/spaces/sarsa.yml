# Default search space of `sweep.py --algo sarsa` (agents/sweeps/search_space.py: float / int / categorical).
# The ranges every tabular learner's update and exploration rules are sensible over; a sweep
# samples them with Optuna's TPE on top of the world's preset (the preset's other keys stay).
alpha: {type: float, low: 0.05, high: 1.0}
gamma: {type: float, low: 0.8, high: 1.0}
q_init: {type: float, low: 0.0, high: 1.0}
explore: {type: categorical, choices: [greedy, egreedy]}
epsilon: {type: float, low: 0.01, high: 0.5, log: true}
