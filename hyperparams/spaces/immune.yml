# Default search space of `sweep.py --algo immune` (agents/sweeps/search_space.py): Q-learning's step
# size and discount, and the immune rule's cloning (seed 000: beta, N_c, which clone acts).
alpha: {type: float, low: 0.05, high: 1.0}
gamma: {type: float, low: 0.8, high: 1.0}
q_init: {type: float, low: 0.0, high: 1.0}
clone_beta: {type: float, low: 0.05, high: 1.0}
clone_n: {type: int, low: 1, high: 8}
clone_selection: {type: categorical, choices: [farthest, roulette]}
