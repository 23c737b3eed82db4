"""`Maze-v0`: grid mazes from CSV or gym-maze .npy files, or bundled by name."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from envs.finite import FiniteModel, grid_model
from envs.grid import Cell, Grid, is_file, load_grid
from envs.options import MAX_EPISODE_STEPS, check_world_options
from envs.planning import has_loops, shortest_steps
from envs.render import grid_ansi, grid_rgb
from envs.validate import Rule, check
from safeio.errors import InputError

MAZE_DIR = Path(__file__).parent / "mazes"
DEFAULT_MAZE = "random-10x10"
# The default step cap: four times the free cells leaves a random walk time to find the goal
# of small mazes and keeps hopeless early episodes of large ones short.
STEPS_PER_FREE_CELL = 4


def bundled_mazes() -> list[str]:
    return sorted(p.stem for p in MAZE_DIR.glob("*.csv"))


def resolve_maze(name_or_path: str) -> Path:
    """A bundled maze's name (`random-10x10`) or a path to a .csv/.npy file."""
    bundled = MAZE_DIR / f"{name_or_path}.csv"
    if "/" not in name_or_path and "\\" not in name_or_path and is_file(bundled):
        return bundled
    path = Path(name_or_path)
    if is_file(path):
        return path
    if path.suffix.lower() in {".csv", ".npy", ".txt"} or "/" in name_or_path:
        raise InputError(f"{name_or_path}: no such maze file")
    raise InputError(
        f"maze '{name_or_path}': not a bundled maze nor a file "
        f"(bundled: {', '.join(bundled_mazes())})"
    )


class GridWorld(gym.Env):
    """What every grid world shares: the model, reset from its starts, a short `step`, render.

    Subclasses build a `Grid` and a `FiniteModel` and call `_setup`.
    """

    metadata = {"render_modes": ["ansi", "rgb_array"], "render_fps": 4}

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
        """What presets may match on (`agents.presets`): the size, the starts and goals, the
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
        a = int(action)
        s_next = int(self.model.next_state[self.s, a])
        reward = float(self.model.reward[self.s, a])
        terminated = bool(self.model.terminated[self.s, a])
        info = {"cell": self.model.cell(s_next), "cost": float(self.model.cost[self.s, a])}
        self.s, self.lastaction = s_next, a
        self.elapsed += 1
        truncated = not terminated and self.elapsed >= self.max_episode_steps
        return s_next, reward, terminated, truncated, info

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


class MazeEnv(GridWorld):
    """
    ## Description
    A grid maze read from a CSV block file (the reference maze study's format), a gym-maze
    `.npy` cell maze, or a bundled maze by name (`random-10x10`, `regular-9x9`,
    `perfect-29x29`, ...; see `envs/mazes/README.md`). The agent walks from a start to a goal.

    ## Action Space
    `Discrete(4)`: 0 NORTH, 1 EAST, 2 SOUTH, 3 WEST. A move into a wall or off the grid stays put.

    ## Observation Space
    `Discrete(n_free)`: the index of the agent's free cell, in row-major order over free cells
    (`env.unwrapped.model.cells[s]` is its (row, col)).

    ## Rewards
    gym-maze's default: +1 for the step onto a goal, `-0.1 / (rows * cols)` for any other step
    (bumps included). Set `step_reward` and `goal_reward` to change it, e.g. -1 and 0 as the
    reference study's DQN used.

    ## Starting State
    One of the maze's starts (uniformly); with `random_start=True` (exploring starts, for
    training) any free non-goal cell that can reach a goal. `reset(options={"start": (r, c)})`
    starts at a given cell.

    ## Episode End
    Terminated on reaching a goal; truncated after `max_episode_steps` (default 4 x free cells).

    ## Arguments
    `maze` (name or path), `random_start`, `step_reward`, `goal_reward`, `max_episode_steps`,
    `render_mode` (`ansi` or `rgb_array`).
    """

    def __init__(
        self,
        maze: str = DEFAULT_MAZE,
        random_start: bool = False,
        step_reward: float | None = None,
        goal_reward: float = 1.0,
        max_episode_steps: int | None = None,
        render_mode: str | None = None,
    ):
        options = {k: v for k, v in locals().items() if k not in ("self", "__class__")}
        check_world_options("Maze-v0", options)  # envs/options.py
        grid = load_grid(resolve_maze(maze))
        if step_reward is None:
            step_reward = -0.1 / grid.free.size
        model = grid_model(grid, float(step_reward), float(goal_reward))
        self.maze = maze
        self._setup(grid, model, random_start, max_episode_steps, render_mode)
