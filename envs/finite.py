"""The model of a finite deterministic world, as arrays and as Gymnasium's toy_text `P` table.

`FiniteModel` holds `next_state[s, a]`, `reward[s, a]`, `terminated[s, a]` and `cost[s, a]`
(what an action costs: 1 per move in a maze, 1 or 3 in the compound maze), the start and goal
states and each state's `(row, col)` cell. It is the `P` table in array form:
`P[s][a] == [(1.0, next_state[s, a], reward[s, a], terminated[s, a])]`, built on first use.
`step(s, a)` is the one transition of every finite world: the env's `step`, the vectorized env
and the evaluator all call it (agents/tabular/td_kernels.py's compiled loop reads the same arrays).
Goal states are absorbing: every action stays put, reward 0, terminated. See envs/FINITE.md.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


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

    def step(self, s, a) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(next states, rewards, terminated) of taking actions `a` in states `s`: integer
        scalars or arrays that broadcast together (numpy scalars out for scalars in). The
        results are new arrays; `cost[s, a]` is what the actions cost."""
        return self.next_state[s, a], self.reward[s, a], self.terminated[s, a]

    @property
    def P(self) -> dict[int, dict[int, list[tuple[float, int, float, bool]]]]:
        if self._P is None:
            ns, rw, tm = (x.tolist() for x in (self.next_state, self.reward, self.terminated))
            self._P = {
                s: {a: [(1.0, ns[s][a], rw[s][a], tm[s][a])] for a in range(self.n_actions)}
                for s in range(self.n_states)
            }
        return self._P

    def cell(self, s: int) -> tuple[int, int]:
        r, c = self.cells[s]
        return int(r), int(c)
