"""`Maze-v0`: grid mazes from CSV or gym-maze .npy files, or bundled by name."""

from __future__ import annotations

from pathlib import Path

from envs.grid import STEP_NAMES, is_file, load_grid
from envs.grid_world import GridWorld, grid_model
from envs.options import check_world_options
from safeio.errors import InputError, did_you_mean

MAZE_DIR = Path(__file__).parent / "mazes"
DEFAULT_MAZE = "random-10x10"
# gym-maze's rewards: +1 for the step onto a goal, -0.1 / (rows * cols) for any other step.
GOAL_REWARD = 1.0
STEP_PENALTY = 0.1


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
        f"maze '{name_or_path}': not a bundled maze nor a file"
        f"{did_you_mean(name_or_path, bundled_mazes())} (bundled: {', '.join(bundled_mazes())})"
    )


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

    family = "maze"
    action_names = STEP_NAMES

    def __init__(
        self,
        maze: str = DEFAULT_MAZE,
        random_start: bool = False,
        step_reward: float | None = None,
        goal_reward: float = GOAL_REWARD,
        max_episode_steps: int | None = None,
        render_mode: str | None = None,
    ):
        options = {k: v for k, v in locals().items() if k not in ("self", "__class__")}
        check_world_options("Maze-v0", options)  # envs/options.py
        grid = load_grid(resolve_maze(maze))
        if step_reward is None:
            step_reward = -STEP_PENALTY / grid.free.size
        model = grid_model(grid, float(step_reward), float(goal_reward))
        self.maze = maze
        self._setup(grid, model, random_start, max_episode_steps, render_mode)
