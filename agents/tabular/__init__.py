"""Tabular learners and planners: a Q-table per state, no network.

`learners.py` holds the Q-table agent, the one episode loop and each algorithm's update rule
(`q`, `sarsa`, `bqsa`, `immune`); `td_kernels.py` the same loop compiled (numba) for finite
worlds; `exploration.py` the action-selection rules; `qtable.py` the `qtable.npz` file;
`planners.py` value and policy iteration on the world's model (`vi`, `pi`); `maze_planner.py`
the size-free maze planner (`planner`). TABULAR.md says why they are built as they are.
"""
