# Default search space of `sweep.py --algo es` (agents/sweeps/search_space.py): the genetic
# algorithm's population, selection pressure and mutation (agents/evolution/EVOLUTION.md).
population: {type: int, low: 8, high: 64}
elite: {type: int, low: 1, high: 4}
parents: {type: int, low: 2, high: 8}
sigma: {type: float, low: 0.05, high: 1.0, log: true}
sigma_decay: {type: float, low: 0.9, high: 1.0}
