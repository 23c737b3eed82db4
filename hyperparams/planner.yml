# Maze planner presets (`--algo planner`, agents/tabular/maze_planner.py; docs/PLANNER.md). Its one
# learned number settles within a few hundred episodes (each episode moves it 10 % of the way
# to that episode's fit); it is scored and checkpointed at the world's cadence
# (hyperparams/cadence.yml).
default:
  n_episodes: 300
  gamma: 0.99
  learning_rate: 0.1
  epsilon: 0.1
