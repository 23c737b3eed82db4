# Value-iteration presets (RL Zoo convention: exact --env spec, then world kind, then default).
default:
  gamma: 0.99
# The compound maze pays +100 at a goal: with gamma 0.99 the goal reward shrinks ~1% per action,
# enough to prefer fewer but dearer actions. A gamma this close to 1 keeps VI cost-optimal;
# the leftover discount only breaks ties between equally cheap paths toward fewer actions.
compound:
  gamma: 0.999999
# Paths past 4,000 moves (a 999x999 maze: 13,180): with gamma 0.99 the goal moves a value d
# moves away by gamma^d (1e-58 there), below float64's resolution of the step penalties summed,
# so the greedy policy is arbitrary far from the goal. gamma = 1 - 1 / (4 d) keeps gamma^d at
# 0.78 (benchmarks/results/scale.md).
maze where optimal_steps > 4000:
  gamma: =1 - 1 / (4 * optimal_steps)
