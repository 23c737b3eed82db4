# Value-iteration presets (RL Zoo convention: exact --env spec, then world kind, then default).
default:
  gamma: 0.99
# The compound maze pays +100 at a goal: with gamma 0.99 the goal reward shrinks ~1% per action,
# enough to prefer fewer but dearer actions. A gamma this close to 1 keeps VI cost-optimal;
# the leftover discount only breaks ties between equally cheap paths toward fewer actions.
compound:
  gamma: 0.999999
