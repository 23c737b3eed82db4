"""The model of a finite deterministic world, as arrays and as Gymnasium's toy_text `P` table.

`FiniteModel` holds `next_state[s, a]`, `reward[s, a]`, `terminated[s, a]` and `cost[s, a]`
(what an action costs: 1 per move in a maze, 1 or 3 in the compound maze). It is the `P` table in
array form: `P[s][a] == [(1.0, next_state[s, a], reward[s, a], terminated[s, a])]`. Planners and
evaluators read the arrays because a 1000x1000 maze has four million transitions, too many for
Python lists to be quick; the `P` dict is built from them on first use.

Goal states follow FrozenLake: every action stays put, reward 0, terminated.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from envs.grid import DELTAS, Cell, Grid


@dataclass
class FiniteModel:
    next_state: np.ndarray  # int64 [S, A]
    reward: np.ndarray  # float64 [S, A]
    terminated: np.ndarray  # bool [S, A]
    cost: np.ndarray  # float64 [S, A]
    starts: np.ndarray  # int64 state indices
    goals: np.ndarray  # int64 state indices
    cells: np.ndarray  # int64 [S, 2]: (row, col) of each state
    is_goal: np.ndarray = field(init=False, repr=False)
    _P: dict | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        self.is_goal = np.zeros(self.n_states, dtype=bool)
        self.is_goal[self.goals] = True

    @property
    def n_states(self) -> int:
        return self.next_state.shape[0]

    @property
    def n_actions(self) -> int:
        return self.next_state.shape[1]

    @property
    def P(self) -> dict[int, dict[int, list[tuple[float, int, float, bool]]]]:
        if self._P is None:
            ns, rw, tm = (x.tolist() for x in (self.next_state, self.reward, self.terminated))
            self._P = {
                s: {a: [(1.0, ns[s][a], rw[s][a], tm[s][a])] for a in range(self.n_actions)}
                for s in range(self.n_states)
            }
        return self._P

    def cell(self, s: int) -> Cell:
        r, c = self.cells[s]
        return int(r), int(c)


def state_index(grid: Grid) -> np.ndarray:
    """`[r, c]` -> state index of a free cell (row-major order), -1 on walls."""
    index = np.full(grid.shape, -1, dtype=np.int64)
    index[grid.free] = np.arange(int(grid.free.sum()))
    return index


def grid_model(
    grid: Grid,
    step_reward: float,
    goal_reward: float,
    moves: list[np.ndarray] | None = None,
    costs: list[float] | None = None,
    goal_pays_cost: bool = False,
) -> FiniteModel:
    """The model of a grid world.

    By default the actions are the four single steps N, E, S, W of cost 1. Worlds with more
    actions (the compound maze) pass `moves`: one `[r, c] -> destination state` array per action,
    with its cost. A step earns `step_reward * cost`; a step onto a goal earns `goal_reward`
    instead (gym-maze's convention), or on top when `goal_pays_cost` (the compound maze's).
    """
    index = state_index(grid)
    cells = np.argwhere(grid.free).astype(np.int64)
    rows, cols = cells[:, 0], cells[:, 1]
    if moves is None:
        moves = [single_step(grid, index, a) for a in range(4)]
        costs = [1.0] * 4
    next_state = np.stack([m[rows, cols] for m in moves], axis=1)
    cost = np.tile(np.asarray(costs, dtype=np.float64), (len(cells), 1))
    goals = np.array(sorted(index[r, c] for r, c in grid.goals), dtype=np.int64)
    starts = np.array([index[r, c] for r, c in grid.starts], dtype=np.int64)
    terminated = np.isin(next_state, goals)
    step = step_reward * cost
    reward = np.where(terminated, goal_reward + (step if goal_pays_cost else 0.0), step)
    # Goal states are absorbing: stay, reward 0, terminated (FrozenLake's convention).
    next_state[goals] = goals[:, None]
    reward[goals] = 0.0
    terminated[goals] = True
    return FiniteModel(next_state, reward, terminated, cost, starts, goals, cells)


def single_step(grid: Grid, index: np.ndarray, action: int) -> np.ndarray:
    """`[r, c]` -> state after one step in `action`'s direction (the same state if blocked)."""
    dr, dc = DELTAS[action]
    r, c = np.indices(grid.shape)
    target_r = np.where(grid.open[:, :, action], r + dr, r)
    target_c = np.where(grid.open[:, :, action], c + dc, c)
    return index[target_r, target_c]
