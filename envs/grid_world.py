"""`GridWorld`, the base of the grid worlds (`Maze-v0`, `CompoundMaze-v0`), and the model of a grid.

`grid_model` turns a `Grid` (envs/grid.py) into the `FiniteModel` (envs/finite.py) a world
steps through; `GridWorld` is the Gymnasium env over the two, with what every grid world
declares for the tools that serve all world families (see envs/FINITE.md).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from envs.finite import FiniteModel
from envs.grid import DELTAS, STEP_NAMES, Cell, Grid
from envs.kinds import MAX_EPISODE_STEPS
from envs.planning import has_loops, shortest_steps
from envs.render import grid_ansi, grid_rgb
from safeio.errors import InputError
from safeio.validate import Rule, check

# The default step cap: four times the free cells leaves a random walk time to find the goal
# of small mazes and keeps hopeless early episodes of large ones short.
STEPS_PER_FREE_CELL = 4


def state_index(grid: Grid) -> np.ndarray:
    """`[r, c]` -> state index of a free cell (row-major order), -1 on walls."""
    index = np.full(grid.shape, -1, dtype=np.int64)
    index[grid.free] = np.arange(int(grid.free.sum()))
    return index


def single_step(grid: Grid, index: np.ndarray, action: int) -> np.ndarray:
    """`[r, c]` -> state after one step in `action`'s direction (the same state if blocked)."""
    dr, dc = DELTAS[action]
    r, c = np.indices(grid.shape)
    target_r = np.where(grid.open[:, :, action], r + dr, r)
    target_c = np.where(grid.open[:, :, action], c + dc, c)
    return index[target_r, target_c]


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
    Goal states are absorbing: stay, reward 0, terminated (FrozenLake's convention).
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
    next_state[goals] = goals[:, None]
    reward[goals] = 0.0
    terminated[goals] = True
    return FiniteModel(next_state, reward, terminated, cost, starts, goals, cells)


class GridWorld(gym.Env):
    """What every grid world shares: the model, reset from its starts, a short `step`, render.

    Subclasses build a `Grid` and a `FiniteModel` and call `_setup`; each declares its
    `family` (the name exports give the world, the key of its record in envs/kinds.py, which
    says how it is evaluated) and may extend `action_names`.
    """

    metadata = {"render_modes": ["ansi", "rgb_array"], "render_fps": 4}
    family: str
    action_names: tuple[str, ...] = STEP_NAMES

    def _setup(
        self,
        grid: Grid,
        model: FiniteModel,
        random_start: bool,
        max_episode_steps: int | None,
        render_mode: str | None,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise InputError(f"render_mode '{render_mode}': expected one of ansi, rgb_array")
        self.grid = grid
        self.model = model
        self.distances = shortest_steps(model)
        for s in model.starts:
            if self.distances[s] < 0:
                raise InputError(f"{grid.source}: start {model.cell(s)} cannot reach any goal")
        self.starts = [model.cell(s) for s in model.starts]
        self.goals = [model.cell(s) for s in model.goals]
        # Exploring starts use every free non-goal cell from which a goal can be reached:
        # walled-off pockets (gym-maze files have some) would only waste episodes.
        self.explore_starts = np.flatnonzero(self.distances > 0)
        if len(self.explore_starts) == 0:  # every start on a goal (a 1x1 maze): those starts
            self.explore_starts = np.asarray(model.starts, dtype=np.int64)
        self.random_start = bool(random_start)
        n_free = model.n_states
        if max_episode_steps is None:
            max_episode_steps = STEPS_PER_FREE_CELL * n_free
        # 0 is not "the default" and 2.5 is not 2: an integer >= 1, or None for the default.
        check("max_episode_steps", max_episode_steps, Rule("int", 1, MAX_EPISODE_STEPS))
        self.max_episode_steps = int(max_episode_steps)
        self.render_mode = render_mode
        self.observation_space = spaces.Discrete(model.n_states)
        self.action_space = spaces.Discrete(model.n_actions)
        self.s = int(model.starts[0])
        self.lastaction: int | None = None
        self.elapsed = 0

    @property
    def P(self):
        return self.model.P

    def properties(self) -> dict[str, int]:
        """What presets may match on (`agents.runs.presets`): the size, the starts and goals, the
        longest shortest path from a start, and whether some cells have several routes."""
        rows, cols = self.grid.shape
        return {
            "free_cells": int(self.model.n_states),
            "starts": len(self.model.starts),
            "goals": len(self.model.goals),
            "optimal_steps": int(self.distances[self.model.starts].max()),
            "loops": int(has_loops(self.model)),
            "rows": int(rows),
            "cols": int(cols),
        }

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = options or {}
        if "start" in options:
            self.s = self.state_of(tuple(options["start"]))
        elif self.random_start:
            self.s = int(self.np_random.choice(self.explore_starts))
        else:
            self.s = int(self.model.starts[self.np_random.integers(len(self.model.starts))])
        self.lastaction, self.elapsed = None, 0
        return self.s, {"cell": self.model.cell(self.s)}

    def step(self, action: int):
        s, a = self.s, int(action)
        s_next, reward, terminated = self.model.step(s, a)
        s_next, terminated = int(s_next), bool(terminated)
        info = {"cell": self.model.cell(s_next), "cost": float(self.model.cost[s, a])}
        self.s, self.lastaction = s_next, a
        self.elapsed += 1
        truncated = not terminated and self.elapsed >= self.max_episode_steps
        return s_next, float(reward), terminated, truncated, info

    def state_of(self, cell: Cell) -> int:
        r, c = cell
        matches = np.flatnonzero((self.model.cells[:, 0] == r) & (self.model.cells[:, 1] == c))
        if len(matches) == 0:
            raise InputError(f"start {cell}: not a free cell of {self.grid.source}")
        return int(matches[0])

    def render(self, policy_arrows: dict[Cell, int] | None = None):
        agent = self.model.cell(self.s)
        if self.render_mode == "ansi":
            return grid_ansi(self.grid, agent, policy_arrows)
        if self.render_mode == "rgb_array":
            return grid_rgb(self.grid, agent, policy_arrows)
        return None
